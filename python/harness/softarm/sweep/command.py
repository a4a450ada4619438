"""`softarm sweep FILE.yaml`: a study (softarm.sweep.study) run on Dask.

Exit codes: 0 the study ran (every run has its row, whatever its checks say: the
table and pass_rate.png tell), 2 a bad study file or argument (one line naming
the key), 3 every run failed (no run produced metrics: the first error is
shown), 130 interrupted (Ctrl-C or SIGTERM: the finished rows are in the table).
"""

from __future__ import annotations

import argparse
import os
from datetime import datetime
from pathlib import Path

from softarm.commandline import UsageError, check_writable, fail

__all__ = ["add_arguments", "run_from_args", "study_path"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", metavar="FILE.yaml", help="a study file, or a name of config/sweeps/")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="a local Dask cluster of N worker processes (default: the CPU count)")
    where.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                       help="an existing Dask cluster (its workers need the package installed and the "
                            "study's files at the same paths)")
    where.add_argument("--serial", action="store_true", help="no Dask: the runs one after another here")
    p.add_argument("--engine", choices=("in_process", "lockstep"), default=None,
                   help="instead of the study's engine (lockstep: the real processes, to cross-check)")
    p.add_argument("--out", type=Path, default=None,
                   help="the study's directory (default: runs/<timestamp>-sweep-<name>/)")
    p.add_argument("--no-plots", action="store_true", help="the table only")
    p.add_argument("--keep-logs", action="store_true",
                   help="lockstep: keep every run's bus and plant logs (default: only a failed run's)")


def study_path(name_or_path: str) -> Path:
    from softarm import paths

    path = Path(name_or_path)
    if path.is_file():
        return path.resolve()
    sweeps = paths.repo_root() / "config" / "sweeps"
    for candidate in (sweeps / name_or_path, sweeps / f"{name_or_path}.yaml"):
        if candidate.is_file():
            return candidate
    known = ", ".join(sorted(p.stem for p in sweeps.glob("*.yaml")))
    raise UsageError(f"no study {name_or_path!r} (a file, or one of config/sweeps/: {known})")


def run_from_args(args: argparse.Namespace) -> int:
    from softarm import interrupt
    from softarm.paths import MissingBinary
    from softarm.scenario import ScenarioError

    try:
        with interrupt.handling():
            return _run(args)
    except (ScenarioError, MissingBinary) as e:
        return fail(str(e), 2)
    except KeyboardInterrupt:
        return fail("interrupted: the finished runs' rows are in the table", 130)


def _run(args: argparse.Namespace) -> int:
    from softarm import paths
    from softarm.sweep.engines import in_process_available
    from softarm.sweep.execution import run_study
    from softarm.sweep.sampling import count
    from softarm.sweep.study import load_study

    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: must be at least 1, got {args.workers}")
    check_writable(args.out, directory=True)
    study = load_study(study_path(args.study))
    if args.engine:
        study.engine = args.engine
    if study.engine == "in_process" and not in_process_available():
        raise UsageError(f"{study.path}: engine: in_process needs softarm.closed_loop, which this build of "
                         f"softarm does not have; run the study with --engine lockstep")
    if study.engine == "lockstep":
        for name in paths.BINARIES:
            paths.binary(name)
    directory = args.out or _default_directory(study.name)
    total = count(study)
    where = ("serially" if args.serial else f"on {args.scheduler}" if args.scheduler
             else f"on a local Dask cluster of {args.workers or os.cpu_count()} worker(s)")
    print(f"study {study.name}: {total} runs of {study.scenario.name}/{','.join(study.runs)} ({study.engine}) {where}; "
          f"files: {directory}/")
    load_before = os.getloadavg()
    result = run_study(study, directory, workers=args.workers or os.cpu_count(), scheduler=args.scheduler,
                       serial=args.serial, keep_logs=args.keep_logs)
    _write_summary(result, args, load_before)
    if not args.no_plots:
        from softarm.sweep.plots import plot_study
        from softarm.sweep.results import read_table

        varied = ((["scenario_run"] if len(study.runs) > 1 else []) + study.parameters()
                  + (["seed"] if study.seeds and len(study.seeds) > 1 else []))
        result.plots = plot_study(read_table(result.table), varied, study.metrics, directory / "plots")
    ok = result.total - result.failed
    print(f"{result.total} runs in {result.wall_seconds:.1f} s ({result.total / result.wall_seconds:.2f} runs/s, "
          f"{result.workers} worker(s)): {result.passed} passed their checks, {ok - result.passed} failed them, "
          f"{result.failed} errored")
    print(f"table: {result.table}")
    for p in result.plots:
        print(f"plot: {p}")
    if result.failed == result.total:
        first = min(result.rows, key=lambda r: r["run"])
        return fail(f"every run failed; run {first['run']}: {first['error']}", 3)
    return 0


def _write_summary(result, args: argparse.Namespace, load_before) -> None:
    """summary.json: the study's throughput and what it ran on (docs/SWEEPS.md, Throughput)."""
    import json
    import platform

    summary = {
        "study": result.study.name, "study_file": str(result.study.path), "engine": result.study.engine,
        "execution": "serial" if args.serial else (args.scheduler or "local cluster"),
        "workers": result.workers, "runs": result.total, "errored": result.failed, "passed": result.passed,
        "wall_seconds": result.wall_seconds, "runs_per_second": result.total / result.wall_seconds,
        "sim_seconds": sum(r.get("sim_seconds") or 0.0 for r in result.rows),
        "load_average_before": list(load_before), "load_average_after": list(os.getloadavg()),
        "cpus": os.cpu_count(), "host": platform.node(),
    }
    (result.directory / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")


def _default_directory(name: str) -> Path:
    from softarm import paths

    root = paths.repo_root() / "runs"
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    directory = root / f"{stamp}-sweep-{name}"
    k = 1
    while directory.exists():
        k += 1
        directory = root / f"{stamp}-sweep-{name}-{k}"
    return directory
