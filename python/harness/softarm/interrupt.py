"""Ctrl-C and SIGTERM for the harness's programs: always "interrupted", exit 130.

A KeyboardInterrupt can be lost: raised inside a callback that C code calls
(the lcm module's handler), or while a child, stopped by the same signal,
ends "normally" and the run looks complete. So the signal is also remembered:
`check()` raises again at the harness's phase boundaries (after the plant
ends, before the evaluation), and an interrupted run is never evaluated.
"""

from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Iterator

__all__ = ["check", "handling", "interrupted"]

_interrupted = False


def _on_signal(signum, _frame):
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt(signal.Signals(signum).name)


def interrupted() -> bool:
    return _interrupted


def check() -> None:
    """KeyboardInterrupt if SIGINT or SIGTERM arrived since handling() began."""
    if _interrupted:
        raise KeyboardInterrupt("interrupted")


@contextmanager
def handling() -> Iterator[None]:
    """SIGINT and SIGTERM raise KeyboardInterrupt and are remembered (check())."""
    global _interrupted
    _interrupted = False
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
