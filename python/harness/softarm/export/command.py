"""`softarm export LOG --format mcap|csv|parquet --out PATH`.

mcap: PATH is the .mcap file; csv / parquet: PATH is a directory (made if
missing) that gets one file per channel. Everything that can be checked is
checked before the log is read: the log is a readable file, PATH can be
written. Events of no known type are skipped and reported by channel. A torn
log: what was readable is exported, then one line names the byte where it tore
and the command exits 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Optional

from softarm.commandline.errors import UsageError
from softarm.commandline.output import check_writable

__all__ = ["FORMATS", "add_arguments", "export", "run_from_args"]

FORMATS = ("mcap", "csv", "parquet")
PROG = "softarm export"


class ExportError(UsageError):
    """A problem with the command's input: one line, exit 2."""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", metavar="LOG", help="an .lcmlog (the harness's bus log, a plant log, lcm-logger's)")
    p.add_argument("--format", required=True, choices=FORMATS,
                   help="mcap: one file (JSON + JSON Schema, for Foxglove/PlotJuggler); csv, parquet: "
                        "a directory with one table per channel")
    p.add_argument("--out", required=True, metavar="PATH", help="the .mcap file, or the tables' directory")


def check_out(out: Path, fmt: str) -> None:
    """Raises UsageError naming --out unless `out` can take this format's output (nothing
    is created): mcap writes one file into an existing directory; csv / parquet fill a
    directory, made with its parents."""
    if fmt == "mcap" and out.is_dir():
        raise UsageError(f"--out {out}: is a directory (--format mcap writes one file)")
    check_writable(out, "--out", directory=fmt != "mcap")


def check_log(log: Path) -> None:
    if not log.is_file():
        raise ExportError(f"{log}: no such log file")
    if not os.access(log, os.R_OK):
        raise ExportError(f"{log}: is not readable")


def export(log: Path, fmt: str, out: Path, say=print) -> Optional[str]:
    """Exports `log`; returns None, or the line saying where the log tore."""
    from softarm.export.reader import LogReader

    check_log(log)
    if out.exists() and out.resolve() == log.resolve():
        raise ExportError(f"--out {out}: is the log itself")
    check_out(out, fmt)
    reader = LogReader(str(log))
    if fmt == "mcap":
        from softarm.export.mcap_writer import McapExport

        with open(out, "wb") as stream:
            sink = McapExport(stream)
            for event in reader.events():
                sink.add(event)
            sink.finish()
        counts = sink.counts
        files = [out]
    else:
        from softarm.export.tables import TableExport

        out.mkdir(parents=True, exist_ok=True)
        sink = TableExport(out, fmt)
        for event in reader.events():
            sink.add(event)
        files = sink.finish()
        counts = {channel: table.rows for (channel, _), table in sink.tables.items()}
    exported = sum(counts.values())
    say(f"{PROG}: {exported} messages of {len(counts)} channels from {log} -> "
        + (str(out) if fmt == "mcap" else f"{out}/ ({len(files)} {fmt} files)"))
    for channel in sorted(counts):
        say(f"  {channel}: {counts[channel]}")
    for (channel, why), n in sorted(reader.skipped.items()):
        say(f"  skipped {channel}: {n} events, {why}")
    if reader.torn_at is not None:
        return (f"{PROG}: {log}: torn at byte {reader.torn_at} of {reader.size}; the "
                f"{reader.events_read} events before it were exported")
    return None


def run_from_args(args: argparse.Namespace) -> int:
    try:
        torn = export(Path(args.log), args.format, Path(args.out))
    except ModuleNotFoundError as e:  # the export extra: pip install 'softarm[export]'
        print(f"{PROG}: --format {args.format} needs the Python package {e.name} "
              "(pip install 'softarm[export]')", file=sys.stderr)
        return 2
    except UsageError as e:  # ExportError is one
        print(f"{PROG}: {e}", file=sys.stderr)
        return 2
    except OSError as e:  # a write failing midway (disk full ...)
        print(f"{PROG}: {e.filename or args.out}: {e.strerror or e}", file=sys.stderr)
        return 2
    if torn:
        print(torn, file=sys.stderr)
        return 2
    return 0
