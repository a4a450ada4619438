"""The processes of one run, stopped together whatever happens.

Each child runs in a session (hence process group) of its own, so a Ctrl-C at
the terminal reaches only the harness, which then stops the children in order
instead of leaving them to race each other. Each child also asks the kernel
for SIGTERM when the harness thread that started it dies
(PR_SET_PDEATHSIG), so not even a SIGKILL of the harness leaves one behind.

stop(): the stop signal to the child's process group, SIGKILL after a grace,
and always a wait() (no zombies). The supervisor is a context manager whose
exit stops everything still running, in reverse start order.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

__all__ = ["Child", "ProcessId", "Supervisor", "still_running"]

_PR_SET_PDEATHSIG = 1
_libc = ctypes.CDLL(None, use_errno=True)


@dataclass(frozen=True)
class ProcessId:
    """A process as started: its pid and its start time (clock ticks since boot), which
    together name it even after the pid is reused."""

    pid: int
    start_ticks: Optional[int]


def _start_ticks(pid: int) -> Optional[int]:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    # Field 22 (starttime), counted after the parenthesised command name.
    return int(stat[stat.rindex(")") + 2:].split()[19])


def still_running(processes: Sequence[ProcessId]) -> List[ProcessId]:
    """Those of `processes` that still exist (running, or exited but not reaped)."""
    return [p for p in processes if p.start_ticks is not None and _start_ticks(p.pid) == p.start_ticks]


def _child_setup(parent_pid: int, fifo_priority: Optional[int], batch: bool = False):
    def setup() -> None:  # runs in the child between fork and exec
        _libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
        if batch:
            # SCHED_BATCH: a fair share of the CPU like any process, but its
            # wake-ups never preempt the one running (not on the critical path).
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        if fifo_priority is not None:
            # Before exec, so every thread the program starts inherits it.
            try:
                os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
            except OSError:
                pass  # not permitted: the caller sees the policy it got (Child.realtime)
    return setup


@dataclass
class Child:
    name: str
    argv: List[str]
    proc: subprocess.Popen
    stdout_path: Path
    stderr_path: Path
    stop_signal: int
    files: list = field(default_factory=list)
    process_id: Optional[ProcessId] = None

    @property
    def pid(self) -> int:
        return self.proc.pid

    def running(self) -> bool:
        """Not exited yet. Does not reap: the pid (= the group id) stays ours until reap()."""
        if self.proc.returncode is not None:
            return False
        try:
            info = os.waitid(os.P_PID, self.proc.pid, os.WEXITED | os.WNOHANG | os.WNOWAIT)
        except ChildProcessError:
            return False
        return info is None

    def reap(self) -> int:
        """After the child exited: SIGKILL whatever it left in its group, then wait()."""
        if self.proc.returncode is None:
            # The leader is a zombie until waited for, so its group id cannot
            # have been reused: the group signal reaches only what it left.
            _signal_group(self.proc.pid, signal.SIGKILL)
        return self.proc.wait()

    def returncode(self) -> Optional[int]:
        """The exit code once the child exited (reaping it), else None."""
        return None if self.running() else self.reap()

    @property
    def realtime(self) -> bool:
        """Whether it runs under SCHED_FIFO."""
        try:
            return os.sched_getscheduler(self.proc.pid) == os.SCHED_FIFO
        except OSError:
            return False

    def stderr(self) -> str:
        try:
            return self.stderr_path.read_text(errors="replace")
        except FileNotFoundError:
            return ""

    def stderr_tail(self, lines: int = 8) -> str:
        return "\n".join(self.stderr().strip().splitlines()[-lines:])


class Supervisor:
    """Starts named children with output in `directory`/<name>.stdout|.stderr."""

    def __init__(self, directory: Path, grace: float = 3.0,
                 on_start: Optional[Callable[[ProcessId], None]] = None):
        self.directory = Path(directory)
        self.grace = grace
        self.on_start = on_start  # called with each child's ProcessId
        self.children: Dict[str, Child] = {}
        self._order: List[str] = []

    def __enter__(self) -> "Supervisor":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()

    def start(self, name: str, argv: Sequence[str], stop_signal: int = signal.SIGTERM,
              env: Optional[Dict[str, str]] = None, fifo_priority: Optional[int] = None,
              batch: bool = False, pass_fds: Sequence[int] = ()) -> Child:
        """fifo_priority: run it under SCHED_FIFO at this priority where permitted;
        batch: under SCHED_BATCH (its wake-ups do not preempt other processes);
        pass_fds: descriptors the child inherits (at the same numbers)."""
        if name in self.children and self.children[name].running():
            raise RuntimeError(f"{name} is already running")
        self.directory.mkdir(parents=True, exist_ok=True)
        out_path, err_path = self.directory / f"{name}.stdout", self.directory / f"{name}.stderr"
        out, err = open(out_path, "wb"), open(err_path, "wb")
        try:
            proc = subprocess.Popen([str(a) for a in argv], stdout=out, stderr=err,
                                    stdin=subprocess.DEVNULL, env=env, start_new_session=True,
                                    pass_fds=tuple(pass_fds),
                                    preexec_fn=_child_setup(os.getpid(), fifo_priority, batch))
        except BaseException:
            out.close()
            err.close()
            raise
        child = Child(name, [str(a) for a in argv], proc, out_path, err_path, stop_signal, [out, err],
                      ProcessId(proc.pid, _start_ticks(proc.pid)))
        self.children[name] = child
        self._order.append(name)
        if self.on_start is not None:
            self.on_start(child.process_id)
        return child

    def __getitem__(self, name: str) -> Child:
        return self.children[name]

    def pids(self) -> List[int]:
        return [c.pid for c in self.children.values()]

    def process_ids(self) -> List[ProcessId]:
        return [c.process_id for c in self.children.values()]

    def stop(self, name: str, grace: Optional[float] = None) -> Optional[int]:
        """Stop signal to the child's group, SIGKILL after `grace`; returns the exit code."""
        child = self.children[name]
        grace = self.grace if grace is None else grace
        if child.running():
            _signal_group(child.pid, child.stop_signal)
            deadline = time.monotonic() + grace
            while child.running() and time.monotonic() < deadline:
                time.sleep(0.005)
            if child.running():
                _signal_group(child.pid, signal.SIGKILL)
        child.reap()
        for f in child.files:
            f.close()
        child.files.clear()
        return child.proc.returncode

    def stop_all(self) -> None:
        """Stops every child in reverse start order; survives a Ctrl-C meanwhile."""
        previous = signal.getsignal(signal.SIGINT)
        in_main = _in_main_thread()
        if in_main:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the cleanup is bounded: finish it
        try:
            for name in reversed(self._order):
                self.stop(name)
        finally:
            if in_main:
                signal.signal(signal.SIGINT, previous)


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def wait_for_file(path: Path, timeout: float, alive=None) -> bool:
    """True once `path` exists (False after `timeout` or when alive() turns False)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists():
            return True
        if alive is not None and not alive():
            return path.exists()
        time.sleep(0.01)
    return path.exists()
