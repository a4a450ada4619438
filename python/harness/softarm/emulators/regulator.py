"""The valves' pressure regulators: a first-order response in exact steps.

Each valve's outlet pressure p follows its target u (the accepted setpoint,
clamped to the terminal's range, then limited by the physical faults) with
time constant tau. The regulator steps on a fixed internal period h counted
from its start on the monotonic clock, with the exact solution of
tau p' = u - p for a constant u over each interval,

    p <- u + (p - u) exp(-dt / tau),

so p at a step boundary is the closed form whatever the machine's load: an
advance that comes late runs the missing steps, none is stretched or lost.
A target that changes between two boundaries (a write, a VTEM slot starting,
a fault) first brings p to that very instant (`change_at`), so the response
is the closed form from the change itself; reads see p as of the last
boundary or change (at most h old).

Physical faults act on the target: a leak settles a fraction below it, a
burst valve's outlet goes to 0, a lost supply limits every outlet to the
supply pressure.
"""

from __future__ import annotations

import math
from typing import List, Optional, Sequence

__all__ = ["Regulator"]


class Regulator:
    def __init__(self, valves: int, time_constant: float, pressure_range: Sequence[float],
                 step: float, start: float):
        if not (math.isfinite(time_constant) and time_constant > 0):
            raise ValueError(f"time_constant: expected a positive number of seconds, got {time_constant!r}")
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"step: expected a positive number of seconds, got {step!r}")
        self.valves = valves
        self.time_constant = float(time_constant)
        self.step = float(step)
        self.range = (float(pressure_range[0]), float(pressure_range[1]))
        self.start = start
        self.steps = 0                                   # boundaries passed since start
        self.time = start                                # the instant `pressures` are of
        self.pressures: List[float] = [0.0] * valves     # outlets, start exhausted
        self.setpoints: List[float] = [0.0] * valves     # accepted, clamped [kPa]
        # physical faults (None: not active)
        self.leak: List[Optional[float]] = [None] * valves     # fraction below the setpoint
        self.burst: List[bool] = [False] * valves
        self.supply: Optional[float] = None                    # supply pressure [kPa]

    def clamp(self, kpa: float) -> float:
        return min(max(kpa, self.range[0]), self.range[1])

    def target(self, k: int) -> float:
        if self.burst[k]:
            return 0.0
        u = self.setpoints[k]
        if self.leak[k] is not None:
            u *= 1.0 - self.leak[k]
        if self.supply is not None:
            u = min(u, self.supply)
        return u

    def _integrate(self, until: float) -> None:
        dt = until - self.time
        if dt <= 0:
            return
        decay = math.exp(-dt / self.time_constant)
        for k in range(self.valves):
            u = self.target(k)
            self.pressures[k] = u + (self.pressures[k] - u) * decay
        self.time = until

    def advance(self, now: float) -> None:
        """Runs every step whose end boundary is at or before `now` (one exact update)."""
        due = int(math.floor((now - self.start) / self.step))
        if due > self.steps:
            self._integrate(self.start + due * self.step)
            self.steps = due

    def change_at(self, t: float) -> None:
        """Brings the outlets exactly to time t; call before a target changes at t."""
        self.advance(t)
        self._integrate(t)
