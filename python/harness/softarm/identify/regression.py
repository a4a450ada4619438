"""The linear first estimate: equation-error least squares on the smoothed
mocap trajectory.

With q, q̇, q̈ known, the model (SPEC 2, with the actuation and the plane
friction of the arm's mass points, SPEC 4)

    B(q) q̈ + C(q, q̇) q̇ + G(q) + K q + D q̇ = diag(α) Δp(t) − b Σ_j J_cjᵀ v_j
                                               − μ Σ_j J_cjᵀ m_j g_n v_j / √(|v_j|² + ε²)

is linear in θ = (k, d, α, b, μ): each sample gives n rows
k_i q_i + d_i q̇_i − α_i Δp_i + b F_v,i + μ F_c,i = −[B q̈ + C q̇ + G]_i, the
right side from the core's O(n) bias_product. Its left side is homogeneous
in θ: only the inertial right side fixes the scale of (k_i, d_i, α_i), so the
estimate is as good as q̈ is — which is why this is the start of the
output-error fit, not the answer.

q̈ of noisy mocap: the measured q (gaps of dropped frames filled linearly)
through a Savitzky–Golay filter, value and derivatives from the same local
polynomial; Δp(t) (the chamber pressures behind the first-order valve lag of
time constant τ_v, from the held commands) through the same filter, so both
sides of the equation see the same smoothing. τ_v enters nonlinearly: a
golden-section search on log τ_v around the linear solve.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np

from softarm.identify.measurement import Measurements

__all__ = ["RegressionEstimate", "RegressionProblem", "refine_by_instruments", "regress",
           "savitzky_golay", "valve_pressures"]

NORMAL_ACCELERATION = 9.81     # the plant's friction.normal_acceleration default [m/s²]
REGULARIZATION_VELOCITY = 1e-3  # friction.regularization_velocity default [m/s]
SMOOTHING_WINDOW = 0.1         # Savitzky–Golay window [s]
SMOOTHING_ORDER = 4
VALVE_TIME_RANGE = (1e-3, 0.2)  # search range of τ_v [s]


@dataclass
class RegressionEstimate:
    stiffness: np.ndarray
    damping: np.ndarray
    actuator_gain: np.ndarray
    viscous_friction: float
    coulomb_friction: float
    valve_time_constant: float
    residual_rms: np.ndarray   # (n,) equation residual per segment [N m]
    samples: int
    weights: Optional[np.ndarray] = None  # (n,) row weights of the solve
    method: str = "least squares"


def savitzky_golay(x: np.ndarray, half: int, order: int, h: float) -> tuple:
    """Value, first and second derivative of x (K, ...) along axis 0 from the
    local least-squares polynomial of `order` over 2 half + 1 samples of step
    h; valid for samples half..K-half-1 (those are returned)."""
    j = np.arange(-half, half + 1, dtype=float)
    vander = j[:, None] ** np.arange(order + 1)[None, :]
    pinv = np.linalg.pinv(vander)  # rows: polynomial coefficients c_r (per unit step)
    out = []
    for r, scale in ((0, 1.0), (1, 1.0 / h), (2, 2.0 / h**2)):
        w = pinv[r] * scale
        # y_s = Σ_j w_j x_{s+j}
        acc = np.zeros((x.shape[0] - 2 * half,) + x.shape[1:])
        for m, wm in enumerate(w):
            acc += wm * x[m:m + acc.shape[0]]
        out.append(acc)
    return tuple(out)


def valve_pressures(schedule: np.ndarray, times: np.ndarray, time_constant: float) -> np.ndarray:
    """Chamber pressures at the (sorted, >= 0) `times` behind a first-order
    lag toward the held commands (exact: p = u + (p_c − u) e^{−(t − t_c)/τ}),
    settled on row 0 at t = 0. (rows, 1 + 2n) schedule -> (len(times), 2n)."""
    out = np.empty((len(times), schedule.shape[1] - 1))
    p = schedule[0, 1:].copy()
    starts = schedule[:, 0]
    # times are sorted: each row covers one slice of them.
    bounds = np.searchsorted(times, starts, side="left")
    bounds[0] = 0
    bounds = np.append(bounds, len(times))
    for r in range(len(schedule)):
        u = schedule[r, 1:]
        t_start = starts[r]
        sl = slice(bounds[r], bounds[r + 1])
        decay = np.exp(-(times[sl] - t_start) / time_constant)[:, None]
        out[sl] = u + (p - u) * decay
        if r + 1 < len(schedule):
            p = u + (p - u) * math.exp(-(starts[r + 1] - t_start) / time_constant)
    return out


class RegressionProblem:
    """The regression's per-sample terms (the smoothed mocap trajectory, the
    inertial right side, the friction regressors), computed once and solved
    by least squares or, with instruments, by instrumental variables."""

    def __init__(self, meas: Measurements):
        self.meas = meas
        self._build()

    def _build(self):
        meas = self.meas
        arm, n, h = meas.arm, meas.n, meas.period
        grid = np.arange(meas.grid_size)
        q_grid = np.column_stack([np.interp(grid, meas.index, meas.q[:, i]) for i in range(n)])
        half = max(3, int(round(SMOOTHING_WINDOW / h / 2)))
        q, dq, ddq = savitzky_golay(q_grid, half, SMOOTHING_ORDER, h)
        times = grid[half:len(grid) - half] * h

        model = arm.model(np.zeros(n), np.zeros(n))  # K = D = 0: bias_product is C q̇ + B q̈ + G
        rhs = np.empty((len(times), n))
        fv = np.empty((len(times), n))
        fc = np.empty((len(times), n))
        g_n, eps = NORMAL_ACCELERATION, REGULARIZATION_VELOCITY
        for s in range(len(times)):
            rhs[s] = -model.bias_product(q[s], dq[s], dq[s], ddq[s])
            jf = arm.frame_jacobians(q[s])
            jc = 0.5 * (jf[:-1] + jf[1:])                 # (n, 2, n) mass-point Jacobians
            v = np.einsum("jab,b->ja", jc, dq[s])          # (n, 2) mass-point velocities
            fv[s] = np.einsum("jab,ja->b", jc, v)
            coulomb = (arm.masses * g_n / np.sqrt(np.sum(v**2, axis=1) + eps**2))[:, None] * v
            fc[s] = np.einsum("jab,ja->b", jc, coulomb)
        self.n, self.h, self.grid, self.half, self.times = n, h, grid, half, times
        self.q, self.dq, self.rhs, self.fv, self.fc = q, dq, rhs, fv, fc

    def design(self, q: np.ndarray, dq: np.ndarray, dp: np.ndarray) -> np.ndarray:
        """(samples, n, 3n + 2) rows of k_i q_i + d_i q̇_i − α_i Δp_i + b F_v + μ F_c."""
        n = self.n
        a = np.zeros((len(self.times), n, 3 * n + 2))
        rows = np.arange(n)
        a[:, rows, rows] = q
        a[:, rows, n + rows] = dq
        a[:, rows, 2 * n + rows] = -dp
        a[:, :, 3 * n] = self.fv
        a[:, :, 3 * n + 1] = self.fc
        return a

    def smoothed_dp(self, tau: float) -> np.ndarray:
        p = valve_pressures(self.meas.schedule, self.grid * self.h, tau)
        dp_grid = p[:, 0::2] - p[:, 1::2]
        return savitzky_golay(dp_grid, self.half, SMOOTHING_ORDER, self.h)[0]

    def smoothed(self, q_grid: np.ndarray):
        """q, q̇ of a (grid, n) trajectory through the same filter as the mocap's."""
        q, dq, _ = savitzky_golay(q_grid, self.half, SMOOTHING_ORDER, self.h)
        return q, dq

    def solve(self, tau: float, weights: np.ndarray, instruments=None):
        """θ, residuals (samples, n) and their weighted sum of squares.
        instruments: (q, q̇) of a noise-free simulation (smoothed()), for
        instrumental variables in place of least squares."""
        n = self.n
        dp = self.smoothed_dp(tau)
        a = self.design(self.q, self.dq, dp)
        aw = (a * weights[None, :, None]).reshape(-1, 3 * n + 2)
        yw = (self.rhs * weights[None, :]).reshape(-1)
        # Columns scaled to unit norm: k, α and friction differ by 1e4.
        norms = np.linalg.norm(aw, axis=0)
        norms[norms == 0] = 1.0
        if instruments is None:
            theta = np.linalg.lstsq(aw / norms, yw, rcond=None)[0] / norms
        else:
            z = self.design(instruments[0], instruments[1], dp)
            zw = (z * weights[None, :, None]).reshape(-1, 3 * n + 2) / norms
            theta = np.linalg.solve(zw.T @ (aw / norms), zw.T @ yw) / norms
        resid = (np.einsum("snp,p->sn", a, theta) - self.rhs)
        return theta, resid, float(np.sum((resid * weights) ** 2))

    def best_tau(self, weights: np.ndarray) -> float:
        lo, hi = math.log(VALVE_TIME_RANGE[0]), math.log(VALVE_TIME_RANGE[1])
        g = (math.sqrt(5) - 1) / 2
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = self.solve(math.exp(a), weights)[2], self.solve(math.exp(b), weights)[2]
        for _ in range(24):
            if fa < fb:
                hi, b, fb = b, a, fa
                a = hi - g * (hi - lo)
                fa = self.solve(math.exp(a), weights)[2]
            else:
                lo, a, fa = a, b, fb
                b = lo + g * (hi - lo)
                fb = self.solve(math.exp(b), weights)[2]
        return math.exp((lo + hi) / 2)

    def estimate(self, theta, resid, tau) -> RegressionEstimate:
        n = self.n
        return RegressionEstimate(
            stiffness=theta[:n], damping=theta[n:2 * n], actuator_gain=theta[2 * n:3 * n],
            viscous_friction=float(theta[3 * n]), coulomb_friction=float(theta[3 * n + 1]),
            valve_time_constant=tau, residual_rms=np.sqrt(np.mean(resid**2, axis=0)),
            samples=len(self.times))


def regress(meas: Measurements, problem: "RegressionProblem" = None) -> RegressionEstimate:
    """Least squares, rows weighted by each segment's residual level
    (re-estimated twice), τ_v by golden section."""
    problem = problem or RegressionProblem(meas)
    weights = np.ones(meas.n)
    tau = 0.02
    for _ in range(2):
        tau = problem.best_tau(weights)
        _, resid, _ = problem.solve(tau, weights)
        rms = np.sqrt(np.mean(resid**2, axis=0))
        weights = 1.0 / np.maximum(rms, 1e-12 * max(rms.max(), 1e-300))
    theta, resid, _ = problem.solve(tau, weights)
    est = problem.estimate(theta, resid, tau)
    est.weights = weights
    return est


def refine_by_instruments(problem: "RegressionProblem", estimate: RegressionEstimate,
                          simulate_q) -> RegressionEstimate:
    """One instrumental-variables pass: the regressors q, q̇ of the smoothed
    mocap carry its noise, which the SG filter correlates with the q̈ on the
    right side; least squares is then biased, at the light distal segments
    by a factor 2-3 in the scale of (k_i, d_i, α_i). The same columns from a
    noise-free simulation of the record at `estimate` (simulate_q(estimate)
    -> (grid, n) q, or None when it cannot run) are uncorrelated with that
    noise: Zᵀ A θ = Zᵀ y is consistent. τ_v and the row weights stay."""
    q_sim = simulate_q(estimate)
    if q_sim is None:
        return estimate
    weights = getattr(estimate, "weights", np.ones(problem.n))
    inst = problem.smoothed(q_sim)
    try:
        theta, resid, _ = problem.solve(estimate.valve_time_constant, weights, instruments=inst)
    except np.linalg.LinAlgError:
        return estimate
    est = problem.estimate(theta, resid, estimate.valve_time_constant)
    est.weights = weights
    est.method = "instrumental variables"
    return est

