"""The events of an .lcmlog with their LCM types, and where the file tore.

The type of an event is the generated type whose fingerprint starts its data
(schema.types_by_fingerprint); an event of no known type, or one that does not
decode as its type, is skipped and counted by channel (Skipped). A torn file (a
log cut mid-write, or garbage where an event should start) ends the events:
what was read before is kept, and LogReader.torn_at says where it stopped.
"""

from __future__ import annotations

import os
import struct
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Dict, Iterator, Optional, Tuple

from softarm.export.schema import types_by_fingerprint
from softarm.logs import log_framing

__all__ = ["Event", "LogReader"]


@dataclass(frozen=True)
class Event:
    number: int       # the event's number in the log
    timestamp: int    # when the logger wrote it [µs]
    channel: str
    message: Any      # decoded with its generated type


@dataclass
class LogReader:
    path: str
    skipped: Dict[Tuple[str, str], int] = field(default_factory=Counter)  # (channel, why) -> events
    events_read: int = 0
    torn_at: Optional[int] = None   # byte offset where reading stopped before the end of the file
    size: int = 0

    def events(self) -> Iterator[Event]:
        """The decodable events, in the log's order."""
        import lcm

        types = types_by_fingerprint()
        # Where the whole events end is found by walking the headers: LCM's
        # reader stops silently at a partial last event, and its tell() then
        # points past the bytes it skipped (a tear 1-3 bytes into an event
        # would pass for the end of the file).
        framing = log_framing(self.path)
        self.size = framing.size
        if not framing.whole:
            self.torn_at = framing.end
        log = lcm.EventLog(os.fspath(self.path), "r")
        try:
            for _ in range(framing.events):
                try:
                    event = log.read_next_event()
                except (IOError, ValueError):
                    event = None
                if event is None:  # the framing said whole: the file changed under us
                    self.torn_at = log.tell()
                    return
                self.events_read += 1
                cls = types.get(bytes(event.data[:8]))
                if cls is None:
                    self.skipped[(event.channel, f"unknown type (fingerprint {bytes(event.data[:8]).hex()})")] += 1
                    continue
                try:
                    message = cls.decode(event.data)
                except (ValueError, AssertionError, IndexError, UnicodeDecodeError, struct.error) as e:
                    self.skipped[(event.channel, f"does not decode as {cls.__name__} ({e})")] += 1
                    continue
                yield Event(event.eventnum, event.timestamp, event.channel, message)
        finally:
            log.close()

