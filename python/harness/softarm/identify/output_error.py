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
Broyden rank-one updates between full Jacobians, a fresh Jacobian at the end
for the covariance: cov = s² (JᵀJ)⁻¹, s² the residual variance per degree
of freedom.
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
                                         VALVE_TIME_RANGE, RegressionEstimate)

__all__ = ["MAX_RESIDUAL_RATIO", "OutputErrorFit", "fit_output_error", "simulate_trial"]

FD_STEP = 1e-3             # relative step of the finite differences
FRICTION_SCALE = (0.02, 0.005)  # typical b [N s/m], μ: scale of their absolute steps
MAX_SIMULATIONS = 120      # a fit that holds takes 40-65
CHI2_TOLERANCE = 0.1       # stop when a Gauss–Newton step would gain less (in χ², i.e.
                           # the parameters are well within a standard deviation of the optimum)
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


def simulate_trial(meas: Measurements, theta: dict, q0, dq0, tolerance=TOLERANCES[0]):
    """The noise-free simulation of the record with parameters theta: angles
    θ_k − θ_0 (F, n) and positions (F, n, 2) at the measured frames."""
    sim = softarm.simulate(_trial_config(meas, theta, q0, dq0, tolerance), meas.schedule,
                           meas.duration)
    k = meas.index
    if sim.q.shape[0] <= k[-1] or sim.mocap_position.shape[0] <= k[-1]:
        raise IdentificationError("trial simulation ended early")
    angles = np.cumsum(sim.q[k], axis=1)
    positions = sim.mocap_position[k][:, :, :2]
    return angles, positions


def fit_output_error(meas: Measurements, start: RegressionEstimate,
                     progress: Optional[Callable[[str], None]] = None,
                     workers: Optional[int] = None) -> OutputErrorFit:
    n = meas.n
    say = progress or (lambda _msg: None)
    q0, dq0 = initial_state(meas)
    sigma_a, sigma_p = meas.angle_noise, meas.position_noise
    count = [0]
    counting = threading.Lock()  # the Jacobian's columns run on the pool's threads

    def residual(x: np.ndarray, tolerance=TOLERANCES[0]) -> np.ndarray:
        with counting:
            count[0] += 1
        try:
            angles, positions = simulate_trial(meas, _theta(x, n), q0, dq0, tolerance)
        except (RuntimeError, ValueError) as e:  # CVODE failure at absurd trial values
            raise _TrialFailed(str(e)) from None
        return np.concatenate([((meas.angles - angles) / sigma_a).ravel(),
                               ((meas.positions - positions) / sigma_p).ravel()])

    x = _start_vector(start, meas)
    steps = np.full(len(x), FD_STEP)
    steps[3 * n:3 * n + 2] = FD_STEP * np.array(FRICTION_SCALE)
    pool = ThreadPoolExecutor(max_workers=workers or min(2, os.cpu_count() or 1))

    def jacobian(x: np.ndarray, r: np.ndarray, tolerance=TOLERANCES[0]) -> np.ndarray:
        def column(j: int) -> np.ndarray:
            xj = x.copy()
            h = steps[j] if j < 3 * n or j >= 3 * n + 2 else max(steps[j], FD_STEP * abs(x[j]))
            xj[j] += h
            return (residual(xj, tolerance) - r) / h
        return np.column_stack(list(pool.map(column, range(len(x)))))

    try:
        level = 0  # index into TOLERANCES: loose while searching, tight to finish
        r = _checked(residual, x)
        cost = float(r @ r)
        say(f"output-error fit: {len(r)} residuals, {len(x)} parameters, start chi2/N = "
            f"{cost / len(r):.3g}")
        J = jacobian(x, r)
        fresh = True
        lam = 1e-3
        iterations = 0
        refused = 0  # steps refused in a row on a fresh Jacobian

        def relinearise():
            """A fresh Jacobian, at the tight tolerance from the first time the
            search looks converged on (the covariance comes from it)."""
            nonlocal level, r, cost
            if level == 0:
                level = 1
                r = residual(x, TOLERANCES[1])
                cost = float(r @ r)
            return jacobian(x, r, TOLERANCES[level])

        while count[0] < MAX_SIMULATIONS:
            iterations += 1
            A, g = J.T @ J, J.T @ r
            d = np.diag(A).copy()
            d[d <= 0] = 1.0
            gn = np.linalg.solve(A + 1e-12 * np.diag(d), -g)
            predicted = float(-g @ gn)  # χ² a full Gauss–Newton step would gain
            # In units of the residual variance: a misfit (s² > 1) resolves
            # the optimum no finer than s allows.
            tolerance = CHI2_TOLERANCE * max(1.0, cost / max(len(r) - len(x), 1))
            if fresh and predicted < tolerance:
                if level == 1:
                    break
                J = relinearise()
                continue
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
                if gained < tolerance:
                    # The secant model says done: check it on a fresh linearisation.
                    J, fresh = relinearise(), True
            elif not fresh:
                J, fresh = relinearise(), True  # the secant model went stale
            else:
                # On a fresh Jacobian a refused step means the remaining gain is
                # below what the finite differences resolve.
                lam *= 4.0
                refused += 1
                if refused >= 3:
                    if level == 1:
                        break
                    J = relinearise()
                    refused = 0
        if level == 0 or not fresh:
            J = relinearise() if level == 0 else jacobian(x, r, TOLERANCES[1])
    except _TrialFailed as e:  # a finite-difference neighbour of an accepted point
        raise IdentificationError(f"{meas.source}: a trial simulation failed: {e}") from None
    finally:
        pool.shutdown()

    dof = max(len(r) - len(x), 1)
    s2 = float(r @ r) / dof
    info = J.T @ J
    try:
        cov = s2 * np.linalg.inv(info)
    except np.linalg.LinAlgError:
        cov = np.full(info.shape, np.inf)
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
        simulations=count[0], iterations=iterations, initial_q=q0, initial_dq=dq0)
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


class _TrialFailed(Exception):
    pass


def _checked(residual, x):
    try:
        return residual(x)
    except _TrialFailed as e:
        raise IdentificationError(f"the simulation at the regression's estimate failed: {e}") from None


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
