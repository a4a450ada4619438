"""The `softarm` command line."""

from __future__ import annotations

import sys

from softarm import harness_cli
from softarm.bench import pinocchio_reference as bench_pinocchio
from softarm.bench import report as bench_report
from softarm.client import cli as client_cli
from softarm.commandline import ArgumentParser, add_version, guarded
from softarm.commission import command as commission_command
from softarm.emulators import command as emulate_command
from softarm.export import command as export_command
from softarm.identify import command as identify_command
from softarm.operator import estop as estop_command


def main(argv: list[str] | None = None) -> int:
    # Every subcommand: a bad input is one line and exit 2 (softarm.commandline).
    return guarded(lambda: _main(argv))


def _main(argv: list[str] | None) -> int:
    parser = ArgumentParser(prog="softarm", description=__doc__)
    add_version(parser)
    sub = parser.add_subparsers(dest="command", required=True)
    harness_cli.add_subcommands(sub)  # demo, run, plot, spy
    client_cli.add_subcommands(sub)  # task, status
    bench = sub.add_parser("bench", help="benchmark the model terms against the numpy reference, "
                                         "write the report (runs/bench-<time>/, --out, or "
                                         "--update-docs: docs/BENCHMARKS.md) and print the table")
    bench_report.add_arguments(bench)
    bench.add_argument("--daemon", action="store_true",
                       help="instead, the daemon section (softarm.bench.daemon): 60 s (--quick: 10 s) at "
                            "1 kHz in wall mode against the plant")
    bench.add_argument("--duration", type=float, default=None, help="--daemon: seconds of the run")
    bench.add_argument("--lockstep", action="store_true",
                       help="instead, the sim lockstep section (softarm.bench.lockstep): the demo's scenarios "
                            "through the harness, simulated s per wall s, against the plant offline in the same run")
    bench.add_argument("--drift-ppm", type=float, default=None,
                       help="--daemon: the plant's clock against the host's [ppm] (default +100)")
    bench.add_argument("--valves", action="store_true",
                       help="instead, the valve bridge section (softarm.bench.valves): softarm-valves "
                            "against the libmodbus bench server, latency and highest cycle rate")
    bench.add_argument("--closed-loop", action="store_true",
                       help="instead, the in-process closed loop section (softarm.bench.closed_loop): "
                            "softarm.closed_loop against the lockstep of the real processes")
    bench.add_argument("--pinocchio", action="store_true",
                       help="instead, only the Pinocchio section (softarm.bench.pinocchio_reference), "
                            "also part of the default run; skipped, saying why, without Pinocchio")
    identify = sub.add_parser("identify", help="identify k, d, alpha per segment from a pulse-train "
                                               "log and write a robot config (or --excite: write one)")
    identify_command.add_arguments(identify)
    emulate = sub.add_parser("emulate-valves", help="a Modbus TCP valve-terminal emulator on 127.0.0.1 "
                                                    "(docs/VALVES.md) until SIGINT/SIGTERM")
    emulate_command.add_arguments(emulate)
    estop = sub.add_parser("estop", help="latched emergency stop for softarm-valves (--reset releases it)")
    estop_command.add_arguments(estop)
    from softarm.mocap import zero as mocap_zero

    zero = sub.add_parser("mocap-zero", help="with the arm held straight, write the softarm-mocap "
                                             "zero offsets that make every q read 0 (docs/MOCAP.md)")
    mocap_zero.add_arguments(zero)
    commission = sub.add_parser("commission", help="pulse every chamber through the running daemon, check from "
                                                   "mocap that the configured segment moves the configured "
                                                   "way, write the commissioning record")
    commission_command.add_arguments(commission)
    from softarm.view import command as view_command

    view = sub.add_parser("view", help="the arm, surfaces, references, forces, pressures and state "
                                       "transitions in Rerun: a log replayed, or live from the bus")
    view_command.add_arguments(view)
    export = sub.add_parser("export", help="a log as MCAP (Foxglove, PlotJuggler) or CSV/Parquet tables "
                                           "per channel (README: Export)")
    export_command.add_arguments(export)
    from softarm.sweep import command as sweep_command

    sweep = sub.add_parser("sweep", help="a study (config/sweeps/NAME.yaml or a file): many closed-loop runs "
                                         "of one scenario run on Dask, a Parquet table and summary plots")
    sweep_command.add_arguments(sweep)
    args = parser.parse_args(argv)
    if args.command in harness_cli.COMMANDS:
        return harness_cli.run(args)
    if args.command in client_cli.COMMANDS:
        return client_cli.run(args)
    if args.command == "identify":
        return identify_command.run_from_args(args)
    if args.command == "emulate-valves":
        return emulate_command.run_from_args(args)
    if args.command == "estop":
        return estop_command.run_from_args(args)
    if args.command == "mocap-zero":
        return mocap_zero.run_from_args(args)
    if args.command == "view":
        return view_command.run_from_args(args)
    if args.command == "export":
        return export_command.run_from_args(args)
    if args.command == "sweep":
        return sweep_command.run_from_args(args)
    if args.command == "commission":
        return commission_command.run_from_args(args)
    if args.command == "bench":
        if args.daemon:
            from softarm.bench import daemon as bench_daemon

            return bench_daemon.run_from_args(args)
        if args.lockstep:
            from softarm.bench import lockstep as bench_lockstep

            return bench_lockstep.run_from_args(args)
        if args.pinocchio:
            return bench_pinocchio.run_from_args(args)
        if args.valves:
            from softarm.bench import valves as bench_valves

            return bench_valves.run_from_args(args)
        if args.closed_loop:
            from softarm.bench import closed_loop as bench_closed_loop

            return bench_closed_loop.run_from_args(args)
        status = bench_report.run_from_args(args)
        if status == 0 and args.filter is None:
            from softarm.bench import core_sections

            status = core_sections.run_from_args(args)  # control tick and plant sections
        if status == 0 and args.filter is None:
            status = bench_pinocchio.run_from_args(args)
        return status
    return 2


if __name__ == "__main__":
    sys.exit(main())
