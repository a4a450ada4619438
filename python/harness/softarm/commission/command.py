"""`softarm commission --lcm-url URL --config FILE`: pulse every chamber, judge, write the record.

Exit codes: 0 every chamber as configured (record written, passed), 1 a chamber
failed (record written, not passed: closed loop stays refused), 2 bad arguments
or config, 3 no daemon / it stopped answering, 4 refused (the daemon is not
IDLE, or no confirmation), 130 interrupted (IDLE sent, no record written).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path
from typing import List, Tuple

import numpy as np

__all__ = ["add_arguments", "run_from_args"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--lcm-url", required=True, help="the bus of the arm's daemon and bridges")
    p.add_argument("--config", type=Path, required=True,
                   help="the daemon's controller config (the record is made for it)")
    p.add_argument("--record", type=Path, default=None,
                   help="where to write the record (default: controller.commissioning.record of the "
                        "config, else commissioning.yaml beside it)")
    p.add_argument("--step", type=float, default=10.0, help="pressure step on one chamber [kPa] (default 10)")
    p.add_argument("--hold", type=float, default=1.0, help="seconds each step is held (default 1)")
    p.add_argument("--rest", type=float, default=1.0, help="seconds at p_bias before each step (default 1)")
    p.add_argument("--min-response", type=float, default=0.02,
                   help="|Δq| a pulsed segment must show at least [rad] (default 0.02)")
    p.add_argument("--yes", action="store_true", help="do not ask before moving the arm")


def _fail(code: int, message: str) -> int:
    from softarm.commandline import fail

    return fail(message, code, program="softarm commission")


def run_from_args(args: argparse.Namespace) -> int:
    from softarm import interrupt

    try:
        with interrupt.handling():
            return _run(args)
    except KeyboardInterrupt:
        return _fail(130, "interrupted: IDLE sent, no record written")


class _Samples:
    """(monotonic receipt time, q) of every status, gathered on the client's LCM thread."""

    def __init__(self):
        self._lock = threading.Lock()
        self.items: List[Tuple[float, np.ndarray]] = []

    def __call__(self, status) -> None:
        with self._lock:
            self.items.append((status.received, np.asarray(status.q, float)))

    def between(self, start: float, end: float) -> np.ndarray:
        with self._lock:
            rows = [q for t, q in self.items if start <= t <= end]
        return np.array(rows)


def _run(args: argparse.Namespace) -> int:
    import softarm
    from softarm.client import Client, NoDaemon, TaskRefused, TaskRejected, Timeout
    from softarm.commission.procedure import judge, plan
    from softarm.commission.record import default_record_path, write_record

    for name in ("step", "hold", "rest", "min_response"):
        if getattr(args, name) <= 0:
            return _fail(2, f"--{name.replace('_', '-')} must be > 0, got {getattr(args, name):g}")
    if not args.config.is_file():
        return _fail(2, f"--config: {args.config}: no such file")
    try:
        controller = softarm.Controller(str(args.config))
    except ValueError as e:
        return _fail(2, f"{args.config}: {e}")
    record_path = args.record or default_record_path(args.config)
    samples = _Samples()
    try:
        with Client(args.lcm_url, config=args.config) as arm:
            builder = arm.builder
            pulses = plan(controller.n, builder.p_bias, args.step, list(controller.actuator_gain))
            for pulse in pulses:
                builder.pressure(pressures=pulse.pressures)  # within the config's limits (TaskRejected)
            status = arm.status()
            if status.n != controller.n:
                return _fail(4, f"the daemon on {args.lcm_url} runs a {status.n}-segment arm, {args.config} "
                                f"has {controller.n}: nothing was sent")
            if status.state != "IDLE":
                return _fail(4, f"the daemon is {status.state}, not IDLE: send `softarm task idle` first; "
                                f"nothing was sent")
            total = len(pulses) * (args.rest + args.hold) + args.rest
            print(f"softarm commission: {len(pulses)} chambers of the arm on {args.lcm_url}, one at a time: "
                  f"+{args.step:g} kPa above p_bias = {builder.p_bias:g} kPa for {args.hold:g} s after "
                  f"{args.rest:g} s at rest (about {total:.0f} s); record: {record_path}")
            if not args.yes:
                if not sys.stdin.isatty():
                    return _fail(4, "no terminal to confirm on: pass --yes; nothing was sent")
                if input("Pulse every chamber of the arm now? [y/N] ").strip().lower() not in ("y", "yes"):
                    return _fail(4, "not confirmed: nothing was sent")
            arm.add_listener(samples)
            results = []
            try:
                for pulse in pulses:
                    rest_start = time.monotonic()
                    _sleep(args.rest)
                    rest = samples.between(rest_start + args.rest / 2, time.monotonic())
                    arm.pressure(pressures=pulse.pressures)
                    step_start = time.monotonic()
                    _sleep(args.hold)
                    held = samples.between(step_start + args.hold / 2, time.monotonic())
                    arm.pressure(pressures=[builder.p_bias] * (2 * controller.n))
                    if len(rest) == 0 or len(held) == 0:
                        return _fail(3, f"no status from the daemon during chamber {pulse.segment}{pulse.chamber}")
                    r = judge(pulse, rest, held, args.min_response)
                    results.append(r)
                    shown = ", ".join(f"{v:+.3f}" for v in r.delta_q)
                    print(f"  chamber {pulse.segment}{pulse.chamber}: Δq = [{shown}] rad  "
                          f"{'ok' if r.passed else 'FAILED: ' + r.reason}")
            finally:
                try:
                    arm.idle()
                except Exception as e:  # noqa: BLE001 (the arm is left as safe as the daemon makes it)
                    print(f"softarm commission: IDLE not confirmed: {e}", file=sys.stderr)
    except TaskRejected as e:
        return _fail(2, f"a pulse is outside the config's limits: {e.reason}")
    except (NoDaemon, Timeout) as e:
        return _fail(3, str(e))
    except TaskRefused as e:
        return _fail(4, f"the daemon refused a pulse: {e.reason}")
    record = write_record(record_path, args.config, results, lcm_url=args.lcm_url, step_kpa=args.step,
                          hold_s=args.hold, min_response_rad=args.min_response)
    failed = [r for r in results if not r.passed]
    print(f"softarm commission: {len(results) - len(failed)} of {len(results)} chambers as configured; "
          f"record {'PASSED' if record.passed else 'FAILED'}: {record_path}")
    return 0 if record.passed else 1


def _sleep(seconds: float) -> None:
    from softarm import interrupt

    end = time.monotonic() + seconds
    while True:
        interrupt.check()
        left = end - time.monotonic()
        if left <= 0:
            return
        time.sleep(min(left, 0.05))
