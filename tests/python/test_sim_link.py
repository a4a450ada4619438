"""The sim lockstep's direct links (cpp/apps/common/sim_link.hpp, docs/TIME.md).

The harness runs a sim run's round trips over socket pairs — plant <-> daemon
(--sim-link-fd) and recorder -> plant (--ack-link-fd / --recorder-link-fd) —
and still puts every message on the bus. What must hold: the same scenario
over the links and over LCM alone is the same simulation, message for message,
and the bus log is as complete; a peer that goes away is said so, never a
hang; a descriptor that is not such a socket is refused at start-up.
"""

from __future__ import annotations

import os
import re
import socket
import subprocess
import time
from collections import defaultdict
from pathlib import Path
from types import SimpleNamespace

import lcm
import pytest

from softarm.harness import Harness, lockstep_loop, write_task_schedule
from softarm.lcmtypes import controller_status_t, valve_command_t

from daemon_support import (CONTROLLER_CONFIG, PLANT_CONFIG, N, STATUS, constant_curvature, controller_binary,
                            plant_binary, preload_library)
from harness_support import require_binaries, scenario_copy
from lcm_netns import Bus, Processes, find_binary, netns  # noqa: F401 (fixture)

SIMULATION = ("SOFTARM_SIM_CLOCK", "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_PLANT_STATE", "SOFTARM_VALVE_CMD")


def by_channel(path: Path):
    out = defaultdict(list)
    for e in lcm.EventLog(str(path), "r"):
        out[e.channel].append(e.data)
    return out


def counters(status: controller_status_t):
    return dict(zip(status.counter_names, status.counter_values))


def test_the_lockstep_over_the_links_is_the_lockstep_over_lcm(tmp_path):
    require_binaries()

    def edit(doc):  # tasks riding in clocks, contact, mocap: every channel of the simulation
        doc["duration"] = 1.5
        doc["runs"] = doc["runs"][:1]
        doc["runs"][0]["tasks"][0].update(segments=[2, 4], count=1, width=0.3, gap=0.2)
        doc["acceptance"] = {}

    path = scenario_copy(tmp_path, "identification_pulses", edit, "sim")
    results = {}
    for links in (True, False):
        lines = []
        harness = Harness(tmp_path / f"links-{links}", progress=lines.append, plots=False, sim_links=links)
        (name, run), = harness.run(path, directory=tmp_path / f"links-{links}").runs.items()
        stderr = (run.log.parent / "softarm-controller.stderr").read_text()
        assert ("sim link to the plant" in stderr) == links, stderr
        # The run's last line says how fast the lockstep itself went (the plant's own timing).
        done = [line for line in lines if "] done:" in line]
        assert len(done) == 1 and re.search(r"the lockstep 1\.5 s in [0-9.]+ s: [0-9.]+x real time", done[0]), lines
        results[links] = run
    linked, plain = results[True], results[False]
    plant_linked = by_channel(linked.log.with_name(linked.log.name.replace(".lcmlog", ".plant.lcmlog")))
    plant_plain = by_channel(plain.log.with_name(plain.log.name.replace(".lcmlog", ".plant.lcmlog")))
    for channel in SIMULATION:
        assert len(plant_linked[channel]) > 0, channel
        assert plant_linked[channel] == plant_plain[channel], f"{channel}: the links changed the simulation"
    # The bus carried it all with the links too (the harness checked the log
    # against the plant's record; here: the same payloads as without them).
    bus_linked, bus_plain = by_channel(linked.log), by_channel(plain.log)
    for channel in ("SOFTARM_VALVE_CMD", "SOFTARM_PLANT_STATE", "SOFTARM_MOCAP", "SOFTARM_CONTACT"):
        assert bus_linked[channel] == bus_plain[channel], channel
    # A command per clock, and the safe command of the daemon's shutdown (seq: the next clock's).
    clocks = len(plant_linked["SOFTARM_SIM_CLOCK"])
    commands = [valve_command_t.decode(d) for d in bus_linked["SOFTARM_VALVE_CMD"]]
    assert [c.seq for c in commands] == list(range(clocks + 1))
    last = controller_status_t.decode(bus_linked["SOFTARM_STATUS"][-1])
    assert counters(last)["sim_link.errors"] == 0
    assert counters(last)["sim_clock.accepted"] == len(plant_linked["SOFTARM_SIM_CLOCK"])
    assert linked.metrics["pressure_tasks_applied"] == linked.metrics["pressure_tasks"] > 0


def test_the_plants_loop_report_is_read_back():
    stderr = ("softarm-plant: something first\n"
              "softarm-plant: sim clock stopped at 12.200000 s after 12200 ticks in 0.903 s wall "
              "(0 stray commands ignored, 0 non-finite)\n")
    assert lockstep_loop(stderr) == (12.2, 12200, 0.903)
    assert lockstep_loop("softarm-plant: no such line\n") is None


def _pair():
    return socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)


def _wait_for(predicate, timeout: float, what: str, procs: Processes):
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"{what} within {timeout} s\n{procs.describe()}")
        time.sleep(0.05)


def _start_linked(procs: Processes, tmp_path: Path, url: str, daemon_env=None, plant_args=()):
    """softarm-controller and softarm-plant (--clock sim, no recorder) joined by a socket pair."""
    a, b = _pair()
    try:
        daemon = procs.start("daemon", [controller_binary(), "--config", CONTROLLER_CONFIG, "--clock", "sim",
                                        "--lcm-url", url, f"--sim-link-fd={a.fileno()}"], pass_fds=[a.fileno()],
                             extra_env=daemon_env)
        _wait_for(lambda: "sim link to the plant" in procs.stderr("daemon"), 15, "the daemon did not start", procs)
        plant = procs.start("plant", [plant_binary(), "--config", PLANT_CONFIG, "--clock", "sim", "--lcm-url", url,
                                      "--expect-segments", str(N), "--log", tmp_path / "plant.lcmlog",
                                      f"--sim-link-fd={b.fileno()}", *plant_args], pass_fds=[b.fileno()])
    finally:
        a.close()
        b.close()
    return daemon, plant


def _running(procs: Processes, tmp_path: Path, url: str):
    """_start_linked, once the lockstep has run 200 ticks."""
    daemon, plant = _start_linked(procs, tmp_path, url)
    _wait_for(lambda: _ticks(tmp_path / "plant.lcmlog") > 200, 30, "no lockstep ticks", procs)
    return daemon, plant


def _ticks(path: Path) -> int:
    if not path.exists():
        return 0
    try:
        return sum(1 for e in lcm.EventLog(str(path), "r") if e.channel == "SOFTARM_SIM_CLOCK")
    except OSError:
        return 0


@pytest.fixture
def procs(tmp_path, netns):  # noqa: F811
    p = Processes(tmp_path)
    yield p
    p.stop_all()


def test_a_controller_that_dies_ends_the_plants_run_with_a_clear_error(tmp_path, netns, procs):  # noqa: F811
    daemon, _ = _running(procs, tmp_path, netns)
    daemon.kill()
    assert procs.wait("plant", 10) == 3, procs.describe()
    assert "softarm-plant: the sim link to the controller is gone at seq" in procs.stderr("plant")


def test_a_plant_that_ends_leaves_the_daemon_up_and_idle(tmp_path, netns, procs):  # noqa: F811
    daemon, plant = _running(procs, tmp_path, netns)
    plant.terminate()
    assert procs.wait("plant", 10) == 0, procs.describe()
    _wait_for(lambda: "the sim link to the plant is closed after seq" in procs.stderr("daemon"), 10,
              "the daemon did not see the plant's end", procs)
    assert "(by the plant)" in procs.stderr("daemon")
    time.sleep(0.3)
    assert daemon.poll() is None, procs.describe()  # idle, not spinning on the closed link, not dead
    assert procs.stop("daemon") == 0, procs.describe()


def test_the_linked_loop_does_not_allocate(tmp_path, netns, procs):  # noqa: F811
    """The daemon's loop on the link (frames, clocks, the command's send) allocates
    nothing; the tasks riding in clocks may (counted apart, in task.heap_allocations)."""
    library = preload_library()
    if library is None:
        pytest.skip("libsoftarm_alloc_preload.so is not built")
    tasks = [SimpleNamespace(at=0.1, message=constant_curvature([-0.1] * N, True)),
             SimpleNamespace(at=2.0, message=constant_curvature([-0.15] * N, True))]
    schedule = write_task_schedule(tmp_path / "tasks.lcmlog", tasks)
    bus = Bus(netns)
    try:
        statuses = bus.collect(STATUS, controller_status_t)
        _, plant = _start_linked(procs, tmp_path, netns, daemon_env={"LD_PRELOAD": library},
                                 plant_args=["--tasks", schedule, "--duration", "3.5"])
        assert bus.wait_until(lambda: plant.poll() is not None, 120), procs.describe()
        bus.handle(0.5)
    finally:
        bus.close()
    assert plant.returncode == 0, procs.describe()
    # Warm (0.6 s: tracking, every channel seen, statuses going) to the end.
    warm = next(s for s in statuses if s.utime >= 600_000)
    end = statuses[-1]
    k0, k1 = counters(warm), counters(end)
    assert end.tick - warm.tick > 2500, (warm.tick, end.tick)
    assert k0["loop.heap_allocations"] == k1["loop.heap_allocations"], (k0, k1)
    assert k1["task.heap_allocations"] > k0["task.heap_allocations"], "the probe must see the second task's"
    assert k1["task.accepted"] == k0["task.accepted"] + 1 and k1["sim_link.errors"] == 0, k1


@pytest.mark.parametrize("argv, message", [
    (lambda fd: [controller_binary(), "--config", CONTROLLER_CONFIG, "--clock", "wall", f"--sim-link-fd={fd}"],
     "--sim-link-fd is for --clock sim only"),
    (lambda fd: [controller_binary(), "--config", CONTROLLER_CONFIG, "--clock", "sim", "--sim-link-fd=0"],
     "--sim-link-fd 0: not a SOCK_SEQPACKET Unix socket"),
    (lambda fd: [plant_binary(), "--config", PLANT_CONFIG, "--clock", "wall", f"--sim-link-fd={fd}"],
     "--sim-link-fd is for --clock sim only"),
    (lambda fd: [plant_binary(), "--config", PLANT_CONFIG, "--clock", "sim", "--sim-link-fd=0"],
     "--sim-link-fd 0: not a SOCK_SEQPACKET Unix socket"),
    (lambda fd: [plant_binary(), "--config", PLANT_CONFIG, "--clock", "sim", f"--recorder-link-fd={fd}"],
     "--recorder-link-fd needs --recorder"),
    (lambda fd: [find_binary("softarm-recorder"), "--output", "/dev/null", f"--ack-link-fd={fd}"],
     "--ack-link-fd needs --ack"),
    (lambda fd: [find_binary("softarm-recorder"), "--output", "/dev/null", "--ack", "--ack-link-fd=0"],
     "--ack-link-fd 0: not a SOCK_SEQPACKET Unix socket"),
])
def test_link_options_are_checked_at_start_up(tmp_path, argv, message):
    a, b = _pair()
    with a, b:
        r, w = os.pipe()  # stdin: a pipe, not a socket
        try:
            done = subprocess.run([str(x) for x in argv(a.fileno())], stdin=r, capture_output=True, text=True,
                                  timeout=30, pass_fds=[a.fileno()])
        finally:
            os.close(r)
            os.close(w)
    assert done.returncode == 2, done
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], done.stderr
