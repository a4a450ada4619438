"""The emulated terminal itself: its words, its regulators, its VTEM slots.

No Modbus here: `read` and `write` take protocol addresses and words and
return words or a Modbus exception code, so the device's behaviour is one
object the server, the publisher and the tests share (under `lock`).

Setpoint words are the process image: a valve's accepted setpoint is its word
converted to kPa and clamped to the range (VTEM: only while its slot's app
runs, else 0 — the outlet stays exhausted). Read-back words per profile:
CPX `[actual, setpoint, diagnostic]` per valve (diagnostic bit 0: the written
word was outside the range and was clamped), VTEM `[status, actual 1,
actual 2]` per slot, generic the actual (and diagnostic) words configured.
"""

from __future__ import annotations

import threading
import time
from typing import Callable, Dict, List, Optional, Sequence, Union

from softarm.emulators import profiles as P
from softarm.emulators.regulator import Regulator
from softarm.emulators.vtem import Slot

__all__ = ["ILLEGAL_ADDRESS", "ILLEGAL_FUNCTION", "Terminal"]

ILLEGAL_FUNCTION, ILLEGAL_ADDRESS = 1, 2
DIAG_CLAMPED = 0x1


class Terminal:
    def __init__(self, regmap: P.RegisterMap, time_constant: float = 0.02, step: float = 0.001,
                 start_delay: float = 0.05, start_in_error: bool = False,
                 clock: Callable[[], float] = time.monotonic):
        self.map = regmap
        self.clock = clock
        self.lock = threading.Lock()
        self.regulator = Regulator(regmap.valves, time_constant, regmap.range, step, clock())
        self.outputs: Dict[int, int] = {a: 0 for a, w in regmap.words.items() if w.writable}
        self.clamped: List[bool] = [False] * regmap.valves
        self.slots: List[Slot] = [Slot(regmap.options, start_delay, start_in_error)
                                  for _ in range(regmap.slots)]
        self._setpoint_address = {w.index: a for a, w in regmap.words.items() if w.kind == P.SETPOINT}

    # ---- time ----
    def sync(self, now: Optional[float] = None) -> float:
        """Brings regulators and slots to `now` (monotonic); call with the lock held."""
        now = self.clock() if now is None else now
        # A slot that became RUNNING since the last sync starts regulating at that
        # instant, not at the next request.
        for t, slot in sorted(((s.running_at, s) for s in self.slots if s.running_at is not None),
                              key=lambda item: item[0]):
            if t <= now:
                self.regulator.change_at(t)
                slot.update(t)
                self._accept(t)
        self.regulator.advance(now)
        return now

    def _accept(self, now: float) -> None:
        """Setpoint words -> the regulators' setpoints (after advancing to `now`)."""
        for k in range(self.map.valves):
            word = self.outputs[self._setpoint_address[k]]
            kpa = self.map.to_kpa(word)
            clamped = self.regulator.clamp(kpa)
            self.clamped[k] = clamped != kpa
            if self.slots and not self.slots[k // 2].running(now):
                clamped = 0.0
            self.regulator.setpoints[k] = clamped

    # ---- Modbus-level access (call with the lock held) ----
    def read(self, function_code: int, address: int, count: int) -> Union[List[int], int]:
        """FC3 reads any word, FC4 input words only; FC6 reads back its written word."""
        if function_code not in (3, 4, 6):
            return ILLEGAL_FUNCTION
        if count < 1 or not self.map.check(address, count, write=False, input_only=function_code == 4):
            return ILLEGAL_ADDRESS
        now = self.sync()
        return [self._word(a, now) for a in range(address, address + count)]

    def write(self, function_code: int, address: int, values: Sequence[int]) -> Optional[int]:
        """FC6 / FC16 to output words; anything else is an illegal address, like a device."""
        if function_code not in (6, 16):
            return ILLEGAL_FUNCTION
        if not values or not self.map.check(address, len(values), write=True, input_only=False):
            return ILLEGAL_ADDRESS
        now = self.sync()
        self.regulator.change_at(now)
        for a, v in zip(range(address, address + len(values)), values):
            self.outputs[a] = int(v) & 0xFFFF
        for a in range(address, address + len(values)):     # command words after the setpoints
            word = self.map.words[a]
            if word.kind == P.COMMAND:
                self.slots[word.index].command(self.outputs[a], now)
        self._accept(now)
        return None

    def _word(self, address: int, now: float) -> int:
        word = self.map.words[address]
        if word.writable:
            return self.outputs[address]
        if word.kind == P.ACTUAL:
            return self.map.to_word(self.regulator.pressures[word.index])
        if word.kind == P.READBACK_SETPOINT:
            return self.map.to_word(self.regulator.setpoints[word.index])
        if word.kind == P.DIAGNOSTIC:
            return DIAG_CLAMPED if self.clamped[word.index] else 0
        if word.kind == P.STATUS:
            return self.slots[word.index].status_word(now)
        return 0   # spare inputs of other modules

    # ---- physical faults (call with the lock held) ----
    def set_physical(self, kind: str, params: dict, active: bool) -> None:
        self.regulator.change_at(self.sync())
        valves = range(self.map.valves) if params.get("valve") is None else [params["valve"]]
        for k in valves:
            if kind == "leak":
                self.regulator.leak[k] = params["fraction"] if active else None
            elif kind == "burst":
                self.regulator.burst[k] = active
        if kind == "supply_loss":
            self.regulator.supply = params["supply"] if active else None

    def pressures(self) -> List[float]:
        with self.lock:
            self.sync()
            return list(self.regulator.pressures)
