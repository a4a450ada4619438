"""softarm.Controller watching the valve bridge (controller.valves): the
bindings drive the same core object the daemon runs. The test plays the
bridge (valve states every 10 ms) and an ideal mocap rig, and computes the
expected fault — its tick and its reason, chamber and values — from its own
stamps.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import softarm

from closed_loop_support import mocap_frame
from daemon_support import CONTROLLER_CONFIG, N, nominal_model

IDS = [1, 2, 3, 4, 5]
PERIOD = 1000  # [us] at the shipped 1 kHz


def config(tmp_path: Path, monitor: bool) -> str:
    text = (CONTROLLER_CONFIG.read_text()
            .replace("robot_file: robot.yaml", f"robot_file: {CONTROLLER_CONFIG.parent / 'robot.yaml'}")
            .replace("monitor: false", f"monitor: {'true' if monitor else 'false'}"))
    path = tmp_path / f"controller_{monitor}.yaml"
    path.write_text(text)
    return str(path)


class Rig:
    """The controller at 1 kHz, a straight arm's mocap every 4 ticks, the bridge every 10."""

    def __init__(self, path: str):
        self.c = softarm.Controller(path)
        self.k = 0
        self.setpoints = np.full(2 * N, 80.0)
        self.actual = self.setpoints.copy()
        self.bridge = True
        self.deviating = []  # stamps of the states in which chamber `watch` was away

    def now(self) -> int:
        return self.k * PERIOD

    def tick(self, watch: int = -1) -> None:
        if self.bridge and self.k % 10 == 0:
            self.c.ingest_valve_state(self.now(), self.now(), self.setpoints, self.actual)
            if watch >= 0 and abs(self.actual[watch] - self.setpoints[watch]) > 20.0:
                self.deviating.append(self.now())
        mocap = mocap_frame(nominal_model(), np.zeros(N), self.now(), IDS) if self.k % 4 == 0 else None
        self.c.tick(self.now(), mocap)
        self.k += 1


def test_config_is_read(tmp_path):
    assert softarm.Controller(config(tmp_path, True)).valves == {
        "monitor": True, "timeout": 0.1, "tolerance": 20.0, "tolerance_time": 0.3}
    assert softarm.Controller(config(tmp_path, False)).valves["monitor"] is False


def test_a_task_checker_does_not_watch_the_bridge(tmp_path):
    """softarm.client and the harness check tasks with watch_valves=False: the
    bridge's freshness is the running daemon's to judge, not the task's."""
    q = softarm.CurvatureReference.constant(np.full(N, 0.1))
    watching = softarm.Controller(config(tmp_path, True))
    assert "no valve state" in watching.submit_curvature(0, q, True)
    checker = softarm.Controller(config(tmp_path, True), watch_valves=False)
    assert checker.valves["monitor"] is False
    assert checker.submit_curvature(0, q, True) is None
    assert "outside [p_min, p_max]" in checker.submit_pressure(0, np.full(2 * N, 400.0))


def test_deviating_chamber_faults_with_its_reason(tmp_path):
    rig = Rig(config(tmp_path, True))
    rig.bridge = False
    for _ in range(20):
        rig.tick()
    refused = rig.c.submit_pressure(rig.now(), rig.setpoints)
    assert refused is not None and "no valve state" in refused
    rig.bridge = True
    for _ in range(20):
        rig.tick()
    assert rig.c.submit_pressure(rig.now(), rig.setpoints) is None
    for _ in range(200):
        rig.tick()
    assert rig.c.state == "PRESSURE"

    rig.actual[6] = 30.0  # segment 4, a side: 50 kPa short of its setpoint
    while rig.c.state == "PRESSURE":
        rig.tick(watch=6)
        assert rig.k < 10_000
    fault_tick = rig.k - 1
    # Expected, from the test's own stamps: the first state in which the
    # deviation spans more than tolerance_time, faulted at its tick.
    span = [t - rig.deviating[0] for t in rig.deviating]
    first_over = next(t for t, s in zip(rig.deviating, span) if s > 300_000)
    assert fault_tick * PERIOD == first_over
    status = rig.c.status()
    assert status["state"] == "FAULT"
    assert status["fault_reason"] == (
        f"chamber 6 (segment 4 a): actual 30.0 kPa vs setpoint 80.0 kPa for "
        f"{(first_over - rig.deviating[0]) / 1e6:.2f} s: leak, burst or lost supply")
    assert status["counters"]["valves.deviation_faults"] == 1
    assert status["inputs"]["valves"]["accepted"] == status["counters"]["valves.accepted"] > 0
    np.testing.assert_array_equal(status["pressures"], np.full(2 * N, 50.0))  # VENT: p_bias
    assert rig.c.command_mode == "VENT"
    assert rig.c.transitions()[-1][3] == "valve pressure away from its setpoint"

    # Back within tolerance: the fault clears by itself (automatic recovery) to IDLE.
    rig.actual[6] = 79.0
    for _ in range(30):
        rig.tick()
    assert rig.c.state == "IDLE"


def test_silent_bridge_and_nan_actuals(tmp_path):
    rig = Rig(config(tmp_path, True))
    for _ in range(20):
        rig.tick()
    assert rig.c.submit_pressure(rig.now(), rig.setpoints) is None
    # NaN (not read this cycle) on every chamber but one: no deviation, and fresh.
    rig.actual[:] = math.nan
    rig.actual[0] = 80.0
    for _ in range(1000):
        rig.tick()
    assert rig.c.state == "PRESSURE"
    assert np.all(rig.c.status()["valve_deviation_time"] == 0.0)
    rig.bridge = False
    for _ in range(200):
        rig.tick()
    status = rig.c.status()
    assert status["state"] == "FAULT"
    assert status["fault_reason"].startswith("valve bridge stale")
    assert status["counters"]["valves.stale_faults"] == 1
    assert status["valve_age"] >= 0.1


def test_monitor_off_ignores_states(tmp_path):
    rig = Rig(config(tmp_path, False))
    assert rig.c.submit_pressure(rig.now(), rig.setpoints) is None  # no bridge needed
    rig.actual[3] = 0.0
    for _ in range(1000):
        rig.tick()
    assert rig.c.state == "PRESSURE"
    assert not rig.c.ingest_valve_state(rig.now(), rig.now(), rig.setpoints, rig.actual)
    assert rig.c.status()["counters"]["valves.accepted"] == 0


def test_bad_states_are_rejected_by_reason(tmp_path):
    rig = Rig(config(tmp_path, True))
    for _ in range(50):
        rig.tick()
    now = rig.now()
    assert not rig.c.ingest_valve_state(now, now, rig.setpoints[:4], rig.actual[:4])
    assert not rig.c.ingest_valve_state(now, now + 50_000, rig.setpoints, rig.actual)
    bad = rig.setpoints.copy()
    bad[2] = math.inf
    assert not rig.c.ingest_valve_state(now, now, bad, rig.actual)
    c = rig.c.status()["counters"]
    assert (c["valves.wrong_size"], c["valves.future"], c["valves.non_finite"]) == (1, 1, 1)
    assert rig.c.status()["inputs"]["valves"]["rejected"] == 3
    with pytest.raises(ValueError):
        rig.c.ingest_valve_state(now, now, "eighty", rig.actual)
