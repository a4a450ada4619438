"""Reading a run's .lcmlog (the recorder's file) into arrays.

The events are read with the PyPI lcm runtime's EventLog and decoded with the
generated softarm types: the plant's states and the valve commands (most of a
log) by the C++ ones, into columns at once (softarm._core.plant_state_columns). Times are seconds since the run's start: the
messages' own utimes less the utime of the plant's first state (0 in sim clock
mode, the realtime start in wall mode). Only what happened up to the plant's
last state is the run: a wall-clock daemon that outlives the plant faults on
stale mocap, and its statuses after that are not part of the experiment.
Channel names are the default prefix's.
"""

from __future__ import annotations

import os
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from softarm.commandline import UsageError

__all__ = ["LCM_HEADER", "LCM_SYNC", "LogFraming", "RunLog", "Transition", "clock_tasks", "log_framing", "plant_log_beside", "read_log",
           "STATE_NAMES", "TASK_MODE_NAMES"]

STATE_NAMES = {0: "IDLE", 1: "APPROACHING", 2: "EXPLORING", 3: "ARRIVED", 4: "FAULT", 5: "TRACKING",
               6: "HOLDING", 7: "PRESSURE"}
TASK_MODE_NAMES = {0: "IDLE", 1: "CURVATURE", 2: "IMPEDANCE", 3: "HOLD", 4: "PRESSURE", 5: "RESET_FAULT"}
VALVE_MODE_NAMES = {0: "IDLE", 1: "CONTROL", 2: "PRESSURE", 3: "HOLD", 4: "VENT"}


@dataclass(frozen=True)
class Transition:
    time: float  # [s]
    from_state: str
    to_state: str
    reason: str

    def as_dict(self) -> Dict[str, Any]:
        return {"time": self.time, "from": self.from_state, "to": self.to_state, "reason": self.reason}


@dataclass
class RunLog:
    path: str
    n: int
    counts: Dict[str, int]
    # SOFTARM_STATUS (the daemon, at its status rate)
    status_time: np.ndarray
    state: np.ndarray          # int, controller_status_t.STATE_*
    task_mode: np.ndarray
    q: np.ndarray              # (K, n) estimate
    q_ref: np.ndarray
    tau: np.ndarray
    tau_filtered: np.ndarray
    integral_q: np.ndarray
    x: np.ndarray              # (K, 2) estimate
    x_d: np.ndarray
    n_par: np.ndarray
    status_in_contact: np.ndarray
    fault_reasons: List[str]
    transitions: List[Transition]
    last_counters: Dict[str, int]
    # SOFTARM_PLANT_STATE (ground truth, one per plant period)
    truth_time: np.ndarray
    truth_seq: np.ndarray
    truth_q: np.ndarray
    truth_dq: np.ndarray
    tip: np.ndarray            # (T, 3)
    contact_force: np.ndarray  # (T, 2)
    in_contact: np.ndarray     # (T,) bool
    penetration: np.ndarray
    chamber_pressures: np.ndarray  # (T, 2n) actual
    # SOFTARM_VALVE_CMD (one per tick; the plant also logs the ones it applied)
    valve_time: np.ndarray
    valve_seq: np.ndarray
    valve_mode: np.ndarray
    valve_pressures: np.ndarray
    # The tasks: sent on SOFTARM_TASK (wall) or riding in SOFTARM_SIM_CLOCK (sim),
    # with their stamp [s since start]
    tasks: List[Tuple[float, Any]] = field(default_factory=list)
    utime0: int = 0  # the run's start on the messages' clock [µs]
    statuses_after_end: int = 0  # statuses after the plant's last state (left out)
    missing_plant_states: int = 0  # gaps of the bus log (lcm-logger's)
    plant_log: Optional[str] = None  # where the truth and the applied commands came from
    # False: a log of a real arm (softarm run --hardware): no plant, the "truth"
    # arrays hold the daemon's estimate from its statuses (q, x, in_contact,
    # force, commanded pressures) and penetration is NaN (nothing measures it).
    ground_truth: bool = True

    def state_name(self, k: int) -> str:
        return STATE_NAMES.get(int(self.state[k]), str(self.state[k]))

    def transition_times(self, to_state: str, from_state: Optional[str] = None,
                         after: float = -np.inf) -> List[float]:
        return [t.time for t in self.transitions
                if t.to_state == to_state and (from_state is None or t.from_state == from_state)
                and t.time >= after]


def clock_tasks(data: bytes, seen_seqs: set) -> list:
    """The tasks an encoded sim_clock_t carries (SPEC 4: a sim run's tasks ride in
    the clock of their tick), once per seq: a re-sent clock carries them again.
    Decoded only when it carries any (num_tasks follows fingerprint, utime, seq)."""
    if int.from_bytes(data[24:28], "big", signed=True) <= 0:
        return []
    from softarm.sim_clock_t import sim_clock_t

    clock = sim_clock_t.decode(data)
    if clock.seq in seen_seqs:
        return []
    seen_seqs.add(clock.seq)
    return list(clock.tasks)


def plant_log_beside(path: "os.PathLike[str] | str") -> Optional[str]:
    """The plant's own record of a harness run (<stem>.plant.lcmlog beside the bus log)."""
    p = os.fspath(path)
    if p.endswith(".plant.lcmlog"):
        return None
    candidate = p[:-len(".lcmlog")] + ".plant.lcmlog" if p.endswith(".lcmlog") else p + ".plant"
    return candidate if os.path.isfile(candidate) else None


def read_log(path: "os.PathLike[str] | str", plant_log: "os.PathLike[str] | str | None" = ...,
             ground_truth: Optional[bool] = None) -> RunLog:
    """A run's log. The bus log (lcm-logger's) gives the daemon's status and the
    tasks; the plant's own log, when there (default: found beside), gives the
    ground truth and the valve commands applied — written by the plant as it
    runs, it misses nothing, where the logger may drop a burst under load.
    missing_plant_states counts what the bus log lacks. ground_truth=False: a
    real arm's log (no plant): the daemon's estimate stands in (RunLog.ground_truth);
    None: so when the log holds no plant state and no plant log is beside it."""
    import lcm

    from softarm.controller_status_t import controller_status_t
    from softarm.task_command_t import task_command_t

    path = os.fspath(path)
    if plant_log is ...:
        plant_log = plant_log_beside(path)
    counts: Counter = Counter()
    # The plant's states and the valve commands (one per tick each, most of the
    # log) are kept encoded and decoded at once, as columns, by the C++ types.
    statuses, states, valves, tasks = [], [], [], []
    clock_seqs = set()
    for event in _events(path):
        channel = event.channel
        counts[channel] += 1
        if channel == "SOFTARM_STATUS":
            statuses.append(controller_status_t.decode(event.data))
        elif channel == "SOFTARM_PLANT_STATE":
            states.append(event.data)
        elif channel == "SOFTARM_VALVE_CMD":
            valves.append(event.data)
        elif channel == "SOFTARM_TASK":
            m = task_command_t.decode(event.data)
            tasks.append((m.utime, m))
        elif channel == "SOFTARM_SIM_CLOCK":
            tasks.extend((m.utime, m) for m in clock_tasks(event.data, clock_seqs))
    truth = _plant_columns(path, states)
    bus_seqs = np.unique(truth["seq"]) if truth is not None else np.zeros(0, dtype=np.int64)
    bus_missing = int(bus_seqs[-1] - bus_seqs[0] + 1 - len(bus_seqs)) if len(bus_seqs) else 0
    if plant_log is not None:
        states, valves = [], []
        for event in lcm.EventLog(os.fspath(plant_log), "r"):
            if event.channel == "SOFTARM_PLANT_STATE":
                states.append(event.data)
            elif event.channel == "SOFTARM_VALVE_CMD":
                valves.append(event.data)
        truth = _plant_columns(os.fspath(plant_log), states)
    if ground_truth is None:
        ground_truth = truth is not None or plant_log is not None
    if not ground_truth:
        return _estimate_log(path, counts, statuses, valves, tasks)
    if truth is None:
        raise UsageError(f"{path}: no SOFTARM_PLANT_STATE in the log (was the plant running?)")
    n = int(truth["num_segments"])

    # Ground truth: a plant state per period, once (the logger hears each once;
    # sort by seq in case the file interleaves): the first of each seq.
    truth = _first_per_seq(truth)
    seqs = truth["seq"]
    missing = int(seqs[-1] - seqs[0] + 1 - len(seqs))
    if plant_log is not None:
        missing = bus_missing  # the truth is complete; report the bus log's gaps

    # Valve commands: the daemon's, one per seq (the plant re-logs the applied ones).
    cmds = _valve_columns(path, valves, 2 * n)

    # The run: from the plant's first state to its last.
    utime0, utime_end = int(truth["utime"][0]), int(truth["utime"][-1])
    after_end = [st for st in statuses if st.utime > utime_end]
    statuses = [st for st in statuses if st.utime <= utime_end]
    last_counters = dict(zip(statuses[-1].counter_names, statuses[-1].counter_values)) if statuses else {}
    tasks = sorted((((u - utime0) * 1e-6, m) for u, m in tasks), key=lambda x: x[0])

    ordered = _transitions(statuses, utime0, utime_end, -(2 ** 63))

    arr = _arr
    return RunLog(
        path=path, n=n, counts=dict(counts),
        status_time=(arr(statuses, "utime") - utime0) * 1e-6,
        state=arr(statuses, "state", dtype=int),
        task_mode=arr(statuses, "task_mode", dtype=int),
        q=arr(statuses, "q", n), q_ref=arr(statuses, "q_ref", n), tau=arr(statuses, "tau", n),
        tau_filtered=arr(statuses, "tau_filtered", n), integral_q=arr(statuses, "integral_q", n),
        x=arr(statuses, "x", 2), x_d=arr(statuses, "x_d", 2), n_par=arr(statuses, "n_par", 2),
        status_in_contact=arr(statuses, "in_contact", dtype=bool),
        fault_reasons=sorted({s.fault_reason for s in statuses if s.fault_reason}),
        transitions=ordered, last_counters=last_counters,
        truth_time=(truth["utime"] - utime0) * 1e-6, truth_seq=seqs,
        truth_q=truth["q"], truth_dq=truth["dq"], tip=truth["tip"],
        contact_force=truth["contact_force"], in_contact=truth["in_contact"],
        penetration=truth["penetration"], chamber_pressures=truth["pressures"],
        valve_time=(cmds["utime"] - utime0) * 1e-6, valve_seq=cmds["seq"],
        valve_mode=cmds["mode"].astype(int), valve_pressures=cmds["pressures"],
        tasks=tasks, missing_plant_states=missing, plant_log=os.fspath(plant_log) if plant_log else None,
        utime0=utime0, statuses_after_end=len(after_end))


def _plant_columns(path: str, payloads: List[bytes]) -> Optional[Dict[str, Any]]:
    """Encoded plant states as columns (softarm._core.plant_state_columns); None when there are none."""
    if not payloads:
        return None
    from softarm import _core

    try:
        return _core.plant_state_columns(payloads)
    except ValueError as e:
        raise UsageError(f"{path}: SOFTARM_PLANT_STATE: {e}") from None


def _valve_columns(path: str, payloads: List[bytes], chambers: int) -> Dict[str, Any]:
    """Encoded valve commands as columns, the first of each seq, in seq order."""
    from softarm import _core

    try:
        columns = _core.valve_command_columns(payloads, chambers)
    except ValueError as e:
        raise UsageError(f"{path}: SOFTARM_VALVE_CMD: {e}") from None
    return _first_per_seq(columns)


def _first_per_seq(columns: Dict[str, Any]) -> Dict[str, Any]:
    """The rows of the first message of each seq, in seq order (np.unique's
    indices are those of first occurrences)."""
    _, first = np.unique(columns["seq"], return_index=True)
    if len(first) == len(columns["seq"]) and np.all(np.diff(first) > 0):
        return columns  # already one per seq, in order
    return {k: (v[first] if isinstance(v, np.ndarray) else v) for k, v in columns.items()}


def _arr(items, attr, width=None, dtype=float) -> np.ndarray:
    """One field of decoded messages as an array ((0,) or (0, width) when there are none)."""
    if not items:
        return np.zeros((0,) if width is None else (0, width), dtype=dtype)
    return np.array([getattr(m, attr) for m in items], dtype=dtype)


def _transitions(statuses, utime0: int, utime_end: int, utime_from: int) -> List[Transition]:
    """The state transitions the statuses report, once each, from utime_from to
    utime_end, in seconds since utime0."""
    transitions: Dict[Tuple[int, int, int, str], Transition] = {}
    for st in statuses:
        for tr in st.transitions:
            key = (tr.utime, tr.from_state, tr.to_state, tr.reason)
            if key not in transitions and utime_from <= tr.utime <= utime_end:
                transitions[key] = Transition((tr.utime - utime0) * 1e-6, STATE_NAMES.get(tr.from_state, str(tr.from_state)),
                                              STATE_NAMES.get(tr.to_state, str(tr.to_state)), tr.reason)
    return sorted(transitions.values(), key=lambda t: t.time)


def _estimate_log(path: str, counts: Counter, statuses: list, valves: list, tasks: list) -> RunLog:
    """A real arm's log: no plant states; the daemon's statuses are the record.
    The run starts with the first status (the arm was there before the log)."""
    if not statuses:
        raise UsageError(f"{path}: no SOFTARM_STATUS in the log (was a daemon running on that bus?)")
    statuses = sorted(statuses, key=lambda st: st.utime)
    n = statuses[0].num_segments
    utime0, utime_end = int(statuses[0].utime), int(statuses[-1].utime)
    cmds = _valve_columns(path, valves, 2 * n)

    arr = _arr
    time = (arr(statuses, "utime") - utime0) * 1e-6
    x = arr(statuses, "x", 2)
    return RunLog(
        path=path, n=n, counts=dict(counts), status_time=time, state=arr(statuses, "state", dtype=int),
        task_mode=arr(statuses, "task_mode", dtype=int),
        q=arr(statuses, "q", n), q_ref=arr(statuses, "q_ref", n), tau=arr(statuses, "tau", n),
        tau_filtered=arr(statuses, "tau_filtered", n), integral_q=arr(statuses, "integral_q", n),
        x=x, x_d=arr(statuses, "x_d", 2), n_par=arr(statuses, "n_par", 2),
        status_in_contact=arr(statuses, "in_contact", dtype=bool),
        fault_reasons=sorted({st.fault_reason for st in statuses if st.fault_reason}),
        transitions=_transitions(statuses, utime0, utime_end, utime0),
        last_counters=dict(zip(statuses[-1].counter_names, statuses[-1].counter_values)),
        truth_time=time, truth_seq=arr(statuses, "tick", dtype=np.int64), truth_q=arr(statuses, "q", n),
        truth_dq=arr(statuses, "dq", n), tip=np.column_stack([x, np.zeros(len(x))]),
        contact_force=arr(statuses, "contact_force", 2), in_contact=arr(statuses, "in_contact", dtype=bool),
        penetration=np.full(len(statuses), np.nan), chamber_pressures=arr(statuses, "pressures", 2 * n),
        valve_time=(cmds["utime"] - utime0) * 1e-6, valve_seq=cmds["seq"],
        valve_mode=cmds["mode"].astype(int), valve_pressures=cmds["pressures"],
        tasks=sorted((((u - utime0) * 1e-6, m) for u, m in tasks), key=lambda e: e[0]),
        missing_plant_states=0, plant_log=None, utime0=utime0, ground_truth=False)


LCM_SYNC = 0xEDA1DA01  # every LCM log event begins with it (lcm/eventlog.c)
LCM_HEADER = struct.Struct(">IqqII")  # sync, event number, timestamp, channel and data lengths
_LCM_SYNC = LCM_SYNC.to_bytes(4, "big")


@dataclass(frozen=True)
class LogFraming:
    """How an LCM log's bytes divide into events. LCM's own reader stops silently
    at a partial last event (and its tell() then points past the bytes it
    skipped) and skips damaged bytes in search of the next header, so it cannot
    say whether a log is whole; this walks the headers instead."""
    size: int             # bytes in the file
    events: int           # whole events from the start
    end: int              # the byte after the last whole event (== size: the log is whole)
    fault: Optional[str] = None  # None, "cut_header", "no_header" or "cut_event", at `end`
    header_bytes: int = 0        # cut_header: the bytes of the header that are there
    event_number: int = -1       # cut_event: the cut event's number ...
    event_bytes: int = 0         # ... and the bytes it needs

    @property
    def whole(self) -> bool:
        return self.fault is None


def log_framing(path: "os.PathLike[str] | str") -> LogFraming:
    """Every event header must follow the previous event exactly and the last
    event must end at the end of the file; where that fails is `end` (OSError
    when the file cannot be read)."""
    with open(path, "rb") as f:
        size = os.fstat(f.fileno()).st_size
        pos = events = 0
        while pos < size:
            f.seek(pos)
            header = f.read(LCM_HEADER.size)
            if len(header) < LCM_HEADER.size:
                return LogFraming(size, events, pos, "cut_header", header_bytes=len(header))
            sync, number, _, channel_len, data_len = LCM_HEADER.unpack(header)
            if sync != LCM_SYNC:
                return LogFraming(size, events, pos, "no_header")
            end = pos + LCM_HEADER.size + channel_len + data_len
            if end > size:
                return LogFraming(size, events, pos, "cut_event", event_number=number, event_bytes=end - pos)
            pos, events = end, events + 1
    return LogFraming(size, events, size)


def _events(path: str):
    """The log's events; a torn last event (a log cut mid-write) ends the
    iteration with a clear error rather than a partial message."""
    import lcm

    with open(path, "rb") as f:
        head = f.read(4)
    if head != _LCM_SYNC:  # a config, a CSV, an empty file: say so rather than "torn"
        raise UsageError(f"{path}: not an LCM log ({'empty' if not head else 'no LCM event at its start'})")
    try:
        yield from lcm.EventLog(path, "r")
    except (IOError, ValueError) as e:
        raise UsageError(f"{path}: the log is torn or truncated ({e})") from None
