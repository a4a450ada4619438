"""Where a run's CPU goes: per process and thread, from /proc (Linux schedstat).

A sampler thread reads, every 20 ms (cheap enough not to disturb the run), each watched process's threads:
CPU time and time spent runnable but waiting for a CPU (/proc/PID/task/TID/
schedstat, nanoseconds), and voluntary / involuntary context switches
(/proc/PID/task/TID/status). A process's figures over a window are the
difference between the first and the last sample taken while the window's
"anchor" process (the plant: the lockstep lasts as long as it runs) was alive;
what an exiting thread did after its last sample (a few ms at most) is lost.
Threads are named by role: the process's main thread, and the others (for an
LCM process, the udpm receive thread that reads every datagram of the group).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence, Tuple

__all__ = ["ThreadFigures", "ProcessFigures", "LoadSampler"]


@dataclass
class ThreadFigures:
    cpu_ns: int = 0
    wait_ns: int = 0  # runnable, waiting for a CPU
    voluntary: int = 0  # context switches: it blocked (a wait, a poll, a read)
    involuntary: int = 0  # context switches: it was preempted

    def minus(self, other: "ThreadFigures") -> "ThreadFigures":
        return ThreadFigures(self.cpu_ns - other.cpu_ns, self.wait_ns - other.wait_ns,
                             self.voluntary - other.voluntary, self.involuntary - other.involuntary)

    def plus(self, other: "ThreadFigures") -> "ThreadFigures":
        return ThreadFigures(self.cpu_ns + other.cpu_ns, self.wait_ns + other.wait_ns,
                             self.voluntary + other.voluntary, self.involuntary + other.involuntary)


@dataclass
class ProcessFigures:
    name: str
    main: ThreadFigures = field(default_factory=ThreadFigures)
    others: ThreadFigures = field(default_factory=ThreadFigures)  # every other thread, summed
    threads: int = 0

    @property
    def total(self) -> ThreadFigures:
        return self.main.plus(self.others)


def _read_thread(pid: int, tid: int) -> Optional[ThreadFigures]:
    base = Path(f"/proc/{pid}/task/{tid}")
    try:
        cpu, wait = (int(x) for x in (base / "schedstat").read_text().split()[:2])
        status = (base / "status").read_text()
    except (OSError, ValueError):
        return None
    f = ThreadFigures(cpu, wait)
    for line in status.splitlines():
        if line.startswith("voluntary_ctxt_switches:"):
            f.voluntary = int(line.split()[1])
        elif line.startswith("nonvoluntary_ctxt_switches:"):
            f.involuntary = int(line.split()[1])
    return f


def _read_process(pid: int, exclude: Sequence[int] = ()) -> Optional[Dict[int, ThreadFigures]]:
    try:
        tids = [int(p.name) for p in Path(f"/proc/{pid}/task").iterdir()]
    except OSError:
        return None
    out = {}
    for tid in tids:
        if tid in exclude:
            continue
        f = _read_thread(pid, tid)
        if f is not None:
            out[tid] = f
    return out or None


class LoadSampler:
    """Samples the processes `processes()` names ({name: pid}, asked every round, so
    children started later join) while `anchor`, the name of the process that
    bounds the window, is alive. window() gives each process's figures over it.
    exclude: thread ids not to count (the sampling thread itself, when the caller
    watches its own process; processes() runs in that thread and may fill it)."""

    def __init__(self, processes: Callable[[], Dict[str, int]], anchor: str, every: float = 0.02,
                 exclude: Sequence[int] = ()):
        self._processes = processes
        self._exclude = exclude
        self._anchor = anchor
        self._every = every
        self._first: Dict[str, Dict[int, ThreadFigures]] = {}
        self._last: Dict[str, Dict[int, ThreadFigures]] = {}
        self._pids: Dict[str, int] = {}
        self._anchor_seen = 0.0
        self._anchor_first: Optional[float] = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="load-sampler", daemon=True)

    def __enter__(self) -> "LoadSampler":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join()

    def _run(self) -> None:
        while not self._stop.is_set():
            procs = self._processes()
            anchor_pid = procs.get(self._anchor)
            if anchor_pid is not None and _read_process(anchor_pid) is not None:
                now = time.monotonic()
                snapshot = {name: _read_process(pid, self._exclude) for name, pid in procs.items()}
                # Only a round in which the anchor was still alive after reading counts.
                if _read_process(anchor_pid) is not None:
                    if self._anchor_first is None:
                        self._anchor_first = now
                    self._anchor_seen = now
                    for name, threads in snapshot.items():
                        if threads is None:
                            continue
                        self._pids[name] = procs[name]
                        self._first.setdefault(name, threads)
                        # A thread seen first in a later round starts from zero.
                        merged = dict(self._last.get(name, {}))
                        merged.update(threads)
                        self._last[name] = merged
            self._stop.wait(self._every)

    def window_seconds(self) -> float:
        """Wall seconds between the first and the last sample of the window."""
        return 0.0 if self._anchor_first is None else self._anchor_seen - self._anchor_first

    def window(self) -> List[ProcessFigures]:
        out = []
        for name, last in self._last.items():
            first = self._first.get(name, {})
            pid = self._pids[name]
            p = ProcessFigures(name, threads=len(last))
            for tid, f in last.items():
                d = f.minus(first.get(tid, ThreadFigures()))
                if tid == pid:
                    p.main = d
                else:
                    p.others = p.others.plus(d)
            out.append(p)
        return out


def per_tick(figures: ThreadFigures, ticks: int) -> Tuple[float, float, float, float]:
    """(CPU µs, wait µs, voluntary, involuntary switches) per tick."""
    t = max(ticks, 1)
    return (figures.cpu_ns / t / 1e3, figures.wait_ns / t / 1e3, figures.voluntary / t, figures.involuntary / t)
