"""softarm.closed_loop: the lockstep in one process, bit-identical to the real binaries (SPEC 14).

For the demo's scenarios and seeds (curvature_tracking: both runs;
surface_following: both runs) the real processes run once per scenario
through the harness (module fixtures), and softarm.closed_loop runs the same
run in-process. The plant's own log of the real run and the in-process log
must hold the same events on every channel of the simulation — clocks with the
tasks they carry, mocap, contact, ground truth, the valve commands applied —
timestamp and payload; the daemon's statuses on the bus must be the
in-process ones but for the daemon's wall-time figures; the metrics the
harness computed must be the in-process ones.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import lcm
import pytest

import softarm
from softarm.closed_loop import ClosedLoopResult
from softarm.controller_status_t import controller_status_t
from softarm.harness import Harness
from softarm.processes import still_running
from softarm.scenario import ScenarioError, load_scenario
from softarm.sim_clock_t import sim_clock_t

from harness_support import SCENARIOS, require_binaries

SIMULATION = ("SOFTARM_SIM_CLOCK", "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_PLANT_STATE", "SOFTARM_VALVE_CMD")
# The daemon's own timing (wall time) and what only the bus transport adds.
WALL_FIELDS = ("period_p50", "period_p99", "period_max", "compute_p50", "compute_p99", "compute_max",
               "period_p50_1s", "period_p99_1s", "period_max_1s", "compute_p50_1s", "compute_p99_1s",
               "compute_max_1s", "wakeup_p50", "wakeup_p99", "wakeup_max", "wakeup_p50_1s", "wakeup_p99_1s",
               "wakeup_max_1s", "overruns")
TRANSPORT_COUNTERS = ("sim_clock.repeated",)  # a clock the plant re-sent (no tick)
# What only a harness run knows (its processes, its bus log's extra channels), not the experiment.
RUN_KEYS = ("log", "channels", "network", "wall_seconds", "missing_plant_states", "tasks_not_in_log")


def events_by_channel(path: Path):
    out = defaultdict(list)
    for e in lcm.EventLog(str(path), "r"):
        out[e.channel].append((e.timestamp, e.data))
    return out


def status_fields(data: bytes) -> dict:
    s = controller_status_t.decode(data)
    fields = {k: getattr(s, k) for k in controller_status_t.__slots__ if k not in WALL_FIELDS}
    fields["counter_values"] = [v for name, v in zip(s.counter_names, s.counter_values)
                                if name not in TRANSPORT_COUNTERS]
    fields["transitions"] = [(t.utime, t.from_state, t.to_state, t.reason) for t in s.transitions]
    fields["channels"] = [(c.name, c.accepted, c.rejected, c.last_rejection, c.last_rejection_utime,
                           c.offset_last, c.offset_min, c.offset_max) for c in s.channels]
    return fields


def lockstep(tmp_path_factory, name: str):
    require_binaries()
    directory = tmp_path_factory.mktemp(f"lockstep-{name}")
    harness = Harness(directory, progress=lambda line: None, plots=False)
    result = harness.run(SCENARIOS / f"{name}.yaml", directory=directory)
    assert still_running(harness.started) == []
    return result


@pytest.fixture(scope="module")
def curvature_lockstep(tmp_path_factory):
    return lockstep(tmp_path_factory, "curvature_tracking")


@pytest.fixture(scope="module")
def surface_lockstep(tmp_path_factory):
    return lockstep(tmp_path_factory, "surface_following")


def check_identical(real, tmp_path: Path, scenario: str, run: str) -> ClosedLoopResult:
    log = tmp_path / f"{run}.inproc.lcmlog"
    inproc = softarm.closed_loop(SCENARIOS / f"{scenario}.yaml", run, log=log)
    real_run = real.runs[run]
    plant = events_by_channel(real_run.log.with_name(real_run.log.name.replace(".lcmlog", ".plant.lcmlog")))
    mine = events_by_channel(log)
    assert set(plant) == set(SIMULATION)
    assert set(mine) == set(SIMULATION) | {"SOFTARM_STATUS"}
    for channel in SIMULATION:
        assert len(mine[channel]) == len(plant[channel]), channel
        first = next((k for k, (a, b) in enumerate(zip(plant[channel], mine[channel])) if a != b), None)
        assert first is None, f"{channel}: event {first} differs"
    # The daemon's statuses on the bus, but for its wall-time figures.
    bus = events_by_channel(real_run.log)
    real_status = [status_fields(d) for _, d in bus["SOFTARM_STATUS"]]
    mine_status = [status_fields(d) for _, d in mine["SOFTARM_STATUS"]]
    assert len(mine_status) == len(real_status)
    first = next((k for k, (a, b) in enumerate(zip(real_status, mine_status)) if a != b), None)
    assert first is None, f"status {first} differs"
    # The metrics the harness computed for the run.
    expected = {k: v for k, v in real_run.metrics.items() if k not in RUN_KEYS}
    got = {k: v for k, v in inproc.metrics.items() if k not in RUN_KEYS}
    assert got == expected
    assert inproc.metrics["network"] == "in-process"
    assert inproc.sim_seconds == pytest.approx(real_run.sim_seconds)
    return inproc


@pytest.mark.parametrize("run", ["without_integral", "with_integral"])
def test_curvature_tracking_is_bit_identical_to_the_lockstep(curvature_lockstep, tmp_path, run):
    inproc = check_identical(curvature_lockstep, tmp_path, "curvature_tracking", run)
    assert inproc.checks == []  # E_reduction compares two runs: not a check of one run


@pytest.mark.parametrize("run", ["circle", "wall"])
def test_surface_following_is_bit_identical_to_the_lockstep(surface_lockstep, tmp_path, run):
    inproc = check_identical(surface_lockstep, tmp_path, "surface_following", run)
    expected = [c for c in surface_lockstep.checks if c["run"] == run]
    assert inproc.checks == expected and inproc.checks
    assert inproc.passed == all(c["passed"] for c in expected)


def test_the_acceptance_of_the_scenario_holds_in_process():
    """Surface following meets its thresholds on both surfaces (as the demo's lockstep does)."""
    for run in ("circle", "wall"):
        result = softarm.closed_loop(SCENARIOS / "surface_following.yaml", run)
        assert result.passed, result.checks
        assert result.log is None and result.events is None


def clock_tasks(events):
    tasks = []
    for channel, _, data in events:
        if channel == "SOFTARM_SIM_CLOCK":
            tasks += list(sim_clock_t.decode(data).tasks)
    return tasks


def counts(events):
    out = defaultdict(int)
    for channel, _, _ in events:
        out[channel] += 1
    return out


def short(doc_path: Path, tmp_path: Path) -> Path:
    """curvature_tracking for 1.5 s: enough to see every effect below."""
    import yaml

    doc = yaml.safe_load(doc_path.read_text())
    doc["controller"] = str(SCENARIOS.parent / "controller.yaml")
    doc["plant"] = str(SCENARIOS.parent / "plant.yaml")
    doc["duration"] = 1.5
    doc["metrics"] = {"window": [0.5, 1.2]}
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def test_overrides_and_seeds_reach_the_run(tmp_path):
    path = short(SCENARIOS / "curvature_tracking.yaml", tmp_path)
    base = softarm.closed_loop(path, "with_integral", keep_events=True)
    again = softarm.closed_loop(load_scenario(path), "with_integral", keep_events=True)
    assert again.events == base.events  # deterministic, from a path or a Scenario
    other_seed = softarm.closed_loop(path, "with_integral", {"seed": 7}, keep_events=True)
    assert other_seed.seed == 7 and other_seed.metrics["seed"] == 7
    mocap = lambda r: [d for c, _, d in r.events if c == "SOFTARM_MOCAP"]  # noqa: E731
    assert mocap(other_seed) != mocap(base)  # the noise (and which frames drop out)
    edited = softarm.closed_loop(path, "with_integral", {
        "tasks[0].amplitude": "pi/30",
        "controller_overrides.controller.status_rate": 25.0,
        "plant_overrides.plant.mocap.rate": 125.0,
    }, keep_events=True)
    (task,) = clock_tasks(edited.events)
    assert task.cosine_amplitude == pytest.approx(3.141592653589793 / 30)
    assert clock_tasks(base.events)[0].cosine_amplitude == pytest.approx(3.141592653589793 / 24)
    n_base, n_edited = counts(base.events), counts(edited.events)
    assert n_edited["SOFTARM_STATUS"] < 0.6 * n_base["SOFTARM_STATUS"]  # half the status rate
    assert n_edited["SOFTARM_MOCAP"] < 0.6 * n_base["SOFTARM_MOCAP"]    # half the mocap rate
    assert n_edited["SOFTARM_PLANT_STATE"] == n_base["SOFTARM_PLANT_STATE"]


def test_the_log_in_memory_is_the_log_on_disk_and_the_tools_read_it(tmp_path):
    from softarm.logs import read_log

    path = short(SCENARIOS / "curvature_tracking.yaml", tmp_path)
    log = tmp_path / "run.lcmlog"
    result = softarm.closed_loop(path, "without_integral", log=log, keep_events=True)
    on_disk = [(e.channel, e.timestamp, e.data) for e in lcm.EventLog(str(log), "r")]
    assert on_disk == result.events
    run_log = read_log(log)
    assert run_log.truth_time[-1] == pytest.approx(1.5)
    assert len(run_log.tasks) == 1 and run_log.transitions


def test_errors_name_what_is_wrong(tmp_path):
    path = short(SCENARIOS / "curvature_tracking.yaml", tmp_path)
    with pytest.raises(ScenarioError, match="no run named 'nope'"):
        softarm.closed_loop(path, "nope")
    with pytest.raises(ScenarioError, match="tasks\\[3\\]"):
        softarm.closed_loop(path, None, {"tasks[3].amplitude": 1.0})
    with pytest.raises(ScenarioError, match="controller.curvature.no_such_gain"):
        softarm.closed_loop(path, None, {"controller_overrides.controller.curvature.no_such_gain": 1.0})
    with pytest.raises(ScenarioError, match="clock"):
        softarm.closed_loop(path, None, {"clock": "wall"})
