"""The results table of a study: results.parquet, one row per finished run.

Columns (docs/SWEEPS.md): run (the point's index), scenario_run (the
scenario's run it ran), param:<dotted path> for each
varied parameter (the value applied: a number, a vector, a string),
scale:<dotted path> for scaled ones (the factor), seed, metric:<name> for each
collected metric, check:<name> for each acceptance check of the run (true:
passed), passed (every check; false for a run that failed), wall_seconds,
sim_seconds, worker (host:pid of the process that ran it), error (null, or the run's error text).

The file is rewritten whole (to a temporary name, then renamed: a reader never
sees half a file) after the first row and then at most every `every` seconds,
and on close: Ctrl-C (or any end) keeps every row that finished.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, Dict, List

__all__ = ["FIXED_COLUMNS", "ResultsTable", "read_table"]

FIXED_COLUMNS = ("run", "scenario_run", "seed", "passed", "wall_seconds", "sim_seconds", "worker", "error")


class ResultsTable:
    def __init__(self, path: Path, parameters: List[str], scaled: List[str], metrics: List[str],
                 every: float = 2.0):
        self.path = Path(path)
        self.rows: List[Dict[str, Any]] = []
        self._leading = (["run", "scenario_run"] + [f"param:{p}" for p in parameters] + [f"scale:{p}" for p in scaled]
                         + ["seed"] + [f"metric:{m}" for m in metrics])
        self.every = every
        self._written = -1.0
        self._dirty = False

    def add(self, row: Dict[str, Any]) -> None:
        self.rows.append(row)
        self._dirty = True
        if self._written < 0 or time.monotonic() - self._written >= self.every:
            self.write()

    def columns(self) -> List[str]:
        checks = sorted({k for r in self.rows for k in r if k.startswith("check:")})
        return self._leading + checks + ["passed", "wall_seconds", "sim_seconds", "worker", "error"]

    def frame(self):
        import pandas as pd

        rows = sorted(self.rows, key=lambda r: r["run"])
        columns = self.columns()
        frame = pd.DataFrame([{c: r.get(c) for c in columns} for r in rows], columns=columns)
        return frame

    def write(self) -> Path:
        frame = self.frame()
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        frame.to_parquet(tmp, index=False)
        os.replace(tmp, self.path)
        self._written = time.monotonic()
        self._dirty = False
        return self.path

    def close(self) -> Path:
        return self.write()


def read_table(path: "os.PathLike[str] | str"):
    """results.parquet as a pandas DataFrame."""
    import pandas as pd

    return pd.read_parquet(path)
