"""The daemon as a system service and a real-time process (issue 5, items 2, 4, 6, 7).

- sd_notify: READY=1, WATCHDOG=1 at half of $WATCHDOG_USEC, STOPPING=1, on a
  notify socket made here (a path and an '@' abstract name).
- wall clock against the plant in wall mode: killing the plant stops the mocap,
  the daemon faults on the first tick past mocap_timeout and vents; a new plant
  brings fresh mocap and the automatic policy recovers.
- no heap allocation in the loop after start-up: the daemon runs under the
  allocation-counting preload library and reports the loop thread's count.
- cmake --install puts the binaries, configs and the unit under the prefix.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

from daemon_support import (MOCAP, N, TASK, WALL_DAEMON_ARGS, WALL_PLANT_PRIORITY, S, Session, V,
                            constant_curvature, counters, effective_config, mocap_frame, preload_library)
from daemon_support import CONTROLLER_CONFIG, controller_binary
from lcm_netns import REPO_ROOT, build_dir, netns  # noqa: F401 (fixture)

CONFIG = effective_config()
TIMEOUT_US = round(CONFIG["controller.safety.mocap_timeout"] * 1e6)
PERIOD_US = round(1e6 / CONFIG["controller.rate"])
P_BIAS = CONFIG["controller.actuation.p_bias"]


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811
    s = Session(tmp_path)
    yield s
    s.close()


# ---- sd_notify ------------------------------------------------------------------------------
def notify_socket(tmp_path: Path, abstract: bool):
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    if abstract:
        name = f"@softarm-test-notify-{os.getpid()}-{time.monotonic_ns()}"
        sock.bind("\0" + name[1:])
    else:
        name = str(tmp_path / "notify.sock")
        sock.bind(name)
    return sock, name


def receive(sock, until: float):
    """(monotonic time, datagram text) received until `until`."""
    out = []
    while (remaining := until - time.monotonic()) > 0:
        sock.settimeout(remaining)
        try:
            out.append((time.monotonic(), sock.recv(4096).decode()))
        except socket.timeout:
            break
    return out


def queued(sock):
    """What is queued on the socket already, without waiting."""
    out = []
    sock.setblocking(False)
    try:
        while True:
            out.append((time.monotonic(), sock.recv(4096).decode()))
    except BlockingIOError:
        return out
    finally:
        sock.setblocking(True)


@pytest.mark.parametrize("clock_mode, abstract", [("wall", False), ("sim", True)],
                         ids=["wall-path-socket", "sim-abstract-socket"])
def test_sd_notify_ready_watchdog_stopping(session, tmp_path, clock_mode, abstract):
    sock, name = notify_socket(tmp_path, abstract)
    watchdog_usec = 200_000
    spawned = time.monotonic()
    session.start_daemon(clock_mode=clock_mode,
                         extra_env={"NOTIFY_SOCKET": name, "WATCHDOG_USEC": str(watchdog_usec)})
    window_end = time.monotonic() + 1.5
    messages = receive(sock, window_end)
    messages += queued(sock)
    assert messages, "nothing on the notify socket"
    first = messages[0][1].split("\n")
    assert "READY=1" in first, messages[0]
    pings = [t for t, text in messages[1:] if text == "WATCHDOG=1"]
    assert all(text == "WATCHDOG=1" for _, text in messages[1:]), messages
    # From the loop (in sim mode: the loop waiting for clocks), every half interval.
    assert len(pings) >= 8, len(pings)
    # One ping when the loop starts, right after READY, then one per half
    # interval. Judged by their number over the window, not by the gaps seen
    # here: the receive times are this process's, and on a loaded machine it
    # may read several queued datagrams at once.
    half = 0.5 * watchdog_usec * 1e-6
    alive = window_end - spawned  # the loop starts within ~0.5 s of the spawn
    assert (alive - 0.5) / half - 1 <= len(pings) <= alive / half + 2, (len(pings), alive)
    session.procs.signal("daemon", signal.SIGTERM)
    assert session.procs.wait("daemon", 5.0) == 0, session.procs.describe()
    tail = receive(sock, time.monotonic() + 0.3)
    assert tail and tail[-1][1] == "STOPPING=1", tail
    sock.close()


def test_watchdog_for_another_pid_is_not_ours(session, tmp_path):
    sock, name = notify_socket(tmp_path, abstract=True)
    session.start_daemon(clock_mode="wall", extra_env={"NOTIFY_SOCKET": name, "WATCHDOG_USEC": "100000",
                                                        "WATCHDOG_PID": "1"})
    messages = receive(sock, time.monotonic() + 0.6)
    assert [text.split("\n")[0] for _, text in messages] == ["READY=1"], messages
    session.procs.signal("daemon", signal.SIGTERM)
    assert session.procs.wait("daemon", 5.0) == 0
    assert receive(sock, time.monotonic() + 0.3)[-1][1] == "STOPPING=1"
    sock.close()


# ---- wall clock: the plant dies -------------------------------------------------------------
def test_wall_clock_plant_killed_then_restarted(session):
    session.start_daemon(clock_mode="wall", extra_args=WALL_DAEMON_ARGS)
    session.start_plant(clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    session.wait_status(lambda s: s.mocap_age < 0.05, 10.0, "mocap from the wall-clock plant")
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=session.now_utime()))
    tracking = session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    session.wait_status(lambda s: s.utime >= tracking.utime + 1_000_000, 5.0, "a second of tracking")

    assert session.statuses[-1].state == S.STATE_TRACKING, session.statuses[-1].fault_reason
    session.procs.procs["plant"].kill()
    killed_at = len(session.commands)
    session.wait(lambda: any(c.mode == V.MODE_VENT for c in session.commands[killed_at:]), 5.0,
                 "the safe command")
    by_seq = {c.seq: c for c in session.commands}
    fault = next(c for c in session.commands[killed_at:] if c.mode == V.MODE_VENT)
    previous = by_seq[fault.seq - 1]
    frame = fault.mocap_utime
    assert previous.mode == V.MODE_CONTROL and previous.mocap_utime == frame
    # The first tick at the timeout faults, the timeout measured from the
    # receipt of the last frame (the first tick whose command it is behind;
    # commands carry their tick's realtime).
    first = min((c for c in session.commands if c.mocap_utime == frame), key=lambda c: c.seq)
    if first.seq - 1 in by_seq:
        earliest = latest = first.utime  # the receipt tick, exactly
    else:
        # This test's collector lost the command before (a loaded machine: the
        # datagram overflowed its socket) — the receipt tick may be the lost one:
        # it lies after the last command collected before `first`.
        earliest = max(c.utime for c in session.commands if c.seq < first.seq) + 1
        latest = first.utime
    # Some receipt time in [earliest, latest] makes `previous` the last tick
    # before the timeout and `fault` the first at it.
    assert max(earliest, previous.utime - TIMEOUT_US + 1) <= min(latest, fault.utime - TIMEOUT_US), (
        earliest, latest, previous.utime, fault.utime)
    assert fault.seq - previous.seq == 1
    assert list(fault.pressures) == [P_BIAS] * (2 * N)
    status = session.wait_status(lambda s: s.state == S.STATE_FAULT, 2.0, "FAULT in status")
    assert status.fault_reason == "stale mocap"
    # The mocap stopped: the phase lock, if it had locked, let go (25 ms without a
    # frame) and the loop is back on the plain grid, no early ticks.
    k = counters(session.wait_status(lambda s: s.utime >= status.utime + 100_000, 2.0, "a later status"))
    assert k["loop.phase_locked"] == 0 and k["loop.phase_locks"] == k["loop.phase_unlocks"], k

    # A new plant: fresh mocap, automatic recovery to IDLE.
    session.procs.stop("plant")
    session.start_plant(clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    status = session.wait_status(lambda s: s.state == S.STATE_IDLE, 10.0, "recovery to IDLE")
    assert status.transitions[-1].reason == "fault reset"
    session.wait(lambda: session.commands[-1].mode == V.MODE_IDLE, 2.0, "IDLE commands")
    assert session.daemon_alive()


# ---- status: every field, and timing figures that agree with the command stream ----------------
def test_wall_clock_status_fields_and_timing(session, tmp_path):
    # This test is about the status fields and the loop timing, not faults
    # (test_daemon_faults.py): a 1 s mocap timeout keeps a wall-clock plant
    # stalled by machine load from ending the task.
    relaxed = tmp_path / "controller.yaml"
    relaxed.write_text(CONTROLLER_CONFIG.read_text()
                       .replace("robot_file: robot.yaml",
                                f"robot_file: {CONTROLLER_CONFIG.parent / 'robot.yaml'}")
                       .replace("mocap_timeout: 0.05", "mocap_timeout: 1.0"))
    session.start_daemon(config=relaxed, clock_mode="wall", extra_args=WALL_DAEMON_ARGS)
    session.start_plant(clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    session.wait_status(lambda s: s.mocap_age < 0.05, 10.0, "mocap")
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=session.now_utime()))
    start = session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    end = session.wait_status(lambda s: s.utime >= start.utime + 2_000_000, 10.0, "two seconds")

    assert end.num_segments == N and end.num_chambers == 2 * N
    for name in ("q", "dq", "q_ref", "dq_ref", "tau", "tau_filtered", "integral_q", "saturated"):
        assert len(getattr(end, name)) == N, name
    assert len(end.pressures) == 2 * N
    np.testing.assert_allclose(end.q_ref, [-0.1] * N)
    # MODE_CURVATURE; two seconds of 1 kHz deadlines, each a tick or a counted
    # overrun (a stalled machine skips deadlines: the overrun check below).
    assert end.task_mode == 1 and end.tick + end.overruns > 2000
    k = counters(end)  # the phase lock's state: reported (whether it locked depends on the load)
    assert k["loop.phase_locked"] in (0, 1) and k["loop.phase_locks"] >= k["loop.phase_unlocks"] >= 0, k
    # Locked, a frame received before its deadline is ticked on at once (an
    # early tick, in that period's place: one tick per period, the command
    # steps below). Unlocked there are none.
    assert 0 <= k["loop.early_ticks"] <= end.tick, k
    if k["loop.phase_locks"] == 0:
        assert k["loop.early_ticks"] == 0, k
    elif k["loop.phase_locked"]:
        assert k["loop.early_ticks"] > 0, k
    assert 0.0 <= end.mocap_age < 1.0  # fresh: within the (relaxed) timeout
    assert end.transitions_total >= end.num_transitions == len(end.transitions) >= 1
    assert end.transitions[-1].reason == "task CURVATURE"
    # Loop timing [us]: absolute 1 kHz deadlines, so the period's median is the period.
    assert abs(end.period_p50 - PERIOD_US) <= 0.05 * PERIOD_US, end.period_p50
    assert abs(end.period_p50_1s - PERIOD_US) <= 0.05 * PERIOD_US, end.period_p50_1s
    for figure in ("period", "compute", "wakeup"):
        p50, p99, worst = (getattr(end, f"{figure}_{x}") for x in ("p50", "p99", "max"))
        assert 0.0 < p50 <= p99 <= worst, figure
        p50, p99, worst = (getattr(end, f"{figure}_{x}_1s") for x in ("p50", "p99", "max"))
        assert 0.0 < p50 <= p99 <= worst, figure + "_1s"
        assert worst <= getattr(end, f"{figure}_max"), figure
    assert end.compute_p50 < PERIOD_US
    # Overruns: in wall mode seq counts ticks and utime the deadlines, so the
    # deadlines skipped show in the command stream as utime steps of more than
    # one period between consecutive seqs; they must add up to the counter.
    # The phase lock to the mocap (docs/TIME.md) moves a deadline by at most
    # 1 % of a period: a step is a whole number of periods within that, never
    # two deadlines closer than 0.99 periods.
    cmds = sorted((c for c in session.commands if start.utime <= c.utime <= end.utime), key=lambda c: c.seq)
    pairs = [(a, b) for a, b in zip(cmds, cmds[1:]) if b.seq == a.seq + 1]
    assert len(pairs) > 0.9 * (end.tick - start.tick), "the test lost too many commands to judge"
    steps = [b.utime - a.utime for a, b in pairs]
    assert min(steps) >= 0.99 * PERIOD_US, min(steps)
    assert all(abs(d - round(d / PERIOD_US) * PERIOD_US) <= 0.01 * PERIOD_US for d in steps), steps
    skipped = sum(round((b.utime - a.utime) / PERIOD_US) - 1 for a, b in pairs)
    if len(pairs) == len(cmds) - 1:  # none lost: exact
        assert skipped == end.overruns - start.overruns, (skipped, start.overruns, end.overruns)
    else:
        assert skipped <= end.overruns - start.overruns


# ---- no allocation in the loop ----------------------------------------------------------------
@pytest.mark.parametrize("clock_mode", ["sim", "wall"])
def test_steady_state_loop_does_not_allocate(session, clock_mode):
    library = preload_library()
    if library is None:
        pytest.skip(f"{build_dir()}/libsoftarm_alloc_preload.so is not built")
    session.start_daemon(clock_mode=clock_mode, extra_env={"LD_PRELOAD": library})
    session.start_plant(clock_mode=clock_mode)
    first = session.wait_status(lambda s: s.mocap_age < 0.05, 20.0, "mocap")
    assert "loop.heap_allocations" in counters(first), "the daemon did not find the preload's counter"
    session.send(TASK, constant_curvature([-0.1] * N, True, utime=session.now_utime()))
    start = session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    # Warm: every channel seen, the law, the filter, status publishing all running.
    warm = session.wait_status(lambda s: s.utime >= start.utime + 500_000, 10.0, "warm-up")
    k0 = counters(warm)

    # The window: tracking, wire-level garbage on the inputs, and a new task in
    # the middle (a task may allocate: it is counted apart, in task.heap_allocations).
    session.send(MOCAP, b"\x00" * 40)
    session.send(MOCAP, mocap_frame(0, [0.0] * N).encode()[:-3])
    session.send(TASK, b"garbage")
    # Counted in ticks, not seconds: on a loaded machine the wall-clock daemon skips
    # deadlines it missed, and the window must still hold its thousand ticks.
    mid = session.wait_status(lambda s: s.utime >= warm.utime + 1_000_000 and s.tick >= warm.tick + 600,
                              30.0, "a second and 600 ticks")
    session.send(TASK, constant_curvature([-0.15] * N, True, utime=session.now_utime()))
    end = session.wait_status(lambda s: s.utime >= mid.utime + 1_000_000 and s.tick >= mid.tick + 600,
                              30.0, "another second and 600 ticks")
    k1 = counters(end)
    assert end.tick - warm.tick > 1000
    assert k1["loop.heap_allocations"] == k0["loop.heap_allocations"], (k0, k1)
    assert k1["task.heap_allocations"] > k0["task.heap_allocations"], "the probe must see allocations"
    assert k1["task.accepted"] == k0["task.accepted"] + 1
    assert k1["mocap.bad_fingerprint"] == k0["mocap.bad_fingerprint"] + 1
    # And from the first tick on (after start-up), not even a warm-up allocation.
    assert k1["loop.heap_allocations"] == 0, k1


# ---- real-time set-up where it is not permitted -------------------------------------------------
def test_realtime_requests_warn_and_continue_when_not_permitted(session, tmp_path):
    setpriv = shutil.which("setpriv")
    if os.geteuid() != 0 or setpriv is None:
        pytest.skip("needs root and setpriv to run the daemon as an unprivileged user")
    # A world-readable copy of the configs for the unprivileged daemon.
    shared = Path(tempfile.mkdtemp(prefix="softarm-daemon-nobody-"))
    try:
        os.chmod(shared, 0o755)
        for name in ("controller.yaml", "robot.yaml"):
            shutil.copy(REPO_ROOT / "config" / name, shared / name)
            os.chmod(shared / name, 0o644)
        argv = [setpriv, "--reuid", "65534", "--regid", "65534", "--clear-groups", "--inh-caps", "-all",
                "--", controller_binary(), "--config", str(shared / "controller.yaml"), "--clock", "wall",
                "--rt-priority", "50", "--lock-memory"]
        proc = session.procs.start("daemon", argv, extra_env={})
        session.wait(lambda: len(session.commands) > 100, 10.0, "ticks of the unprivileged daemon")
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(5.0) == 0, session.procs.describe()
        err = session.procs.stderr("daemon")
        assert "warning: --rt-priority 50: SCHED_FIFO not permitted" in err, err
        assert "warning: --lock-memory: mlockall failed" in err, err
        session.bus.handle(0.3)
        assert session.commands[-1].mode == V.MODE_VENT
    finally:
        shutil.rmtree(shared, ignore_errors=True)


# ---- install ---------------------------------------------------------------------------------
def test_cmake_install_puts_binaries_configs_and_unit_under_the_prefix(tmp_path):
    build = build_dir()
    if not (build / "CMakeCache.txt").is_file() or not (build / "softarm-controller").is_file():
        pytest.skip(f"{build} is not a CMake build with the apps")
    prefix = tmp_path / "prefix"
    done = subprocess.run(["cmake", "--install", str(build), "--prefix", str(prefix)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for path in ("bin/softarm-controller", "bin/softarm-plant", "etc/softarm/controller.yaml",
                 "etc/softarm/robot.yaml", "lib/systemd/system/softarm-controller.service"):
        assert (prefix / path).is_file(), path
    unit = (prefix / "lib/systemd/system/softarm-controller.service").read_text()
    exec_start = next(line for line in unit.splitlines() if line.startswith("ExecStart=")).split("=", 1)[1]
    argv = exec_start.split()
    assert argv[0] == str(prefix / "bin/softarm-controller")
    config = argv[argv.index("--config") + 1]
    assert config == str(prefix / "etc/softarm/controller.yaml")
    # The installed daemon reads the installed config (robot.yaml beside it).
    printed = subprocess.run([argv[0], "--config", config, "--print-config"], capture_output=True, text=True)
    assert printed.returncode == 0, printed.stderr
    assert "segments: 5" in printed.stdout
