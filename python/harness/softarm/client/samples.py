"""The sampled curvature reference of `softarm task curvature --file F`.

Two formats, chosen by the file's extension:

- CSV (.csv, .txt): one sample per row, `time, q_1, ..., q_n` (seconds from the
  task's acceptance, curvatures in rad), or `time, q` for the same q on every
  segment. A first row that is not numbers is a header and skipped; `#` starts
  a comment line.
- YAML (.yaml, .yml): a map with `times: [t_0, t_1, ...]` and `values:`, one
  entry per time, each a list of n curvatures or one number for every segment.

Times must be strictly increasing (the daemon's reference refuses others).
Between samples the daemon interpolates linearly; after the last it holds it.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import List, Tuple, Union

import numpy as np
import yaml

__all__ = ["SampleFileError", "load_samples"]


class SampleFileError(ValueError):
    """A sample file that cannot be read: names the file and the row or key."""


def _rows(values: List, n: int, where: str) -> np.ndarray:
    out = np.empty((len(values), n))
    for k, v in enumerate(values):
        row = np.atleast_1d(np.asarray(v, float))
        if row.size == 1:
            row = np.full(n, float(row[0]))
        if row.ndim != 1 or row.size != n:
            raise SampleFileError(f"{where} {k}: has {row.size} curvatures, the arm has {n} segments (or give one)")
        out[k] = row
    return out


def load_samples(path: Union[str, Path], n: int) -> Tuple[np.ndarray, np.ndarray]:
    """(times (k,), values (k, n)) of a sample file for an arm of n segments."""
    path = Path(path)
    if not path.is_file():
        raise SampleFileError(f"{path}: no such file")
    if path.suffix.lower() in (".yaml", ".yml"):
        try:
            doc = yaml.safe_load(path.read_text())
        except yaml.YAMLError as e:
            raise SampleFileError(f"{path}: not YAML: {e}") from None
        if not isinstance(doc, dict) or "times" not in doc or "values" not in doc:
            raise SampleFileError(f"{path}: must be a map with `times` and `values`")
        times, values = doc["times"], doc["values"]
        if not isinstance(times, list) or not isinstance(values, list) or len(times) != len(values):
            raise SampleFileError(f"{path}: times and values must be lists of the same length")
        try:
            t = np.asarray(times, float)
            return t, _rows(values, n, f"{path}: values[")
        except (TypeError, ValueError) as e:
            if isinstance(e, SampleFileError):
                raise
            raise SampleFileError(f"{path}: times and values must be numbers: {e}") from None
    times, values = [], []
    with open(path, newline="") as f:
        for number, row in enumerate(csv.reader(f), start=1):
            cells = [c.strip() for c in row if c.strip()]
            if not cells or cells[0].startswith("#"):
                continue
            try:
                numbers = [float(c) for c in cells]
            except ValueError:
                if not times:
                    continue  # a header
                raise SampleFileError(f"{path}: row {number}: not numbers: {row}") from None
            if len(numbers) < 2:
                raise SampleFileError(f"{path}: row {number}: needs a time and curvatures")
            times.append(numbers[0])
            values.append(numbers[1:])
    if not times:
        raise SampleFileError(f"{path}: no samples")
    return np.asarray(times, float), _rows(values, n, f"{path}: sample")
