"""The harness's subcommands of `softarm`: demo, run SCENARIO, plot LOG, spy.

Exit codes: 0 success (every acceptance check passed), 1 an acceptance check
failed, 2 a bad scenario / missing binary / bad argument (one clear line),
3 a run failed (a process misbehaved: its stderr is shown), 4 refused (--hardware:
no daemon on the bus, another arm, not confirmed — nothing was sent), 130
interrupted (Ctrl-C or SIGTERM: every process was stopped first; --hardware: IDLE sent).
"""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path
from typing import List

from softarm.commandline import UsageError, check_writable, fail

__all__ = ["COMMANDS", "add_subcommands", "run"]

COMMANDS = ("demo", "run", "plot", "spy")


def add_subcommands(sub) -> None:
    demo = sub.add_parser("demo", help="the paper's two experiments closed loop (plant + daemon, sim "
                                       "clock): tables, plots and logs under runs/")
    _common(demo)
    demo.add_argument("--out", type=Path, default=None,
                      help="where runs/<timestamp>-demo/ goes (default: runs/ of the checkout)")
    demo.add_argument("--no-build", action="store_true",
                      help="do not run `cmake --build` for softarm-plant and softarm-controller first")

    run = sub.add_parser("run", help="run a scenario (config/scenarios/NAME.yaml or a file) closed loop")
    run.add_argument("scenario", help="a scenario file, or a name of config/scenarios/")
    run.add_argument("--run", action="append", dest="runs", metavar="NAME",
                     help="only this run of the scenario (repeatable)")
    _common(run)
    run.add_argument("--out", type=Path, default=None,
                     help="the run directory (default: runs/<timestamp>-<scenario>/)")
    run.add_argument("--lcm-url", default=None,
                     help="with --network host: the LCM URL (default: a random port), e.g. to watch "
                          "with `softarm spy --lcm-url URL`; with --hardware: the arm's bus")
    run.add_argument("--hardware", action="store_true",
                     help="on a real arm (SPEC 12): the scenario's tasks to the daemon on --lcm-url; starts no "
                          "plant or daemon, asks first (or --yes), records with lcm-logger, IDLE on Ctrl-C")
    run.add_argument("--yes", action="store_true", help="--hardware: do not ask for confirmation")

    plot = sub.add_parser("plot", help="metrics and plots of a log (a .lcmlog, a run directory or a "
                                       "scenario directory of the harness)")
    plot.add_argument("log", type=Path)
    plot.add_argument("--out", type=Path, default=None, help="where to write (default: beside the log)")
    plot.add_argument("--experiment", choices=("curvature", "surface", "identification"), default=None,
                      help="default: from the log's first task")
    plot.add_argument("--window", type=float, nargs=2, metavar=("START", "END"), default=None,
                      help="curvature: seconds after the task (default: scenario.yaml beside the log, "
                           "else from one period to the end)")

    spy = sub.add_parser("spy", help="lcm-spy with the softarm types (needs a display)")
    spy.add_argument("--lcm-url", default=None, help="default: udpm://239.255.76.67:7667?ttl=0")
    spy.add_argument("--print-command", action="store_true", help="print the java command and exit")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--network", choices=("auto", "private", "host"), default="auto",
                   help="auto: a private network namespace when possible, else the host (ttl=0)")
    p.add_argument("--no-plots", action="store_true", help="metrics only")


def _fail(code: int, message: str) -> int:
    return fail(message, code)


def run(args: argparse.Namespace) -> int:
    from softarm.hardware import HardwareRefused
    from softarm.harness import HarnessError
    from softarm.paths import MissingBinary
    from softarm.scenario import ScenarioError

    if args.command == "spy":
        from softarm.netns import DEFAULT_LCM_URL
        from softarm.spy import run_spy

        return run_spy(args.lcm_url or DEFAULT_LCM_URL, print_only=args.print_command)
    from softarm import interrupt

    try:
        with interrupt.handling():
            return _dispatch(args)
    except (ScenarioError, MissingBinary, FileNotFoundError, UsageError) as e:
        return _fail(2, str(e))
    except HardwareRefused as e:
        return _fail(4, f"refused: {e}")
    except HarnessError as e:
        if interrupt.interrupted():
            return _fail(130, "interrupted: every process of the run was stopped")
        return _fail(3, str(e))
    except KeyboardInterrupt:
        return _fail(130, "interrupted: every process of the run was stopped")


def _dispatch(args: argparse.Namespace) -> int:
    from softarm import interrupt

    check_writable(args.out, directory=True)  # demo, run, plot: before the runs

    if args.command == "demo":
        from softarm.demo import run_demo

        code = run_demo(args.out, build=not args.no_build, network_mode=args.network,
                        plots=not args.no_plots)
    elif args.command == "run":
        code = _run_scenario(args)
    else:
        code = _plot(args)
    interrupt.check()  # a signal lost in a callback still ends as an interruption
    return code


def _run_scenario(args: argparse.Namespace) -> int:
    from softarm.harness import Harness
    from softarm.metrics import format_checks
    from softarm.paths import scenario_path
    from softarm.scenario import load_scenario

    scenario = load_scenario(scenario_path(args.scenario))
    if args.runs:
        unknown = [r for r in args.runs if r not in [x.name for x in scenario.runs]]
        if unknown:
            return _fail(2, f"{scenario.path}: no run {unknown[0]!r} (runs: "
                            f"{', '.join(r.name for r in scenario.runs)})")
    if args.hardware:
        from softarm.hardware import run_hardware

        if not args.lcm_url:
            return _fail(2, "--hardware needs --lcm-url URL: the bus of the arm's daemon and bridges")
        result = run_hardware(scenario, args.lcm_url, yes=args.yes, directory=args.out, only=args.runs,
                              plots=not args.no_plots)
    else:
        if args.yes:
            return _fail(2, "--yes is for --hardware")
        harness = Harness(progress=print, network_mode=args.network, plots=not args.no_plots,
                          host_url=args.lcm_url)
        result = harness.run(scenario, directory=args.out, only=args.runs)
    print()
    print(result.table())
    if result.checks:
        print(format_checks(result.checks))
    print(f"files: {result.directory}/")
    return 0 if result.passed else 1


def _logs_in(path: Path) -> List[Path]:
    if path.is_file():
        return [path]
    logs = sorted(path.glob("*.lcmlog")) or sorted(path.glob("*/*.lcmlog"))
    # .plant logs are read with their bus log; tasks.lcmlog is the harness's input to the plant.
    logs = [p for p in logs if not p.name.endswith(".plant.lcmlog") and p.name != "tasks.lcmlog"]
    if not logs:
        raise FileNotFoundError(f"no .lcmlog in {path} (nor in its subdirectories)")
    return logs


def _plot(args: argparse.Namespace) -> int:
    from softarm.analysis import analyze
    from softarm.metrics import format_comparison
    from softarm.plots import plot_curvature

    if not args.log.exists():
        raise FileNotFoundError(f"{args.log}: no such file or directory")
    logs = _logs_in(args.log)
    results = {}
    for log in logs:
        # A harness run directory names the run; a bare log, its file.
        name = log.parent.name if (log.parent / "controller.yaml").is_file() else log.stem
        out = args.out / name if (args.out is not None and len(logs) > 1) else args.out
        a = analyze(log, args.experiment, tuple(args.window) if args.window else None, out_dir=out,
                    name=name)
        results[name] = a
        for p in a.plots:
            print(f"wrote {p}")
        print(f"wrote {(out or log.parent) / 'metrics.json'}")
    experiments = {a.experiment for a in results.values()}
    if len(experiments) != 1:
        for name, a in results.items():
            print(f"\n{name}:\n{format_comparison(a.experiment, {name: a.metrics})}")
        return 0
    experiment = experiments.pop()
    if experiment == "curvature" and len(results) > 1:
        target = (args.out or args.log) / "comparison.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        plot_curvature({k: (a.log, a.metrics) for k, a in results.items()}, target)
        print(f"wrote {target}")
    print()
    print(format_comparison(experiment, {k: a.metrics for k, a in results.items()}))
    return 0
