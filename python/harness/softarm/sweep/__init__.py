"""Parameter studies (SPEC 14): `softarm sweep FILE.yaml` runs many closed loops of
one scenario run — a grid, a list or a seeded random sample of dotted-path
overrides, times seeds — on Dask, into a Parquet table and summary plots
(docs/SWEEPS.md).

study: the strict loader of study files. sampling: the points. engines: one
run (in_process: softarm.closed_loop; lockstep: the real processes) into its row.
execution: Dask (local cluster or --scheduler) or serial. results: the table.
plots: the summary plots. progress: the bar on stderr. command: the CLI.
"""

from softarm.sweep.execution import StudyResult, run_study
from softarm.sweep.results import read_table
from softarm.sweep.sampling import Point, count, expand
from softarm.sweep.study import Study, load_study

__all__ = ["Point", "Study", "StudyResult", "count", "expand", "load_study", "read_table", "run_study"]
