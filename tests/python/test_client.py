"""softarm.client against the real daemon and the real plant (wall clock, private netns).

One daemon + plant per module (operator_support): the daemon runs a config
that differs from the shipped one the client checks with. Every task kind is
taken and takes effect (the state and the commanded pressures in the status,
the estimate moving); every kind of bad task is rejected in-process with the
reason the daemon itself gives for the same message (sent raw, unchecked, to
the daemon: the reference is the daemon binary); the daemon's own refusals,
lost tasks, timeouts and a FAULT reset.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from daemon_support import N, T, task
from operator_support import DAEMON_CURVATURE_LIMIT, arm_fixture, make_ready
from softarm.client import Client, NoDaemon, RateMeter, Status, TaskBuilder, TaskRefused, TaskRejected, Timeout
from softarm.client.status import ChannelStatus

P_BIAS = 50.0  # config/controller.yaml controller.actuation.p_bias


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    yield from arm_fixture(tmp_path_factory)


@pytest.fixture(scope="module")
def client(arm):
    with Client(arm.url, timeout=5.0) as c:
        yield c


@pytest.fixture
def ready(arm, client):
    return make_ready(client, arm)


# ---- without a daemon -------------------------------------------------------------------
def _status(utime: int, **accepted) -> Status:
    channels = {name: ChannelStatus(name, count, 0, "", 0.0, 0.0, 0.0) for name, count in accepted.items()}
    z = np.zeros(2)
    return Status(utime=utime, tick=0, state="IDLE", task_mode="IDLE", fault_reason="", last_rejection="",
                  q=z, dq=z, q_ref=z, integral_q=z, x=z, x_d=z, in_contact=False, contact_force=z,
                  pressures=z, saturated=[], mocap_age=0.0, overruns=0, counters={}, channels=channels,
                  task_taken_id=-1, task_refused_id=-1, task_refused_reason="")


def test_rates_are_messages_per_second_of_the_daemons_clock_over_the_window():
    meter = RateMeter(window=1.0)
    # Statuses every 0.1 s; mocap accepted at 250/s, contact at 1000/s.
    for k in range(31):
        s = meter.add(_status(10_000_000 + k * 100_000, mocap=25 * k, contact=100 * k))
    assert s.rates["mocap"] == pytest.approx(250.0)
    assert s.rates["contact"] == pytest.approx(1000.0)
    assert s.rates["status"] == pytest.approx(10.0)
    # A restarted daemon (its clock behind the last status) starts the window over.
    s = meter.add(_status(1_000_000, mocap=0, contact=0))
    assert s.rates == {}
    s = meter.add(_status(1_500_000, mocap=50, contact=0))
    assert s.rates["mocap"] == pytest.approx(100.0)


def test_the_sample_file_formats(tmp_path):
    from softarm.client import SampleFileError, load_samples

    (tmp_path / "a.csv").write_text("# a comment\nt, q1, q2\n0, 0.1, 0.2\n1.5, 0.3, 0.4\n")
    times, values = load_samples(tmp_path / "a.csv", 2)
    np.testing.assert_array_equal(times, [0.0, 1.5])
    np.testing.assert_array_equal(values, [[0.1, 0.2], [0.3, 0.4]])
    (tmp_path / "b.csv").write_text("0,0.1\n2,-0.1\n")
    np.testing.assert_array_equal(load_samples(tmp_path / "b.csv", 3)[1], [[0.1] * 3, [-0.1] * 3])
    (tmp_path / "c.yaml").write_text("times: [0, 1]\nvalues: [0.1, [0.1, 0.2]]\n")
    np.testing.assert_array_equal(load_samples(tmp_path / "c.yaml", 2)[1], [[0.1, 0.1], [0.1, 0.2]])
    (tmp_path / "d.csv").write_text("0, 0.1, 0.2, 0.3\n")
    with pytest.raises(SampleFileError, match="sample 0: has 3 curvatures, the arm has 2"):
        load_samples(tmp_path / "d.csv", 2)
    with pytest.raises(SampleFileError, match="no such file"):
        load_samples(tmp_path / "none.csv", 2)


def test_no_daemon_is_an_exception_naming_the_url(netns_free_url):
    with Client(netns_free_url, timeout=0.5) as c:
        with pytest.raises(NoDaemon, match="no status from any daemon on"):
            c.status()
        with pytest.raises(NoDaemon):
            c.idle()


@pytest.fixture
def netns_free_url(arm):
    """A port of the module's namespace that no daemon uses."""
    return "udpm://239.255.76.67:7691?ttl=0"


# ---- every task kind, taken and taking effect ---------------------------------------------
def test_curvature_constant_is_taken_and_the_arm_tracks_it(ready, client, arm):
    target = -0.1
    taken = client.curvature(constant=target)
    assert taken.task_taken_id > 0 and taken.state == "TRACKING", taken.line()
    np.testing.assert_allclose(taken.q_ref, [target] * N)
    # The plant's stiffness differs from the nominal one: the integral closes the gap.
    s = client.wait_for(lambda s: np.all(np.abs(s.q - target) < 0.03), timeout=30.0)
    assert s.state == "TRACKING" and s.fault_reason == ""
    assert np.any(s.integral_q != 0.0), "the integral is on by default"


def test_cosine_without_integral_and_a_sampled_reference(ready, client):
    offset, amplitude, period = 0.05, 0.04, 2.0
    taken = client.curvature(cosine={"offset": offset, "amplitude": amplitude, "period": period},
                             integral=False)
    assert taken.state == "TRACKING"
    seen = []
    while len(seen) < 40:
        s = client.status()
        assert s.state == "TRACKING", s.line()
        seen.append(s)
    refs = np.array([s.q_ref for s in seen])
    assert np.all(refs >= offset - amplitude - 1e-9) and np.all(refs <= offset + amplitude + 1e-9)
    assert np.ptp(refs[:, 0]) > 0.1 * amplitude, "the cosine reference does not move"
    assert all(np.all(s.integral_q == 0.0) for s in seen), "the integral runs though the task said no"

    times, values = [0.0, 0.5, 1.0], [[0.0] * N, [0.05] * N, [0.08] * N]
    client.curvature(samples=(times, values))
    s = client.wait_for(lambda s: np.allclose(s.q_ref, values[-1]), timeout=10.0)
    assert s.state == "TRACKING"


def test_hold_pressure_impedance_and_idle_take_effect(ready, client):
    assert client.hold().state == "HOLDING"

    taken = client.pressure(segment=2, delta=10.0)
    assert taken.state == "PRESSURE"
    expected = np.full(2 * N, P_BIAS)
    expected[2], expected[3] = P_BIAS + 10.0, P_BIAS - 10.0  # segment 2: chambers 2 and 3
    np.testing.assert_allclose(taken.pressures, expected)
    # τ_2 = α (p_a − p_b) > 0 bends segment 2 positive, the others stay near straight.
    s = client.wait_for(lambda s: s.q[1] > 0.02, timeout=10.0)
    assert abs(s.q[1]) > np.max(np.abs(np.delete(s.q, 1))), s.q

    pressures = np.linspace(40.0, 60.0, 2 * N)
    np.testing.assert_allclose(client.pressure(pressures=pressures).pressures, pressures)

    taken = client.impedance(x0=[0.42071, 0.17929], xt=[0.33264, 0.15152], surface="circle")
    assert taken.state == "APPROACHING" and taken.task_mode == "IMPEDANCE"

    s = client.idle()
    assert s.state == "IDLE"
    np.testing.assert_allclose(client.wait_for(lambda s: s.task_mode == "IDLE").pressures, P_BIAS)


def test_a_second_task_in_the_same_state_is_confirmed_by_its_id(ready, client):
    first = client.hold()
    second = client.hold()
    assert first.state == second.state == "HOLDING"
    assert second.task_taken_id > first.task_taken_id


# ---- bad tasks: the daemon's words, before anything is sent ------------------------------
def _bad_messages():
    sampled = dict(reference=T.REFERENCE_SAMPLED, num_segments=N, q_constant=[0.0] * N)
    return {
        "beyond curvature_limit": task(T.MODE_CURVATURE, q_constant=[4.0] * N),
        "wrong number of segments": task(T.MODE_CURVATURE, q_constant=[0.1] * 3),
        "non-finite": task(T.MODE_CURVATURE, q_constant=[math.nan] * N),
        "times not increasing": task(T.MODE_CURVATURE, num_samples=2, sample_times=[0.0, 0.0],
                                     sample_values=[[0.0] * N] * 2, **sampled),
        "no samples": task(T.MODE_CURVATURE, num_samples=0, **sampled),
        "bad period": task(T.MODE_CURVATURE, reference=T.REFERENCE_COSINE, cosine_period=0.0),
        "unknown reference": task(T.MODE_CURVATURE, reference=7),
        "unknown surface": task(T.MODE_IMPEDANCE, surface="nowhere"),
        "out of reach": task(T.MODE_IMPEDANCE, surface="circle", x_approach=[2.0, 0.0], x_target=[2.0, 0.1]),
        "pressure out of limits": task(T.MODE_PRESSURE, pressures=[250.0] + [50.0] * (2 * N - 1)),
        "wrong number of chambers": task(T.MODE_PRESSURE, pressures=[50.0] * 3),
        "unknown mode": task(9),
    }


def test_every_bad_task_is_rejected_in_process_with_the_reason_the_daemon_gives(ready, client):
    builder = TaskBuilder()  # the shipped config; the daemon runs another (both refuse these)
    for what, message in _bad_messages().items():
        local = builder.reason(message)
        assert local, f"{what}: passed the in-process check"
        with pytest.raises(TaskRefused) as refused:
            client.send(message)  # unchecked, to the daemon itself
        assert refused.value.reason == local, what
        with pytest.raises(TaskRejected) as rejected:
            builder.check(message)
        assert rejected.value.reason == local
    # The typed methods build the same messages and stop them before sending.
    judged = client.status().handled("task")
    cases = [
        (lambda: client.curvature(constant=4.0), "reference beyond curvature_limit"),
        (lambda: client.curvature(constant=[0.1, 0.2]), f"task: num_segments must be 0 or {N}, got 2"),
        (lambda: client.curvature(constant=math.inf), "task: non-finite value"),
        (lambda: client.curvature(samples=([0.0, 1.0, 1.0], [[0.0] * N] * 3)), "task: reference times[2]"),
        (lambda: client.curvature(cosine={"period": -1.0}), "task: reference period: must be finite and > 0"),
        (lambda: client.impedance([0.4, 0.2], [0.3, 0.15], surface="nowhere"), "unknown surface"),
        (lambda: client.impedance([2.0, 0.0], [2.0, 0.1]), "impedance target out of reach"),
        (lambda: client.pressure(segment=1, delta=200.0), "pressure task outside [p_min, p_max]"),
        (lambda: client.pressure(pressures=[50.0] * 4), f"task: num_chambers must be 0 or {2 * N}, got 4"),
    ]
    for call, reason in cases:
        with pytest.raises(TaskRejected) as rejected:
            call()
        assert rejected.value.reason.startswith(reason), (rejected.value.reason, reason)
    with pytest.raises(TaskRejected, match="segments 1..5"):
        client.pressure(segment=N + 1, delta=1.0)
    time.sleep(0.2)
    assert client.status().handled("task") == judged, "a rejected task reached the daemon"


def test_a_task_the_daemon_refuses_gives_its_reason_and_changes_nothing(ready, client):
    q = 2.0  # within the shipped config's curvature_limit (3.14), beyond the daemon's
    assert q > DAEMON_CURVATURE_LIMIT
    with pytest.raises(TaskRefused) as refused:
        client.curvature(constant=q)
    assert refused.value.reason == "reference beyond curvature_limit"
    assert refused.value.status.state == "IDLE" and refused.value.status.task_refused_id == refused.value.task_id


# ---- lost tasks, timeouts -----------------------------------------------------------------
def test_a_task_that_never_arrives_is_resent_then_times_out_with_the_last_status(arm, ready):
    # Tasks published where the daemon does not listen: every status shows no task judged.
    with Client(arm.url, timeout=1.5, resend_after=0.2, task_channel="SOFTARM_TASK_NOWHERE") as lost:
        with pytest.raises(Timeout) as timed_out:
            lost.hold()
        assert timed_out.value.status is not None and timed_out.value.status.state == "IDLE"
        assert "not confirmed within 1.5 s" in str(timed_out.value)
        assert lost.resends >= 2


def test_wait_for_times_out_with_the_last_status(ready, client):
    with pytest.raises(Timeout) as timed_out:
        client.wait_for("ARRIVED", timeout=0.5)
    assert timed_out.value.status.state == "IDLE"
    assert "not ARRIVED within 0.5 s" in str(timed_out.value)


# ---- a sim-clock daemon: tasks stamped on its simulated clock ------------------------------
def test_a_sim_clock_daemon_takes_tasks_stamped_on_its_clock(arm):
    from daemon_support import CONTROLLER_CONFIG, PLANT_CONFIG, controller_binary, plant_binary

    url = "udpm://239.255.76.67:7693?ttl=0"  # beside the module's wall-clock arm
    arm.procs.start("sim_daemon", [controller_binary(), "--config", CONTROLLER_CONFIG, "--clock", "sim",
                                   "--lcm-url", url])
    arm.procs.start("sim_plant", [plant_binary(), "--config", PLANT_CONFIG, "--clock", "sim", "--lcm-url", url,
                                  "--expect-segments", str(N)])
    try:
        with Client(url, timeout=10.0) as sim:
            first = sim.wait_for(lambda s: s.sim_clock and s.utime > 200_000)
            # Simulated time, nowhere near the realtime clock a wall daemon is stamped with.
            assert first.utime < 1e12
            assert sim.hold().state == "HOLDING"
            assert sim.curvature(constant=-0.05).state == "TRACKING"
            assert sim.status().channels["task"].rejected == 0
    finally:
        arm.procs.stop("sim_plant")
        arm.procs.stop("sim_daemon")


# ---- FAULT (last: it stops the plant) -----------------------------------------------------
def test_fault_refuses_tasks_until_reset_with_fresh_mocap(arm, ready, client):
    client.curvature(constant=0.0)  # a closed loop: it needs mocap (IDLE does not)
    arm.stop_plant()  # mocap stops: FAULT after mocap_timeout; recovery: reset
    s = client.wait_for("FAULT", timeout=10.0)
    assert "mocap" in s.fault_reason
    with pytest.raises(TaskRefused, match="in FAULT: send RESET_FAULT first"):
        client.curvature(constant=0.1)
    with pytest.raises(TaskRefused, match="fault persists: no fresh mocap"):
        client.reset_fault()
    arm.start_plant()
    client.wait_for(lambda s: s.channels["mocap"].accepted > 0 and s.mocap_age < 0.1, timeout=20.0)
    assert client.status().state == "FAULT"  # recovery: reset — fresh mocap alone does not leave it
    assert client.reset_fault().state == "IDLE"
    assert client.hold().state == "HOLDING"


def test_a_scenarios_sampled_curvature_task_encodes_like_the_clients(tmp_path):
    """runconfig's sampled task carries q_constant (it shares num_segments on the wire), as the
    client's does: both encode, and the daemon's conversion (ported by TaskBuilder) takes them."""
    from harness_support import scenario_copy
    from softarm.runconfig import prepare_run
    from softarm.scenario import load_scenario

    def edit(doc):
        doc["runs"] = [{"name": "sampled", "tasks": [{"at": 0.2, "mode": "curvature", "reference": "sampled",
                                                      "times": [0.0, 1.0], "values": [[0.0] * N, [0.1] * N],
                                                      "use_integral": True}]}]
        doc.pop("acceptance", None)

    scenario = load_scenario(scenario_copy(tmp_path, "curvature_tracking", edit, "sampled"))
    prepared = prepare_run(scenario, scenario.runs[0], tmp_path / "run")
    message = prepared.messages[0].message
    assert message.reference == T.REFERENCE_SAMPLED
    message.encode()
    ours = TaskBuilder().curvature(samples=([0.0, 1.0], [[0.0] * N, [0.1] * N]))
    assert TaskBuilder().reason(message) is None
    assert type(ours).decode(ours.encode()).sample_values == type(message).decode(message.encode()).sample_values
