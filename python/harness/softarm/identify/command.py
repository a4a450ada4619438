"""`softarm identify`: the command line of the identification.

    softarm identify LOG [--config ROBOT.yaml] [--out ROBOT_OUT.yaml]
    softarm identify --excite PULSES.csv [--config ROBOT.yaml | --segments N] [--duration S] ...

The first fits a record. Exit codes (docs/IDENTIFICATION.md):
  0  fitted: converged, residuals at the mocap noise; --out written
  2  the record cannot give a fit (a torn or truncated log, no excitation,
     the wrong arm, contact, ...) or a usage error; nothing written
  3  the fit does not explain the record (residuals far above the mocap
     noise, converged or not); --out written only with --force
  4  the fit did not converge within its budget of simulations (or stalled); --out
     written only with --force, and then marked `converged: false`
The second writes the pulse-train schedule to record one (`softarm-plant --clock offline --pressures PULSES.csv --log
run.lcmlog`, or as PRESSURE tasks through the daemon).
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_arguments", "run_from_args"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", nargs="?", default=None,
                   help="LCM log of a pulse-train record (offline plant or closed-loop harness)")
    p.add_argument("--config", default=None,
                   help="robot config with the known lengths and masses (default: "
                        "config/robot.yaml of the checkout); its k, d, alpha are only compared")
    p.add_argument("--out", default=None, help="write the identified robot config here")
    p.add_argument("--body-ids", default=None,
                   help="mocap body ids of frames 0..n, comma separated, -1 = untracked "
                        "(default -1,1,...,n)")
    p.add_argument("--plane", default="xy", choices=["xy", "yz", "zx"], help="the robot plane")
    p.add_argument("--channel-prefix", default="SOFTARM_", help="LCM channel prefix of the log")
    p.add_argument("--force", action="store_true",
                   help="write --out even when the fit did not converge (exit 4; the file is "
                        "marked converged: false) or its residuals are far above the mocap "
                        "noise (exit 3)")
    p.add_argument("--max-simulations", type=int, default=None, metavar="N",
                   help="budget of the output-error fit in simulations (default 12 (3n + 4), "
                        "228 for n = 5); a fit that has not converged by then exits 4")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    g = p.add_argument_group("excitation (instead of a fit)")
    g.add_argument("--excite", metavar="CSV", default=None,
                   help="write a pulse-train pressure schedule (time, 2n chamber pressures) "
                        "and exit")
    g.add_argument("--segments", type=int, default=None, help="segment count (default: --config's)")
    g.add_argument("--duration", type=float, default=12.0, help="record length [s]")
    g.add_argument("--seed", type=int, default=1, help="of the pulse patterns")
    g.add_argument("--amplitude", type=float, default=40.0, help="largest differential pressure [kPa]")
    g.add_argument("--p-bias", type=float, default=50.0, help="[kPa]")
    g.add_argument("--p-min", type=float, default=0.0, help="[kPa]")
    g.add_argument("--p-max", type=float, default=150.0, help="[kPa]")
    g.add_argument("--sequential", action="store_true", help="one segment at a time")


def _default_config() -> str:
    from softarm.paths import repo_root

    return str(repo_root() / "config" / "robot.yaml")


def _fail(message: str, code: int = 2) -> int:
    from softarm.commandline import fail

    return fail(f"error: {message}", code, program="softarm identify")


def run_from_args(args: argparse.Namespace) -> int:
    import softarm
    from softarm.commandline import UsageError, check_writable
    from softarm.identify import (IdentificationError, format_report, identify, pulse_train,
                                  write_robot_config)

    if (args.log is None) == (args.excite is None):
        return _fail("give a LOG to identify, or --excite CSV to write a pulse train")
    if args.excite is None and args.segments is not None:
        return _fail("--segments is for --excite (a fit takes the arm from --config)")
    try:  # before the fit, which takes minutes
        check_writable(args.out)
        check_writable(args.excite, "--excite")
    except UsageError as e:
        return _fail(str(e))
    config = args.config
    if config is None and not (args.excite is not None and args.segments is not None):
        try:
            config = _default_config()
        except (FileNotFoundError, ImportError) as e:
            return _fail(f"no default robot config ({e}); give --config")
    if args.excite is not None:
        n = args.segments
        if n is None:
            try:
                n = int(softarm.load_robot_config(config)["segments"])
            except softarm.ConfigError as e:
                return _fail(f"--config: {e}")
        try:
            train = pulse_train(n, duration=args.duration, seed=args.seed, amplitude=args.amplitude,
                                p_bias=args.p_bias, p_min=args.p_min, p_max=args.p_max,
                                sequential=args.sequential)
            train.write_csv(args.excite)
        except (ValueError, OSError) as e:
            return _fail(str(e))
        print(f"wrote {args.excite}: {n} segments, {len(train.table)} rows over {args.duration:g} s "
              f"(feed it to `softarm-plant --clock offline --pressures {args.excite} --log RUN.lcmlog`,"
              " or as PRESSURE tasks)")
        return 0

    body_ids = None
    if args.body_ids is not None:
        try:
            body_ids = [int(v) for v in args.body_ids.split(",")]
        except ValueError:
            return _fail(f"--body-ids: comma-separated integers, got {args.body_ids!r}")
    if args.max_simulations is not None and args.max_simulations < 1:
        return _fail(f"--max-simulations: must be >= 1, got {args.max_simulations}")
    say = None if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    try:
        result = identify(args.log, config, body_ids=body_ids, plane=args.plane,
                          channel_prefix=args.channel_prefix, progress=say,
                          max_simulations=args.max_simulations)
    except IdentificationError as e:
        return _fail(str(e))
    print(format_report(result))
    # A record the model does not explain is that first (convergence is then
    # moot: the optimum itself is the wrong answer); else an unconverged fit.
    code, problem = 0, None
    if not result.explains_the_record:
        code, problem = 3, (f"the fit does not explain the record (residuals "
                            f"{result.fit.weighted_rms:.2f} times the mocap noise"
                            + ("" if result.converged else "; not converged either") + ")")
    elif not result.converged:
        fit = result.fit
        code, problem = 4, (
            f"the fit did not converge ({'out of budget' if fit.stop_reason == 'budget' else 'stalled'}"
            f" after {fit.search_simulations} simulations, budget {fit.budget}; a Gauss-Newton step would "
            f"still gain {fit.predicted_gain:.3g} in chi2 and move a parameter by "
            f"{fit.step_in_sd:.3g} sd): the estimates are not an answer")
    if problem is not None and not args.force:
        what = ": no robot config written (--force writes it anyway)" if args.out else ""
        return _fail(problem + what, code=code)
    if args.out:
        try:
            write_robot_config(result, args.out)
        except OSError as e:
            return _fail(f"--out: {e}")
        print(f"  wrote {args.out}" + ("" if result.converged else " (marked converged: false)"))
    if problem is not None:  # --force: written, but still not a clean result
        return _fail(problem + " (--force: written anyway)", code=code)
    return 0
