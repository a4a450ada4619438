"""MCAP out of decoded LCM events (mcap.writer.Writer), as Foxglove and PlotJuggler read it.

Schema encoding "jsonschema" (schema.json_schema of the LCM type, named by the
LCM type), message encoding "json" (flatten.to_plain: a non-finite double is
null), one MCAP channel per LCM channel (and type) with the LCM channel's name
as its topic. A message's log_time is its own ``utime`` (µs -> ns; a type
without one, or a negative one, takes the event's timestamp), publish_time the
time the logger wrote the event; sequence is the event number.
"""

from __future__ import annotations

import json
from typing import IO, Dict, Tuple

from softarm.export.flatten import to_plain
from softarm.export.reader import Event
from softarm.export.schema import json_schema, type_name

__all__ = ["McapExport"]


class McapExport:
    def __init__(self, stream: IO[bytes]):
        from mcap.writer import Writer

        self.writer = Writer(stream)  # chunked, zstd-compressed, indexed
        self.writer.start(profile="", library="softarm export")
        self.schemas: Dict[type, int] = {}
        self.channels: Dict[Tuple[str, type], int] = {}
        self.counts: Dict[str, int] = {}

    def _channel(self, topic: str, cls: type) -> int:
        key = (topic, cls)
        if key not in self.channels:
            if cls not in self.schemas:
                self.schemas[cls] = self.writer.register_schema(
                    name=type_name(cls), encoding="jsonschema",
                    data=json.dumps(json_schema(cls)).encode())
            self.channels[key] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=self.schemas[cls],
                metadata={"lcm_type": type_name(cls)})
        return self.channels[key]

    def add(self, event: Event) -> None:
        channel = self._channel(event.channel, type(event.message))
        utime = getattr(event.message, "utime", None)
        if not isinstance(utime, int) or utime < 0:
            utime = event.timestamp
        self.writer.add_message(channel_id=channel, log_time=utime * 1000,
                                publish_time=max(event.timestamp, 0) * 1000, sequence=event.number,
                                data=json.dumps(to_plain(event.message), allow_nan=False).encode())
        self.counts[event.channel] = self.counts.get(event.channel, 0) + 1

    def finish(self) -> None:
        self.writer.finish()

