"""`softarm task ...` and `softarm status [--watch]`: a running daemon from the shell.

softarm task KIND ... checks the task with the daemon's Controller built from
--config (default: the shipped config/controller.yaml), sends it with a fresh
id and waits for SOFTARM_STATUS to confirm that id. Exit codes:

  0  taken by the daemon (one line: the task and the daemon's state)
  1  refused by the daemon (its reason): a valid task the daemon's state or
     config does not allow (in FAULT, a different curvature_limit, ...)
  2  rejected before sending (the in-process Controller's reason, one line),
     a bad argument, an unreadable --config or --file
  3  no confirmation within --timeout (the last status), or no daemon at all
  130 interrupted (Ctrl-C) while waiting

softarm status prints the daemon's state once (exit 0; 3 when no daemon
reports within --timeout); --watch refreshes it in place about twice a second
until Ctrl-C (exit 0).
"""

from __future__ import annotations

import argparse
import os
import select
import signal
import sys
import time
from pathlib import Path

from softarm.commandline import fail

__all__ = ["COMMANDS", "add_subcommands", "run"]

COMMANDS = ("task", "status")
_CLEAR = "\x1b[H\x1b[2J"


def _connection(p: argparse.ArgumentParser, timeout: float) -> None:
    from softarm.client.client import DEFAULT_LCM_URL

    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, help=f"the daemon's LCM URL (default {DEFAULT_LCM_URL})")
    p.add_argument("--timeout", type=float, default=timeout,
                   help=f"seconds to wait for the daemon (default {timeout:g})")


def add_subcommands(sub) -> None:
    common = argparse.ArgumentParser(add_help=False)
    _connection(common, 3.0)
    common.add_argument("--config", type=Path, default=None,
                        help="the controller config the daemon runs, for the in-process check "
                             "(default: config/controller.yaml of the checkout, else /etc/softarm/)")
    task = sub.add_parser("task", help="send one task to a running daemon and wait for it to be taken",
                          description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    kinds = task.add_subparsers(dest="kind", required=True)

    curvature = kinds.add_parser("curvature", parents=[common], help="CURVATURE: track a reference q̄(t)")
    which = curvature.add_mutually_exclusive_group(required=True)
    which.add_argument("--constant", type=float, nargs="+", metavar="Q",
                       help="q̄ [rad]: one value for every segment, or one per segment")
    which.add_argument("--cosine", action="store_true",
                       help="q̄_i = offset − amplitude cos(2π t / period) on every segment")
    which.add_argument("--file", type=Path, metavar="F",
                       help="sampled q̄(t): CSV rows `t, q_1..q_n` or YAML {times, values} "
                            "(softarm.client.samples), linearly interpolated")
    curvature.add_argument("--offset", type=float, default=None, help="--cosine: [rad] (default π/20)")
    curvature.add_argument("--amplitude", type=float, default=None, help="--cosine: [rad] (default π/24)")
    curvature.add_argument("--period", type=float, default=None, help="--cosine: [s] (default 3)")
    curvature.add_argument("--integral", action=argparse.BooleanOptionalAction, default=True,
                           help="the curvature integral I_q (default on)")

    impedance = kinds.add_parser("impedance", parents=[common],
                                 help="IMPEDANCE: approach x0 on a surface, follow it to xt")
    impedance.add_argument("--x0", type=float, nargs=2, metavar=("X", "Y"),
                           help="first contact point [m] (with --xt; default the config's contact.x0)")
    impedance.add_argument("--xt", type=float, nargs=2, metavar=("X", "Y"),
                           help="target on the surface [m] (default the config's contact.x_target)")
    impedance.add_argument("--surface", default="", help="a surface of the config (default contact.surface)")
    impedance.add_argument("--integral", action=argparse.BooleanOptionalAction, default=True,
                           help="the tangential integral I_c (default on)")

    pressure = kinds.add_parser("pressure", parents=[common],
                                help="PRESSURE: segment I's chambers at p_bias ± delta, the others at p_bias")
    pressure.add_argument("--segment", type=int, metavar="I", help="1..n")
    pressure.add_argument("--delta", type=float, metavar="KPA",
                          help="chamber a at p_bias + delta, chamber b at p_bias − delta [kPa]")
    pressure.add_argument("--pressures", type=float, nargs="+", metavar="P",
                          help="instead: all 2n chamber pressures [kPa]")

    for name, text in (("hold", "HOLD: keep the last safe pressures"),
                       ("idle", "IDLE: vent (p_bias on every chamber), the arm relaxed"),
                       ("reset-fault", "RESET_FAULT: leave FAULT (with fresh mocap)")):
        kinds.add_parser(name, parents=[common], help=text)

    status = sub.add_parser("status", help="a running daemon's state, estimates, counters and rates")
    _connection(status, 3.0)
    status.add_argument("--watch", action="store_true", help="refresh in place (~2 Hz) until Ctrl-C")


def _fail(code: int, message: str) -> int:
    return fail(message, code)


def run(args: argparse.Namespace) -> int:
    from softarm.client.errors import NoDaemon, TaskRefused, TaskRejected, Timeout

    try:
        if args.command == "status":
            return _status(args)
        return _task(args)
    except TaskRejected as e:
        return _fail(2, f"task rejected (not sent): {e.reason}")
    except TaskRefused as e:
        return _fail(1, f"task refused by the daemon: {e.reason}")
    except NoDaemon as e:
        return _fail(3, str(e))
    except Timeout as e:
        return _fail(3, str(e))
    except (FileNotFoundError, ValueError) as e:  # a config, a sample file, an argument
        return _fail(2, str(e))
    except KeyboardInterrupt:
        return _fail(130, "interrupted (a task already sent may still be taken: see softarm status)")


def _message(args: argparse.Namespace, builder):
    from softarm.client.errors import TaskRejected
    from softarm.client.samples import load_samples

    if args.kind == "curvature":
        if not args.cosine and any(v is not None for v in (args.offset, args.amplitude, args.period)):
            raise TaskRejected("--offset, --amplitude and --period go with --cosine")
        if args.constant is not None:
            return builder.curvature(constant=args.constant, integral=args.integral)
        if args.cosine:
            return builder.curvature(cosine={"offset": args.offset, "amplitude": args.amplitude,
                                             "period": args.period}, integral=args.integral)
        return builder.curvature(samples=load_samples(args.file, builder.n), integral=args.integral)
    if args.kind == "impedance":
        return builder.impedance(args.x0, args.xt, args.surface, args.integral)
    if args.kind == "pressure":
        if args.pressures is not None and (args.segment is not None or args.delta is not None):
            raise TaskRejected("pressure: --pressures, or --segment with --delta")
        if args.pressures is None and (args.segment is None or args.delta is None):
            raise TaskRejected("pressure: needs --segment I and --delta KPA (or --pressures)")
        return builder.pressure(args.segment, args.delta, args.pressures)
    return builder.simple(args.kind.replace("-", "_"))


def _task(args: argparse.Namespace) -> int:
    from softarm.client.client import Client
    from softarm.client.tasks import TaskBuilder
    from softarm.runconfig import describe

    builder = TaskBuilder(args.config)  # before any LCM: a bad task never waits for a daemon
    message = _message(args, builder)
    with Client(args.lcm_url, config=builder, timeout=args.timeout) as client:
        status = client.send(message)
    print(f"task {message.id} taken: {describe(message)}; the daemon is {status.state}")
    return 0


def _status(args: argparse.Namespace) -> int:
    if args.watch:
        return _watch(args)
    from softarm.client.client import Client
    from softarm.client.format import format_status

    with Client(args.lcm_url, timeout=args.timeout) as client:
        client.status()
        time.sleep(min(0.5, args.timeout))  # a few statuses more: rates need two
        print(format_status(client.latest, args.lcm_url))
        return 0


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _watch(args: argparse.Namespace) -> int:
    """Refreshes until Ctrl-C (or SIGTERM): exit 0.

    The stop signals end the pause between refreshes through signal's wakeup fd
    (the C-level handler writes to it in whatever thread the kernel picked), not
    as a KeyboardInterrupt: with the client's LCM thread running Python code,
    CPython 3.11 can lose the interrupt (that thread clears the interpreter's
    "check now" flag, which only the main thread may act on), and the watch
    slept on through Ctrl-C (test_operator_cli, three times with every core
    busy; a thread dump showed the main thread in its sleep).
    """
    from softarm.client.client import Client
    from softarm.client.errors import Timeout
    from softarm.client.format import format_status

    with Client(args.lcm_url, timeout=args.timeout) as client:
        status = client.status()  # a Ctrl-C while none has come: interrupted, 130, as for a task
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_w, False)
        previous_fd = signal.set_wakeup_fd(wake_w, warn_on_full_buffer=False)
        previous = {s: signal.signal(s, lambda *_: None) for s in _STOP_SIGNALS}  # the fd says it
        try:
            while True:
                text = format_status(status, args.lcm_url)
                age = time.monotonic() - status.received
                if age > 1.0:
                    text += f"\n\nno status for {age:.1f} s (the daemon stopped?)"
                sys.stdout.write(_CLEAR + text + "\n\n(Ctrl-C to stop)\n")
                sys.stdout.flush()
                if select.select([wake_r], [], [], 0.5)[0]:
                    sys.stdout.write("\n")
                    return 0
                try:
                    status = client.status(timeout=0.5)
                except Timeout:
                    status = client.latest
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
            signal.set_wakeup_fd(previous_fd)
            os.close(wake_r)
            os.close(wake_w)
