"""Summary plots of a study (PNG, Agg): each numeric metric against each varied
parameter (one file per metric, a panel per parameter; runs that passed their
checks in one colour, failed in another, errored runs left out), and the pass
rate against each parameter (per distinct value, or per quantile bin when a
parameter takes many values).

A parameter's axis: its value when it is a number; for a scaled one, the factor;
for a vector, the mean of its entries (the axis label says so); strings (surface
names) are categories.
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Tuple

import numpy as np

__all__ = ["axis_of", "plot_study"]

_MAX_CATEGORIES = 12
_OWN_COLUMNS = ("scenario_run", "seed")
_BINS = 8


def axis_of(frame, path: str) -> Tuple[np.ndarray, str, List[str]]:
    """(x per row, axis label, category names or []). `path` is a varied dotted path, or a
    column of the table itself: scenario_run (a study over several runs), seed."""
    column = (path if path in _OWN_COLUMNS else f"scale:{path}" if f"scale:{path}" in frame
              else f"param:{path}")
    # The override map's prefix says nothing the config key does not: "plant: robot.stiffness".
    short = path.replace("controller_overrides.", "controller: ", 1).replace("plant_overrides.", "plant: ", 1)
    label = f"{short} (factor)" if column.startswith("scale:") else short
    values = list(frame[column])
    if any(isinstance(v, str) for v in values):
        names = sorted({str(v) for v in values})
        return np.array([names.index(str(v)) for v in values], float), label, names
    if any(isinstance(v, (list, np.ndarray)) for v in values):
        label += " (mean of entries)"
        return np.array([float(np.mean(v)) for v in values]), label, []
    return np.array([np.nan if v is None else float(v) for v in values]), label, []


def _numeric_metric(frame, column: str):
    values = list(frame[column])
    if all(v is None or (isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool))
           for v in values) and any(v is not None for v in values):
        return np.array([np.nan if v is None else float(v) for v in values])
    return None


def plot_study(frame, parameters: List[str], metrics: List[str], directory: Path) -> List[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    written: List[Path] = []
    ok = frame["error"].isna().to_numpy() if len(frame) else np.zeros(0, bool)
    passed = frame["passed"].fillna(False).astype(bool).to_numpy() if len(frame) else np.zeros(0, bool)
    axes = {p: axis_of(frame, p) for p in parameters}
    for m in metrics:
        y = _numeric_metric(frame[ok], f"metric:{m}") if ok.any() else None
        if y is None:
            continue  # vectors, strings: in the table, not plotted
        fig, panels = plt.subplots(1, len(parameters), figsize=(max(6.0, 4.6 * len(parameters)), 3.6), squeeze=False)
        for ax, p in zip(panels[0], parameters):
            x, label, names = axes[p]
            x = x[ok]
            good = passed[ok]
            ax.scatter(x[good], y[good], s=16, color="tab:blue", label="passed")
            ax.scatter(x[~good], y[~good], s=16, color="tab:red", marker="x", label="failed")
            ax.set_xlabel(label, fontsize=8)
            ax.set_ylabel(m)
            if names:
                ax.set_xticks(range(len(names)), names)
            ax.grid(alpha=0.3)
        panels[0][0].legend(fontsize=8)
        fig.suptitle(f"{m} ({int(ok.sum())} runs)", fontsize=10)
        fig.tight_layout()
        path = directory / f"metric_{m}.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    if len(frame):
        fig, panels = plt.subplots(1, len(parameters), figsize=(max(6.0, 4.6 * len(parameters)), 3.6), squeeze=False)
        for ax, p in zip(panels[0], parameters):
            x, label, names = axes[p]
            centres, rates, counts = _pass_rate(x, passed)
            ax.plot(centres, rates, "o-")
            for c, r, k in zip(centres, rates, counts):
                ax.annotate(str(k), (c, r), textcoords="offset points", xytext=(0, 5), fontsize=7,
                            ha="center")
            ax.set_ylim(-0.05, 1.1)
            ax.set_xlabel(label, fontsize=8)
            ax.set_ylabel("pass rate")
            if names:
                ax.set_xticks(range(len(names)), names)
            ax.grid(alpha=0.3)
        fig.suptitle(f"pass rate: {int(passed.sum())}/{len(frame)} runs passed (numbers: runs per point)",
                     fontsize=10)
        fig.tight_layout()
        path = directory / "pass_rate.png"
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written


def _pass_rate(x: np.ndarray, passed: np.ndarray):
    """Per distinct value, or per quantile bin of many values: (centres, rates, counts)."""
    finite = np.isfinite(x)
    x, passed = x[finite], passed[finite]
    distinct = np.unique(x)
    if len(distinct) <= _MAX_CATEGORIES:
        groups = [(v, x == v) for v in distinct]
    else:
        edges = np.quantile(x, np.linspace(0.0, 1.0, _BINS + 1))
        index = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, _BINS - 1)
        groups = [(float(np.mean(x[index == b])), index == b) for b in range(_BINS) if (index == b).any()]
    return ([float(v) for v, _ in groups], [float(passed[sel].mean()) for _, sel in groups],
            [int(sel.sum()) for _, sel in groups])
