"""Sim runs are the same under any load, and their bus logs are complete (SPEC 4).

The same scenario through the harness twice — once on a quiet machine, once
with a busy loop on every core — must give byte-identical messages on every
channel of the plant's own log (the simulation: clocks with the tasks they
carry, mocap, contact, ground truth, the valve commands applied), and the
recorder's bus log must hold every one of them, plus the daemon's commands.
A wall-clock surface run meets its acceptance too, and is judged on the
plant's run (not on what a daemon does after the plant is gone), with times
since the run's start.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import lcm
import pytest

from softarm.harness import Harness
from softarm.processes import still_running

from harness_support import require_binaries, scenario_copy

SIMULATION = ("SOFTARM_SIM_CLOCK", "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_PLANT_STATE", "SOFTARM_VALVE_CMD")


def events_by_channel(path: Path):
    out = defaultdict(list)
    for e in lcm.EventLog(str(path), "r"):
        out[e.channel].append((e.timestamp, e.data))
    return out


def run(path: Path, directory: Path):
    harness = Harness(directory, progress=lambda line: None, plots=False)
    result = harness.run(path, directory=directory)
    assert still_running(harness.started) == []
    return result


class BusyCores:
    """One busy loop per core (SCHED_OTHER, like any other load)."""

    def __enter__(self):
        self.procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                      for _ in range(multiprocessing.cpu_count())]
        return self

    def __exit__(self, *exc):
        for p in self.procs:
            p.send_signal(signal.SIGKILL)
            p.wait()


def test_the_same_scenario_is_bit_identical_quiet_and_under_load(tmp_path):
    require_binaries()

    def edit(doc):  # the pulse trains: many tasks, each at its tick
        doc["duration"] = 2.2
        doc["runs"] = doc["runs"][:1]
        doc["runs"][0]["tasks"][0].update(segments=[2, 4], count=1, width=0.3, gap=0.2)
        doc["acceptance"] = {}

    path = scenario_copy(tmp_path, "identification_pulses", edit, "sim")
    quiet = run(path, tmp_path / "quiet")
    with BusyCores():
        loaded = run(path, tmp_path / "loaded")
    (name, a), = quiet.runs.items()
    b = loaded.runs[name]
    plant_a = events_by_channel(a.log.with_name(a.log.name.replace(".lcmlog", ".plant.lcmlog")))
    plant_b = events_by_channel(b.log.with_name(b.log.name.replace(".lcmlog", ".plant.lcmlog")))
    assert set(plant_a) == set(SIMULATION)
    for channel in SIMULATION:
        assert len(plant_a[channel]) > 0, channel
        assert plant_a[channel] == plant_b[channel], f"{channel} differs between the quiet and the loaded run"
    # The bus logs: the daemon's commands too, payload for payload (the receive
    # times differ, as do the status messages' wall-time figures).
    bus_a, bus_b = events_by_channel(a.log), events_by_channel(b.log)
    for channel in ("SOFTARM_VALVE_CMD", "SOFTARM_PLANT_STATE", "SOFTARM_MOCAP", "SOFTARM_CONTACT"):
        assert [d for _, d in bus_a[channel]] == [d for _, d in bus_b[channel]], channel
    # The tasks took effect at their ticks: the commands applied are the same
    # and the pressure tasks of the run are all there.
    assert a.metrics["pressure_tasks_applied"] == a.metrics["pressure_tasks"] > 0


def test_a_wall_clock_surface_run_passes_and_is_judged_on_the_plants_run(tmp_path):
    require_binaries()

    def edit(doc):
        doc["clock"] = "wall"
        doc["duration"] = 8.0
        doc["runs"] = [r for r in doc["runs"] if r["name"] == "wall"]
        # Real time on a shared VM: a stall of the whole machine (hypervisor
        # steal, tens of ms) must not end the run in a stale-mocap FAULT. This
        # test is about running and judging a wall-clock run; the fault timing
        # is tested in the lockstep (test_daemon_time.py, test_daemon_faults.py).
        doc["controller_overrides"]["controller.safety.mocap_timeout"] = 0.5
        # ... and a 200 Hz loop, whose 5 ms period rides through the stalls of
        # a few ms such a machine has even when idle (a 1 kHz loop there misses
        # a quarter of its deadlines; the lockstep tests run it at 1 kHz).
        doc["controller_overrides"]["controller.rate"] = 200.0

    result = run(scenario_copy(tmp_path, "surface_following", edit, "wall"), tmp_path / "wall")
    assert result.passed, result.checks
    r = result.runs["wall"]
    assert r.metrics["final_state"] == "ARRIVED"
    log = r.analysis.log
    # Times since the run's start, not epoch seconds; nothing after the plant's end.
    assert 0.0 <= log.transitions[0].time < 1.0
    assert log.status_time[-1] <= log.truth_time[-1] + 1e-9
    assert log.truth_time[0] == 0.0
