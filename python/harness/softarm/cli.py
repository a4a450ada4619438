"""The `softarm` command line."""

from __future__ import annotations

import argparse
import sys

from softarm import harness_cli
from softarm.bench import report as bench_report
from softarm.client import cli as client_cli
from softarm.identify import command as identify_command


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="softarm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    harness_cli.add_subcommands(sub)  # demo, run, plot, spy
    client_cli.add_subcommands(sub)  # task, status
    bench = sub.add_parser("bench", help="benchmark the model terms against the numpy reference, "
                                         "write docs/BENCHMARKS.md and print the table")
    bench_report.add_arguments(bench)
    bench.add_argument("--daemon", action="store_true",
                       help="instead, the daemon section (softarm.bench.daemon): 60 s (--quick: 10 s) at "
                            "1 kHz in wall mode against the plant")
    bench.add_argument("--duration", type=float, default=None, help="--daemon: seconds of the run")
    identify = sub.add_parser("identify", help="identify k, d, alpha per segment from a pulse-train "
                                               "log and write a robot config (or --excite: write one)")
    identify_command.add_arguments(identify)
    args = parser.parse_args(argv)
    if args.command in harness_cli.COMMANDS:
        return harness_cli.run(args)
    if args.command in client_cli.COMMANDS:
        return client_cli.run(args)
    if args.command == "identify":
        return identify_command.run_from_args(args)
    if args.command == "bench":
        if args.daemon:
            from softarm.bench import daemon as bench_daemon

            return bench_daemon.run_from_args(args)
        status = bench_report.run_from_args(args)
        if status == 0 and args.filter is None:
            from softarm.bench import core_sections

            status = core_sections.run_from_args(args)  # control tick and plant sections
        return status
    return 2


if __name__ == "__main__":
    sys.exit(main())
