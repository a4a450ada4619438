"""`softarm task ...` and `softarm status [--watch]` as a user runs them, against the
real daemon and the real plant (wall clock, private netns; operator_support).

Each task kind: exit 0 and one line, and the daemon's status shows it took
effect (read here with softarm.client). Bad tasks: exit 2 with the in-process
Controller's reason and nothing reaches the daemon (its task channel's counts
do not move). A task the daemon refuses (valid for the shipped config the CLI
checks with, not for the daemon's): exit 1 with the daemon's reason. No
daemon: exit 3. The status screen, once and --watch.
"""

from __future__ import annotations

import os
import re
import select
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from daemon_support import N
from lcm_netns import REPO_ROOT
from operator_support import arm_fixture, make_ready, softarm_cli
from softarm.client import Client

P_BIAS = 50.0
NO_DAEMON_URL = "udpm://239.255.76.67:7692?ttl=0"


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


def task_cli(arm, *args, timeout: float = 5.0):
    return softarm_cli(["task", *args, "--lcm-url", arm.url, "--timeout", timeout])


def taken(done: subprocess.CompletedProcess) -> int:
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1, done.stdout
    match = re.match(r"task (\d+) taken: ", lines[0])
    assert match, lines[0]
    return int(match.group(1))


def test_every_task_kind_is_taken_and_takes_effect(arm, ready, client, tmp_path):
    task_id = taken(task_cli(arm, "curvature", "--constant", "-0.1"))
    s = client.status()
    assert s.task_taken_id == task_id and s.state == "TRACKING"
    np.testing.assert_allclose(s.q_ref, [-0.1] * N)

    per_segment = [-0.02, -0.04, -0.06, -0.08, -0.1]
    taken(task_cli(arm, "curvature", "--constant", *per_segment))
    np.testing.assert_allclose(client.status().q_ref, per_segment)

    taken(task_cli(arm, "curvature", "--cosine", "--offset", "0.05", "--amplitude", "0.04", "--period", "2",
                   "--no-integral"))
    s = client.wait_for(lambda s: s.state == "TRACKING" and s.q_ref[0] > 0.0)
    assert np.all(s.q_ref <= 0.09 + 1e-9) and np.all(s.integral_q == 0.0)

    csv = tmp_path / "q.csv"
    csv.write_text("t, q\n0.0, 0.0\n0.3, 0.06\n")
    taken(task_cli(arm, "curvature", "--file", csv))
    client.wait_for(lambda s: s.state == "TRACKING" and np.allclose(s.q_ref, 0.06), timeout=10.0)
    yml = tmp_path / "q.yaml"
    yml.write_text(f"times: [0.0, 0.2]\nvalues: [0.0, {[0.01 * (i + 1) for i in range(N)]}]\n")
    taken(task_cli(arm, "curvature", "--file", yml))
    client.wait_for(lambda s: np.allclose(s.q_ref, [0.01 * (i + 1) for i in range(N)]), timeout=10.0)

    taken(task_cli(arm, "hold"))
    assert client.status().state == "HOLDING"

    taken(task_cli(arm, "pressure", "--segment", "3", "--delta", "8"))
    s = client.status()
    expected = np.full(2 * N, P_BIAS)
    expected[4], expected[5] = P_BIAS + 8.0, P_BIAS - 8.0
    assert s.state == "PRESSURE"
    np.testing.assert_allclose(s.pressures, expected)

    taken(task_cli(arm, "impedance", "--x0", "0.42071", "0.17929", "--xt", "0.33264", "0.15152",
                   "--surface", "circle"))
    assert client.status().state in ("APPROACHING", "EXPLORING")

    taken(task_cli(arm, "idle"))
    assert client.status().state == "IDLE"
    taken(task_cli(arm, "reset-fault"))  # not in FAULT: taken, nothing to do
    assert client.status().state == "IDLE"


BAD = [
    (["curvature", "--constant", "4"], "reference beyond curvature_limit"),
    (["curvature", "--constant", "nan"], "task: non-finite value"),
    (["curvature", "--constant", "0.1", "0.2"], f"task: num_segments must be 0 or {N}, got 2"),
    (["curvature", "--cosine", "--period", "0"], "task: reference period: must be finite and > 0"),
    (["impedance", "--x0", "0.4", "0.2", "--xt", "0.3", "0.15", "--surface", "nowhere"], "unknown surface"),
    (["impedance", "--x0", "2", "0", "--xt", "2", "0.1"], "impedance target out of reach"),
    (["pressure", "--segment", "1", "--delta", "200"], "pressure task outside [p_min, p_max]"),
    (["pressure", "--segment", "9", "--delta", "1"], "the arm has segments 1..5"),
]


def test_every_kind_of_bad_task_exits_2_with_the_controllers_reason_and_sends_nothing(arm, ready, client,
                                                                                   tmp_path):
    judged = client.status().handled("task")
    bad_file = tmp_path / "backwards.csv"
    bad_file.write_text("0, 0.1\n1, 0.2\n0.5, 0.3\n")
    for args, reason in BAD + [(["curvature", "--file", bad_file], "task: reference times[2]")]:
        done = task_cli(arm, *args)
        assert done.returncode == 2, (args, done.stdout, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("softarm: task rejected (not sent): "), done.stderr
        assert reason in lines[0], (args, lines[0])
    missing = task_cli(arm, "curvature", "--file", tmp_path / "none.csv")
    assert missing.returncode == 2 and "no such file" in missing.stderr
    bad_config = task_cli(arm, "idle", "--config", tmp_path / "none.yaml")
    assert bad_config.returncode == 2 and "no such controller config" in bad_config.stderr
    time.sleep(0.2)
    assert client.status().handled("task") == judged, "a rejected task reached the daemon"


def test_a_task_the_daemon_refuses_exits_1_with_its_reason(arm, ready, client):
    done = task_cli(arm, "curvature", "--constant", "2.0")  # the daemon's curvature_limit is 1.0
    assert done.returncode == 1, (done.stdout, done.stderr)
    assert done.stderr.strip() == "softarm: task refused by the daemon: reference beyond curvature_limit"
    assert client.status().state == "IDLE"


def test_no_daemon_exits_3(arm):
    started = time.monotonic()
    done = softarm_cli(["task", "hold", "--lcm-url", NO_DAEMON_URL, "--timeout", "1"])
    assert done.returncode == 3, done.stderr
    assert done.stderr.strip() == (f"softarm: no status from any daemon on {NO_DAEMON_URL} within 1 s "
                                   "(channel SOFTARM_STATUS)")
    assert time.monotonic() - started < 30.0
    status = softarm_cli(["status", "--lcm-url", NO_DAEMON_URL, "--timeout", "1"])
    assert status.returncode == 3 and "no status from any daemon" in status.stderr


def test_status_shows_state_estimates_counters_and_rates(arm, ready, client):
    taken(task_cli(arm, "pressure", "--segment", "1", "--delta", "5"))
    done = softarm_cli(["status", "--lcm-url", arm.url])
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "state      PRESSURE   task PRESSURE" in out
    for label in ("q ", "x ", "contact ", "pressures ", "mocap age", "channels", "counters"):
        assert re.search(rf"^{label}", out, re.M), (label, out)
    assert "+55.0, +45.0" in out  # segment 1's chambers
    rows = {m.group(1): (int(m.group(2)), float(m.group(3)))
            for m in re.finditer(r"^\s+(mocap|contact|task)\s+(\d+)\s+\d+\s+([\d.]+)/s", out, re.M)}
    assert set(rows) == {"mocap", "contact", "task"}, out
    # The plant publishes mocap at 250 Hz (1 % of frames dropped) and contact at 1 kHz:
    # the rates are counts over the daemon's clock, never above what was sent.
    assert 0 < rows["mocap"][1] <= 250 * 1.2 and 0 < rows["contact"][1] <= 1000 * 1.2, rows
    assert re.search(r"^  task\s+.*accepted \d+", out, re.M), out  # counters, grouped
    taken(task_cli(arm, "idle"))


def test_status_watch_refreshes_in_place_until_ctrl_c(arm, ready):
    # -X faulthandler: if it ever hangs after the Ctrl-C (it did, with every core busy, before
    # the watch took its stop signals through the wakeup fd: softarm/client/cli.py), SIGABRT
    # makes it print every thread's stack, which the failure then shows.
    proc = subprocess.Popen([sys.executable, "-X", "faulthandler", "-m", "softarm.cli", "status", "--watch",
                             "--lcm-url", arm.url], stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=REPO_ROOT)
    out = b""
    end = time.monotonic() + 30.0
    try:
        while out.count(b"\x1b[H\x1b[2J") < 3 and time.monotonic() < end:
            if select.select([proc.stdout], [], [], 0.5)[0]:
                out += os.read(proc.stdout.fileno(), 65536)
        assert out.count(b"\x1b[H\x1b[2J") >= 3, (out, proc.stderr.read() if proc.poll() is not None else "")
        proc.send_signal(signal.SIGINT)
        try:
            code = proc.wait(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGABRT)
            _, err = proc.communicate(timeout=10.0)
            raise AssertionError(f"no exit 10 s after SIGINT; its threads:\n{err.decode(errors='replace')}")
        assert code == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    screens = out.decode().split("\x1b[H\x1b[2J")[1:]
    assert all("state      IDLE" in s and "(Ctrl-C to stop)" in s for s in screens[:3])
    ticks = [int(re.search(r"tick (\d+)", s).group(1)) for s in screens[:3]]
    assert ticks == sorted(ticks) and ticks[0] < ticks[-1], "the screen does not refresh"


# ---- docs/INTERFACES.md against the bus ---------------------------------------------------
def _doc_table():
    """{channel: (type, published with daemon + plant)} of the doc's channel table."""
    rows = {}
    for line in (REPO_ROOT / "docs" / "INTERFACES.md").read_text().splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 6 and cells[0].startswith("`SOFTARM_"):
            assert cells[5] in ("yes", "no"), line
            rows[cells[0].strip("`")] = (cells[1].strip("`"), cells[5] == "yes")
    return rows


def test_interfaces_doc_lists_exactly_the_channels_on_the_bus(arm, ready):
    import softarm.lcmtypes as types
    from lcm_netns import Bus

    table = _doc_table()
    # Every channel of docs/VALVES.md and of SPEC 5 is in the table.
    for channel in ("SOFTARM_VALVE_STATE", "SOFTARM_ESTOP", "SOFTARM_TERMINAL_PRESSURES", "SOFTARM_MOCAP",
                    "SOFTARM_TASK", "SOFTARM_SIM_CLOCK", "SOFTARM_PLANT_STATE"):
        assert channel in table, channel
    bus = Bus(arm.url)
    seen = {}

    def on_any(channel, data):
        seen.setdefault(channel, data)

    bus.subscribe(".*", on_any)
    try:
        published = {c for c, (_, on_bus) in table.items() if on_bus}
        bus.wait_until(lambda: published <= set(seen), timeout=20.0)
        bus.handle(1.0)  # and anything else that is there
    finally:
        bus.close()
    assert set(seen) == published, f"on the bus: {sorted(seen)}; the doc says: {sorted(published)}"
    for channel, data in seen.items():
        getattr(types, table[channel][0]).decode(data)  # the doc's type is the channel's
