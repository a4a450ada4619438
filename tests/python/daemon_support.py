"""Shared pieces of the softarm-controller tests (test_daemon_*.py).

The tests run the real daemon binary (and, where a plant is needed, the real
softarm-plant) over real LCM in a private network namespace (lcm_netns). The
harness side is written here with the PyPI ``lcm`` runtime and the generated
Python types: task messages, synthetic mocap frames of a known posture, the
daemon's status decoded into a dict of counters.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import numpy as np

import softarm
from softarm.runconfig import blank_task
from softarm.contact_sensor_t import contact_sensor_t
from softarm.controller_status_t import controller_status_t
from softarm.mocap_body_t import mocap_body_t
from softarm.mocap_frame_t import mocap_frame_t
from softarm.plant_state_t import plant_state_t
from softarm.sim_clock_t import sim_clock_t
from softarm.task_command_t import task_command_t
from softarm.valve_command_t import valve_command_t

from lcm_netns import REPO_ROOT, Bus, Processes, build_dir, find_binary

CONTROLLER_CONFIG = REPO_ROOT / "config" / "controller.yaml"
PLANT_CONFIG = REPO_ROOT / "config" / "plant.yaml"
N = 5  # the shipped configs' arm

MOCAP, CONTACT, TASK = "SOFTARM_MOCAP", "SOFTARM_CONTACT", "SOFTARM_TASK"
SIM_CLOCK, VALVE_CMD, STATUS = "SOFTARM_SIM_CLOCK", "SOFTARM_VALVE_CMD", "SOFTARM_STATUS"
PLANT_STATE = "SOFTARM_PLANT_STATE"

S = controller_status_t  # STATE_* constants
V = valve_command_t      # MODE_* constants
T = task_command_t       # MODE_*, REFERENCE_* constants


def controller_binary() -> str:
    return find_binary("softarm-controller")


def plant_binary() -> str:
    return find_binary("softarm-plant")


def preload_library() -> Optional[str]:
    path = build_dir() / "libsoftarm_alloc_preload.so"
    return str(path) if path.is_file() else None


_FIFO = None


def fifo_permitted() -> bool:
    """Whether this process may start SCHED_FIFO processes (chrt installed and allowed)."""
    global _FIFO
    if _FIFO is None:
        import shutil
        import subprocess

        _FIFO = shutil.which("chrt") is not None and subprocess.run(
            ["chrt", "-f", "1", "true"], capture_output=True).returncode == 0
    return _FIFO


# The wall-clock tests run the daemon at this SCHED_FIFO priority (it warns and
# runs normally where that is not permitted) and the plant just below it: the
# tests share the machine with builds, and a descheduled process makes mocap
# late, which the daemon rightly treats as stale.
WALL_DAEMON_ARGS = ("--rt-priority", "20")
WALL_PLANT_PRIORITY = 10


# ---- messages -------------------------------------------------------------------------
def task(mode: int, utime: int = 0, **fields) -> task_command_t:
    """A task_command_t with every field set (empty arrays, zeros) and `fields` applied."""
    t = blank_task(mode)
    t.utime = utime
    t.id = utime
    for k, v in fields.items():
        setattr(t, k, v)
    if "q_constant" in fields and "num_segments" not in fields:
        t.num_segments = len(t.q_constant)
    if "pressures" in fields and "num_chambers" not in fields:
        t.num_chambers = len(t.pressures)
    return t


def constant_curvature(q: Sequence[float], use_integral: bool, utime: int = 0) -> task_command_t:
    return task(T.MODE_CURVATURE, utime, reference=T.REFERENCE_CONSTANT, q_constant=list(q),
                use_integral=use_integral)


_NOMINAL = None


def nominal_model() -> "softarm.Model":
    global _NOMINAL
    if _NOMINAL is None:
        r = softarm.load_robot_config(str(REPO_ROOT / "config" / "robot.yaml"))
        _NOMINAL = softarm.Model(r["lengths"], r["masses"], r["stiffness"], r["damping"],
                                 gravity=tuple(r["gravity"]), base=tuple(r["base"]))
    return _NOMINAL


def mocap_frame(utime: int, q: Sequence[float], ids: Sequence[int] = (1, 2, 3, 4, 5)) -> mocap_frame_t:
    """An ideal rig's frame of the arm at curvatures q: frames 1..n as bodies `ids`."""
    poses = nominal_model().forward_kinematics(np.asarray(q, float))  # (n+1, 3)
    frame = mocap_frame_t()
    frame.utime = utime
    frame.bodies = []
    for i, body_id in enumerate(ids, start=1):
        b = mocap_body_t()
        b.id = body_id
        b.position = [float(poses[i, 0]), float(poses[i, 1]), 0.0]
        half = 0.5 * float(poses[i, 2])
        b.orientation = [math.cos(half), 0.0, 0.0, math.sin(half)]
        b.tracked = True
        frame.bodies.append(b)
    frame.num_bodies = len(frame.bodies)
    return frame


def contact_reading(utime: int, force=(0.0, 0.0), in_contact=False) -> contact_sensor_t:
    c = contact_sensor_t()
    c.utime = utime
    c.force = list(force)
    c.in_contact = in_contact
    return c


def clock(seq: int, utime: int, tasks: Sequence[task_command_t] = ()) -> sim_clock_t:
    c = sim_clock_t()
    c.seq = seq
    c.utime = utime
    c.tasks = list(tasks)
    c.num_tasks = len(c.tasks)
    return c


def counters(status: controller_status_t) -> Dict[str, int]:
    assert status.num_counters == len(status.counter_names) == len(status.counter_values)
    table = dict(zip(status.counter_names, status.counter_values))
    assert len(table) == status.num_counters, "counter names must be unique"
    return table


# ---- configs --------------------------------------------------------------------------
def write_json(path: Path, document: dict) -> Path:
    path.write_text(json.dumps(document, indent=1))  # JSON is YAML
    return path


def _printed_lines(base: Path) -> List[str]:
    import subprocess

    done = subprocess.run([controller_binary(), "--config", str(base), "--print-config"],
                          capture_output=True, text=True, check=True)
    return done.stdout.splitlines()


def _walk(lines: List[str]):
    """(index, dotted key, value text) of every `key: value` line of --print-config output
    (one key per line, two spaces per level; list items of `surfaces` are skipped)."""
    path: List[str] = []
    for i, line in enumerate(lines):
        stripped = line.strip()
        if not stripped or stripped.startswith(("#", "-")) or ":" not in stripped:
            continue
        depth = (len(line) - len(line.lstrip(" "))) // 2
        key, _, value = stripped.partition(":")
        del path[depth:]
        if not value.strip():
            path.append(key)  # a section
            continue
        yield i, ".".join(path + [key]), value.strip()


def effective_config(base: Path = CONTROLLER_CONFIG) -> Dict[str, object]:
    """The daemon's effective config as {dotted key: value} (numbers and lists parsed)."""
    values: Dict[str, object] = {}
    for _, key, text in _walk(_printed_lines(base)):
        try:
            values[key] = json.loads(text)
        except ValueError:
            values[key] = text
    return values


def edited_controller_config(tmp_path: Path, name: str, edits: Dict[str, str],
                             base: Path = CONTROLLER_CONFIG) -> Path:
    """The shipped controller config with some values replaced.

    Works on the daemon's own --print-config output, so the copy keeps every
    other value of the shipped file: edits = {"controller.impedance.damping": "[1.0, 1.0]"}.
    """
    lines = _printed_lines(base)
    pending = dict(edits)
    for i, key, _ in list(_walk(lines)):
        if key in pending:
            depth = key.count(".")
            lines[i] = "  " * depth + f"{key.rsplit('.', 1)[-1]}: {pending.pop(key)}"
    assert not pending, f"not in the printed config: {sorted(pending)}"
    out = tmp_path / f"{name}.yaml"
    out.write_text("\n".join(lines) + "\n")
    return out


# ---- the daemon under test --------------------------------------------------------------
class Session:
    """The daemon (and optionally the plant) in the test's namespace, with the bus."""

    def __init__(self, tmp_path: Path):
        self.tmp_path = tmp_path
        self.procs = Processes(tmp_path)
        self.bus = Bus()
        self.commands: List = self.bus.collect(VALVE_CMD, valve_command_t)
        self.statuses: List = self.bus.collect(STATUS, controller_status_t)

    def start_daemon(self, config: Path = CONTROLLER_CONFIG, clock_mode: str = "sim",
                     extra_args: Sequence[str] = (), extra_env: Optional[Dict[str, str]] = None,
                     wait_ready: bool = False):
        argv = [controller_binary(), "--config", str(config), "--clock", clock_mode, *extra_args]
        self.clock_mode = clock_mode
        proc = self.procs.start("daemon", argv, extra_env=extra_env)
        # The daemon subscribes right after start-up; a sim-mode daemon has no
        # status before its first clock, so readiness is "alive for a moment".
        time.sleep(0.3)
        assert proc.poll() is None, self.procs.describe()
        return proc

    def start_plant(self, config: Path = PLANT_CONFIG, clock_mode: str = "sim",
                    extra_args: Sequence[str] = (), fifo_priority: Optional[int] = None):
        """fifo_priority: run it under SCHED_FIFO (chrt) where permitted, so a wall-clock
        plant keeps real time on a loaded machine."""
        argv = [plant_binary(), "--config", str(config), "--clock", clock_mode,
                "--expect-segments", str(N), *extra_args]
        if fifo_priority is not None and fifo_permitted():
            argv = ["chrt", "-f", str(fifo_priority), *argv]
        return self.procs.start("plant", argv)

    def now_utime(self) -> int:
        """The daemon's clock as a sender stamps a task with (SPEC 3 "Time"): the
        realtime clock in wall mode; in sim mode the newest status's time (the
        daemon judges a task against the tick that takes it, a little later)."""
        if getattr(self, "clock_mode", "sim") == "wall":
            return int(time.time() * 1e6)
        self.bus.drain()
        return self.statuses[-1].utime if self.statuses else 0

    def daemon_alive(self) -> bool:
        return self.procs.procs["daemon"].poll() is None

    def wait(self, predicate, timeout: float, what: str) -> None:
        ok = self.bus.wait_until(predicate, timeout, alive=self.daemon_alive)
        assert ok, f"timed out after {timeout} s waiting for {what}\n{self.procs.describe()}"

    def wait_status(self, predicate, timeout: float, what: str) -> controller_status_t:
        self.wait(lambda: bool(self.statuses) and predicate(self.statuses[-1]), timeout, what)
        return self.statuses[-1]

    def status_after(self, utime: int, timeout: float = 10.0) -> controller_status_t:
        """The first status published at or after controller time `utime`."""
        self.wait(lambda: any(s.utime >= utime for s in self.statuses), timeout,
                  f"a status at utime >= {utime}")
        return next(s for s in self.statuses if s.utime >= utime)

    def send(self, channel: str, message) -> None:
        self.bus.publish(channel, message)

    def close(self) -> None:
        self.procs.stop_all()
        self.bus.close()


class ClockDriver:
    """The test as the lockstep clock source (what softarm-plant --clock sim does).

    step(): publish the tick's inputs, then SIM_CLOCK(seq, utime), and wait for
    the daemon's VALVE_CMD with that seq. Inputs published before a clock are
    in that clock's tick (one socket, in order).
    """

    def __init__(self, session: Session, seq: int = 0, utime: int = 0, period_us: int = 1000):
        self.session = session
        self.seq = seq
        self.utime = utime
        self.period_us = period_us
        self._seen = 0
        self.by_seq: Dict[int, valve_command_t] = {}

    def _collect(self) -> None:
        commands = self.session.commands
        while self._seen < len(commands):
            c = commands[self._seen]
            self.by_seq[c.seq] = c
            self._seen += 1

    def command(self, seq: int, timeout: float = 2.0) -> valve_command_t:
        def seen():
            self._collect()
            return seq in self.by_seq

        self.session.wait(seen, timeout, f"the valve command answering seq {seq}")
        return self.by_seq[seq]

    def step(self, mocap_q: Optional[Sequence[float]] = None, before=()) -> valve_command_t:
        """One tick at the current (seq, utime); mocap_q: publish a frame captured now."""
        for channel, message in before:
            self.session.send(channel, message)
        if mocap_q is not None:
            self.session.send(MOCAP, mocap_frame(self.utime, mocap_q))
        self.session.send(SIM_CLOCK, clock(self.seq, self.utime))
        answer = self.command(self.seq)
        self.seq += 1
        self.utime += self.period_us
        return answer

    def run(self, ticks: int, mocap_q: Optional[Sequence[float]] = None, mocap_every: int = 4) -> valve_command_t:
        last = None
        for _ in range(ticks):
            frame_due = mocap_q is not None and (self.utime // self.period_us) % mocap_every == 0
            last = self.step(mocap_q if frame_due else None)
        return last

    def fresh_status(self, mocap_q: Optional[Sequence[float]] = None, mocap_every: int = 4,
                     max_ticks: int = 200) -> controller_status_t:
        """Runs ticks (with mocap as in run()) until the daemon publishes a new status."""
        start = len(self.session.statuses)
        for _ in range(max_ticks):
            self.run(1, mocap_q, mocap_every)
            self.session.bus.drain()
            if len(self.session.statuses) > start:
                return self.session.statuses[-1]
        raise AssertionError(f"no status in {max_ticks} ticks\n{self.session.procs.describe()}")


def session_fixture(netns, tmp_path):
    """The body of the daemon tests' `session` fixture: a Session, closed after."""
    s = Session(tmp_path)
    yield s
    s.close()
