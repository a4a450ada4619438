"""The pulse plan and its judgement: pure functions of the arm's size and the measured curvatures.

Chamber a of segment i (index 2(i−1)) raised by `step` above p_bias, every
other chamber at p_bias, gives τ_i = α_i · step (the core's mapping τ_i =
α_i (p_a − p_b)); at rest on a level plane the arm settles at K q = τ, so only
segment i bends, by α_i · step / k_i, with the sign of α_i (chamber b: the
opposite sign). The judgement needs only that sign and which segment moved:
- no segment's |Δq| above `min_response` → nothing moved (no supply, valve
  not connected, mocap not tracking);
- the largest |Δq| not on segment i, or not `dominance` times the next → the
  chamber drives another segment, or the mocap bodies are mapped to the wrong
  segments;
- Δq_i of the wrong sign → the segment's chambers are swapped (positive feedback).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Dict, List, Sequence

import numpy as np

__all__ = ["ChamberResult", "Pulse", "judge", "plan"]


@dataclass(frozen=True)
class Pulse:
    segment: int        # 1..n
    chamber: str        # "a" or "b"
    index: int          # chamber index in valve_command_t / task pressures
    pressures: List[float]
    expected_sign: int  # of Δq_segment


@dataclass
class ChamberResult:
    segment: int
    chamber: str
    index: int
    delta_q: List[float]   # per segment [rad]: held-step mean − rest mean
    moved_segment: int     # 1..n, the largest |Δq| (0: none above min_response)
    expected_sign: int
    passed: bool
    reason: str            # why it failed ("" when passed)

    def as_dict(self) -> Dict[str, Any]:
        d = asdict(self)
        d["delta_q"] = [round(float(v), 6) for v in self.delta_q]
        return d


def plan(n: int, p_bias: float, step: float, actuator_gains: Sequence[float]) -> List[Pulse]:
    """Every chamber of every segment in turn: 1a, 1b, 2a, ..."""
    if step <= 0:
        raise ValueError(f"step must be > 0 kPa, got {step:g}")
    if len(actuator_gains) != n:
        raise ValueError(f"actuator_gains has {len(actuator_gains)} entries, the arm has {n} segments")
    pulses = []
    for i in range(1, n + 1):
        sign = 1 if actuator_gains[i - 1] > 0 else -1
        for chamber, offset, chamber_sign in (("a", 0, 1), ("b", 1, -1)):
            p = [float(p_bias)] * (2 * n)
            index = 2 * (i - 1) + offset
            p[index] = float(p_bias) + float(step)
            pulses.append(Pulse(i, chamber, index, p, sign * chamber_sign))
    return pulses


def judge(pulse: Pulse, rest_q: np.ndarray, held_q: np.ndarray, min_response: float,
          dominance: float = 2.0) -> ChamberResult:
    """rest_q, held_q: (samples, n) estimated curvatures before the step and at its end."""
    rest_q, held_q = np.atleast_2d(rest_q), np.atleast_2d(held_q)
    if len(rest_q) == 0 or len(held_q) == 0:
        raise ValueError("no curvature samples to judge")
    delta = held_q.mean(axis=0) - rest_q.mean(axis=0)
    order = np.argsort(-np.abs(delta))
    largest = int(order[0])
    name = f"chamber {pulse.segment}{pulse.chamber}"
    moved = largest + 1 if abs(delta[largest]) >= min_response else 0

    def result(passed: bool, reason: str) -> ChamberResult:
        return ChamberResult(pulse.segment, pulse.chamber, pulse.index, delta.tolist(), moved,
                             pulse.expected_sign, passed, reason)

    shown = ", ".join(f"{v:+.3f}" for v in delta)
    if moved == 0:
        return result(False, f"{name}: no segment moved (largest |Δq| {abs(delta[largest]):.4f} rad < "
                             f"{min_response:g}; Δq = [{shown}] rad): no supply, valve not connected, or "
                             f"mocap not tracking")
    if largest != pulse.segment - 1:
        return result(False, f"{name}: segment {moved} moved most (Δq = [{shown}] rad), expected segment "
                             f"{pulse.segment}: valve→chamber tubing or mocap body→segment map is wrong")
    if len(delta) > 1 and abs(delta[order[1]]) * dominance > abs(delta[largest]):
        return result(False, f"{name}: segment {pulse.segment} moved, but segment {int(order[1]) + 1} nearly "
                             f"as much (Δq = [{shown}] rad): mocap bodies mapped to the wrong segments?")
    if np.sign(delta[largest]) != pulse.expected_sign:
        return result(False, f"{name}: segment {pulse.segment} bent the wrong way (Δq = "
                             f"{delta[largest]:+.4f} rad, expected {'+' if pulse.expected_sign > 0 else '-'}): "
                             f"its chambers a and b are swapped — positive feedback in closed loop")
    return result(True, "")
