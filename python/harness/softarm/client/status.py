"""A daemon's SOFTARM_STATUS as a typed value, and message rates from consecutive ones.

Status.from_message(controller_status_t) keeps what an operator reads (state
and task mode by name, fault, estimates, set points, contact, commanded
pressures, counters, per-channel reports, the task confirmation ids);
RateMeter turns a sequence of statuses into per-channel message rates
(accepted messages per second of the daemon's clock) and the status rate.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Deque, Dict, List, Tuple

import numpy as np

from softarm.logs import STATE_NAMES, TASK_MODE_NAMES

__all__ = ["ChannelStatus", "RateMeter", "Status"]


@dataclass(frozen=True)
class ChannelStatus:
    """One input channel of the daemon (input_channel_status_t)."""

    name: str
    accepted: int
    rejected: int
    last_rejection: str
    offset_last: float  # receipt − stamp of the last accepted message [s]
    offset_min: float
    offset_max: float


@dataclass
class Status:
    utime: int                    # on the daemon's clock [µs]
    tick: int
    state: str                    # IDLE, APPROACHING, ..., FAULT, TRACKING, HOLDING, PRESSURE
    task_mode: str                # IDLE, CURVATURE, IMPEDANCE, HOLD, PRESSURE, RESET_FAULT
    fault_reason: str
    last_rejection: str
    q: np.ndarray                 # [rad]
    dq: np.ndarray
    q_ref: np.ndarray
    integral_q: np.ndarray        # curvature integral state [rad s]
    x: np.ndarray                 # tip from the estimate [m]
    x_d: np.ndarray               # impedance set point [m]
    in_contact: bool
    contact_force: np.ndarray     # [N]
    pressures: np.ndarray         # commanded chamber pressures [kPa]
    saturated: List[bool]
    mocap_age: float              # [s]
    overruns: int
    counters: Dict[str, int]
    channels: Dict[str, ChannelStatus]
    task_taken_id: int
    task_refused_id: int
    task_refused_reason: str
    received: float = 0.0         # time.monotonic() at receipt, in this process
    rates: Dict[str, float] = field(default_factory=dict)  # accepted messages/s per channel, "status"

    @classmethod
    def from_message(cls, m, received: float = 0.0) -> "Status":
        channels = {c.name: ChannelStatus(c.name, int(c.accepted), int(c.rejected), c.last_rejection,
                                          float(c.offset_last), float(c.offset_min), float(c.offset_max))
                    for c in m.channels}
        return cls(
            utime=int(m.utime), tick=int(m.tick),
            state=STATE_NAMES.get(m.state, str(m.state)),
            task_mode=TASK_MODE_NAMES.get(m.task_mode, str(m.task_mode)),
            fault_reason=m.fault_reason, last_rejection=m.last_rejection,
            q=np.asarray(m.q, float), dq=np.asarray(m.dq, float), q_ref=np.asarray(m.q_ref, float),
            integral_q=np.asarray(m.integral_q, float),
            x=np.asarray(m.x, float), x_d=np.asarray(m.x_d, float),
            in_contact=bool(m.in_contact), contact_force=np.asarray(m.contact_force, float),
            pressures=np.asarray(m.pressures, float), saturated=[bool(s) for s in m.saturated],
            mocap_age=float(m.mocap_age), overruns=int(m.overruns),
            counters=dict(zip(m.counter_names, (int(v) for v in m.counter_values))),
            channels=channels, task_taken_id=int(m.task_taken_id), task_refused_id=int(m.task_refused_id),
            task_refused_reason=m.task_refused_reason, received=received)

    @property
    def n(self) -> int:
        return len(self.q)

    @property
    def sim_clock(self) -> bool:
        """Whether the daemon runs on a sim clock (it has accepted clocks)."""
        c = self.channels.get("sim_clock")
        return c is not None and c.accepted > 0

    def handled(self, channel: str = "task") -> int:
        """Messages of a channel the daemon has judged (accepted + rejected)."""
        c = self.channels.get(channel)
        return 0 if c is None else c.accepted + c.rejected

    def line(self) -> str:
        """One line: state, mode, fault, q, x."""
        text = f"state {self.state}, task {self.task_mode}"
        if self.fault_reason:
            text += f", fault: {self.fault_reason}"
        return (text + f", q = {np.round(self.q, 3).tolist()} rad, x = {np.round(self.x, 4).tolist()} m, "
                f"mocap age {self.mocap_age * 1e3:.1f} ms")


class RateMeter:
    """Per-channel message rates over the last `window` seconds of the daemon's clock.

    add(status) sets status.rates from the oldest kept status at least
    `window` older (or the oldest kept): (Δaccepted) / Δutime per channel, and
    the status rate itself as Δstatuses / Δutime.
    """

    def __init__(self, window: float = 1.0):
        self.window_us = int(window * 1e6)
        self._history: Deque[Tuple[int, int, Dict[str, int]]] = deque()
        self._count = 0

    def add(self, status: Status) -> Status:
        self._count += 1
        accepted = {name: c.accepted for name, c in status.channels.items()}
        if self._history and status.utime < self._history[-1][0]:
            self._history.clear()  # a restarted daemon (or a new sim run): start over
        self._history.append((status.utime, self._count, accepted))
        while len(self._history) > 2 and status.utime - self._history[1][0] >= self.window_us:
            self._history.popleft()
        base_utime, base_count, base = self._history[0]
        span = (status.utime - base_utime) * 1e-6
        if span > 0:
            status.rates = {name: (accepted[name] - base.get(name, 0)) / span for name in accepted}
            status.rates["status"] = (self._count - base_count) / span
        return status
