"""One table per LCM channel, one row per message, the columns of flatten.py:
CSV through pandas, Parquet through pyarrow.

A table's first columns are ``log_timestamp`` (when the logger wrote the event
[µs]) and ``event`` (its number in the log); then the message's columns in
field order, the union over its messages (a column a message lacks — fewer
transitions, another counter — is empty there). Column types follow the LCM
types (int8_t -> int8 … double -> float64, boolean -> bool, string and JSON ->
string), nullable where a message lacks the column. A CSV keeps NaN as an
empty cell, Parquet as NaN. Files are named after the channel
(``SOFTARM_STATUS.csv``); a channel that carried more than one type gets one
file per type (``SOFTARM_X.controller_status_t.csv``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Dict, List, Tuple

from softarm.export.flatten import flatten
from softarm.export.reader import Event

__all__ = ["TableExport"]

ARROW = {"int8_t": "int8", "int16_t": "int16", "int32_t": "int32", "int64_t": "int64", "byte": "uint8",
         "float": "float32", "double": "float64", "boolean": "bool_", "string": "string", "json": "string"}
PANDAS = {"int8_t": "Int8", "int16_t": "Int16", "int32_t": "Int32", "int64_t": "Int64", "byte": "UInt8",
          "float": "float32", "double": "float64", "boolean": "boolean", "string": "object", "json": "object"}


class _Table:
    def __init__(self):
        self.types: Dict[str, str] = {"log_timestamp": "int64_t", "event": "int64_t"}
        self.columns: Dict[str, List] = {"log_timestamp": [], "event": []}
        self.rows = 0

    def add(self, event: Event) -> None:
        row = [("log_timestamp", "int64_t", event.timestamp), ("event", "int64_t", event.number)]
        row += flatten(event.message)
        for name, kind, value in row:
            if name not in self.columns:
                self.types[name] = kind
                self.columns[name] = [None] * self.rows
            self.columns[name].append(value)
        self.rows += 1
        if len(row) != len(self.columns):  # this message lacks some columns: empty there
            for values in self.columns.values():
                if len(values) < self.rows:
                    values.append(None)


class TableExport:
    def __init__(self, directory: Path, fmt: str):
        self.directory = Path(directory)
        self.format = fmt  # "csv" | "parquet"
        self.tables: Dict[Tuple[str, type], _Table] = {}

    def add(self, event: Event) -> None:
        self.tables.setdefault((event.channel, type(event.message)), _Table()).add(event)

    def finish(self) -> List[Path]:
        """Writes the tables; returns the files."""
        types_of: Dict[str, int] = {}
        for channel, _ in self.tables:
            types_of[channel] = types_of.get(channel, 0) + 1
        written = []
        for (channel, cls), table in self.tables.items():
            stem = _file_name(channel) + (f".{cls.__name__}" if types_of[channel] > 1 else "")
            path = self.directory / f"{stem}.{self.format}"
            (self._parquet if self.format == "parquet" else self._csv)(table, path)
            written.append(path)
        return written

    @staticmethod
    def _csv(table: _Table, path: Path) -> None:
        import numpy as np
        import pandas as pd

        data = {}
        for name, values in table.columns.items():
            dtype = PANDAS[table.types[name]]
            if dtype.startswith("float"):
                data[name] = np.array([np.nan if v is None else v for v in values], dtype=dtype)
            else:
                data[name] = pd.array(values, dtype=dtype)
        # repr-exact floats: pandas writes the shortest text that reads back as the same double
        pd.DataFrame(data).to_csv(path, index=False)

    @staticmethod
    def _parquet(table: _Table, path: Path) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = {name: pa.array(values, type=getattr(pa, ARROW[table.types[name]])())
                  for name, values in table.columns.items()}
        pq.write_table(pa.table(arrays), path)


def _file_name(channel: str) -> str:
    """The channel's name as a file name (anything but letters, digits, '.', '-', '_' as '_')."""
    return re.sub(r"[^A-Za-z0-9._-]", "_", channel) or "_"
