"""A study's runs, executed on Dask (a LocalCluster of worker processes, or an
existing cluster by its scheduler's address) or serially in this process.

Every run is one task (softarm.sweep.engines.execute) submitted at the start;
rows are collected as runs finish, in whatever order, into the results table
(written as it fills), with the progress on stderr. A run that raised is a row
with its error; a task Dask itself lost (its worker died) is one too. Ctrl-C
(KeyboardInterrupt here) cancels what is not finished, writes the finished
rows and re-raises: the command exits 130 with the table in place.
"""

from __future__ import annotations

import logging
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, TextIO

from softarm.sweep.engines import RunTask, execute, row_head
from softarm.sweep.progress import Progress
from softarm.sweep.results import ResultsTable
from softarm.sweep.sampling import Point, expand
from softarm.sweep.study import Study

__all__ = ["StudyResult", "run_study", "tasks_of"]


@dataclass
class StudyResult:
    study: Study
    directory: Path
    table: Path
    rows: List[Dict[str, Any]]
    total: int
    wall_seconds: float
    workers: int
    plots: List[Path] = field(default_factory=list)

    @property
    def failed(self) -> int:
        return sum(1 for r in self.rows if r.get("error") is not None)

    @property
    def passed(self) -> int:
        return sum(1 for r in self.rows if r.get("passed"))


def tasks_of(study: Study, directory: Path, points: Optional[List[Point]] = None,
             keep_logs: bool = False) -> List[RunTask]:
    points = expand(study) if points is None else points
    return [RunTask(study.scenario, p, study.engine, study.metrics, directory / "runs", keep_logs)
            for p in points]


def run_study(study: Study, directory: Path, workers: Optional[int] = None, scheduler: Optional[str] = None,
              serial: bool = False, progress: TextIO = sys.stderr, say=print,
              write_every: float = 2.0, keep_logs: bool = False) -> StudyResult:
    """Runs every point of the study; rows in directory/results.parquet."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    if (directory / "study.yaml").resolve() != study.path.resolve():  # --out beside the file itself
        shutil.copyfile(study.path, directory / "study.yaml")
    tasks = tasks_of(study, directory, keep_logs=keep_logs)
    table = ResultsTable(directory / "results.parquet", study.parameters(), study.scaled(), study.metrics,
                         every=write_every)
    bar = Progress(len(tasks), progress)
    started = time.monotonic()
    used = 1
    try:
        if serial:
            for t in tasks:
                row = execute(t)
                table.add(row)
                bar.update(row["error"] is not None)
        else:
            used = _on_dask(tasks, table, bar, workers, scheduler, say)
    finally:
        bar.close()
        table.close()
    return StudyResult(study, directory, table.path, table.rows, len(tasks), time.monotonic() - started, used)


def _on_dask(tasks: List[RunTask], table: ResultsTable, bar: Progress, workers: Optional[int],
             scheduler: Optional[str], say) -> int:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        # Processes, one run each at a time (a run is one busy thread); no dashboard
        # port to collide with another study's; the scheduler on loopback.
        cluster = LocalCluster(n_workers=workers or 1, threads_per_worker=1, processes=True,
                               host="127.0.0.1", scheduler_port=0, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        client = Client(scheduler, timeout=30)
    futures = []
    try:
        count = len(client.nthreads()) if scheduler else (workers or 1)
        say(f"dask: {client.scheduler.address}, {count} worker(s)")
        futures = client.map(execute, tasks, pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        for future in as_completed(futures):
            try:
                row = future.result()
            except Exception as e:  # noqa: BLE001 - Dask lost the task (a worker died): still a row
                row = _lost(by_key[future.key], e)
            table.add(row)
            bar.update(row["error"] is not None)
        return count
    finally:
        for f in futures:
            if not f.done():
                f.cancel()
        client.close()
        if cluster is not None:
            cluster.close()


def _lost(task: RunTask, e: BaseException) -> Dict[str, Any]:
    row = row_head(task.point)
    row.update({"passed": False, "wall_seconds": None, "sim_seconds": None,
                "error": f"{type(e).__name__}: {e} (dask lost the task)"})
    return row
