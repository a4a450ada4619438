"""The output-error fit: simulate the arm with trial parameters, compare with
the mocap, minimise the mismatch (maximum likelihood under white Gaussian
mocap noise).

The model is the plant simulator itself, ``softarm.simulate`` (the core's
dynamics of SPEC 2 under CVODE, with the valve lag and the plane friction of
SPEC 4), driven by the recorded valve commands, noise off, its mocap at the
rig's grid: nothing of the physics is re-derived here. Unknowns, per segment
k_i, d_i, α_i (log-parametrised: positive, and steps are relative), and three
nuisance parameters the record needs to be explained at the noise level: the
viscous and Coulomb friction coefficients of the mass points on the plane
(b, μ, ≥ 0) and the valves' time constant τ_v.

Well-posedness: the pressures are the only input, and the equation is
homogeneous in (k_i, d_i, α_i) except for the inertial terms B q̈ + C q̇ —
so with B known (lengths and masses given) the scale of each segment's
triple is fixed by how the arm's inertia shapes the response (the swing of
the slow, lightly damped mode, the coupling of the distal segments'
accelerations). A record that does not excite that (no pulses) has a
singular information matrix; that is checked (relative standard deviations)
and refused rather than reported.

Residuals: the in-plane angles θ_k − θ_0 of frames 1..n (σ_θ) and the
in-plane positions of frames 1..n (σ_p), with the σ estimated from the data
(measurement.noise_sigma), so the weighted residual RMS is ≈ 1 at a fit down
to the noise. Levenberg–Marquardt with a forward-difference Jacobian (each
column one simulation, run two at a time: the simulation releases the GIL),
Broyden rank-one updates between full Jacobians.

Start: the regression's least-squares estimate, refined by instrumental
variables (_best_start, regression.refine_by_instruments): least squares on
the smoothed mocap is biased where the regressors' noise correlates with the
q̈ on the right side (the scale of a light distal segment's triple comes out
2-3x low with doubled mocap noise); the same regressors from the noise-free
simulation of the record are instruments free of that noise. Each pass costs
one simulation and is kept only if it lowers the output error.

Convergence is a result: the search stops when, on a fresh Jacobian at the
tight tolerance, (gradient) the full Gauss–Newton step would gain less than
GRADIENT_TOLERANCE in χ² — gᵀ(JᵀJ)⁻¹g, the gradient in the metric of the
covariance, in units of s² = max(1, χ²/dof) — and (step) that step moves no
parameter by STEP_TOLERANCE of its standard deviation or more. Otherwise it
runs until its budget of simulations, JACOBIAN_BUDGET Jacobians' worth
(simulation_budget: 12 (3n + 4), 228 for n = 5), is spent ("budget"), or
until three damped steps in a row on a fresh tight Jacobian fail to lower χ²
twice: on forward differences, then on central ones ("stalled"). Either way the fit is returned with converged = False and its
reason; the covariance is then still computed (one more Jacobian), but the
intervals of an unconverged fit do not describe the error.

Intervals: linearisation at the optimum. With white Gaussian residuals the
covariance is s² (JᵀJ)⁻¹, s² the residual variance per degree of freedom.
Mocap noise need not be white over time (a rig's filtering, vibration), so
the residuals' autocorrelation is tested (residual_whiteness: a portmanteau
test over WHITENESS_WINDOW of lags) and a Newey–West sandwich covariance
(Bartlett window, widened where the autocorrelation is significant) is
computed too; each parameter's standard deviation is the larger of the two
(never narrower than the white-noise one). The 95 % intervals are ±1.96 sd
in the log of k, d, α (multiplicative). Assumptions that remain: the
model's structure is right (lengths, masses, gravity, base as configured;
the χ² near dof is the check), the noise is stationary and independent
between channels, and the initial state (fitted on the settle phase) is
exact; intervals of nuisance parameters near their bound 0 are not exact.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

import softarm
from softarm.identify.errors import IdentificationError
from softarm.identify.measurement import Measurements
from softarm.identify.regression import (NORMAL_ACCELERATION, REGULARIZATION_VELOCITY,
                                         VALVE_TIME_RANGE, RegressionEstimate,
                                         RegressionProblem, refine_by_instruments)

__all__ = ["MAX_RESIDUAL_RATIO", "OutputErrorFit", "Whiteness", "fit_output_error",
           "residual_whiteness", "sandwich_covariance", "simulate_trial", "simulation_budget"]

FD_STEP = 1e-3             # relative step of the finite differences
FRICTION_SCALE = (0.02, 0.005)  # typical b [N s/m], μ: scale of their absolute steps
# Convergence (module docstring): at a fresh Jacobian at the tight tolerance,
# a full Gauss–Newton step would gain less than GRADIENT_TOLERANCE in χ²
# (units of max(1, s²)) and move no parameter by STEP_TOLERANCE standard
# deviations or more.
GRADIENT_TOLERANCE = 0.25
STEP_TOLERANCE = 0.5
# The budget: this many Jacobians' worth of simulations (simulation_budget).
# Fits from the start below take 2-5 Jacobians.
JACOBIAN_BUDGET = 12
# Instrumental-variables passes on the regression's start (_best_start).
IV_PASSES = 2
INITIAL_WINDOW = (0.1, 0.5)  # [s] of frames the initial state is fitted on
MAX_RELATIVE_SD = 0.2      # above this a parameter is not identified by the record
# Weighted residual RMS (1 = the mocap noise) above which the model does not
# explain the record: something the fit does not know acted on the arm.
MAX_RESIDUAL_RATIO = 1.5
# CVODE (rtol, atol) of the trial runs: the search's, and the final Jacobian's,
# whose finite differences must stay clear of the integration error so the
# covariance does not take integrator noise for information.
TOLERANCES = ((1e-6, 1e-7), (1e-7, 1e-8))


@dataclass
class OutputErrorFit:
    x: np.ndarray              # [log k, log d, log α, b, μ, log τ_v]
    covariance: np.ndarray     # of x
    stiffness: np.ndarray
    damping: np.ndarray
    actuator_gain: np.ndarray
    viscous_friction: float
    coulomb_friction: float
    valve_time_constant: float
    angle_rms: float           # unweighted residual RMS [rad]
    position_rms: float        # [m]
    weighted_rms: float        # ≈ 1 at the noise level
    residual_variance: float   # s²
    simulations: int
    iterations: int
    initial_q: np.ndarray
    initial_dq: np.ndarray
    converged: bool = True
    stop_reason: str = "converged"   # "converged" | "budget" | "stalled"
    budget: int = 0                  # simulations allowed to the search
    search_simulations: int = 0      # simulations until the search stopped
    start_simulations: int = 0       # of those, spent on the start
    start: str = ""                  # how the start was obtained
    predicted_gain: float = math.nan  # convergence criteria at the end (see _criteria)
    step_in_sd: float = math.nan
    covariance_white: Optional[np.ndarray] = None  # s² (JᵀJ)⁻¹, white residuals assumed
    interval_inflation: Optional[np.ndarray] = None  # sd factor ≥ 1 from the sandwich
    whiteness: Optional["Whiteness"] = None

    def relative_sd(self) -> np.ndarray:
        """Standard deviations relative to the value: k, d, α (3n) from the log
        parametrisation, then b, μ (absolute / value) and τ_v."""
        sd = np.sqrt(np.diag(self.covariance))
        n3 = len(self.x) - 3
        out = sd.copy()
        out[n3:n3 + 2] = sd[n3:n3 + 2] / np.maximum(np.abs(self.x[n3:n3 + 2]), 1e-300)
        return out


def initial_state(meas: Measurements):
    """q(0), q̇(0): a quadratic fit to the first frames — up to the first
    command change (the excitation's settle phase), between 0.1 and 0.5 s."""
    changes = meas.schedule[1:, 0]
    span = float(np.clip(changes[0] if len(changes) else INITIAL_WINDOW[1], *INITIAL_WINDOW))
    t = meas.index * meas.period
    sel = t <= span + 1e-12
    if sel.sum() < 5:
        sel = np.arange(len(t)) < 5
    coeff = np.polynomial.polynomial.polyfit(t[sel], meas.q[sel], 2)  # (3, n)
    return coeff[0], coeff[1]


def _trial_config(meas: Measurements, theta: dict, q0, dq0, tolerance=TOLERANCES[0]) -> dict:
    arm, n = meas.arm, meas.n
    p = meas.schedule[:, 1:]
    return {
        "robot": {
            "segments": n,
            "lengths": arm.lengths.tolist(), "masses": arm.masses.tolist(),
            "inertias": arm.inertias.tolist(),
            "stiffness": theta["stiffness"].tolist(), "damping": theta["damping"].tolist(),
            "actuator_gain": theta["actuator_gain"].tolist(),
            "gravity": arm.gravity.tolist(), "base": arm.base.tolist(),
        },
        "plant": {
            "period": meas.period,
            "seed": 1,
            "initial": {"q": list(map(float, q0)), "dq": list(map(float, dq0)),
                        "pressures": p[0].tolist()},
            "integrator": {"rtol": tolerance[0], "atol": tolerance[1], "max_step": 0.0,
                           "max_steps": 100000},
            # The commands as recorded reach the valves: the limits only enclose them.
            "valves": {"time_constant": theta["valve_time_constant"],
                       "p_min": float(min(0.0, p.min())), "p_max": float(max(150.0, p.max()))},
            "friction": {"viscous": theta["viscous_friction"], "coulomb": theta["coulomb_friction"],
                         "normal_acceleration": NORMAL_ACCELERATION,
                         "regularization_velocity": REGULARIZATION_VELOCITY},
            "mocap": {"rate": 1.0 / meas.period, "latency": 0.0, "position_noise": 0.0,
                      "angle_noise": 0.0, "dropout": 0.0, "occlusion": 0.0,
                      "body_ids": [-1] + list(range(1, n + 1)), "plane": "xy",
                      "plane_offset": 0.0},
            # Contact samples are not compared; few of them keep the run fast.
            "contact_sensor": {"rate": 1.0, "latency": 0.0, "noise": 0.0, "threshold": 0.05},
        },
    }


def _theta(x: np.ndarray, n: int) -> dict:
    return {"stiffness": np.exp(x[:n]), "damping": np.exp(x[n:2 * n]),
            "actuator_gain": np.exp(x[2 * n:3 * n]), "viscous_friction": float(max(x[3 * n], 0.0)),
            "coulomb_friction": float(max(x[3 * n + 1], 0.0)),
            "valve_time_constant": float(math.exp(x[3 * n + 2]))}


def simulate_trial(meas: Measurements, theta: dict, q0, dq0, tolerance=TOLERANCES[0],
                   with_q: bool = False):
    """The noise-free simulation of the record with parameters theta: angles
    θ_k − θ_0 (F, n) and positions (F, n, 2) at the measured frames (and,
    with_q, q on the whole grid, (grid_size, n))."""
    sim = softarm.simulate(_trial_config(meas, theta, q0, dq0, tolerance), meas.schedule,
                           meas.duration)
    k = meas.index
    if sim.q.shape[0] <= k[-1] or sim.mocap_position.shape[0] <= k[-1]:
        raise IdentificationError("trial simulation ended early")
    angles = np.cumsum(sim.q[k], axis=1)
    positions = sim.mocap_position[k][:, :, :2]
    if with_q:
        return angles, positions, sim.q[:meas.grid_size].copy()
    return angles, positions


def simulation_budget(n: int) -> int:
    """The fit's budget of simulations for an n-segment arm: JACOBIAN_BUDGET
    forward-difference Jacobians of its 3n + 3 parameters, each with one trial
    step ((3n + 4) simulations per Jacobian)."""
    return JACOBIAN_BUDGET * (3 * n + 4)


def fit_output_error(meas: Measurements, start: RegressionEstimate,
                     progress: Optional[Callable[[str], None]] = None,
                     workers: Optional[int] = None,
                     budget: Optional[int] = None,
                     problem: Optional[RegressionProblem] = None) -> OutputErrorFit:
    """Levenberg–Marquardt from `start` until the convergence criteria hold
    (module docstring) or `budget` simulations (default simulation_budget(n))
    are spent. An unconverged fit is returned with converged = False, never
    raised: the caller decides (the CLI exits 4 and writes nothing unless
    --force)."""
    n = meas.n
    say = progress or (lambda _msg: None)
    budget = int(budget) if budget is not None else simulation_budget(n)
    q0, dq0 = initial_state(meas)
    sigma_a, sigma_p = meas.angle_noise, meas.position_noise
    count = [0]
    counting = threading.Lock()  # the Jacobian's columns run on the pool's threads

    def residual(x: np.ndarray, tolerance=TOLERANCES[0], with_q: bool = False):
        with counting:
            count[0] += 1
        try:
            out = simulate_trial(meas, _theta(x, n), q0, dq0, tolerance, with_q)
        except (RuntimeError, ValueError) as e:  # CVODE failure at absurd trial values
            raise _TrialFailed(str(e)) from None
        r = np.concatenate([((meas.angles - out[0]) / sigma_a).ravel(),
                            ((meas.positions - out[1]) / sigma_p).ravel()])
        return (r, out[2]) if with_q else r

    steps = np.full(3 * n + 3, FD_STEP)
    steps[3 * n:3 * n + 2] = FD_STEP * np.array(FRICTION_SCALE)
    pool = ThreadPoolExecutor(max_workers=workers or min(2, os.cpu_count() or 1))

    central = [False]  # central differences from the first stall on (below)

    def jacobian(x: np.ndarray, r: np.ndarray, tolerance=TOLERANCES[0]) -> np.ndarray:
        def column(j: int) -> np.ndarray:
            h = steps[j] if j < 3 * n or j >= 3 * n + 2 else max(steps[j], FD_STEP * abs(x[j]))
            forward = x.copy()
            forward[j] += h
            if not central[0]:
                return (residual(forward, tolerance) - r) / h
            backward = x.copy()
            backward[j] -= h
            if 3 * n <= j < 3 * n + 2:  # the frictions: the model clamps them at 0
                backward[j] = max(backward[j], 0.0)
            r_backward = residual(backward, tolerance) if backward[j] < x[j] else r
            return (residual(forward, tolerance) - r_backward) / (forward[j] - backward[j])
        return np.column_stack(list(pool.map(column, range(len(x)))))

    reason = "budget"
    try:
        x, r, start_note = _best_start(meas, start, residual, problem, say)
        start_simulations = count[0]
        level = 0  # index into TOLERANCES: loose while searching, tight to finish
        cost = float(r @ r)
        dof = max(len(r) - len(x), 1)
        say(f"output-error fit: {len(r)} residuals, {len(x)} parameters, start chi2/N = "
            f"{cost / len(r):.3g}, budget {budget} simulations")
        J = jacobian(x, r)
        fresh = True
        lam = 1e-3
        iterations = 0
        refused = 0  # steps refused in a row on a fresh Jacobian
        criteria = (math.inf, math.inf)

        def relinearise():
            """A fresh Jacobian, at the tight tolerance from the first time the
            search looks converged on (the covariance comes from it)."""
            nonlocal level, r, cost
            if level == 0:
                level = 1
                r = residual(x, TOLERANCES[1])
                cost = float(r @ r)
            return jacobian(x, r, TOLERANCES[level])

        while True:
            A, g = J.T @ J, J.T @ r
            d = np.diag(A).copy()
            d[d <= 0] = 1.0
            gn = np.linalg.solve(A + 1e-12 * np.diag(d), -g)
            s2 = max(1.0, cost / dof)  # a misfit resolves the optimum no finer than s allows
            if fresh:
                criteria = _criteria(A, g, gn, s2)
                if criteria[0] < GRADIENT_TOLERANCE and criteria[1] < STEP_TOLERANCE:
                    if level == 1:
                        reason = "converged"
                        break
                    J = relinearise()
                    continue
            if count[0] >= budget:
                break
            iterations += 1
            s = np.linalg.solve(A + lam * np.diag(d), -g)
            x_new = _project(x + s, n)
            try:
                r_new = residual(x_new, TOLERANCES[level])
                cost_new = float(r_new @ r_new)
            except _TrialFailed:
                cost_new = math.inf
            if cost_new < cost:
                step = x_new - x
                # Broyden's rank-one update: the secant condition on the step taken.
                J = J + np.outer((r_new - r) - J @ step, step) / float(step @ step)
                x, r, gained, cost = x_new, r_new, cost - cost_new, cost_new
                fresh, refused = False, 0
                lam = max(lam / 3.0, 1e-9)
                say(f"  step {iterations}: chi2/N = {cost / len(r):.4f} ({count[0]} simulations)")
                if gained < GRADIENT_TOLERANCE * s2:
                    # The secant model says done: check it on a fresh linearisation.
                    J, fresh = relinearise(), True
            elif not fresh:
                J, fresh = relinearise(), True  # the secant model went stale
            else:
                # On a fresh Jacobian a refused step means the remaining gain is
                # below what the finite differences resolve, or the model is
                # not what the local linearisation says: more damping.
                lam *= 4.0
                refused += 1
                if refused >= 3:
                    if level == 1 and central[0]:
                        reason = "stalled"
                        break
                    if level == 1:
                        # The forward differences' O(h) error can point a step
                        # the χ² does not follow (a predicted gain of ~1 that no
                        # damping realises, seen at the optimum of noisy records):
                        # one more try on central differences, O(h²), 2x the cost.
                        central[0] = True
                        say("  forward-difference steps refused: central differences from here")
                    J = relinearise()
                    refused = 0
        search_simulations = count[0]
        if level == 0 or not fresh:  # the covariance needs a fresh, tight Jacobian
            J = relinearise() if level == 0 else jacobian(x, r, TOLERANCES[1])
            A, g = J.T @ J, J.T @ r
            d = np.diag(A).copy()
            d[d <= 0] = 1.0
            gn = np.linalg.solve(A + 1e-12 * np.diag(d), -g)
            criteria = _criteria(A, g, gn, max(1.0, float(r @ r) / dof))
    except _TrialFailed as e:  # a finite-difference neighbour of an accepted point
        raise IdentificationError(f"{meas.source}: a trial simulation failed: {e}") from None
    finally:
        pool.shutdown()

    dof = max(len(r) - len(x), 1)
    s2 = float(r @ r) / dof
    info = J.T @ J
    try:
        info_inv = np.linalg.inv(info)
        cov_white = s2 * info_inv
    except np.linalg.LinAlgError:
        info_inv = None
        cov_white = np.full(info.shape, np.inf)
    whiteness = residual_whiteness(meas, r)
    if info_inv is not None:
        cov_hac = sandwich_covariance(meas, J, r, info_inv, whiteness.lags)
        inflation = np.sqrt(np.maximum(1.0, np.diag(cov_hac) / np.diag(cov_white)))
    else:
        inflation = np.ones(len(x))
    cov = cov_white * np.outer(inflation, inflation)
    converged = reason == "converged"
    theta = _theta(x, n)
    m = meas.angles.size
    fit = OutputErrorFit(
        x=x, covariance=cov, stiffness=theta["stiffness"], damping=theta["damping"],
        actuator_gain=theta["actuator_gain"], viscous_friction=theta["viscous_friction"],
        coulomb_friction=theta["coulomb_friction"],
        valve_time_constant=theta["valve_time_constant"],
        angle_rms=float(np.sqrt(np.mean(r[:m] ** 2)) * sigma_a),
        position_rms=float(np.sqrt(np.mean(r[m:] ** 2)) * sigma_p),
        weighted_rms=float(np.sqrt(np.mean(r**2))), residual_variance=s2,
        simulations=count[0], iterations=iterations, initial_q=q0, initial_dq=dq0,
        converged=converged, stop_reason=reason, budget=budget,
        search_simulations=search_simulations, start_simulations=start_simulations,
        start=start_note, predicted_gain=float(criteria[0]), step_in_sd=float(criteria[1]),
        covariance_white=cov_white, interval_inflation=inflation, whiteness=whiteness)
    if converged:
        say(f"converged after {search_simulations} simulations (budget {budget}): a Gauss-Newton "
            f"step would gain {criteria[0]:.3g} (chi2 / max(1, s^2)) and move no parameter by more "
            f"than {criteria[1]:.3g} standard deviations")
    else:
        say(f"NOT converged ({reason}) after {search_simulations} simulations (budget {budget})")
        return fit
    rel = fit.relative_sd()[:3 * n]
    bad = [i for i in range(3 * n) if not (np.isfinite(rel[i]) and rel[i] <= MAX_RELATIVE_SD)]
    if bad:
        names = ", ".join(f"{('k', 'd', 'alpha')[i // n]}_{i % n + 1}" for i in bad)
        if fit.weighted_rms > MAX_RESIDUAL_RATIO:
            raise IdentificationError(
                f"{meas.source}: the model does not explain the record (residuals "
                f"{fit.weighted_rms:.1f} times the mocap noise) and leaves {names} undetermined: "
                "something the fit does not know acts on the arm (contact, gravity, a base pose, "
                "lengths or masses other than the config's?)")
        raise IdentificationError(
            f"{meas.source}: the record does not determine {names} (relative standard deviation "
            f"above {MAX_RELATIVE_SD:.0%}): the pulses do not excite the arm's dynamics enough; "
            "record a longer or stronger pulse train")
    return fit


def _criteria(A: np.ndarray, g: np.ndarray, gn: np.ndarray, s2: float):
    """(gradient, step) of the convergence test at a fresh Jacobian: the χ² a
    full Gauss–Newton step would gain, −gᵀ·gn = gᵀ(JᵀJ)⁻¹g (the gradient's
    size in the metric of the covariance), in units of s² = max(1, χ²/dof);
    and the largest component of that step in standard deviations
    (sd_j = s √((JᵀJ)⁻¹)_jj)."""
    gain = float(-g @ gn) / s2
    try:
        sd = np.sqrt(s2 * np.diag(np.linalg.inv(A)))
        step = float(np.max(np.abs(gn) / sd))
    except np.linalg.LinAlgError:
        step = math.inf
    return gain, step


WHITENESS_WINDOW = 0.1     # [s] of lags the residuals' autocorrelation is tested over
WHITENESS_LEVEL = 0.01     # the test's significance level


@dataclass
class Whiteness:
    """The residuals' autocorrelation over time (pooled over the 3n channels:
    angles and positions of frames 1..n, each normalised by its noise σ).

    rho: (m,) autocorrelation at lags 1..m grid periods; se: (m,) its standard
    error under white residuals (1/√pairs); q: the portmanteau statistic
    Σ ρ²/se² (≈ χ²(m) when white), p_value its upper tail (Wilson–Hilferty);
    white: p_value ≥ WHITENESS_LEVEL; lags: the Bartlett window of the
    sandwich covariance (Newey–West's rule, widened to twice the longest lag
    at which the autocorrelation is significant)."""

    rho: np.ndarray
    se: np.ndarray
    q: float
    p_value: float
    white: bool
    lags: int


def _channels(meas: Measurements, v: np.ndarray) -> np.ndarray:
    """Residual-shaped rows (F n + F 2n, ...) as (F, 3n, ...): angles then positions per frame."""
    f, n = len(meas.index), meas.n
    tail = v.shape[1:]
    return np.concatenate([v[:f * n].reshape((f, n) + tail),
                           v[f * n:].reshape((f, 2 * n) + tail)], axis=1)


def residual_whiteness(meas: Measurements, r: np.ndarray) -> Whiteness:
    R = _channels(meas, r)
    grid = np.zeros((meas.grid_size, R.shape[1]))
    present = np.zeros(meas.grid_size, dtype=bool)
    grid[meas.index] = R
    present[meas.index] = True
    m = max(1, int(round(WHITENESS_WINDOW / meas.period)))
    m = min(m, max(1, len(meas.index) // 10))
    variance = float(np.mean(R**2))
    rho, se = np.empty(m), np.empty(m)
    for lag in range(1, m + 1):
        both = present[:-lag] & present[lag:]
        pairs = int(both.sum()) * R.shape[1]
        num = float(np.sum(grid[:-lag][both] * grid[lag:][both]))
        rho[lag - 1] = num / max(pairs, 1) / variance
        se[lag - 1] = 1.0 / math.sqrt(max(pairs, 1))
    q = float(np.sum((rho / se) ** 2))
    # Wilson–Hilferty: (Q/m)^(1/3) is nearly normal for χ²(m).
    z = ((q / m) ** (1.0 / 3.0) - (1.0 - 2.0 / (9.0 * m))) / math.sqrt(2.0 / (9.0 * m))
    p_value = 0.5 * math.erfc(z / math.sqrt(2.0))
    significant = np.flatnonzero(np.abs(rho) > 3.0 * se)
    rule = int(math.floor(4.0 * (len(meas.index) / 100.0) ** (2.0 / 9.0)))
    lags = max(rule, 2 * (int(significant[-1]) + 1) if significant.size else 0)
    return Whiteness(rho=rho, se=se, q=q, p_value=p_value, white=p_value >= WHITENESS_LEVEL,
                     lags=lags)


def sandwich_covariance(meas: Measurements, J: np.ndarray, r: np.ndarray,
                        info_inv: np.ndarray, lags: int) -> np.ndarray:
    """Newey–West (HAC) covariance of the least-squares estimate: (JᵀJ)⁻¹ S
    (JᵀJ)⁻¹ with S = Σ_|l|≤L (1 − |l|/(L+1)) Σ_t s_t s_{t+l}ᵀ over the
    per-frame scores s_t = Σ_c J_tc r_tc on the rig's grid (dropped frames
    score 0). Equals s² (JᵀJ)⁻¹ up to its estimation noise when the
    residuals are white; larger when they are correlated over time."""
    scores_f = np.einsum("tcp,tc->tp", _channels(meas, J), _channels(meas, r))
    scores = np.zeros((meas.grid_size, J.shape[1]))
    scores[meas.index] = scores_f
    S = scores.T @ scores
    for lag in range(1, lags + 1):
        w = 1.0 - lag / (lags + 1.0)
        G = scores[:-lag].T @ scores[lag:]
        S += w * (G + G.T)
    dof_scale = len(r) / max(len(r) - J.shape[1], 1)
    return dof_scale * info_inv @ S @ info_inv


class _TrialFailed(Exception):
    pass


def _checked(residual, x, **kwargs):
    try:
        return residual(x, **kwargs)
    except _TrialFailed as e:
        raise IdentificationError(f"the simulation at the regression's estimate failed: {e}") from None


def _best_start(meas: Measurements, start: RegressionEstimate, residual,
                problem: Optional[RegressionProblem], say):
    """The search's start: the regression's least-squares estimate, refined
    by instrumental variables (regression.refine_by_instruments) on the
    noise-free simulation of the record at the current start, while that
    lowers the output error (at most IV_PASSES passes, one simulation each:
    the simulation that gives the residual gives the instruments)."""
    x = _start_vector(start, meas)
    r, q_grid = _checked(residual, x, with_q=True)
    cost = float(r @ r)
    note = f"least-squares regression (chi2/N {cost / len(r):.3g})"
    if problem is None:
        return x, r, note
    estimate = start
    for _ in range(IV_PASSES):
        refined = refine_by_instruments(problem, estimate, lambda _e: q_grid)
        if refined is estimate:
            break
        x_new = _start_vector(refined, meas)
        try:
            r_new, q_new = residual(x_new, with_q=True)
        except _TrialFailed:
            break
        cost_new = float(r_new @ r_new)
        say(f"instrumental-variables start: chi2/N {cost / len(r):.4g} -> {cost_new / len(r):.4g}, "
            "k " + " ".join(f"{v:.4g}" for v in np.exp(x_new[:meas.n])))
        if not cost_new < cost:
            break
        x, r, q_grid, cost, estimate = x_new, r_new, q_new, cost_new, refined
        note = f"instrumental-variables regression (chi2/N {cost / len(r):.3g})"
    return x, r, note


def _start_vector(start: RegressionEstimate, meas: Measurements) -> np.ndarray:
    """The regression's estimate as the fit's start; a non-positive value (a
    segment the regression could not scale) falls back to the config's."""
    arm = meas.arm

    def positive(values, fallback):
        values = np.array(values, dtype=float)
        bad = ~(np.isfinite(values) & (values > 0))
        values[bad] = fallback[bad]
        return values

    k = positive(start.stiffness, arm.stiffness)
    d = positive(start.damping, arm.damping)
    a = positive(start.actuator_gain, arm.actuator_gain)
    tau = float(np.clip(start.valve_time_constant, *VALVE_TIME_RANGE))
    return np.concatenate([np.log(k), np.log(d), np.log(a),
                           [max(start.viscous_friction, 0.0), max(start.coulomb_friction, 0.0),
                            math.log(tau)]])


def _project(x: np.ndarray, n: int) -> np.ndarray:
    x = x.copy()
    x[3 * n:3 * n + 2] = np.maximum(x[3 * n:3 * n + 2], 0.0)
    # A few orders of magnitude around any plausible arm: keeps a wild step
    # from asking CVODE for the impossible.
    x[:3 * n] = np.clip(x[:3 * n], -30.0, 10.0)
    x[3 * n + 2] = float(np.clip(x[3 * n + 2], math.log(1e-4), math.log(2.0)))
    return x
