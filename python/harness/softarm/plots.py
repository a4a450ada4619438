"""Plots of the runs (matplotlib, Agg backend, PNG), in the spirit of the notes' Figs. 11–14.

- curvature: per segment q̄, q (plant truth) and τ over time, one trace per run
  (without / with the integral), the metrics window shaded;
- surface: x, x_d and the true tip over time, τ per segment, the controller state;
- shape: the arm over the obstacle at several instants, drawn through
  softarm.Model.forward_kinematics (each segment subdivided into arcs of the
  same curvature, which is exactly the PCC arc, so no kinematics is redone here);
- identification: commanded differential pressure and q per segment.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from softarm.logs import STATE_NAMES, RunLog

__all__ = ["arm_points", "fine_model", "plot_curvature", "plot_identification", "plot_shape", "plot_surface"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _every(t: np.ndarray, points: int = 2500) -> slice:
    """A stride that leaves at most ~`points` samples (the lines look the same, render faster)."""
    return slice(None, None, max(1, len(t) // points))


def plot_curvature(runs: Dict[str, Tuple[RunLog, Dict[str, Any]]], path: Path) -> Path:
    """runs: name -> (log, curvature metrics). Times are from each run's task acceptance."""
    plt = _pyplot()
    first_log = next(iter(runs.values()))[0]
    n = first_log.n
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.9 * n + 1.0), sharex=True, squeeze=False)
    reference_drawn = False
    for k, (name, (log, m)) in enumerate(runs.items()):
        t0 = m["task_time"]
        every = _every(log.truth_time)
        t = log.truth_time[every] - t0
        st = log.status_time - t0
        color = f"C{k}"
        for i in range(n):
            ax_q, ax_tau = axes[i, 0], axes[i, 1]
            if not reference_drawn:
                tracking = st >= 0
                ax_q.plot(st[tracking], log.q_ref[tracking, i], "k--", lw=1.2,
                          label="q̄ (reference)" if i == 0 else None)
            ax_q.plot(t, log.truth_q[every, i], color=color, lw=1.0,
                      label=f"q, {name}" if i == 0 else None)
            ax_q.text(0.01, 0.88 - 0.12 * k, f"RMS {name}: {m['rms'][i]:.4f} rad", color=color,
                      transform=ax_q.transAxes, ha="left", va="top", fontsize=7)
            ax_tau.plot(st, log.tau[:, i], color=color, lw=1.0, label=f"τ, {name}" if i == 0 else None)
            ax_q.set_ylabel(f"segment {i + 1}\nq [rad]")
            ax_tau.set_ylabel("τ [N m]")
        reference_drawn = True
    w = next(iter(runs.values()))[1]["window_after_task"]
    for i in range(n):
        for ax in axes[i]:
            ax.axvspan(w[0], w[1], color="0.92", zorder=0)
            ax.grid(True, lw=0.3)
    axes[-1, 0].set_xlabel("time since the task [s]")
    axes[-1, 1].set_xlabel("time since the task [s]")
    summary = ", ".join(f"{name}: E = {m['E']:.4f} rad" for name, (_, m) in runs.items())
    source = "plant truth" if first_log.ground_truth else "the daemon's estimate: a real arm"
    fig.suptitle(f"Curvature tracking (q: {source}; shaded: the window of E)\n{summary}", fontsize=10)
    fig.legend(*_handles(axes[0, 0], axes[0, 1]), loc="upper center", ncol=5, fontsize=8,
               bbox_to_anchor=(0.5, 0.955), frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.935))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _handles(*axes):
    handles, labels = [], []
    for ax in axes:
        h, lab = ax.get_legend_handles_labels()
        handles += h
        labels += lab
    return handles, labels


def _surface_artist(ax, spec: Dict[str, Any], **style) -> None:
    kind = spec.get("type")
    if kind == "circle":
        import matplotlib.patches as patches

        ax.add_patch(patches.Circle(spec["center"], spec["radius"], fill=True, alpha=0.25, **style))
    elif kind == "line":
        a, b = np.asarray(spec["a"]), np.asarray(spec["b"])
        ax.plot([a[0], b[0]], [a[1], b[1]], lw=3, alpha=0.6, **style)
        # Hatch the solid side (opposite the outward normal, the left of a -> b).
        d = (b - a) / np.linalg.norm(b - a)
        normal = np.array([-d[1], d[0]])
        for s in np.linspace(0.0, 1.0, 25):
            p = a + s * (b - a)
            q = p - 0.015 * normal + 0.01 * d
            ax.plot([p[0], q[0]], [p[1], q[1]], lw=0.6, alpha=0.6, **style)
    elif kind == "polyline":
        pts = np.asarray(spec["points"])
        ax.plot(pts[:, 0], pts[:, 1], lw=3, alpha=0.6, **style)


def plot_surface(log: RunLog, m: Dict[str, Any], path: Path) -> Path:
    plt = _pyplot()
    t0 = m["task_time"]
    # From just before the task (before it the arm rests and x_d is unset).
    s_sel = log.status_time >= t0 - 0.1
    t_sel = np.nonzero(log.truth_time >= t0 - 0.1)[0]
    t_sel = t_sel[_every(t_sel)]
    st, tt = log.status_time[s_sel] - t0, log.truth_time[t_sel] - t0
    n = log.n
    fig, axes = plt.subplots(4, 1, figsize=(10, 10), sharex=True,
                             gridspec_kw={"height_ratios": [2, 2, 2, 1.2]})
    for j, label in enumerate(("x", "y")):
        ax = axes[j]
        if log.ground_truth:  # else the "truth" is the estimate itself
            ax.plot(tt, log.tip[t_sel, j], "k", lw=1.0, label=f"tip {label} (plant truth)")
        ax.plot(st, log.x[s_sel, j], "C0", lw=0.9, alpha=0.8, label=f"{label} (estimate)")
        ax.plot(st, log.x_d[s_sel, j], "C3--", lw=1.2, label=f"{label}_d (set point)")
        ax.axhline(m["x_target"][j], color="C2", lw=0.8, ls=":", label=f"x_t {label}")
        ax.set_ylabel(f"{label} [m]")
        ax.legend(fontsize=7, loc="best")
    for i in range(n):
        axes[2].plot(st, log.tau[s_sel, i], lw=0.9, label=f"τ_{i + 1}")
    axes[2].set_ylabel("τ [N m]")
    axes[2].legend(fontsize=7, ncol=n, loc="best")
    ax = axes[3]
    ax.step(st, log.state[s_sel], where="post", color="k", lw=1.2)
    shown = sorted(set(log.state[s_sel].tolist()) | {1, 2, 3})
    ax.set_yticks(shown)
    ax.set_yticklabels([STATE_NAMES.get(s, str(s)) for s in shown], fontsize=8)
    contact = log.in_contact[t_sel].astype(float)
    ax2 = ax.twinx()
    ax2.fill_between(tt, 0, contact, step="post", color="C1", alpha=0.25,
                     label="true contact" if log.ground_truth else "contact (daemon)")
    ax2.set_ylim(0, 4)
    ax2.set_yticks([])
    ax2.legend(fontsize=7, loc="upper left")
    ax.set_xlabel("time since the task [s]")
    for a in axes:
        a.grid(True, lw=0.3)
        for tr in log.transitions:
            if tr.time >= t0:
                a.axvline(tr.time - t0, color="0.6", lw=0.6, ls="--")
    arrival = m["arrival_time"]
    fig.suptitle(f"Surface following on the {m['surface']} (Algorithm 1): contact after "
                 f"{_s(m['contact_time'])}, ARRIVED after {_s(arrival)}\nfinal tangential error "
                 f"{1e3 * m['final_tangential_error']:.2f} mm"
                 + (f", max penetration {1e3 * m['max_penetration']:.2f} mm (plant truth)" if log.ground_truth
                    else " (the daemon's estimate: a real arm)"), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _s(v: Optional[float]) -> str:
    return "never" if v is None else f"{v:.2f} s"


def fine_model(model, per_segment: int = 12):
    """A softarm.Model whose frames sample the arcs of `model`: each segment of
    length L becomes `per_segment` segments of length L/m. At curvatures
    repeat(q/m, m) its frames lie exactly on the original PCC arcs."""
    import softarm

    lengths = np.repeat(np.asarray(model.lengths, float) / per_segment, per_segment)
    ones = np.ones_like(lengths)
    return softarm.Model(lengths, ones, ones, ones, base=tuple(np.asarray(model.base, float)))


def arm_points(fine, q: Sequence[float]) -> np.ndarray:
    """Points along the arm's arcs at curvatures q (fine: fine_model(model, m)): (n m + 1, 2)."""
    per_segment = fine.n // len(q)
    q_fine = np.repeat(np.asarray(q, float) / per_segment, per_segment)
    return fine.forward_kinematics(q_fine)[:, :2]


def plot_shape(log: RunLog, m: Dict[str, Any], model, surfaces: List[Dict[str, Any]], path: Path,
               x_approach: Optional[Sequence[float]] = None) -> Path:
    """The arm (true curvatures) at several instants over the obstacles."""
    plt = _pyplot()
    t0 = m["task_time"]
    instants: List[Tuple[float, str]] = [(t0, "task")]
    for label, key in (("contact", "contact_time"), ("ARRIVED", "arrival_time")):
        if m.get(key) is not None:
            instants.append((t0 + m[key], label))
    if m.get("contact_time") is not None and m.get("arrival_time") is not None:
        a, b = t0 + m["contact_time"], t0 + m["arrival_time"]
        instants += [(a + (b - a) * f, "exploring") for f in (1 / 3, 2 / 3)]
    elif m.get("contact_time") is None:
        instants += [(t0 + f * (log.truth_time[-1] - t0), "approaching") for f in (1 / 3, 2 / 3)]
    instants.append((float(log.truth_time[-1]), "end"))
    instants.sort()
    fig, ax = plt.subplots(figsize=(9.5, 6.5))
    for spec in surfaces:
        _surface_artist(ax, spec, color="C7")
    cmap = plt.get_cmap("viridis")
    fine = fine_model(model)
    drawn = [log.tip[:, :2], np.atleast_2d(m["x_target"]), np.atleast_2d(np.asarray(model.base)[:2])]
    for k, (t, label) in enumerate(instants):
        j = int(np.clip(np.searchsorted(log.truth_time, t), 0, len(log.truth_time) - 1))
        pts = arm_points(fine, log.truth_q[j])
        drawn.append(pts)
        frames = model.forward_kinematics(log.truth_q[j])
        c = cmap(k / max(1, len(instants) - 1))
        ax.plot(pts[:, 0], pts[:, 1], color=c, lw=2.0, label=f"t = {t - t0:5.2f} s ({label})")
        ax.plot(frames[1:, 0], frames[1:, 1], "o", color=c, ms=3)
    ax.plot(log.tip[:, 0], log.tip[:, 1], color="0.5", lw=0.6, label="tip path")
    ax.plot(*m["x_target"], "x", color="C3", ms=10, mew=2, label="x_t (target)")
    if x_approach is not None:
        ax.plot(*x_approach, "+", color="C1", ms=10, mew=2, label="x_0 (first contact)")
    ax.plot(*np.asarray(model.base)[:2], "ks", ms=7, label="base")
    # The view: the arm's whereabouts (a line obstacle may extend far beyond).
    everything = np.vstack(drawn)
    lo, hi = everything.min(axis=0) - 0.05, everything.max(axis=0) + 0.05
    for spec in surfaces:
        if spec.get("type") == "circle":
            c, r = np.asarray(spec["center"], float), float(spec["radius"])
            lo, hi = np.minimum(lo, c - r - 0.02), np.maximum(hi, c + r + 0.02)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.set_title(f"The arm over the {m['surface']} (plant truth, times since the task)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return Path(path)


def plot_identification(log: RunLog, path: Path) -> Path:
    plt = _pyplot()
    n = log.n
    diff = log.valve_pressures[:, 0::2] - log.valve_pressures[:, 1::2]
    fig, axes = plt.subplots(n, 1, figsize=(10, 1.8 * n + 1.0), sharex=True, squeeze=False)
    for i in range(n):
        ax = axes[i, 0]
        ax.plot(log.valve_time, diff[:, i], "C1", lw=0.9, label="Δp commanded [kPa]")
        ax.set_ylabel(f"segment {i + 1}\nΔp [kPa]")
        ax2 = ax.twinx()
        ax2.plot(log.truth_time, log.truth_q[:, i], "C0", lw=1.0, label="q (plant truth) [rad]")
        ax2.set_ylabel("q [rad]")
        ax.grid(True, lw=0.3)
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
            ax2.legend(fontsize=7, loc="upper right")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle("Identification: pulse trains per segment (PRESSURE mode through the daemon)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
