"""Pulse-train excitation for identification (SPEC 8.3).

Each segment gets its own train of differential-pressure pulses around the
bias (chamber a at p_bias + Δp/2, chamber b at p_bias − Δp/2): random hold
times and random signed levels, drawn from a seeded generator so every
segment's pattern is distinct and the schedule is reproducible. Random holds
of 0.15–0.6 s put the steps' energy around the arm's slow, lightly damped
swing (≈ 0.7 Hz for the nominal arm) as well as into its fast overdamped
modes; independent patterns keep the segments' inputs uncorrelated, so one
record identifies all segments at once. ``sequential=True`` excites one
segment at a time instead (the others held at the bias).

The schedule is a (rows, 1 + 2n) table of [time, p_1a, p_1b, ..., p_na, p_nb]
held row to row — the format of ``softarm.simulate(config, pressures, ...)``
and of ``softarm-plant --clock offline --pressures CSV``. The same rows, as
timed chamber-pressure targets, are what the daemon's PRESSURE task mode
takes (:meth:`PulseTrain.task_commands`).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import List, Tuple, Union

import numpy as np

__all__ = ["PulseTrain", "pulse_train"]


@dataclass(frozen=True)
class PulseTrain:
    """A designed pressure schedule.

    table: (rows, 1 + 2n) [time s, p_1a, p_1b, ...] kPa, rows held until the next.
    differential: (rows, n) Δp_i = p_ia − p_ib of each row [kPa].
    duration: the record length the schedule is meant for [s] (the last row
      holds until then).
    """

    table: np.ndarray
    differential: np.ndarray
    duration: float
    p_bias: float

    @property
    def n(self) -> int:
        return self.differential.shape[1]

    def write_csv(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """The CSV `softarm-plant --clock offline --pressures` reads.

        A final row at `duration` repeats the last pressures, so the plant's
        default duration (the last row's time) is the whole record.
        """
        n = self.n
        header = ",".join(["time"] + [f"p{i}{c}" for i in range(1, n + 1) for c in "ab"])
        rows = self.table
        if rows[-1, 0] < self.duration:
            rows = np.vstack([rows, np.concatenate([[self.duration], rows[-1, 1:]])])
        with open(path, "w", encoding="utf-8") as f:
            f.write(f"# softarm pulse-train excitation: {n} segments, {self.duration:g} s, "
                    f"p_bias {self.p_bias:g} kPa\n")
            f.write(header + "\n")
            for row in rows:
                f.write(",".join(repr(float(v)) for v in row) + "\n")  # round-trips exactly

    def task_pressures(self) -> List[Tuple[float, np.ndarray]]:
        """(time from the start [s], 2n chamber pressures) of every row: one
        PRESSURE task each, sent at that time after the first."""
        return [(float(r[0]), r[1:].copy()) for r in self.table]

    def task_commands(self, start_utime: int):
        """The schedule as SOFTARM_TASK messages (task_command_t, MODE_PRESSURE),
        each with its utime = start_utime + the row's time: a harness sends
        each one when the controller's clock reaches its utime."""
        from softarm.task_command_t import task_command_t

        out = []
        for t, p in self.task_pressures():
            msg = task_command_t()
            msg.utime = int(start_utime + round(t * 1e6))
            msg.mode = task_command_t.MODE_PRESSURE
            msg.num_segments = 0
            msg.num_samples = 0
            msg.num_chambers = len(p)
            msg.pressures = [float(v) for v in p]
            out.append(msg)
        return out


def pulse_train(
    n: int,
    duration: float = 12.0,
    seed: int = 1,
    amplitude: float = 40.0,
    min_hold: float = 0.15,
    max_hold: float = 0.6,
    settle: float = 0.5,
    p_bias: float = 50.0,
    p_min: float = 0.0,
    p_max: float = 150.0,
    quantum: float = 0.01,
    sequential: bool = False,
    rest_probability: float = 0.25,
) -> PulseTrain:
    """Design a pulse train.

    n: segments. duration: record length [s]. amplitude: the largest |Δp|
    [kPa]; pulse levels are drawn uniformly in [amplitude/3, amplitude] with a
    random sign, or 0 (rest) with `rest_probability`. Hold times uniform in
    [min_hold, max_hold], rounded to `quantum` [s]. The first `settle` seconds
    stay at the bias so the record starts at rest (the identification takes
    its initial state from there). Chamber pressures stay within
    [p_min, p_max]: amplitude is refused if p_bias ± amplitude/2 leaves them.
    """
    if n < 1:
        raise ValueError(f"n: must be >= 1, got {n}")
    for name, v in (("duration", duration), ("amplitude", amplitude), ("min_hold", min_hold),
                    ("max_hold", max_hold), ("quantum", quantum)):
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name}: must be a positive number, got {v}")
    if not (np.isfinite(settle) and 0 <= settle < duration):
        raise ValueError(f"settle: must be in [0, duration), got {settle}")
    if max_hold < min_hold:
        raise ValueError(f"max_hold: must be >= min_hold ({min_hold}), got {max_hold}")
    if not (p_min <= p_bias - amplitude / 2 and p_bias + amplitude / 2 <= p_max):
        raise ValueError(f"amplitude: p_bias ± amplitude/2 = {p_bias - amplitude / 2:g}.."
                         f"{p_bias + amplitude / 2:g} kPa leaves [{p_min:g}, {p_max:g}] kPa")
    if not 0 <= rest_probability < 1:
        raise ValueError(f"rest_probability: must be in [0, 1), got {rest_probability}")
    rng = np.random.default_rng(seed)

    def train(start: float, stop: float) -> List[Tuple[float, float]]:
        """(time, level) switch points of one segment's pulses in [start, stop)."""
        points, t, last = [], start, 0.0
        while t < stop - 1e-9:
            if rng.random() < rest_probability and last != 0.0:
                level = 0.0
            else:
                # Never the same sign twice in a row: every switch is a step.
                sign = -np.sign(last) if last != 0.0 else rng.choice([-1.0, 1.0])
                level = sign * rng.uniform(amplitude / 3, amplitude)
            points.append((t, level))
            last = level
            t += max(quantum, round(rng.uniform(min_hold, max_hold) / quantum) * quantum)
        return points

    switches: List[List[Tuple[float, float]]] = []
    if sequential:
        span = (duration - settle) / n
        for i in range(n):
            a = settle + i * span
            switches.append(train(a, a + span) + [(a + span, 0.0)])
    else:
        switches = [train(settle, duration) for _ in range(n)]
    times = sorted({0.0} | {round(t / quantum) * quantum for s in switches for t, _ in s})
    times = [t for t in times if t < duration]
    levels = np.zeros((len(times), n))
    for i, s in enumerate(switches):
        st = np.array([round(t / quantum) * quantum for t, _ in s])
        sv = np.array([v for _, v in s])
        for r, t in enumerate(times):
            k = np.searchsorted(st, t + 1e-9) - 1
            levels[r, i] = sv[k] if k >= 0 else 0.0
    table = np.empty((len(times), 1 + 2 * n))
    table[:, 0] = times
    table[:, 1::2] = p_bias + levels / 2
    table[:, 2::2] = p_bias - levels / 2
    return PulseTrain(table=table, differential=levels, duration=float(duration), p_bias=p_bias)

