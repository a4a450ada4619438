"""The daemon section of docs/BENCHMARKS.md (`softarm bench --daemon`, SPEC 9, issue 5 item 8).

softarm-controller --clock wall at its configured 1 kHz against softarm-plant
--clock wall for 60 s (the paper's cosine curvature reference, mirrored away
from the obstacle, with the integral), both under SCHED_FIFO and the daemon
with locked memory where that is permitted, in a private network namespace
when one can be made. The plant is a mocap source with its own clock: its
clock runs --drift-ppm (default +100 ppm) fast against the host's, so its
250 Hz frames slide against the daemon's grid as a rig's would, and the
daemon's phase lock (docs/TIME.md) has something to follow. Then a shorter
run at a controller rate that is no whole multiple of the frames' (800 Hz
against 250 Hz), where the daemon keeps the plain grid. Measured:

- from the daemon's own status (fixed-size histograms, 0.4 % resolution):
  deadlines missed (periods skipped), wake-up latency (wake time − deadline),
  tick period, compute time (wake → valve command published), p50/p99/max;
- from outside, with kernel receive timestamps (SO_TIMESTAMPNS on a raw
  multicast socket joined to the LCM group): mocap publish → the first valve
  command whose ``mocap_utime`` names that frame, p50/p99/p99.9/max, split into
  the wait for the daemon's next tick (the phase between the plant's and the
  daemon's grids) and the tick's deadline → the command on the wire; the
  period jitter of the commands on the wire (kernel time between consecutive
  seqs); the lock's state from the status counters (loop.phase_*);
- side by side, the reference: a trivial loop on the same absolute 1 kHz
  deadlines (clock_nanosleep TIMER_ABSTIME through ctypes, the same scheduling
  class), measured right after, which shows what the machine's scheduler gives
  any loop, with nothing of the controller in it.
"""

from __future__ import annotations

import argparse
import ctypes
import datetime as dt
import math
import os
import platform
import re
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, TextIO, Tuple
from urllib.parse import urlparse

import numpy as np

from softarm.bench import output as bench_output
from softarm.bench.markdown_sections import update_section_file
from softarm.commandline import UsageError, fail

SECTION = "daemon"
DAEMON_PRIORITY = 80  # what config/softarm-controller.service runs it at
PLANT_PRIORITY = 70
FULL_S, QUICK_S = 60.0, 10.0
REFERENCE_S = 10.0
RATE_HZ = 1000.0          # the configured controller rate: 4 ticks per 250 Hz frame
PLAIN_RATE_HZ = 800.0     # 3.2 ticks per frame: no whole ratio, the plain grid
DRIFT_PPM = 100.0         # the plant's clock against the host's

_SO_TIMESTAMPNS = 35  # <asm-generic/socket.h>
_SCM_TIMESTAMPNS = _SO_TIMESTAMPNS
_LCM_SHORT_MAGIC = 0x4C433032  # "LC02": a message in one datagram
_CLOCK_MONOTONIC = 1
_TIMER_ABSTIME = 1


class BenchError(RuntimeError):
    """A problem the user can fix (missing build, a process that did not start)."""


# ---- observing LCM from outside, with kernel timestamps ------------------------------------
class Observer:
    """Receives the LCM group's datagrams on a raw socket, keeping (kernel time [ns], payload)
    for the channels asked for. Runs in a thread; decoding happens after the run."""

    def __init__(self, url: str, channels: Tuple[str, ...]):
        parsed = urlparse(url)
        if parsed.scheme != "udpm":
            raise BenchError(f"the benchmark observes udpm:// LCM only, got {url}")
        group, _, port = parsed.netloc.partition(":")
        self.channels = {c.encode(): c for c in channels}
        self.received: Dict[str, List[Tuple[int, bytes]]] = {c: [] for c in channels}
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 8 << 20)
        self.sock.bind(("", int(port or 7667)))
        membership = struct.pack("4s4s", socket.inet_aton(group), socket.inet_aton("0.0.0.0"))
        self.sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, membership)
        self.sock.setsockopt(socket.SOL_SOCKET, _SO_TIMESTAMPNS, 1)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="lcm-observer", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        self.sock.close()

    def _run(self) -> None:
        space = socket.CMSG_SPACE(16)
        while not self._stop.is_set():
            if not select.select([self.sock], [], [], 0.1)[0]:
                continue
            data, ancillary, _, _ = self.sock.recvmsg(65536, space)
            stamp = None
            for level, kind, payload in ancillary:
                if level == socket.SOL_SOCKET and kind == _SCM_TIMESTAMPNS:
                    sec, nsec = struct.unpack("qq", payload[:16])
                    stamp = sec * 1_000_000_000 + nsec
            if stamp is None or len(data) < 8 or struct.unpack(">I", data[:4])[0] != _LCM_SHORT_MAGIC:
                continue
            end = data.find(b"\0", 8)
            if end < 0:
                continue
            name = self.channels.get(data[8:end])
            if name is not None:
                self.received[name].append((stamp, data[end + 1:]))


# ---- the reference loop -------------------------------------------------------------------
class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def reference_loop(seconds: float, period_ns: int, fifo_priority: Optional[int]) -> np.ndarray:
    """Wake-up latencies [ns] of a loop that does nothing but sleep to absolute deadlines."""
    libc = ctypes.CDLL(None, use_errno=True)
    previous = None
    if fifo_priority is not None:
        try:
            previous = os.sched_getscheduler(0), os.sched_getparam(0)
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo_priority))
        except OSError:
            previous = None
    try:
        count = int(seconds * 1e9 / period_ns)
        latencies = np.empty(count, dtype=np.int64)
        deadline = time.clock_gettime_ns(time.CLOCK_MONOTONIC) + period_ns
        ts = _Timespec()
        for k in range(count):
            ts.tv_sec, ts.tv_nsec = divmod(deadline, 1_000_000_000)
            libc.clock_nanosleep(_CLOCK_MONOTONIC, _TIMER_ABSTIME, ctypes.byref(ts), None)
            latencies[k] = time.clock_gettime_ns(time.CLOCK_MONOTONIC) - deadline
            deadline += period_ns
            now = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
            if now >= deadline:  # the same rule as the daemon: skip, do not burst
                deadline += ((now - deadline) // period_ns + 1) * period_ns
        return latencies
    finally:
        if previous is not None:
            os.sched_setscheduler(0, previous[0], previous[1])


# ---- the run --------------------------------------------------------------------------------
@dataclass
class Results:
    seconds: float = 0.0
    rate_hz: float = RATE_HZ
    drift_ppm: float = 0.0
    network: str = ""
    fifo: bool = False
    locked: bool = False
    status: object = None           # the daemon's last controller_status_t before the stop
    first_status: object = None
    statuses: int = 0
    commands: int = 0
    command_gaps: int = 0           # deadlines skipped, counted from the commands' utime steps
    latencies_ns: np.ndarray = field(default_factory=lambda: np.empty(0))
    # Frames whose command left after its tick's deadline (a tick at the deadline):
    waits_ns: np.ndarray = field(default_factory=lambda: np.empty(0))      # publish → tick deadline
    tick_parts_ns: np.ndarray = field(default_factory=lambda: np.empty(0))  # tick deadline → command
    # Frames whose command left before its tick's deadline (an early tick, at the frame's receipt):
    early_ns: np.ndarray = field(default_factory=lambda: np.empty(0))
    command_intervals_ns: np.ndarray = field(default_factory=lambda: np.empty(0))  # consecutive seqs, on the wire
    counters: Dict[str, int] = field(default_factory=dict)  # the last status's counter table
    frames: int = 0
    frames_used: int = 0
    reference_ns: np.ndarray = field(default_factory=lambda: np.empty(0))
    steal_ms: Optional[float] = None  # CPU time the hypervisor took from this VM during the run
    load_before: Optional[Tuple[float, float, float]] = None
    load_after: Optional[Tuple[float, float, float]] = None
    daemon_stderr: str = ""
    plant_stderr: str = ""
    state_counts: Dict[int, int] = field(default_factory=dict)
    task_restarts: int = 0          # tasks re-sent after a fault's recovery to IDLE
    faults: int = 0


def steal_jiffies() -> Optional[int]:
    """The `steal` column of /proc/stat (time a hypervisor ran something else), or None."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) if fields[0] == "cpu" and len(fields) > 8 else None
    except (OSError, ValueError):
        return None


def fifo_permitted() -> bool:
    chrt = shutil.which("chrt")
    return chrt is not None and subprocess.run([chrt, "-f", "1", "true"], capture_output=True).returncode == 0


def _binary(build_dir: Path, name: str) -> Path:
    path = build_dir / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise BenchError(f"{path} not found: build the apps (scripts/setup.sh) or pass --build-dir")
    return path


def _repo_config(name: str) -> Path:
    from softarm.paths import repo_root

    return repo_root() / "config" / name


def _cosine_task(n: int):
    from softarm.task_command_t import task_command_t

    t = task_command_t()
    t.utime = time.time_ns() // 1000  # judged against the daemon's clock: a stale stamp is refused
    t.mode = task_command_t.MODE_CURVATURE
    t.reference = task_command_t.REFERENCE_COSINE
    # The paper's q̄_i(t) = π/20 − π/24 cos(2πt/3), mirrored (negative) so the
    # arm bends away from the obstacle of the shipped plant config.
    t.cosine_offset, t.cosine_amplitude, t.cosine_period = -math.pi / 20, -math.pi / 24, 3.0
    t.num_segments, t.q_constant = 0, []
    t.num_samples, t.sample_times, t.sample_values = 0, [], []
    t.use_integral = True
    t.surface, t.x_approach, t.x_target = "", [0.0, 0.0], [0.0, 0.0]
    t.num_chambers, t.pressures = 0, []
    return t


def _config_with_url(tmp: Path, url: str, rate_hz: float = RATE_HZ) -> Path:
    """config/controller.yaml with lcm.url (and controller.rate) set, next to a copy of robot.yaml."""
    shutil.copy(_repo_config("robot.yaml"), tmp / "robot.yaml")
    text = _repo_config("controller.yaml").read_text()
    rate_line = re.compile(r"^(  rate: )[0-9.eE+-]+", re.MULTILINE)
    if not rate_line.search(text):
        raise BenchError("config/controller.yaml: controller.rate not found")
    text = rate_line.sub(lambda m: f"{m.group(1)}{rate_hz!r}", text, count=1)
    (tmp / "controller.yaml").write_text(text + f'\nlcm:\n  url: "{url}"\n  channel_prefix: SOFTARM_\n')
    return tmp / "controller.yaml"


def run(build_dir: Path, seconds: float, progress: TextIO, rate_hz: float = RATE_HZ,
        drift_ppm: float = DRIFT_PPM) -> Results:
    import lcm

    from softarm.controller_status_t import controller_status_t
    from softarm.mocap_frame_t import mocap_frame_t
    from softarm.netns import network
    from softarm.valve_command_t import valve_command_t

    controller_bin = _binary(build_dir, "softarm-controller")
    plant_bin = _binary(build_dir, "softarm-plant")
    r = Results(seconds=seconds, rate_hz=rate_hz, drift_ppm=drift_ppm)
    r.fifo = fifo_permitted()
    r.load_before = os.getloadavg()
    steal_before = steal_jiffies()
    with network("auto") as net, tempfile.TemporaryDirectory(prefix="softarm-bench-daemon-") as tmpdir:
        tmp = Path(tmpdir)
        r.network = net.description
        controller_config = _config_with_url(tmp, net.url, rate_hz)
        plant_config = _repo_config("plant.yaml")
        observer = Observer(net.url, ("SOFTARM_MOCAP", "SOFTARM_VALVE_CMD", "SOFTARM_STATUS"))
        observer.start()
        bus = lcm.LCM(net.url)
        plant_argv = [str(plant_bin), "--config", str(plant_config), "--clock", "wall", "--lcm-url", net.url,
                      "--clock-drift", repr(drift_ppm)]
        daemon_argv = [str(controller_bin), "--config", str(controller_config), "--clock", "wall",
                       "--rt-priority", str(DAEMON_PRIORITY), "--lock-memory"]
        if r.fifo:
            plant_argv = ["chrt", "-f", str(PLANT_PRIORITY), *plant_argv]
        logs = {name: open(tmp / f"{name}.stderr", "wb") for name in ("plant", "daemon")}
        procs = {}
        try:
            print(f"[bench] daemon: {net.description}", file=progress, flush=True)
            procs["daemon"] = subprocess.Popen(daemon_argv, stdout=subprocess.DEVNULL, stderr=logs["daemon"])
            time.sleep(0.5)
            procs["plant"] = subprocess.Popen(plant_argv, stdout=subprocess.DEVNULL, stderr=logs["plant"])
            time.sleep(1.0)
            for name, p in procs.items():
                if p.poll() is not None:
                    raise BenchError(f"{name} exited with {p.returncode}: "
                                     f"{(tmp / f'{name}.stderr').read_text()[-2000:]}")
            bus.publish("SOFTARM_TASK", _cosine_task(5).encode())
            print(f"[bench] daemon: {seconds:g} s at {rate_hz:g} Hz, wall clock, against the plant "
                  f"(its clock {drift_ppm:+g} ppm)", file=progress, flush=True)
            start = time.monotonic()
            next_report = start + 5.0
            while (elapsed := time.monotonic() - start) < seconds:
                time.sleep(min(0.2, seconds - elapsed))
                # After a fault the automatic policy recovers to IDLE, where the
                # task ends; the operator (this benchmark) starts it again.
                seen = observer.received["SOFTARM_STATUS"]
                if seen:
                    last = controller_status_t.decode(seen[-1][1])
                    if last.state == controller_status_t.STATE_IDLE and last.transitions_total > 1:
                        bus.publish("SOFTARM_TASK", _cosine_task(5).encode())
                        r.task_restarts += 1
                        time.sleep(0.1)
                if time.monotonic() >= next_report:
                    next_report += 5.0
                    print(f"[bench] daemon: {time.monotonic() - start:4.0f} / {seconds:g} s",
                          file=progress, flush=True)
                for name, p in procs.items():
                    if p.poll() is not None:
                        raise BenchError(f"{name} exited early with {p.returncode}: "
                                         f"{(tmp / f'{name}.stderr').read_text()[-2000:]}")
            # The status of the running loop, before the stop adds its own tick.
            statuses = list(observer.received["SOFTARM_STATUS"])
            procs["daemon"].send_signal(signal.SIGTERM)
            procs["daemon"].wait(10.0)
            procs["plant"].send_signal(signal.SIGTERM)
            procs["plant"].wait(10.0)
        finally:
            for p in procs.values():
                if p.poll() is None:
                    p.kill()
                    p.wait()
            for f in logs.values():
                f.close()
            observer.stop()
        r.daemon_stderr = (tmp / "daemon.stderr").read_text(errors="replace")
        r.plant_stderr = (tmp / "plant.stderr").read_text(errors="replace")
    r.load_after = os.getloadavg()
    steal_after = steal_jiffies()
    if steal_before is not None and steal_after is not None:
        r.steal_ms = (steal_after - steal_before) * 1000.0 / os.sysconf("SC_CLK_TCK")
    r.locked = "mlockall failed" not in r.daemon_stderr
    if "SCHED_FIFO not permitted" in r.daemon_stderr:
        r.fifo = False

    # ---- decode, after the run ----
    decoded = [(t, controller_status_t.decode(p)) for t, p in statuses]
    if not decoded:
        raise BenchError("no status from the daemon")
    r.statuses = len(decoded)
    r.status = decoded[-1][1]
    task_started = [s for _, s in decoded if s.state == controller_status_t.STATE_TRACKING]
    r.first_status = task_started[0] if task_started else decoded[0][1]
    for _, s in decoded:
        r.state_counts[s.state] = r.state_counts.get(s.state, 0) + 1
    r.counters = dict(zip(r.status.counter_names, r.status.counter_values))
    r.faults = r.counters.get("faults", 0)

    commands = [(t, valve_command_t.decode(p)) for t, p in observer.received["SOFTARM_VALVE_CMD"]]
    commands = [(t, c) for t, c in commands if c.utime <= r.status.utime]
    r.commands = len(commands)
    period_us = 1e6 / rate_hz
    by_seq = sorted(commands, key=lambda tc: tc[1].seq)
    # The phase lock moves a deadline by up to 1 % of a period: round, do not floor.
    r.command_gaps = sum(max(0, round((b.utime - a.utime) / period_us) - 1)
                         for (_, a), (_, b) in zip(by_seq, by_seq[1:]) if b.seq == a.seq + 1)
    r.command_intervals_ns = np.array([tb - ta for (ta, a), (tb, b) in zip(by_seq, by_seq[1:])
                                       if b.seq == a.seq + 1], dtype=np.int64)
    published = [(t, mocap_frame_t.decode(p).utime) for t, p in observer.received["SOFTARM_MOCAP"]]
    pair_frames(r, published, [(t, c.utime, c.mocap_utime) for t, c in commands])
    return r


def pair_frames(r: Results, published: List[Tuple[int, int]], commands: List[Tuple[int, int, int]]) -> None:
    """Each mocap frame to the first valve command that used it, into r's latency figures.

    published: (kernel receive time [ns, CLOCK_REALTIME], frame utime) per SOFTARM_MOCAP
    datagram; commands: (kernel receive time [ns], tick utime [µs], mocap_utime) per
    SOFTARM_VALVE_CMD, in receive order. A frame counts once (its first datagram); a
    command seen before the frame was (clock trouble) does not pair.
    """
    first_use: Dict[int, Tuple[int, int]] = {}  # frame utime -> (kernel time, tick utime) of the command
    for t, tick, frame in commands:
        if frame and frame not in first_use:
            first_use[frame] = (t, tick)
    sent: Dict[int, int] = {}
    for t, frame in published:
        sent.setdefault(frame, t)
    r.frames = len(sent)
    # Kernel timestamps are CLOCK_REALTIME; the daemon's tick utime is the
    # realtime at its start plus monotonic time, so the two compare to ~µs.
    pairs = [(t, first_use[u]) for u, t in sent.items() if u in first_use and first_use[u][0] >= t]
    r.frames_used = len(pairs)
    r.latencies_ns = np.array([tc - t for t, (tc, _) in pairs], dtype=np.int64)
    # A command on the wire before its tick's deadline came from an early tick
    # (locked, taken at the frame's receipt: docs/TIME.md); the others waited
    # for a deadline, and split there.
    at_deadline = [(t, tc, tick) for t, (tc, tick) in pairs if tc >= tick * 1000]
    r.early_ns = np.array([tc - t for t, (tc, tick) in pairs if tc < tick * 1000], dtype=np.int64)
    r.waits_ns = np.array([tick * 1000 - t for t, _, tick in at_deadline], dtype=np.int64)
    r.tick_parts_ns = np.array([tc - tick * 1000 for _, tc, tick in at_deadline], dtype=np.int64)


# ---- rendering ------------------------------------------------------------------------------
def _q(values_ns: np.ndarray, q: float) -> float:
    return float(np.quantile(values_ns, q)) / 1e3 if values_ns.size else float("nan")


def _max(values_ns: np.ndarray) -> float:
    return float(values_ns.max()) / 1e3 if values_ns.size else float("nan")


def _us(x: float) -> str:
    if not math.isfinite(x):
        return "—"
    return f"{x:,.1f}" if x < 1000 else f"{x:,.0f}"


def _faults(r: Results) -> str:
    tracking = r.state_counts.get(5, 0) / max(1, r.statuses)  # STATE_TRACKING
    if not r.faults:
        return f"no fault, tracking in {100 * tracking:.0f} % of the statuses"
    reasons = sorted({t.reason for t in r.status.transitions if t.to_state == 4}) or ["see the log"]
    plural = "s" if r.faults != 1 else ""
    return (f"{r.faults} fault{plural} ({', '.join(reasons)}; the automatic policy recovers to IDLE, "
            f"the benchmark restarted the task {r.task_restarts} time{'s' if r.task_restarts != 1 else ''}: "
            f"tracking in {100 * tracking:.0f} % of the statuses)")


def _git_head() -> str:
    try:
        done = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
        return done.stdout.strip() or "unknown"
    except OSError:
        return "unknown"


def render(r: Results, quick: bool, elapsed_s: float, plain: Optional[Results] = None) -> str:
    s = r.status
    ticks = s.tick
    load = lambda x: "unknown" if x is None else " ".join(f"{v:.2f}" for v in x)  # noqa: E731
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    scheduling = (f"daemon SCHED_FIFO {DAEMON_PRIORITY}" if r.fifo else "daemon SCHED_OTHER (FIFO not permitted)")
    scheduling += ", mlockall" if r.locked else ", memory not locked"
    scheduling += f"; plant SCHED_FIFO {PLANT_PRIORITY}" if r.fifo else "; plant SCHED_OTHER"
    out = ["## Controller daemon (issue 5)", ""]
    out.append(
        f"Generated by `softarm bench --daemon{' --quick' if quick else ''}` in {elapsed_s:.0f} s: "
        f"softarm-controller --clock wall at 1 kHz against softarm-plant --clock wall (its clock "
        f"{r.drift_ppm:+g} ppm fast) for {r.seconds:g} s, tracking the paper's cosine curvature reference (mirrored) with the integral. "
        "Loop figures from the daemon's own status (since start, fixed-size histograms, 0.4 % "
        "resolution); latency measured outside with kernel receive timestamps; the reference loop "
        "right after, on the same deadlines and scheduling class."
    )
    out.append("")
    out += ["### Machine", "", "| | |", "|---|---|",
            f"| Date | {dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')} |",
            f"| CPU | {cpu}, {os.cpu_count()} logical CPUs |",
            f"| Kernel | {platform.system()} {platform.release()} ({platform.machine()}) |",
            f"| Load average (1, 5, 15 min) | {load(r.load_before)} before, {load(r.load_after)} after |",
            f"| Scheduling | {scheduling} |",
            f"| Network | {r.network} |",
            f"| Commit | {_git_head()} (the working tree may differ) |"]
    if r.steal_ms:
        out.append(f"| Note | a virtual machine: its hypervisor took {r.steal_ms:,.0f} ms of CPU time (steal) "
                   "from it during the loop run; a stolen vCPU stalls whatever runs on it, whatever "
                   "its priority, and such stalls are the maxima below |")
    if r.load_before is not None and r.load_before[0] >= 1.0:
        out.append("| Note | the machine was busy (other processes ran on its cores): the figures are "
                   "pessimistic for an otherwise idle lab PC |")
    out.append("")

    out += ["### Fixed-rate loop (1 kHz, wall clock)", "",
            f"{ticks:,} ticks; **{s.overruns} deadlines missed** ({_share(s.overruns, ticks)} of the ticks; "
            f"periods skipped, never burst; the command stream shows {r.command_gaps} skipped periods "
            f"between the {r.commands:,} commands received); {_faults(r)}. {_lock(r)}", "",
            "| Figure [µs] | p50 | p99 | max |", "|---|--:|--:|--:|",
            f"| Wake-up latency, daemon (wake − deadline) | {_us(s.wakeup_p50)} | {_us(s.wakeup_p99)} | "
            f"{_us(s.wakeup_max)} |",
            f"| Wake-up latency, reference loop ({REFERENCE_S:g} s, {r.reference_ns.size:,} wake-ups) | "
            f"{_us(_q(r.reference_ns, 0.5))} | {_us(_q(r.reference_ns, 0.99))} | "
            f"{_us(_max(r.reference_ns))} |",
            f"| Period (wake to wake) | {_us(s.period_p50)} | {_us(s.period_p99)} | {_us(s.period_max)} |",
            f"| Compute (wake → valve command published) | {_us(s.compute_p50)} | {_us(s.compute_p99)} | "
            f"{_us(s.compute_max)} |",
            f"| Compute, last second | {_us(s.compute_p50_1s)} | {_us(s.compute_p99_1s)} | "
            f"{_us(s.compute_max_1s)} |",
            *_compute_part_rows(r.daemon_stderr),
            "",
            _jitter_line(r), ""]
    out.append(
        "Compute covers draining LCM, the tasks, the Controller's tick (estimator, law, filter, "
        "mapping) and encoding and publishing the command; the reference loop is a Python loop "
        "(ctypes clock_nanosleep), so its latency includes the interpreter's wake-up cost.")
    out.append("")

    out += ["### Mocap publish → first valve command that used it", "",
            f"The plant's clock {r.drift_ppm:+g} ppm against the host's. "
            f"{r.frames:,} frames published (250 Hz), {r.frames_used:,} used by a command (the rest "
            "were dropped or occluded by the plant's emulation, and so rejected).", ""]
    out += _latency_table(r)
    out += [_target_line(r, ticks), ""]
    out.append(
        "Between the kernel's receive timestamps of the SOFTARM_MOCAP datagram and of the first "
        "SOFTARM_VALVE_CMD whose `mocap_utime` is that frame's utime, both on one observer socket: "
        "the wait for the daemon's next tick plus the tick itself. The plant publishes on its own "
        "grid, drifting against the daemon's; with 4 ticks per frame the daemon locks its grid's "
        "phase to the frames' arrivals (a deadline 40 µs after each, docs/TIME.md) and, locked, "
        "ticks as soon as a frame is received (an early tick, in place of that period's deadline): "
        "its latency is the daemon's reaction — LCM's receive thread, the loop's wake-up, the tick, "
        "the send. The rows below it part the frames by whether their command left before the "
        "deadline of its tick (the daemon's tick time: the realtime clock at its start plus "
        "monotonic time) — an early tick that finished early — or after it: a tick at its deadline "
        "(before the lock, at the start) or an early tick that ran past it. Without early ticks "
        "(the plain grid) they split into the wait for the deadline and the tick.")
    if plain is not None:
        p = plain.status
        out += ["", f"### Plain grid: {plain.rate_hz:g} Hz against 250 Hz frames (no whole ratio)", "",
                f"{plain.seconds:g} s, the same plant and drift; {p.tick:,} ticks, {p.overruns} deadlines "
                f"missed ({_share(p.overruns, p.tick)}); {_lock(plain)} "
                f"{plain.frames_used:,} of {plain.frames:,} frames used.", ""]
        out += _latency_table(plain)
        out += [_jitter_line(plain), "",
                "With no whole number of ticks per frame the frames' phase against the grid moves "
                "from frame to frame, the lock stays off and the wait is anywhere in a period: what "
                "every frame paid before the lock."]
    return "\n".join(out)


_COMPUTE_PARTS = re.compile(
    r"compute parts p50/p99/max us: drain ([\d.]+)/([\d.]+)/([\d.]+), "
    r"inputs\+tick ([\d.]+)/([\d.]+)/([\d.]+), publish ([\d.]+)/([\d.]+)/([\d.]+)")


def _compute_part_rows(daemon_stderr: str) -> List[str]:
    """Compute in its parts, from the daemon's stop line (since start; each
    part's own quantiles, so they need not add up to the total's)."""
    m = _COMPUTE_PARTS.search(daemon_stderr)
    if m is None:
        return []
    v = [float(x) for x in m.groups()]
    names = ("drain LCM (wake → queue empty)", "inputs, tasks, Controller::tick",
             "encode + publish the command")
    return [f"| … {name} | {_us(v[3 * i])} | {_us(v[3 * i + 1])} | {_us(v[3 * i + 2])} |"
            for i, name in enumerate(names)]


def _share(part: int, whole: int) -> str:
    return f"{100.0 * part / whole:.3f} %" if whole else "—"


def _lock(r: Results) -> str:
    c = r.counters
    if "loop.phase_locked" not in c:
        return "The daemon reports no phase lock (an older build)."
    state = "locked" if c["loop.phase_locked"] else "**not locked** (plain grid)"
    return (f"Phase lock at the end: {state}; locked {c.get('loop.phase_locks', 0)} time(s), "
            f"fell back to the plain grid {c.get('loop.phase_unlocks', 0)} time(s); "
            f"{c.get('loop.early_ticks', 0):,} early ticks (at a frame's receipt).")


def _latency_table(r: Results) -> List[str]:
    def row(name: str, v: np.ndarray) -> str:
        return (f"| {name} | {_us(_q(v, 0.5))} | {_us(_q(v, 0.99))} | {_us(_q(v, 0.999))} | "
                f"{_us(_max(v))} |")
    rows = ["| [µs] | p50 | p99 | p99.9 | max |", "|---|--:|--:|--:|--:|", row("Latency", r.latencies_ns)]
    if r.early_ns.size:
        # Early ticks: the deadline says nothing about when the tick started,
        # so no split; by whether the command beat its tick's deadline.
        return rows + [row(f"… command on the wire before its tick's deadline ({r.early_ns.size:,} frames)",
                           r.early_ns),
                       row(f"… command on the wire after it ({r.waits_ns.size:,} frames)",
                           r.waits_ns + r.tick_parts_ns), ""]
    return rows + [row("of which: waiting for the next tick (publish → tick deadline)", r.waits_ns),
                   row("of which: the tick (deadline → command on the wire)", r.tick_parts_ns), ""]


# Issue 15, deliverable 1: with a whole number of ticks per frame.
TARGET_P50_US, TARGET_P99_US, TARGET_MISSED = 100.0, 250.0, 0.001


def _target_line(r: Results, ticks: int) -> str:
    p50, p99 = _q(r.latencies_ns, 0.5), _q(r.latencies_ns, 0.99)
    missed = r.status.overruns / ticks if ticks else float("nan")
    met = p50 <= TARGET_P50_US and p99 <= TARGET_P99_US and missed <= TARGET_MISSED
    return (f"Target (issue 15; a whole number of ticks per frame): latency p50 ≤ {TARGET_P50_US:g} µs and "
            f"p99 ≤ {TARGET_P99_US:g} µs, deadlines missed ≤ {100 * TARGET_MISSED:g} % of the ticks: "
            f"p50 {_us(p50)}, p99 {_us(p99)} µs, {100 * missed:.3f} % — **{'met' if met else 'not met'}**.")


def _jitter_line(r: Results) -> str:
    v = r.command_intervals_ns
    if not v.size:
        return "Period jitter on the wire: no consecutive commands seen."
    period = 1e9 / r.rate_hz
    dev = np.abs(v - period)
    return (f"Period jitter on the wire (kernel time between consecutive commands, {v.size:,} intervals, "
            f"nominal {period / 1e3:g} µs): |interval − period| p50 {_us(_q(dev, 0.5))} µs, "
            f"p99 {_us(_q(dev, 0.99))} µs, p99.9 {_us(_q(dev, 0.999))} µs; std {np.std(v) / 1e3:.1f} µs; "
            f"shortest {_us(float(v.min()) / 1e3)} µs.")


def run_report(build_dir="build", output="docs/BENCHMARKS.md", quick: bool = False,
               seconds: Optional[float] = None, progress: TextIO = sys.stderr,
               drift_ppm: float = DRIFT_PPM) -> str:
    start = time.monotonic()
    duration = seconds if seconds is not None else (QUICK_S if quick else FULL_S)
    results = run(Path(build_dir), duration, progress, RATE_HZ, drift_ppm)
    plain = run(Path(build_dir), max(QUICK_S, duration / 3), progress, PLAIN_RATE_HZ, drift_ppm)
    print(f"[bench] daemon: reference loop, {REFERENCE_S:g} s", file=progress, flush=True)
    results.reference_ns = reference_loop(REFERENCE_S, 1_000_000, DAEMON_PRIORITY if results.fifo else None)
    section = render(results, quick, time.monotonic() - start, plain)
    path = update_section_file(output, SECTION, section)
    print(f"[bench] wrote section '{SECTION}' of {path}", file=progress, flush=True)
    return section


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--build-dir", default="build", help="CMake build with the apps (default: build)")
    bench_output.add_arguments(parser)
    parser.add_argument("--quick", action="store_true", help=f"{QUICK_S:g} s instead of {FULL_S:g} s")
    parser.add_argument("--duration", type=float, default=None, help="seconds of the run (overrides --quick)")
    parser.add_argument("--drift-ppm", type=float, default=None,
                        help=f"the plant's clock against the host's [ppm] (default {DRIFT_PPM:+g})")


def _drift(args: argparse.Namespace) -> float:
    drift = getattr(args, "drift_ppm", None)
    if drift is None:
        return DRIFT_PPM
    if not -1000.0 <= drift <= 1000.0:
        raise UsageError(f"--drift-ppm: {drift:g} is outside [-1000, 1000]")
    return drift


def run_from_args(args: argparse.Namespace) -> int:
    try:
        section = run_report(args.build_dir, bench_output.resolve(args), args.quick,
                             getattr(args, "duration", None), drift_ppm=_drift(args))
    except (BenchError, UsageError) as e:
        return fail(str(e), program="softarm bench --daemon")
    print(section)
    return 0


def main(argv: Optional[List[str]] = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m softarm.bench.daemon", description=__doc__)
    add_arguments(parser)
    return run_from_args(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
