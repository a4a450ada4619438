"""Register maps of the valve-terminal profiles (docs/VALVES.md "Profiles and register maps").

A profile becomes a :class:`RegisterMap`: every protocol address the terminal
answers, each with what it holds (a valve's setpoint, its actual pressure, a
diagnostic word, a VTEM slot's command or status word, or a spare word of the
terminal's other modules). The emulator answers a request only when every
address it covers is mapped and of the right direction, as a device does
(else Modbus exception 2, illegal data address).

The keys and defaults are the bridge's (docs/VALVES.md); a profile section
from a softarm-valves config file gives the same map on both sides.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Dict, Mapping, Optional, Tuple

__all__ = ["PROFILES", "ProfileError", "RegisterMap", "Word", "build_map", "profile_keys"]

PROFILES = ("festo_cpx", "festo_vtem", "generic")

# Every key of a profile section with its default (docs/VALVES.md). Keys that only
# steer the bridge (function codes, timeouts) are accepted so one config file serves
# both sides; the emulator answers every supported function code regardless.
_DEFAULTS: Dict[str, Dict[str, object]] = {
    "festo_cpx": {"output_address": 40001, "output_offset": 2, "input_address": 45392,
                  "input_offset": 3, "write_function": 16, "read_function": 4,
                  "range": [0.0, 600.0]},
    "festo_vtem": {"output_address": 40001, "output_offset": 0, "input_address": 45392,
                   "input_offset": 0, "write_function": 16, "read_function": 4,
                   "app_id": 3, "app_start_control": 3, "acknowledge_mode": 62, "end_mode": 61,
                   "running_state": 3, "range": [0.0, 600.0], "start_timeout": 2.0,
                   "acknowledge_timeout": 1.0, "exhaust_time": 0.5},
    "generic": {"write_function": 16, "setpoint_address": None, "setpoint_stride": 1,
                "read_function": 4, "actual_address": None, "actual_stride": 1,
                "diagnostic_offset": -1, "range": None},
}

# Word kinds. OUT words are holding registers the client writes (FC6/FC16) and may
# read back (FC3); IN words are the terminal's inputs, read with FC3 or FC4.
SETPOINT, COMMAND, SPARE_OUT = "setpoint", "command", "spare_out"
ACTUAL, DIAGNOSTIC, READBACK_SETPOINT, STATUS, SPARE_IN = (
    "actual", "diagnostic", "readback_setpoint", "status", "spare_in")
_OUTPUT_KINDS = {SETPOINT, COMMAND, SPARE_OUT}


class ProfileError(ValueError):
    """A profile option is unknown, missing or out of range; the message names the key."""


def profile_keys(profile: str) -> Tuple[str, ...]:
    if profile not in _DEFAULTS:
        raise ProfileError(f"terminal.profile: {profile!r} is not one of {', '.join(PROFILES)}")
    return tuple(_DEFAULTS[profile])


@dataclass(frozen=True)
class Word:
    kind: str
    index: int = 0     # valve (setpoint, actual, diagnostic, readback) or slot (command, status)

    @property
    def writable(self) -> bool:
        return self.kind in _OUTPUT_KINDS


@dataclass
class RegisterMap:
    """The addresses one profile answers, and the parameters the emulator needs."""

    profile: str
    valves: int
    range: Tuple[float, float]
    scale: float
    offset: float
    words: Dict[int, Word] = field(default_factory=dict)
    options: Dict[str, object] = field(default_factory=dict)   # the profile section, defaults filled

    @property
    def slots(self) -> int:
        """VTEM slots (two valves each); 0 for the other profiles."""
        return (self.valves + 1) // 2 if self.profile == "festo_vtem" else 0

    def check(self, address: int, count: int, write: bool, input_only: bool) -> bool:
        """True when every word of [address, address + count) exists and fits the request."""
        for a in range(address, address + count):
            word = self.words.get(a)
            if word is None:
                return False
            if write and not word.writable:
                return False
            if input_only and word.writable:
                return False
        return True

    def address_of(self, kind: str, index: int) -> int:
        for address, word in self.words.items():
            if word.kind == kind and word.index == index:
                return address
        raise KeyError(f"no {kind} word for {index} in the {self.profile} map")

    # ---- unit conversion (docs/VALVES.md "Units and conversion") ----
    def to_word(self, kpa: float) -> int:
        return max(0, min(0xFFFF, int(round(kpa * self.scale + self.offset))))

    def to_kpa(self, word: int) -> float:
        return (word - self.offset) / self.scale


def _number(section: Mapping, key: str, where: str, integer: bool = False,
            minimum: Optional[float] = None) -> float:
    value = section[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ProfileError(f"{where}.{key}: expected a number, got {value!r}")
    if integer and (not float(value).is_integer()):
        raise ProfileError(f"{where}.{key}: expected an integer, got {value!r}")
    if not math.isfinite(value) or (minimum is not None and value < minimum):
        raise ProfileError(f"{where}.{key}: {value!r} is out of range (minimum {minimum})")
    return int(value) if integer else float(value)


def _range(section: Mapping, where: str) -> Tuple[float, float]:
    value = section["range"]
    if (not isinstance(value, (list, tuple)) or len(value) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            or not (math.isfinite(value[0]) and math.isfinite(value[1]))
            or not 0.0 <= value[0] < value[1]):
        raise ProfileError(f"{where}.range: expected [min, max] kPa with 0 <= min < max, got {value!r}")
    return float(value[0]), float(value[1])


def build_map(profile: str, valves: int, section: Optional[Mapping] = None, scale: float = 10.0,
              offset: float = 0.0) -> RegisterMap:
    """The register map of `profile` for `valves` valves; `section` overrides the defaults.

    Raises ProfileError naming the key (`terminal.<profile>.<key>`).
    """
    where = f"terminal.{profile}"
    defaults = _DEFAULTS.get(profile)
    if defaults is None:
        raise ProfileError(f"terminal.profile: {profile!r} is not one of {', '.join(PROFILES)}")
    if isinstance(valves, bool) or not isinstance(valves, int) or valves < 1:
        raise ProfileError(f"valves: expected a positive integer, got {valves!r}")
    if not (math.isfinite(scale) and scale > 0):
        raise ProfileError(f"terminal.scale: expected a positive number, got {scale!r}")
    if not math.isfinite(offset):
        raise ProfileError(f"terminal.offset: expected a number, got {offset!r}")
    section = dict(section or {})
    for key in section:
        if key not in defaults:
            raise ProfileError(f"{where}.{key}: unknown key (known: {', '.join(defaults)})")
    options = {**defaults, **section}
    for key, value in options.items():
        if value is None:
            raise ProfileError(f"{where}.{key}: missing (the {profile} profile has no default)")
    for key in ("write_function", "read_function"):
        allowed = (6, 16) if key == "write_function" else (3, 4)
        if options[key] not in allowed:
            raise ProfileError(f"{where}.{key}: {options[key]!r} is not one of {allowed}")
    m = RegisterMap(profile, valves, _range(options, where), float(scale), float(offset),
                    options=options)

    def put(address: int, word: Word, key: str) -> None:
        if not 0 <= address <= 0xFFFF:
            raise ProfileError(f"{where}.{key}: address {address} is outside 0..65535")
        if address in m.words:
            raise ProfileError(f"{where}.{key}: address {address} is already the "
                               f"{m.words[address].kind} word of {m.words[address].index}")
        m.words[address] = word

    if profile == "festo_cpx":
        out = _number(options, "output_address", where, True, 0)
        out_offset = _number(options, "output_offset", where, True, 0)
        inp = _number(options, "input_address", where, True, 0)
        in_offset = _number(options, "input_offset", where, True, 0)
        for a in range(out_offset):      # words of the modules before the first VPPM
            put(out + a, Word(SPARE_OUT, a), "output_offset")
        for k in range(valves):
            put(out + out_offset + k, Word(SETPOINT, k), "output_address")
        for a in range(in_offset):
            put(inp + a, Word(SPARE_IN, a), "input_offset")
        for k in range(valves):
            base = inp + in_offset + 3 * k
            put(base, Word(ACTUAL, k), "input_address")
            put(base + 1, Word(READBACK_SETPOINT, k), "input_address")
            put(base + 2, Word(DIAGNOSTIC, k), "input_address")
    elif profile == "festo_vtem":
        out = _number(options, "output_address", where, True, 0)
        out_offset = _number(options, "output_offset", where, True, 0)
        inp = _number(options, "input_address", where, True, 0)
        in_offset = _number(options, "input_offset", where, True, 0)
        for key in ("app_id", "acknowledge_mode", "end_mode"):
            if not 0 <= _number(options, key, where, True) <= 63:
                raise ProfileError(f"{where}.{key}: {options[key]!r} does not fit bits 0-5 (0..63)")
        for key in ("app_start_control", "running_state"):
            if not 0 <= _number(options, key, where, True) <= 3:
                raise ProfileError(f"{where}.{key}: {options[key]!r} does not fit bits 6-7 (0..3)")
        for a in range(out_offset):
            put(out + a, Word(SPARE_OUT, a), "output_offset")
        for a in range(in_offset):
            put(inp + a, Word(SPARE_IN, a), "input_offset")
        for s in range((valves + 1) // 2):
            put(out + out_offset + 3 * s, Word(COMMAND, s), "output_address")
            put(inp + in_offset + 3 * s, Word(STATUS, s), "input_address")
            for j in (0, 1):
                # An odd last valve leaves the slot's second words unused but present.
                k = 2 * s + j
                put(out + out_offset + 3 * s + 1 + j, Word(SETPOINT, k) if k < valves
                    else Word(SPARE_OUT, 1000 + k), "output_address")
                put(inp + in_offset + 3 * s + 1 + j, Word(ACTUAL, k) if k < valves
                    else Word(SPARE_IN, 1000 + k), "input_address")
    else:
        sp = _number(options, "setpoint_address", where, True, 0)
        sp_stride = _number(options, "setpoint_stride", where, True, 1)
        act = _number(options, "actual_address", where, True, 0)
        act_stride = _number(options, "actual_stride", where, True, 1)
        diag = _number(options, "diagnostic_offset", where, True, -1)
        if options["write_function"] == 16 and sp_stride != 1:
            raise ProfileError(f"{where}.setpoint_stride: FC16 writes contiguous words, needs 1")
        if diag >= act_stride or diag == 0:
            raise ProfileError(f"{where}.diagnostic_offset: {diag} must be -1 or within "
                               f"1..actual_stride-1 ({act_stride - 1})")
        for k in range(valves):
            put(sp + sp_stride * k, Word(SETPOINT, k), "setpoint_address")
        for k in range(valves):
            put(act + act_stride * k, Word(ACTUAL, k), "actual_address")
            if diag > 0:
                put(act + act_stride * k + diag, Word(DIAGNOSTIC, k), "diagnostic_offset")
            # The gaps of a strided block are the terminal's other inputs: one read covers them.
            for g in range(1, act_stride):
                if g != diag and k < valves - 1:
                    put(act + act_stride * k + g, Word(SPARE_IN, act_stride * k + g), "actual_stride")
    return m

