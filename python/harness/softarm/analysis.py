"""One run's log → metrics.json and plots (what `softarm plot LOG` and the harness do).

The context a log needs is taken from the files the harness keeps beside it
(controller.yaml: the surfaces and contact defaults; plant.yaml: the true arm
for the shape plot; scenario.yaml: the metrics window), else from the
repository's config/.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import yaml

from softarm.commandline import UsageError

from softarm import metrics as M
from softarm import plots as P
from softarm.logs import RunLog, read_log

__all__ = ["Analysis", "analyze", "detect_experiment", "write_json"]


@dataclass
class Analysis:
    log: RunLog
    experiment: str
    metrics: Dict[str, Any]
    plots: List[Path] = field(default_factory=list)


def detect_experiment(log: RunLog) -> str:
    """From the first task of the log: CURVATURE, IMPEDANCE or PRESSURE."""
    from softarm.task_command_t import task_command_t as T

    for _, m in log.tasks:
        if m.mode == T.MODE_CURVATURE:
            return "curvature"
        if m.mode == T.MODE_IMPEDANCE:
            return "surface"
        if m.mode == T.MODE_PRESSURE:
            return "identification"
    raise UsageError(f"{log.path}: no CURVATURE, IMPEDANCE or PRESSURE task in the log: nothing to evaluate")


def _beside(log_path: Path, name: str, fallback: Optional[Path]) -> Optional[Path]:
    p = log_path.parent / name
    if p.is_file():
        return p
    return fallback


def _repo_config(name: str) -> Optional[Path]:
    try:
        from softarm.paths import repo_root

        p = repo_root() / "config" / name
        return p if p.is_file() else None
    except FileNotFoundError:
        return None


def _window_beside(log_path: Path) -> Optional[Tuple[float, float]]:
    p = log_path.parent / "scenario.yaml"
    if not p.is_file():
        return None
    doc = yaml.safe_load(p.read_text()) or {}
    w = (doc.get("metrics") or {}).get("window")
    return (float(w[0]), float(w[1])) if w else None


def _default_window(log: RunLog) -> Tuple[float, float]:
    """After the first period of a cosine reference (the transient), to the end."""
    from softarm.metrics import _task_start
    from softarm.task_command_t import task_command_t as T

    task = next(m for _, m in log.tasks if m.mode == T.MODE_CURVATURE)
    t0 = _task_start(log, "task CURVATURE")
    start = task.cosine_period if task.reference == T.REFERENCE_COSINE else 0.0
    return (start, float(log.truth_time[-1]) - t0)


def write_json(path: Path, document: Any) -> Path:
    def default(o):
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        if isinstance(o, Path):
            return str(o)
        raise TypeError(f"not JSON: {type(o)}")

    path.write_text(json.dumps(document, indent=2, default=default) + "\n")
    return path


def analyze(log_path: Path, experiment: Optional[str] = None, window: Optional[Tuple[float, float]] = None,
            controller_config: Optional[Path] = None, plant_config: Optional[Path] = None,
            out_dir: Optional[Path] = None, name: str = "run", plots: bool = True,
            log: Optional[RunLog] = None, sent_tasks: Optional[List[Any]] = None,
            ground_truth: Optional[bool] = None) -> Analysis:
    """Metrics (and plots) of one log; writes metrics.json and the PNGs into out_dir
    (default: beside the log).

    sent_tasks: the task_command_t messages the harness sent, used for any the
    log lacks (the logger can drop a message; the daemon had it all the same).
    ground_truth: False for a real arm's log (the daemon's estimate is the
    record, whatever else is on the bus); None: from the log (softarm.logs.read_log).
    """
    import softarm

    log_path = Path(log_path)
    out_dir = Path(out_dir) if out_dir is not None else log_path.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    log = log if log is not None else read_log(log_path, plant_log=... if ground_truth is not False else None,
                                               ground_truth=ground_truth)
    tasks_not_logged = 0
    if sent_tasks is not None:
        logged = {m.encode() for _, m in log.tasks}
        missing = [m for m in sent_tasks if m.encode() not in logged]
        tasks_not_logged = len(missing)
        if missing:
            log.tasks = sorted(log.tasks + [((m.utime - log.utime0) * 1e-6, m) for m in missing], key=lambda x: x[0])
    experiment = experiment or detect_experiment(log)
    controller_config = controller_config or _beside(log_path, "controller.yaml", _repo_config("controller.yaml"))
    plant_config = plant_config or _beside(log_path, "plant.yaml", _repo_config("plant.yaml"))
    out: List[Path] = []
    if experiment == "curvature":
        window = window or _window_beside(log_path) or _default_window(log)
        m = M.curvature_metrics(log, window)
        if plots:
            out.append(P.plot_curvature({name: (log, m)}, out_dir / "curvature.png"))
    elif experiment == "surface":
        if controller_config is None:
            raise FileNotFoundError(f"no controller.yaml beside {log_path} and no config/controller.yaml: "
                                    "the surface is unknown")
        doc = yaml.safe_load(Path(controller_config).read_text())
        surfaces = {s["name"]: s for s in doc.get("surfaces", []) or []}
        contact = doc["controller"]["contact"]
        m = M.surface_metrics(log, surfaces, contact["surface"], contact["x_target"])
        m["epsilon"] = float(contact["epsilon"])
        if plots:
            out.append(P.plot_surface(log, m, out_dir / "surface.png"))
            if plant_config is not None:
                plant_doc = yaml.safe_load(Path(plant_config).read_text())
                obstacles = plant_doc.get("surfaces") or [surfaces[m["surface"]]]
                from softarm.task_command_t import task_command_t as T

                task = next(t for _, t in log.tasks if t.mode == T.MODE_IMPEDANCE)
                x0 = task.x_approach if (any(task.x_approach) or any(task.x_target)) else contact["x0"]
                model = softarm.Model.from_config(str(plant_config))
                out.append(P.plot_shape(log, m, model, obstacles, out_dir / "shape.png", x_approach=x0))
    elif experiment == "identification":
        m = M.identification_metrics(log)
        if plots:
            out.append(P.plot_identification(log, out_dir / "identification.png"))
    else:
        raise ValueError(f"unknown experiment {experiment!r}")
    m["log"] = str(log_path)
    m["ground_truth"] = log.ground_truth  # False: a real arm, the metrics are of the daemon's estimate
    m["channels"] = log.counts
    m["missing_plant_states"] = log.missing_plant_states
    m["tasks_not_in_log"] = tasks_not_logged
    target = out_dir / "metrics.json"
    if target.is_file():
        # Re-evaluating a harness run keeps what only the run knew (network, wall time).
        try:
            m = {**json.loads(target.read_text()), **m}
        except ValueError:
            pass
    write_json(target, m)
    return Analysis(log, experiment, m, out)
