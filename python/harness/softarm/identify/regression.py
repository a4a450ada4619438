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

import numpy as np

from softarm.identify.measurement import Measurements

__all__ = ["RegressionEstimate", "regress", "savitzky_golay", "valve_pressures"]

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


def regress(meas: Measurements) -> RegressionEstimate:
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

    def design(dp: np.ndarray) -> np.ndarray:
        """(samples * n, 3n + 2) rows of k_i q_i + d_i q̇_i − α_i Δp_i + b F_v + μ F_c."""
        a = np.zeros((len(times), n, 3 * n + 2))
        rows = np.arange(n)
        a[:, rows, rows] = q
        a[:, rows, n + rows] = dq
        a[:, rows, 2 * n + rows] = -dp
        a[:, :, 3 * n] = fv
        a[:, :, 3 * n + 1] = fc
        return a

    def smoothed_dp(tau: float) -> np.ndarray:
        p = valve_pressures(meas.schedule, grid * h, tau)
        dp_grid = p[:, 0::2] - p[:, 1::2]
        return savitzky_golay(dp_grid, half, SMOOTHING_ORDER, h)[0]

    weights = np.ones(n)

    def solve(tau: float):
        a = design(smoothed_dp(tau))
        aw = (a * weights[None, :, None]).reshape(-1, 3 * n + 2)
        yw = (rhs * weights[None, :]).reshape(-1)
        # Columns scaled to unit norm: k, α and friction differ by 1e4.
        norms = np.linalg.norm(aw, axis=0)
        norms[norms == 0] = 1.0
        theta = np.linalg.lstsq(aw / norms, yw, rcond=None)[0] / norms
        resid = (np.einsum("snp,p->sn", a, theta) - rhs)
        return theta, resid, float(np.sum((resid * weights) ** 2))

    def best_tau() -> float:
        lo, hi = math.log(VALVE_TIME_RANGE[0]), math.log(VALVE_TIME_RANGE[1])
        g = (math.sqrt(5) - 1) / 2
        a, b = hi - g * (hi - lo), lo + g * (hi - lo)
        fa, fb = solve(math.exp(a))[2], solve(math.exp(b))[2]
        for _ in range(24):
            if fa < fb:
                hi, b, fb = b, a, fa
                a = hi - g * (hi - lo)
                fa = solve(math.exp(a))[2]
            else:
                lo, a, fa = a, b, fb
                b = lo + g * (hi - lo)
                fb = solve(math.exp(b))[2]
        return math.exp((lo + hi) / 2)

    # Rows weighted by each segment's residual level, re-estimated twice.
    tau = 0.02
    for _ in range(2):
        tau = best_tau()
        _, resid, _ = solve(tau)
        rms = np.sqrt(np.mean(resid**2, axis=0))
        weights = 1.0 / np.maximum(rms, 1e-12 * max(rms.max(), 1e-300))
    theta, resid, _ = solve(tau)
    return RegressionEstimate(
        stiffness=theta[:n], damping=theta[n:2 * n], actuator_gain=theta[2 * n:3 * n],
        viscous_friction=float(theta[3 * n]), coulomb_friction=float(theta[3 * n + 1]),
        valve_time_constant=tau, residual_rms=np.sqrt(np.mean(resid**2, axis=0)),
        samples=len(times))
