"""Injectable faults of the valve-terminal emulator (docs/VALVES.md "The emulator").

Connection faults act on the Modbus side:
    drop         close every connection; for the duration, accept and close at once
    silence      take requests, never answer them
    exception    answer every request with Modbus exception `code` (default 4)
    slow         answer every request after `delay` seconds (default 0.1)
Physical faults act on the regulators:
    leak         the outlet settles `fraction` (default 0.2) below the setpoint
    burst        the outlet stays at 0
    supply_loss  every outlet limited to `supply` kPa (default 0)
leak and burst take `valve` (an index; default: every valve).

On the command line a fault is ``KIND@T[:DURATION][,key=value...]``: start T
seconds after the emulator listens, end after DURATION seconds (default: never),
e.g. ``--fault drop@2:1.5`` or ``--fault leak@3,valve=2,fraction=0.3``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Optional

__all__ = ["CONNECTION_KINDS", "KINDS", "PHYSICAL_KINDS", "Fault", "FaultError", "make_fault", "parse_fault"]

CONNECTION_KINDS = ("drop", "silence", "exception", "slow")
PHYSICAL_KINDS = ("leak", "burst", "supply_loss")
KINDS = CONNECTION_KINDS + PHYSICAL_KINDS

# The parameters of each kind and their defaults (None: every valve).
_PARAMETERS: Dict[str, Dict[str, Optional[float]]] = {
    "drop": {}, "silence": {}, "exception": {"code": 4}, "slow": {"delay": 0.1},
    "leak": {"valve": None, "fraction": 0.2}, "burst": {"valve": None},
    "supply_loss": {"supply": 0.0},
}


class FaultError(ValueError):
    """A fault is unknown or malformed; the message says which part."""


@dataclass
class Fault:
    kind: str
    duration: Optional[float] = None     # seconds; None: until cleared
    at: float = 0.0                      # CLI: seconds after listening
    params: Dict[str, Optional[float]] = field(default_factory=dict)

    def describe(self) -> str:
        extra = "".join(f", {k}={v}" for k, v in self.params.items() if v is not None)
        span = "until cleared" if self.duration is None else f"for {self.duration:g} s"
        return f"{self.kind} {span}{extra}"


def make_fault(kind: str, duration: Optional[float] = None, at: float = 0.0, **params) -> Fault:
    """A checked fault: known kind and parameters, sensible values."""
    if kind not in _PARAMETERS:
        raise FaultError(f"fault kind {kind!r} is not one of {', '.join(KINDS)}")
    known = _PARAMETERS[kind]
    for key in params:
        if key not in known:
            raise FaultError(f"fault {kind}: unknown parameter {key!r} "
                             f"(known: {', '.join(known) or 'none'})")
    values = {**known, **params}
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise FaultError(f"fault {kind}: duration must be a positive number of seconds, got {duration!r}")
    if not (math.isfinite(at) and at >= 0):
        raise FaultError(f"fault {kind}: start time must be >= 0 s, got {at!r}")
    if kind == "exception":
        code = values["code"]
        if not (float(code).is_integer() and 1 <= code <= 255):
            raise FaultError(f"fault exception: code must be an integer 1..255, got {code!r}")
        values["code"] = int(code)
    if kind == "slow" and not (math.isfinite(values["delay"]) and values["delay"] > 0):
        raise FaultError(f"fault slow: delay must be a positive number of seconds, got {values['delay']!r}")
    if kind == "leak" and not 0.0 < values["fraction"] <= 1.0:
        raise FaultError(f"fault leak: fraction must be in (0, 1], got {values['fraction']!r}")
    if kind == "supply_loss" and not (math.isfinite(values["supply"]) and values["supply"] >= 0):
        raise FaultError(f"fault supply_loss: supply must be >= 0 kPa, got {values['supply']!r}")
    if values.get("valve") is not None:
        valve = values["valve"]
        if not (float(valve).is_integer() and valve >= 0):
            raise FaultError(f"fault {kind}: valve must be a valve index >= 0, got {valve!r}")
        values["valve"] = int(valve)
    return Fault(kind, duration, at, values)


def parse_fault(text: str) -> Fault:
    """``KIND@T[:DURATION][,key=value...]`` -> Fault (FaultError naming the bad part)."""
    head, *pairs = text.split(",")
    if "@" not in head:
        raise FaultError(f"--fault {text!r}: expected KIND@T[:DURATION][,key=value...]")
    kind, when = head.split("@", 1)
    start, _, duration = when.partition(":")
    try:
        at = float(start)
        length = float(duration) if duration else None
    except ValueError:
        raise FaultError(f"--fault {text!r}: T and DURATION must be numbers of seconds") from None
    params = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise FaultError(f"--fault {text!r}: {pair!r} is not key=value")
        try:
            params[key.strip()] = float(value)
        except ValueError:
            raise FaultError(f"--fault {text!r}: {key.strip()} must be a number") from None
    return make_fault(kind.strip(), length, at, **params)
