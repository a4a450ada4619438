"""The VTEM motion terminal's per-slot state machine (docs/VALVES.md, `festo_vtem`).

The command word a client writes holds the motion-app id / mode in bits 0-5
and the app control in bits 6-7; the status word the slot reports holds its
mode in bits 0-5 and its state in bits 6-7. States of this emulator:

    IDLE (0)      no app runs, no error; valves exhausted
    ERROR (1)     an error waits for the acknowledge (mode 62); starts refused
    STARTING (2)  the app was started; running after `start_delay`
    RUNNING (3)   (`running_state`) the app regulates the slot's setpoints

Mode `acknowledge_mode` clears an error (and ends a running app): status mode
62, IDLE. `app_id` with control `app_start_control` starts the app from IDLE
(it is ignored in ERROR and changes nothing while STARTING or RUNNING — the
bridge writes it every cycle). `end_mode` ends the app: status mode 61, IDLE.
Any other word changes nothing. Only a RUNNING slot applies its setpoints.
"""

from __future__ import annotations

from typing import Mapping, Optional

__all__ = ["IDLE", "ERROR", "STARTING", "Slot"]

IDLE, ERROR, STARTING = 0, 1, 2


class Slot:
    def __init__(self, options: Mapping, start_delay: float, start_in_error: bool):
        self.app_id = int(options["app_id"])
        self.start_control = int(options["app_start_control"])
        self.acknowledge_mode = int(options["acknowledge_mode"])
        self.end_mode = int(options["end_mode"])
        self.running_state = int(options["running_state"])
        self.start_delay = float(start_delay)
        self.mode = 0
        self.state = ERROR if start_in_error else IDLE
        self.running_at: Optional[float] = None   # monotonic time STARTING becomes RUNNING

    def command(self, word: int, now: float) -> None:
        """A command word written at monotonic time `now`."""
        self.update(now)
        mode, control = word & 0x3F, (word >> 6) & 0x3
        if mode == self.acknowledge_mode:
            self.mode, self.state, self.running_at = mode, IDLE, None
        elif mode == self.end_mode:
            if self.state != ERROR:
                self.mode, self.state, self.running_at = mode, IDLE, None
        elif mode == self.app_id and control == self.start_control:
            if self.state == IDLE:
                self.mode, self.state = mode, STARTING
                self.running_at = now + self.start_delay

    def update(self, now: float) -> None:
        if self.state == STARTING and self.running_at is not None and now >= self.running_at:
            self.state, self.running_at = self.running_state, None

    def running(self, now: float) -> bool:
        self.update(now)
        return self.state == self.running_state and self.mode == self.app_id

    def status_word(self, now: float) -> int:
        self.update(now)
        return (self.mode & 0x3F) | ((self.state & 0x3) << 6)
