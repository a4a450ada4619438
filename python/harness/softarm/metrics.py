"""The metrics of SPEC 8, computed from a run's log (softarm.logs.RunLog).

Curvature tracking (notes Figs. 11, 12): the error e_i(t) = q̄_i(t) − q_i(t)
of the plant's true curvatures (SOFTARM_PLANT_STATE, every plant period)
against the reference of the first CURVATURE task, rebuilt from the task
message in the log with softarm.CurvatureReference and evaluated at t − t_0
(t_0: the tick that accepted the task, from the daemon's transitions). Over
the window [t_0 + w_0, t_0 + w_1]: RMS_i = sqrt(mean e_i²) per segment and
E = sqrt(Σ_i RMS_i²) [rad].

Surface following (Algorithm 1, Figs. 13, 14), from the first IMPEDANCE task
on: contact time (task → EXPLORING, i.e. contact detected by the controller;
also the first true contact), arrival time (task → ARRIVED), fraction of the
EXPLORING time in true contact, contact after arrival, contact-lost
transitions, final tangential error |n∥ᵀ(x − x_d)| with x the plant's true tip
at the end, x_d the controller's last set point and n∥ the surface tangent at
the point closest to x, the final distance to the target x_t, and the deepest
penetration (plant truth).

Identification (pulse trains in PRESSURE mode): whether every pressure task's
chamber pressures reached the valves, and each pulsed segment's peak |q|
during its own pulses.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from softarm.commandline import UsageError

from softarm.logs import RunLog

__all__ = ["check_acceptance", "curvature_metrics", "format_checks", "format_comparison", "format_run_table",
           "identification_metrics", "reference_of_task", "surface_metrics"]


def _task_start(log: RunLog, reason: str) -> float:
    for t in log.transitions:
        if t.reason == reason:
            return t.time
    raise UsageError(f"{log.path}: the controller never accepted a task ({reason!r} not among its "
                     f"transitions: {[t.reason for t in log.transitions]})")


def _tasks_of_mode(log: RunLog, mode: int) -> List[Any]:
    return [m for _, m in log.tasks if m.mode == mode]


def reference_of_task(task, n: int):
    """softarm.CurvatureReference of a CURVATURE task_command_t (as the daemon builds it)."""
    import softarm
    from softarm.task_command_t import task_command_t as T

    if task.reference == T.REFERENCE_CONSTANT:
        return softarm.CurvatureReference.constant(np.asarray(task.q_constant, float))
    if task.reference == T.REFERENCE_COSINE:
        return softarm.CurvatureReference.cosine(n, task.cosine_offset, task.cosine_amplitude,
                                                 task.cosine_period)
    return softarm.CurvatureReference.sampled(np.asarray(task.sample_times, float),
                                              np.asarray(task.sample_values, float))


def curvature_metrics(log: RunLog, window: Tuple[float, float]) -> Dict[str, Any]:
    from softarm.task_command_t import task_command_t as T

    tasks = _tasks_of_mode(log, T.MODE_CURVATURE)
    if not tasks:
        raise UsageError(f"{log.path}: no CURVATURE task in the log")
    task = tasks[0]
    t0 = _task_start(log, "task CURVATURE")
    ref = reference_of_task(task, log.n)
    t = log.truth_time
    sel = (t >= t0 + window[0]) & (t <= t0 + window[1])
    if sel.sum() < 2:
        raise UsageError(f"{log.path}: the window {window} s after the task at {t0:.3f} s holds no "
                         f"plant states (the log ends at {t[-1]:.3f} s)")
    q_bar = np.array([ref.evaluate(tk - t0)[0] for tk in t[sel]])
    err = q_bar - log.truth_q[sel]
    rms = np.sqrt(np.mean(err ** 2, axis=0))
    # The daemon's own q_ref must be this reference at the same times (a check
    # that t_0 and the rebuilt reference are the daemon's).
    tracking = (log.status_time >= t0) & (log.state == 5)
    mismatch = 0.0
    if tracking.any():
        expected = np.array([ref.evaluate(tk - t0)[0] for tk in log.status_time[tracking]])
        mismatch = float(np.max(np.abs(expected - log.q_ref[tracking])))
    return {
        "experiment": "curvature",
        "task_time": t0,
        "use_integral": bool(task.use_integral),
        "reference": {T.REFERENCE_CONSTANT: "constant", T.REFERENCE_COSINE: "cosine",
                      T.REFERENCE_SAMPLED: "sampled"}[task.reference],
        "window": [t0 + window[0], t0 + window[1]],
        "window_after_task": list(window),
        "samples": int(sel.sum()),
        "rms": rms.tolist(),
        "mean_error": err.mean(axis=0).tolist(),
        "max_abs_error": np.abs(err).max(axis=0).tolist(),
        "E": float(math.sqrt(np.sum(rms ** 2))),
        "reference_mismatch": mismatch,
        "final_integral_q": log.integral_q[-1].tolist() if len(log.integral_q) else [],
        "faults": log.fault_reasons,
        "transitions": [tr.as_dict() for tr in log.transitions],
    }


def _exploring_intervals(log: RunLog, start: float, end: float) -> List[Tuple[float, float]]:
    intervals, opened = [], None
    for tr in log.transitions:
        if tr.time < start:
            continue
        if tr.to_state == "EXPLORING" and opened is None:
            opened = tr.time
        elif tr.from_state == "EXPLORING" and opened is not None:
            intervals.append((opened, tr.time))
            opened = None
    if opened is not None:
        intervals.append((opened, end))
    return intervals


def surface_metrics(log: RunLog, surfaces: Dict[str, Dict[str, Any]], default_surface: str,
                    default_target: Sequence[float]) -> Dict[str, Any]:
    from softarm.runconfig import surface_from_spec
    from softarm.task_command_t import task_command_t as T

    tasks = _tasks_of_mode(log, T.MODE_IMPEDANCE)
    if not tasks:
        raise UsageError(f"{log.path}: no IMPEDANCE task in the log")
    task = tasks[0]
    name = task.surface or default_surface
    if name not in surfaces:
        raise UsageError(f"{log.path}: the task's surface {name!r} is not in the controller config")
    surface = surface_from_spec(surfaces[name])
    has_targets = any(task.x_approach) or any(task.x_target)
    x_t = np.asarray(task.x_target if has_targets else default_target, float)
    t_task = _task_start(log, "task IMPEDANCE")
    t_end = float(log.truth_time[-1])
    t = log.truth_time
    after = t >= t_task

    explore = log.transition_times("EXPLORING", after=t_task)
    arrive = log.transition_times("ARRIVED", from_state="EXPLORING", after=t_task)
    lost = [tr for tr in log.transitions if tr.time >= t_task and tr.from_state == "EXPLORING"
            and tr.to_state == "APPROACHING"]
    first_true = t[after & log.in_contact]
    intervals = _exploring_intervals(log, t_task, t_end)
    in_explore = np.zeros_like(t, dtype=bool)
    for a, b in intervals:
        in_explore |= (t >= a) & (t < b)
    fraction = float(log.in_contact[in_explore].mean()) if in_explore.any() else 0.0
    arrived_at = arrive[0] if arrive else None
    after_arrival = t >= arrived_at if arrived_at is not None else np.zeros_like(t, dtype=bool)

    tip = log.tip[-1, :2]
    x_d = log.x_d[-1] if len(log.x_d) else np.full(2, np.nan)
    closest = surface.closest(tip)
    tangential = float(abs(np.dot(closest.tangent, tip - x_d)))
    closest_est = surface.closest(log.x[-1]) if len(log.x) else None
    tangential_est = (float(abs(np.dot(closest_est.tangent, log.x[-1] - x_d)))
                      if closest_est is not None else float("nan"))
    explore_pen = log.penetration[in_explore]
    return {
        "experiment": "surface",
        "surface": name,
        "x_target": x_t.tolist(),
        "task_time": t_task,
        "contact_time": (explore[0] - t_task) if explore else None,
        "first_true_contact_time": float(first_true[0] - t_task) if len(first_true) else None,
        "arrival_time": (arrived_at - t_task) if arrived_at is not None else None,
        "final_state": log.state_name(-1) if len(log.state) else None,
        "exploring_time": float(sum(b - a for a, b in intervals)),
        "exploring_contact_fraction": fraction,
        "contact_after_arrival": float(log.in_contact[after_arrival].mean()) if after_arrival.any() else None,
        "contact_lost_transitions": len(lost),
        "final_tip": tip.tolist(),
        "final_x_d": np.asarray(x_d).tolist(),
        "final_tangential_error": tangential,
        "final_tangential_error_estimate": tangential_est,
        "final_distance_to_target": float(np.linalg.norm(tip - x_t)),
        "final_signed_distance": float(closest.signed_distance),
        # A real arm's log has no penetration measurement (None: not known).
        "max_penetration": float(log.penetration.max()) if log.ground_truth else None,
        "max_penetration_exploring": ((float(explore_pen.max()) if len(explore_pen) else 0.0)
                                      if log.ground_truth else None),
        "final_in_contact": bool(log.in_contact[-1]),
        "faults": log.fault_reasons,
        "transitions": [tr.as_dict() for tr in log.transitions],
    }


def identification_metrics(log: RunLog) -> Dict[str, Any]:
    from softarm.task_command_t import task_command_t as T
    from softarm.valve_command_t import valve_command_t as V

    tasks = _tasks_of_mode(log, T.MODE_PRESSURE)
    if not tasks:
        raise UsageError(f"{log.path}: no PRESSURE task in the log")
    pressure_rows = log.valve_pressures[log.valve_mode == V.MODE_PRESSURE]
    applied = [bool(len(pressure_rows)) and bool(np.any(np.all(
        np.abs(pressure_rows - np.asarray(m.pressures)) <= 1e-9, axis=1))) for m in tasks]
    n = log.n
    diff = log.valve_pressures[:, 0::2] - log.valve_pressures[:, 1::2]  # (K, n) commanded Δp
    pressure_mode = log.valve_mode == V.MODE_PRESSURE
    segments = []
    # The truth sample of each valve command: the state after the tick it was applied in.
    idx = np.clip(np.searchsorted(log.truth_time, log.valve_time, side="right"), 0, len(log.truth_time) - 1)
    for i in range(n):
        own = pressure_mode & (np.abs(diff[:, i]) > 1e-9)
        edges = int(np.count_nonzero(np.diff(own.astype(int)) == 1) + (1 if len(own) and own[0] else 0))
        peak = float(np.abs(log.truth_q[idx[own], i]).max()) if own.any() else 0.0
        segments.append({"segment": i + 1, "pulses": edges,
                         "pulse_time": float(own.sum() * np.median(np.diff(log.valve_time))) if own.any() else 0.0,
                         "max_differential_kpa": float(np.abs(diff[own, i]).max()) if own.any() else 0.0,
                         "peak_abs_q": peak})
    return {
        "experiment": "identification",
        "task_time": _task_start(log, "task PRESSURE"),
        "pressure_tasks": len(tasks),
        "pressure_tasks_applied": int(sum(applied)),
        "valve_commands_pressure_mode": int(pressure_mode.sum()),
        "segments": segments,
        "mocap_frames": int(log.counts.get("SOFTARM_MOCAP", 0)),
        "faults": log.fault_reasons,
        "fault_entered": any(tr.to_state == "FAULT" for tr in log.transitions),
        "transitions": [tr.as_dict() for tr in log.transitions],
    }


# ---- acceptance ---------------------------------------------------------------------------
def check_acceptance(experiment: str, acceptance: Dict[str, Any], runs: Dict[str, Dict[str, Any]],
                     epsilon: Optional[float] = None) -> List[Dict[str, Any]]:
    """Every acceptance check of a scenario: {check, run, value, limit, passed}."""
    checks: List[Dict[str, Any]] = []

    def add(check: str, run: str, value, limit, passed: bool) -> None:
        checks.append({"check": check, "run": run, "value": value, "limit": limit, "passed": bool(passed)})

    if experiment == "curvature":
        if "E_reduction" in acceptance:
            r = acceptance["E_reduction"]
            base, imp = runs[r["baseline"]]["E"], runs[r["improved"]]["E"]
            reduction = (base - imp) / base if base > 0 else 0.0
            add(f"E reduction, {r['improved']} vs {r['baseline']}", r["improved"], reduction,
                f">= {r['at_least']:g}", imp < base and reduction >= r["at_least"])
        if "max_E" in acceptance:
            for name, m in runs.items():
                add("E [rad]", name, m["E"], f"<= {acceptance['max_E']:g}", m["E"] <= acceptance["max_E"])
        if "E_within" in acceptance:
            w = acceptance["E_within"]
            reference = runs[w["reference"]]["E"]
            for name in w["runs"]:
                deviation = abs(runs[name]["E"] - reference) / reference if reference > 0 else math.inf
                add(f"E vs {w['reference']} (relative)", name, deviation, f"<= {w['fraction']:g}",
                    deviation <= w["fraction"])
    elif experiment == "surface":
        for name, m in runs.items():
            if "arrive_within" in acceptance:
                v = m["arrival_time"]
                add("ARRIVED after [s]", name, v, f"<= {acceptance['arrive_within']:g}",
                    v is not None and v <= acceptance["arrive_within"])
            if "min_contact_fraction" in acceptance:
                add("EXPLORING time in contact", name, m["exploring_contact_fraction"],
                    f">= {acceptance['min_contact_fraction']:g}",
                    m["exploring_contact_fraction"] >= acceptance["min_contact_fraction"])
            if acceptance.get("keep_contact"):
                # Three conditions, three checks: a failing one names its own value and limit.
                add("in contact after ARRIVED (fraction)", name, m["contact_after_arrival"], "= 1",
                    m["contact_after_arrival"] == 1.0)
                add("contact lost (transitions)", name, m["contact_lost_transitions"], "= 0",
                    m["contact_lost_transitions"] == 0)
                add("final state", name, m["final_state"], "= ARRIVED", m["final_state"] == "ARRIVED")
            limit = acceptance.get("max_tangential_error", epsilon)
            if limit is not None:
                add("final tangential error [m]", name, m["final_tangential_error"], f"<= {limit:g}",
                    m["final_tangential_error"] <= limit)
            if "max_penetration" in acceptance and m["max_penetration"] is not None:
                add("max penetration [m]", name, m["max_penetration"],
                    f"<= {acceptance['max_penetration']:g}", m["max_penetration"] <= acceptance["max_penetration"])
    else:
        for name, m in runs.items():
            if acceptance.get("pressures_applied"):
                add("pressure tasks applied", name, m["pressure_tasks_applied"], f"= {m['pressure_tasks']}",
                    m["pressure_tasks_applied"] == m["pressure_tasks"])
            if "min_peak_response" in acceptance:
                pulsed = [s for s in m["segments"] if s["pulses"] > 0]
                worst = min((s["peak_abs_q"] for s in pulsed), default=0.0)
                add("smallest peak |q| of a pulsed segment [rad]", name, worst,
                    f">= {acceptance['min_peak_response']:g}", bool(pulsed) and worst >= acceptance["min_peak_response"])
            if acceptance.get("no_fault"):
                add("no FAULT", name, m["fault_entered"], "= false", not m["fault_entered"])
    return checks


# ---- tables --------------------------------------------------------------------------------
def _fmt(v, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def format_comparison(experiment: str, runs: Dict[str, Dict[str, Any]]) -> str:
    """The scenario's table: one column per run."""
    names = list(runs)
    rows: List[Tuple[str, List[str]]] = []
    if experiment == "curvature":
        n = len(next(iter(runs.values()))["rms"])
        rows.append(("integral term", [_fmt(runs[r]["use_integral"]) for r in names]))
        rows.append(("window after task [s]", [f"{runs[r]['window_after_task'][0]:g}..{runs[r]['window_after_task'][1]:g}"
                                                for r in names]))
        for i in range(n):
            rows.append((f"RMS segment {i + 1} [rad]", [_fmt(runs[r]["rms"][i]) for r in names]))
        rows.append(("E = sqrt(sum RMS_i^2) [rad]", [_fmt(runs[r]["E"]) for r in names]))
    elif experiment == "surface":
        rows += [
            ("surface", [runs[r]["surface"] for r in names]),
            ("contact detected after [s]", [_fmt(runs[r]["contact_time"], 3) for r in names]),
            ("ARRIVED after [s]", [_fmt(runs[r]["arrival_time"], 3) for r in names]),
            ("EXPLORING time in contact", [_fmt(runs[r]["exploring_contact_fraction"], 3) for r in names]),
            ("in contact after ARRIVED", [_fmt(runs[r]["contact_after_arrival"], 3) for r in names]),
            ("contact lost (transitions)", [_fmt(runs[r]["contact_lost_transitions"]) for r in names]),
            ("final tangential error [mm]", [_fmt(1e3 * runs[r]["final_tangential_error"], 2) for r in names]),
            ("final distance to x_t [mm]", [_fmt(1e3 * runs[r]["final_distance_to_target"], 2) for r in names]),
            ("max penetration [mm]", [_fmt(1e3 * runs[r]["max_penetration"], 2) for r in names]),
            ("final state", [_fmt(runs[r]["final_state"]) for r in names]),
        ]
    else:
        first = next(iter(runs.values()))
        for s in range(len(first["segments"])):
            rows.append((f"segment {s + 1}: pulses, peak |q| [rad]",
                         [f"{runs[r]['segments'][s]['pulses']}, {runs[r]['segments'][s]['peak_abs_q']:.3f}"
                          for r in names]))
        rows.append(("pressure tasks applied", [f"{runs[r]['pressure_tasks_applied']}/{runs[r]['pressure_tasks']}"
                                                for r in names]))
        rows.append(("mocap frames", [_fmt(runs[r]["mocap_frames"]) for r in names]))
    width = max(len(label) for label, _ in rows)
    cols = [max(len(name), *(len(v[i]) for _, v in rows)) for i, name in enumerate(names)]
    lines = ["  " + " " * width + "  " + "  ".join(name.rjust(c) for name, c in zip(names, cols))]
    for label, values in rows:
        lines.append("  " + label.ljust(width) + "  " + "  ".join(v.rjust(c) for v, c in zip(values, cols)))
    return "\n".join(lines)


def format_run_table(experiment: str, name: str, metrics: Dict[str, Any]) -> str:
    return format_comparison(experiment, {name: metrics})


def format_checks(checks: List[Dict[str, Any]]) -> str:
    lines = []
    for c in checks:
        value = c["value"]
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        lines.append(f"  [{'PASS' if c['passed'] else 'FAIL'}] {c['check']} ({c['run']}): {shown} "
                     f"(needs {c['limit']})")
    return "\n".join(lines)
