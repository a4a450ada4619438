"""The generated LCM types as data: their fields, and a JSON Schema per type.

lcm-gen's Python classes describe themselves: ``__slots__`` (field names),
``__typenames__`` (LCM type of each, "softarm.x_t" for a nested struct) and
``__dimensions__`` (None for a scalar, else one entry per array dimension: an
int for a fixed length, the name of the count field for a variable one). Every
type here is read from those, so a new .lcm file needs no code: the types are
found by scanning the installed package for lcm-gen modules.
"""

from __future__ import annotations

import functools
import importlib
import pkgutil
from dataclasses import dataclass
from typing import Dict, Tuple, Union

__all__ = ["Field", "PRIMITIVES", "fields", "json_schema", "type_name", "types_by_fingerprint"]

# LCM primitive -> (JSON Schema type, bounds). Doubles may also be null: JSON has
# no NaN or infinity, and the exporter writes a non-finite value as null.
PRIMITIVES: Dict[str, dict] = {
    "int8_t": {"type": "integer", "minimum": -2 ** 7, "maximum": 2 ** 7 - 1},
    "int16_t": {"type": "integer", "minimum": -2 ** 15, "maximum": 2 ** 15 - 1},
    "int32_t": {"type": "integer", "minimum": -2 ** 31, "maximum": 2 ** 31 - 1},
    "int64_t": {"type": "integer", "minimum": -2 ** 63, "maximum": 2 ** 63 - 1},
    "byte": {"type": "integer", "minimum": 0, "maximum": 255},
    "float": {"type": ["number", "null"]},
    "double": {"type": ["number", "null"]},
    "boolean": {"type": "boolean"},
    "string": {"type": "string"},
}


@dataclass(frozen=True)
class Field:
    name: str
    typename: str                                 # LCM primitive, or "package.type_t"
    dimensions: Tuple[Union[int, str], ...] = ()  # () scalar; int fixed; str: the count field

    @property
    def primitive(self) -> bool:
        return self.typename in PRIMITIVES


@functools.lru_cache(maxsize=None)
def fields(cls: type) -> Tuple[Field, ...]:
    """The fields of a generated type, in wire order."""
    dims = getattr(cls, "__dimensions__")
    return tuple(Field(name, typename, tuple(d) if d else ())
                 for name, typename, d in zip(cls.__slots__, cls.__typenames__, dims))


def type_name(cls: type) -> str:
    """"softarm.controller_status_t": the LCM name (package from the module)."""
    package = cls.__module__.rsplit(".", 1)[0] if "." in cls.__module__ else ""
    return f"{package}.{cls.__name__}" if package else cls.__name__


def _is_lcm_type(obj) -> bool:
    return (isinstance(obj, type) and all(hasattr(obj, a) for a in
            ("__slots__", "__typenames__", "__dimensions__", "_get_packed_fingerprint", "decode")))


def types_by_fingerprint(package: str = "softarm") -> Dict[bytes, type]:
    """Every lcm-gen type installed in `package`, by its packed 8-byte fingerprint."""
    import softarm.lcmtypes  # noqa: F401 (binds nested types as the generated code expects)

    found: Dict[bytes, type] = {}
    root = importlib.import_module(package)
    for info in pkgutil.iter_modules(root.__path__):
        if info.ispkg or not info.name.endswith("_t"):
            continue
        module = importlib.import_module(f"{package}.{info.name}")
        cls = getattr(module, info.name, None)
        if _is_lcm_type(cls):
            found[cls._get_packed_fingerprint()] = cls
    return found


def nested_type(typename: str) -> type:
    """The class of a nested LCM type named \"package.type_t\"."""
    package, name = typename.rsplit(".", 1)
    return getattr(importlib.import_module(f"{package}.{name}"), name)


def _element_schema(typename: str, defs: Dict[str, dict]) -> dict:
    if typename in PRIMITIVES:
        return dict(PRIMITIVES[typename])
    if typename not in defs:
        defs[typename] = {}  # reserved first: a type may not recurse, but be safe
        defs[typename] = _object_schema(nested_type(typename), defs)
    return {"$ref": f"#/$defs/{typename}"}


def _object_schema(cls: type, defs: Dict[str, dict]) -> dict:
    properties = {}
    for f in fields(cls):
        schema = _element_schema(f.typename, defs)
        for d in reversed(f.dimensions):
            schema = {"type": "array", "items": schema}
            if isinstance(d, int):
                schema.update(minItems=d, maxItems=d)
            else:
                schema["description"] = f"{d} items"
        schema.setdefault("description", f"LCM {f.typename}")
        properties[f.name] = schema
    return {"type": "object", "title": type_name(cls), "properties": properties,
            "required": list(cls.__slots__), "additionalProperties": False}


def json_schema(cls: type) -> dict:
    """A JSON Schema (draft 2020-12) of the JSON the exporter writes for `cls`
    (mcap_writer.to_json): an object per struct, arrays as JSON arrays, nested
    types under $defs."""
    defs: Dict[str, dict] = {}
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", **_object_schema(cls, defs)}
    if defs:
        schema["$defs"] = defs
    return schema

