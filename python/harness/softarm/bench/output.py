"""Where `softarm bench` writes its report: its own file (--out, default
runs/bench-<timestamp>/BENCHMARKS.md of the checkout), and the tracked
docs/BENCHMARKS.md only when asked (--update-docs), so a trial run never
rewrites a file under version control. Either way only the run's own sections
of the file are rewritten (softarm.bench.markdown_sections)."""

from __future__ import annotations

import argparse
from datetime import datetime, timezone
from pathlib import Path

from softarm.commandline import UsageError, check_writable

__all__ = ["add_arguments", "resolve"]

DOCS = Path("docs") / "BENCHMARKS.md"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", "--output", dest="output", type=Path, default=None,
                        help="the report file (default: runs/bench-<UTC timestamp>/BENCHMARKS.md "
                             "of the checkout); only this run's sections of it are rewritten")
    parser.add_argument("--update-docs", action="store_true",
                        help="write the sections into the checkout's docs/BENCHMARKS.md instead")


def resolve(args: argparse.Namespace) -> Path:
    """The report path of these arguments, checked writable before any measuring;
    the same path for every section of one `softarm bench` (kept on args)."""
    from softarm.paths import repo_root

    if getattr(args, "report_path", None) is not None:
        return args.report_path

    if args.update_docs and args.output is not None:
        raise UsageError("give --out PATH or --update-docs, not both")
    if args.update_docs:
        path = repo_root() / DOCS
    elif args.output is not None:
        path = Path(args.output)
    else:
        stamp = datetime.now(timezone.utc).strftime("%Y%m%d-%H%M%S")
        path = repo_root() / "runs" / f"bench-{stamp}" / "BENCHMARKS.md"
    check_writable(path, "--update-docs" if args.update_docs else "--out", create_parents=True)
    args.report_path = path
    return path
