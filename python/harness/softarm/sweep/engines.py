"""One run of a study, on whichever process executes it (a Dask worker, or the
sweep itself with --serial): the point's overrides applied to the scenario run,
the closed loop run by the study's engine, the row of the results table built.

in_process: softarm.closed_loop (the daemon's Controller and the plant's engine
in this process, no LCM). lockstep: the real processes through softarm.harness
(plant, daemon and recorder over LCM in a network namespace of the run's own, the
run's files in its directory) — slower, the reference to cross-check a study
with. A run that raises is a row with its error text: never a lost study.
"""

from __future__ import annotations

import os
import socket
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Optional

from softarm import interrupt
from softarm.scenario import Scenario, override_run
from softarm.sweep.sampling import Point

__all__ = ["RunTask", "execute", "in_process_available", "row_head"]


@dataclass
class RunTask:
    scenario: Scenario          # the study's base scenario (acceptance replaced if the study says so)
    point: Point
    engine: str
    metrics: List[str]
    directory: Optional[Path]   # lockstep: where the run's files go
    keep_logs: bool = False     # lockstep: keep a finished run's .lcmlog files (~1 MB per simulated s)


def in_process_available() -> bool:
    import softarm

    return callable(getattr(softarm, "closed_loop", None))


def execute(task: RunTask) -> Dict[str, Any]:
    """The run's row (the columns of softarm.sweep.results): never raises for the run's own
    failure (only for Ctrl-C)."""
    started = time.monotonic()
    row = row_head(task.point)
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    try:
        scenario = override_run(task.scenario, task.point.run, task.point.overrides)
        row["seed"] = scenario.runs[0].seed
        outcome = _ENGINES[task.engine](scenario, task)
    except KeyboardInterrupt:
        raise
    except BaseException as e:  # noqa: BLE001 - the study goes on; the row says what happened
        if interrupt.interrupted():  # --serial: the harness turned Ctrl-C into its own error
            raise KeyboardInterrupt("interrupted") from e
        row.update({"passed": False, "wall_seconds": time.monotonic() - started, "sim_seconds": None,
                    "error": _error_text(e)})
        return row
    metrics, checks, sim_seconds = outcome
    for m in task.metrics:
        row[f"metric:{m}"] = _plain(metrics.get(m))
    for c in checks:
        row[f"check:{c['check']}"] = bool(c["passed"])
    row.update({"passed": all(c["passed"] for c in checks), "wall_seconds": time.monotonic() - started,
                "sim_seconds": sim_seconds, "error": None})
    return row


def row_head(point: Point) -> Dict[str, Any]:
    """The columns a row has before its run: index, parameters, factors, seed."""
    row: Dict[str, Any] = {"run": point.index, "scenario_run": point.run, "seed": point.seed}
    row.update({f"param:{k}": v for k, v in point.parameters.items()})
    row.update({f"scale:{k}": v for k, v in point.scales.items()})
    return row


def _lockstep(scenario: Scenario, task: RunTask):
    from softarm.harness import Harness

    # Quiet: a run's phases are in its directory and its failure in the row's error.
    harness = Harness(progress=lambda _line: None, network_mode="auto", plots=False)
    directory = task.directory / f"{task.point.index:05d}"
    result = harness.run(scenario, directory=directory)
    run = result.runs[task.point.run]
    if not task.keep_logs:  # evaluated: the configs and metrics.json stay; a failed run keeps its logs
        for log in directory.glob("*/*.lcmlog"):
            log.unlink()
    return run.metrics, result.checks, run.sim_seconds


def _in_process(_scenario: Scenario, task: RunTask):
    import softarm

    # The base scenario and the point's overrides, as closed_loop takes them (it reduces
    # the scenario to the run itself, with the same override_run).
    result = softarm.closed_loop(task.scenario, run=task.point.run, overrides=task.point.overrides)
    return result.metrics, list(result.checks), float(result.sim_seconds)


_ENGINES = {"lockstep": _lockstep, "in_process": _in_process}


def _plain(v: Any) -> Any:
    """numpy scalars and arrays as Python numbers and lists (one Parquet type per column)."""
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, tuple):
        return list(v)
    if isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    if isinstance(v, list):
        return [float(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v]
    return v


def _error_text(e: BaseException) -> str:
    """The exception and where it was raised (the last frame), one paragraph."""
    text = f"{type(e).__name__}: {e}".strip()
    frames = traceback.extract_tb(e.__traceback__)
    if frames:
        last = frames[-1]
        text += f" (at {Path(last.filename).name}:{last.lineno})"
    return text
