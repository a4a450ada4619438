"""The identification's outputs: the robot config the controller loads, and
the text report (estimates, 95 % intervals, residuals against the noise)."""

from __future__ import annotations

import datetime
import os
from typing import Iterable, List, Union

import numpy as np

from softarm.identify.output_error import MAX_RESIDUAL_RATIO
from softarm.identify.result import Estimate, IdentificationResult

__all__ = ["format_report", "robot_yaml", "write_robot_config"]


def _list(values: Iterable[float], fmt: str = "{!r}") -> str:
    return "[" + ", ".join(fmt.format(float(v)) for v in values) + "]"


def _g(values: Iterable[float]) -> str:
    return _list(values, "{:.6g}")


def robot_yaml(result: IdentificationResult) -> str:
    """config/robot.yaml's format: the `robot` section (lengths, masses,
    inertias, gravity and base copied from the known config, stiffness,
    damping and actuator_gain identified), and an `identification` section
    with the intervals and the fit's figures for the record (the robot
    loaders read only `robot`)."""
    arm, fit, meas = result.arm, result.fit, result.measurements
    k, d, a = result.stiffness, result.damping, result.actuator_gain
    b, mu, tau = result.viscous_friction, result.coulomb_friction, result.valve_time_constant
    stamp = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    warning = [] if result.converged else [
        "# NOT CONVERGED: written with --force. The output-error fit stopped "
        f"({fit.stop_reason}) after",
        f"# {fit.search_simulations} of its {fit.budget} simulations before its convergence criteria "
        "held: these values",
        "# are where the search stopped, not an identification, and the intervals below do not",
        "# describe their error (identification.converged: false).",
    ]
    lines = warning + [
        f"# Identified by `softarm identify` from {meas.source} ({stamp}):",
        f"# output-error fit of {meas.duration:.1f} s of mocap ({len(meas.index)} frames) to the",
        "# recorded valve commands; lengths, masses, inertias, gravity and base are copied",
        f"# from {arm.config_path}.",
        "robot:",
        f"  segments: {arm.n}",
        f"  lengths: {_list(arm.lengths)}            # L_i [m]",
        f"  masses: {_list(arm.masses)}              # mu_i [kg]",
        f"  inertias: {_list(arm.inertias)}          # I_i [kg m^2]",
        f"  stiffness: {_g(k.value)}         # k_i [N m / rad]",
        f"  damping: {_g(d.value)}           # d_i [N m s / rad]",
        f"  actuator_gain: {_g(a.value)}     # alpha_i [N m / kPa]",
        f"  gravity: {_list(arm.gravity)}",
        f"  base: {_list(arm.base)}",
        "",
        "# What the fit says about itself (not read by the controller).",
        "identification:",
        f"  converged: {'true' if result.converged else 'false'}"
        + ("" if result.converged else f"            # stopped: {fit.stop_reason}"),
        f"  simulations: {fit.search_simulations}          # of a budget of {fit.budget}",
        f"  log: {_quote(meas.source)}",
        f"  config: {_quote(arm.config_path)}",
        f"  duration: {meas.duration:.6g}             # [s] of mocap fitted",
        f"  frames: {len(meas.index)}",
        "  interval_method: \"linearised, sd = max(white-noise s^2 (J'J)^-1, Newey-West sandwich)\"",
        f"  residual_whiteness_p: {fit.whiteness.p_value:.3g}   # autocorrelation test over "
        f"{len(fit.whiteness.rho)} lags" if fit.whiteness is not None else "",
        f"  stiffness_ci95: [{_g(k.lower)}, {_g(k.upper)}]",
        f"  damping_ci95: [{_g(d.lower)}, {_g(d.upper)}]",
        f"  actuator_gain_ci95: [{_g(a.lower)}, {_g(a.upper)}]",
        f"  plane_viscous_friction: {b.value[0]:.6g}     # [N s/m] per mass point, sd {b.sd[0]:.2g}",
        f"  plane_coulomb_friction: {mu.value[0]:.6g}    # coefficient, sd {mu.sd[0]:.2g}",
        f"  valve_time_constant: {tau.value[0]:.6g}       # [s], sd {tau.sd[0]:.2g}",
        f"  angle_residual_rms: {fit.angle_rms:.4g}      # [rad]",
        f"  angle_noise: {meas.angle_noise:.4g}             # [rad], estimated from the record",
        f"  position_residual_rms: {fit.position_rms:.4g}   # [m]",
        f"  position_noise: {meas.position_noise:.4g}          # [m]",
        f"  weighted_residual_rms: {fit.weighted_rms:.4f}  # 1 = down to the noise",
        "",
    ]
    return "\n".join(lines)


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def write_robot_config(result: IdentificationResult, path: Union[str, "os.PathLike[str]"]) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(robot_yaml(result))


def _rows(name: str, unit: str, e: Estimate, nominal: np.ndarray, scale: float) -> List[str]:
    out = []
    for i in range(len(e.value)):
        change = 100.0 * (e.value[i] / nominal[i] - 1.0) if nominal[i] > 0 else float("nan")
        out.append(f"  {name}_{i + 1:<2d} {e.value[i] * scale:10.5f}  [{e.lower[i] * scale:9.5f}, "
                   f"{e.upper[i] * scale:9.5f}]  ±{100 * e.sd[i] / e.value[i]:5.2f}%   "
                   f"config {nominal[i] * scale:8.5f} ({change:+6.1f}%)  {unit}")
    return out


def _convergence_line(fit) -> str:
    from softarm.identify.output_error import GRADIENT_TOLERANCE, STEP_TOLERANCE

    state = "converged" if fit.converged else f"NOT converged ({fit.stop_reason})"
    return (f"  convergence: {state}: a Gauss-Newton step would gain {fit.predicted_gain:.3g} "
            f"(< {GRADIENT_TOLERANCE}) in chi2/max(1, s^2) and move a parameter by at most "
            f"{fit.step_in_sd:.3g} sd (< {STEP_TOLERANCE})")


def _interval_lines(fit) -> List[str]:
    w = fit.whiteness
    if w is None:
        return []
    widened = fit.interval_inflation
    most = float(np.max(widened)) if widened is not None else 1.0
    verdict = ("white (no significant autocorrelation)" if w.white else
               "correlated over time: the intervals are widened by the sandwich covariance")
    return [
        "",
        "  intervals: 95% = estimate x/÷ exp(1.96 sd) (log scale), sd from the linearised fit at "
        "the optimum;",
        "    noise model: Gaussian mocap noise, sigma per channel estimated from the record, "
        "independent between",
        "    channels; the sd is the larger of the white-noise s^2 (J'J)^-1 and the Newey-West "
        f"sandwich ({w.lags} lags),",
        f"    which allows for residuals correlated over time. Residual autocorrelation: lag 1 "
        f"{w.rho[0]:+.3f} (se {w.se[0]:.3f}),",
        f"    portmanteau test over {len(w.rho)} lags p = {w.p_value:.3g}: {verdict}; "
        f"largest widening x{most:.2f}.",
    ]


def format_report(result: IdentificationResult) -> str:
    arm, meas, fit, reg = result.arm, result.measurements, result.fit, result.regression
    lines = [
        f"softarm identify: {meas.source}",
        f"  arm: {arm.n} segments, lengths and masses from {arm.config_path}",
        f"  record: {meas.duration:.2f} s, {len(meas.index)} mocap frames at "
        f"{1 / meas.period:.0f} Hz used ({meas.frames_rejected} of {meas.frames_in_log} left out), "
        f"{len(meas.schedule)} valve command changes",
        f"  mocap noise (from the record): angles {meas.angle_noise:.2e} rad, positions "
        f"{meas.position_noise:.2e} m",
        f"  fit: start from the {fit.start}, then output error: {fit.search_simulations} "
        f"simulations of a budget of {fit.budget} ({fit.iterations} iterations)",
        _convergence_line(fit),
        "",
        "  estimate, 95% interval, relative sd, config value (change):",
        "  (the scale of k, d, alpha is fixed by the config's masses through the inertia: masses",
        "  off by x% put all three off by the same x%, with the same fit and the same control)",
    ]
    lines += _rows("k", "N m/rad", result.stiffness, arm.stiffness, 1.0)
    lines += _rows("d", "N m s/rad", result.damping, arm.damping, 1.0)
    lines += _rows("a", "N m/kPa (x1000)", result.actuator_gain, arm.actuator_gain, 1000.0)
    b, mu, tau = result.viscous_friction, result.coulomb_friction, result.valve_time_constant
    lines += [
        "",
        "  nuisance parameters (needed to explain the record, not part of the robot config):",
        f"    plane friction: viscous {b.value[0]:.4g} ± {b.sd[0]:.1g} N s/m, Coulomb coefficient "
        f"{mu.value[0]:.4g} ± {mu.sd[0]:.1g}",
        f"    valve time constant: {1000 * tau.value[0]:.2f} ± {1000 * tau.sd[0]:.2f} ms",
        "",
        "  residuals (measured - simulated with the estimate):",
        f"    angles    RMS {fit.angle_rms:.3e} rad  (noise {meas.angle_noise:.3e} rad, ratio "
        f"{fit.angle_rms / meas.angle_noise:.3f})",
        f"    positions RMS {fit.position_rms:.3e} m    (noise {meas.position_noise:.3e} m, ratio "
        f"{fit.position_rms / meas.position_noise:.3f})",
        f"  regression start: k {_g(reg.stiffness)}, d {_g(reg.damping)}, alpha {_g(reg.actuator_gain)}",
    ]
    lines += _interval_lines(fit)
    if not result.converged:
        lines += [
            "",
            f"  NOT CONVERGED ({fit.stop_reason}): the search stopped before its convergence "
            "criteria held;",
            "  the values above are where it stopped, not an identification, and their intervals "
            "do not",
            "  describe their error. Record a longer pulse train, or check the config's lengths "
            "and masses.",
        ]
    if not result.explains_the_record:
        lines += [
            "",
            f"  POOR FIT: the residuals are {fit.weighted_rms:.2f} times the mocap noise (at most "
            f"{MAX_RESIDUAL_RATIO} expected): the model does not explain this record (contact, gravity,",
            "  a base pose or lengths other than the config's, a leaking chamber ...): the estimates",
            "  are biased and the intervals too narrow.",
        ]
    return "\n".join(lines)
