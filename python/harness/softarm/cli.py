"""The `softarm` command line."""

from __future__ import annotations

import argparse
import sys

from softarm.bench import report as bench_report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="softarm", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    demo = sub.add_parser("demo", help="simulate the nominal arm (open loop for now) and print the response")
    demo.add_argument("--config", default=None, help="robot config (default: config/robot.yaml)")
    demo.add_argument("--duration", type=float, default=3.0, help="simulated seconds")
    bench = sub.add_parser("bench", help="benchmark the model terms against the numpy reference, "
                                         "write docs/BENCHMARKS.md and print the table")
    bench_report.add_arguments(bench)
    bench.add_argument("--daemon", action="store_true",
                       help="instead, the daemon section (softarm.bench.daemon): 60 s (--quick: 10 s) at "
                            "1 kHz in wall mode against the plant")
    bench.add_argument("--duration", type=float, default=None, help="--daemon: seconds of the run")
    args = parser.parse_args(argv)
    if args.command == "demo":
        from softarm.demo import run_open_loop_demo

        return run_open_loop_demo(config=args.config, duration=args.duration)
    if args.command == "bench":
        if args.daemon:
            from softarm.bench import daemon as bench_daemon

            return bench_daemon.run_from_args(args)
        return bench_report.run_from_args(args)
    return 2


if __name__ == "__main__":
    sys.exit(main())
