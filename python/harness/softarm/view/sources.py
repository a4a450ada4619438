"""Where `softarm view` reads its messages: a log file or a live LCM bus.

Both give (channel, data) pairs in the order they were heard; the scene decodes
them. The live source stops at SIGINT/SIGTERM (a flag checked between short
waits: a KeyboardInterrupt raised inside the lcm module's callback could be
lost), so the viewer can close its recording and exit 0.
"""

from __future__ import annotations

import os
import select
import signal
from collections import deque
from contextlib import contextmanager
from typing import Iterator, Tuple

from softarm.logs import _events

__all__ = ["BusSource", "log_events", "stopped_by_signal"]

Event = Tuple[str, bytes]


def log_events(path: "os.PathLike[str] | str") -> Iterator[Event]:
    """The events of an .lcmlog, in file order (a torn log: ValueError naming it)."""
    for event in _events(os.fspath(path)):
        yield event.channel, event.data


class _Stop:
    requested = False


@contextmanager
def stopped_by_signal() -> Iterator[_Stop]:
    """While inside: SIGINT and SIGTERM set .requested instead of raising."""
    stop = _Stop()

    def on_signal(_signum, _frame):
        stop.requested = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stop
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


QUEUE_CAPACITY = 100_000  # messages


class BusSource:
    """Every message on the bus at `url`, from construction (subscribed then) until stop.requested."""

    def __init__(self, url: str):
        import lcm

        self.url = url
        self._lcm = lcm.LCM(url)
        self._heard: deque = deque()
        self._sub = self._lcm.subscribe(".*", lambda channel, data: self._heard.append((channel, data)))
        # LCM keeps only 30 unhandled messages per subscription by default: on a busy
        # machine a pause of a few tens of ms in this process (a Rerun flush, a
        # scheduler slice elsewhere) would drop part of the 1 kHz bus from the recording.
        # The queue takes the pause instead; it is bounded, ~100 s of the bus.
        self._sub.set_queue_capacity(QUEUE_CAPACITY)

    def events(self, stop: _Stop, poll: float = 0.1) -> Iterator[Event]:
        fd = self._lcm.fileno()
        while not stop.requested:
            try:
                ready = select.select([fd], [], [], poll)[0]
            except InterruptedError:
                continue
            while ready and not stop.requested:
                self._lcm.handle()
                while self._heard:
                    yield self._heard.popleft()
                ready = select.select([fd], [], [], 0)[0]

    def close(self) -> None:
        self._lcm.unsubscribe(self._sub)
