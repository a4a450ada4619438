"""The valves' pressure regulators: a first-order response in exact steps.

Each valve's outlet pressure p follows its target u (the accepted setpoint,
clamped to the terminal's range, then limited by the physical faults) with
time constant tau. The regulator steps on a fixed internal period h counted
from its start on the monotonic clock: step i covers [t0 + i h, t0 + (i+1) h]
and applies the exact solution of tau p' = u - p for a constant u,

    p <- u + (p - u) exp(-h / tau),

so p at a step boundary is the closed form whatever the machine's load: an
advance that comes late runs the missing steps, none is stretched or lost.
A target written between boundaries takes effect at the next boundary (at
most one period h late).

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
        self._decay = math.exp(-self.step / self.time_constant)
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

    def advance(self, now: float) -> None:
        """Runs every step whose end boundary is at or before `now`."""
        due = int(math.floor((now - self.start) / self.step))
        n = due - self.steps
        if n <= 0:
            return
        decay = self._decay ** n   # n steps of a constant target in one: exact as well
        for k in range(self.valves):
            u = self.target(k)
            self.pressures[k] = u + (self.pressures[k] - u) * decay
        self.steps = due

    def time_of_step(self, i: int) -> float:
        """Monotonic time of boundary i."""
        return self.start + i * self.step
