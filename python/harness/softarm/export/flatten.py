"""A decoded LCM message as plain data: a JSON-able dict (to_plain) and flat
named columns for a table row (flatten).

Columns, from the type's fields (schema.fields), so any type flattens:

- a scalar: its name (``utime``, ``state``); a nested struct: ``<field>_<sub>``.
- a 1-D array of numbers, booleans or strings: one column per item, labelled by
  what the item is where that is known —
  per segment (dimension ``num_segments``): ``q_1 … q_n``;
  per chamber (``num_chambers``; chambers are [a_1, b_1, a_2, b_2, …]):
  ``requested_1a, requested_1b, …``, and the ``pressures`` field as ``p_1a, p_1b, …``;
  a planar vector (fixed length 2: x, x_d, n_par, contact_force …): ``x_x, x_y``;
  ``tip[3]``: ``tip_x, tip_y, tip_theta``; ``position[3]``: ``_x, _y, _z``;
  ``orientation[4]`` (a quaternion): ``_w, _x, _y, _z``;
  anything else: ``<name>_1 … <name>_k``.
- names and values side by side (``counter_names[]`` + ``counter_values[]``):
  one column per name, ``counter_<name>``, holding the value.
- an array of a struct type that names itself (a string field ``name``:
  ``channels[]``): the fields of each item as ``channels_<name>_<sub>``
  (``channels_mocap_accepted``), the name itself left out.
- every other array (of structs without a name: ``transitions[]``,
  ``bodies[]``, a sim clock's ``tasks[]``; a 2-D array: ``sample_values[][]``):
  one column of JSON text, the list as to_plain gives it.

The count fields (``num_segments`` …) stay columns. Each column carries its
LCM type ("json" for the JSON ones), which tables.py maps to column types.
"""

from __future__ import annotations

import functools
import json
import math
from typing import Any, List, Tuple

from softarm.export.schema import Field, fields, nested_type

__all__ = ["Column", "flatten", "to_plain"]

Column = Tuple[str, str, Any]  # (name, LCM type or "json", value)

PLANAR = ("x", "y")
COMPONENTS = {  # (field name, length) -> item labels, where the field's meaning is known
    ("tip", 3): ("x", "y", "theta"),
    ("position", 3): ("x", "y", "z"),
    ("orientation", 4): ("w", "x", "y", "z"),
}
SHORT = {"pressures": "p"}  # column prefix of a field, when not its name


def to_plain(value: Any) -> Any:
    """A message (or a field's value) as JSON-able data: a struct as a dict in
    field order, arrays as lists; a non-finite float as None (JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, (list, tuple)):
        if all(type(v) is float and math.isfinite(v) or type(v) in (int, bool, str) for v in value):
            return value  # the common case, a vector of numbers: as it is
        return [to_plain(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    if hasattr(value, "__typenames__"):
        return {name: to_plain(getattr(value, name)) for name in value.__slots__}
    return value


@functools.lru_cache(maxsize=None)
def _labels(f: Field, length: int) -> Tuple[str, ...]:
    d = f.dimensions[0]
    if d == "num_chambers":
        return tuple(f"{k // 2 + 1}{'ab'[k % 2]}" for k in range(length))
    if (f.name, d) in COMPONENTS:
        return COMPONENTS[(f.name, d)]
    if d == 2 and f.typename in ("double", "float"):
        return PLANAR
    return tuple(str(k + 1) for k in range(length))  # per segment (num_segments) and anything else


@functools.lru_cache(maxsize=None)
def _paired(cls: type) -> frozenset:
    """The <p> of each <p>_names (strings) + <p>_values pair of the same dimension."""
    by_name = {f.name: f for f in fields(cls)}
    return frozenset(f.name[:-len("_names")] for f in by_name.values()
                     if f.name.endswith("_names") and f.typename == "string" and len(f.dimensions) == 1
                     and by_name.get(f.name[:-len("_names")] + "_values", f).dimensions == f.dimensions
                     and f.name[:-len("_names")] + "_values" in by_name)


@functools.lru_cache(maxsize=None)
def _named(typename: str) -> bool:
    """Whether structs of this type name themselves (a string field `name`): an
    array of them becomes columns by name. Decided by the type, not the message,
    so that every row of a table has the same columns."""
    return any(f.name == "name" and f.typename == "string" and not f.dimensions
               for f in fields(nested_type(typename)))


def flatten(message: Any, prefix: str = "") -> List[Column]:
    """The message as (column, type, value) triples, in field order."""
    out: List[Column] = []
    paired = _paired(type(message))
    for f in fields(type(message)):
        value = getattr(message, f.name)
        name = prefix + f.name
        if f.name.endswith("_names") and f.name[:-len("_names")] in paired:
            continue  # they name the _values columns
        if f.name.endswith("_values") and f.name[:-len("_values")] in paired:
            names = getattr(message, f.name[:-len("_values")] + "_names")
            values_type = f.typename if f.primitive else "json"
            out.extend((f"{prefix}{f.name[:-len('_values')]}_{n}", values_type,
                        v if f.primitive else json.dumps(to_plain(v))) for n, v in zip(names, value))
            continue
        if not f.dimensions:
            if f.primitive:
                out.append((name, f.typename, value))
            else:
                out.extend(flatten(value, name + "_"))
            continue
        if len(f.dimensions) == 1 and f.primitive:
            stem = prefix + SHORT.get(f.name, f.name)
            out.extend((f"{stem}_{label}", f.typename, v) for label, v in zip(_labels(f, len(value)), value))
            continue
        if len(f.dimensions) == 1 and not f.primitive and _named(f.typename):
            seen: dict = {}
            for v in value:
                seen[v.name] = seen.get(v.name, 0) + 1  # a repeated name: <name>_2, <name>_3 ...
                item = f"{name}_{v.name}_" if seen[v.name] == 1 else f"{name}_{v.name}_{seen[v.name]}_"
                out.extend(c for c in flatten(v, item) if c[0] != item + "name")
            continue
        out.append((name, "json", json.dumps(to_plain(value))))
    return out

