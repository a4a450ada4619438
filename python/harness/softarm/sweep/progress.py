"""The study's progress on stderr: runs done of the total, failed ones, the rate
and the ETA. On a terminal one line redrawn in place; otherwise (a log, a pipe)
one line per finished run, so a reader counts runs rather than waits."""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO

__all__ = ["Progress", "format_duration"]


def format_duration(seconds: Optional[float]) -> str:
    if seconds is None:
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    WIDTH = 24

    def __init__(self, total: int, stream: TextIO = sys.stderr, label: str = "sweep"):
        self.total, self.stream, self.label = total, stream, label
        self.done = self.failed = 0
        self.started = time.monotonic()
        self.tty = hasattr(stream, "isatty") and stream.isatty()

    def line(self) -> str:
        elapsed = time.monotonic() - self.started
        rate = self.done / elapsed if elapsed > 0 and self.done else None
        eta = (self.total - self.done) / rate if rate else None
        filled = int(self.WIDTH * self.done / self.total) if self.total else self.WIDTH
        bar = "#" * filled + "-" * (self.WIDTH - filled)
        failed = f", {self.failed} failed" if self.failed else ""
        speed = f"{rate:.2f} runs/s" if rate else "- runs/s"
        return (f"{self.label} [{bar}] {self.done}/{self.total} runs{failed}, {speed}, "
                f"elapsed {format_duration(elapsed)}, ETA {format_duration(eta)}")

    def update(self, failed: bool = False) -> None:
        self.done += 1
        self.failed += int(failed)
        self.show()

    def show(self) -> None:
        if self.tty:
            self.stream.write("\r" + self.line() + "\x1b[K")
        else:
            self.stream.write(self.line() + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
