"""softarm-mocap's loop: one SOFTARM_MOCAP frame per frame of the source (docs/MOCAP.md).

Each frame is stamped on receipt, CLOCK_REALTIME less the configured latency
(docs/TIME.md), and carries every configured body in the config's order: a
body the source did not deliver, or delivered non-finite (or with a quaternion
far from unit), is sent untracked (position 0, identity orientation). Bodies
the config does not name are not published.

Start-up: until every configured body has been seen (by name; replay: by id)
the bridge publishes what it gets and retries a failed connection; if
`startup_timeout` passes first it stops with one error naming the bodies it
never saw and those it did (exit 1). After that a lost connection is retried
with back-off doubling from reconnect.initial_delay to reconnect.max_delay,
for as long as it takes. Every report.period: one console line and a
mocap_bridge_status_t on SOFTARM_MOCAP_STATUS (frame rate, longest interval,
gaps, reconnects, each body's age). SIGINT/SIGTERM end the loop: exit 0.
"""

from __future__ import annotations

import math
import signal
import sys
import threading
import time
from typing import List, Optional

from softarm.mocap.config import BodyConfig, MocapConfig
from softarm.mocap.sources import SourceEnded, SourceFrame, SourceLost, make_source

__all__ = ["Bridge", "BridgeStats", "FrameBuilder"]

STARTUP_FAILED = 1


def _now_us() -> int:
    return time.time_ns() // 1000


class FrameBuilder:
    """SourceFrame → mocap_frame_t of the configured bodies (transforms.py for rig poses;
    a recorded frame is already in the daemon's axes and is passed on as recorded)."""

    def __init__(self, config: MocapConfig):
        from softarm.lcmtypes import mocap_body_t, mocap_frame_t

        self._frame_t, self._body_t = mocap_frame_t, mocap_body_t
        self.bodies: List[BodyConfig] = list(config.bodies)
        self.latency_us = int(round(config.latency * 1e6))

    def _body(self, body_id: int, pose) -> object:
        b = self._body_t()
        b.id = body_id
        if pose is None:
            b.position, b.orientation, b.tracked = [0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], False
        else:
            b.position = [float(v) for v in pose[0]]
            b.orientation = [float(v) for v in pose[1]]
            b.tracked = True
        return b

    def build(self, source_frame: SourceFrame):
        frame = self._frame_t()
        frame.utime = source_frame.receipt_utime - self.latency_us
        if source_frame.recorded is not None:
            recorded = {}
            for b in source_frame.recorded.bodies:  # the first occurrence of an id counts
                recorded.setdefault(b.id, b)
            poses = []
            for body in self.bodies:
                r = recorded.get(body.id)
                ok = r is not None and r.tracked and all(
                    math.isfinite(v) for v in (*r.position, *r.orientation))
                poses.append((r.position, r.orientation) if ok else None)
        else:
            poses = []
            for body in self.bodies:
                raw = source_frame.rig_bodies.get(body.name)
                poses.append(None if raw is None else body.transform.apply(*raw))
        frame.bodies = [self._body(body.id, pose) for body, pose in zip(self.bodies, poses)]
        frame.num_bodies = len(frame.bodies)
        return frame


class BridgeStats:
    """What the bridge reports: counts since start, and rate and intervals per period."""

    def __init__(self, config: MocapConfig, start_us: int):
        from softarm.lcmtypes import mocap_bridge_status_t

        self.status_t = mocap_bridge_status_t
        self.backend = config.backend
        self.bodies = list(config.bodies)
        self.gap_us = config.report_gap * 1e6
        self.connection = mocap_bridge_status_t.CONNECTION_CONNECTING
        self.frames = 0
        self.gaps = 0
        self.reconnects = 0
        self.last_error = ""
        self.last_tracked: List[Optional[int]] = [None] * len(self.bodies)
        self.untracked = [0] * len(self.bodies)
        self._last_receipt: Optional[int] = None
        self._period_start = start_us
        self._period_frames = 0
        self._max_interval_us = 0

    def on_frame(self, frame) -> None:
        t = frame.utime
        if self._last_receipt is not None:
            interval = t - self._last_receipt
            self._max_interval_us = max(self._max_interval_us, interval)
            if interval > self.gap_us:
                self.gaps += 1
        self._last_receipt = t
        self.frames += 1
        self._period_frames += 1
        for i, b in enumerate(frame.bodies):
            if b.tracked:
                self.last_tracked[i] = t
            else:
                self.untracked[i] += 1

    def ages(self, now_us: int) -> List[float]:
        return [-1.0 if t is None else max(0.0, (now_us - t) / 1e6) for t in self.last_tracked]

    def report(self, now_us: int):
        """(status message, console line) of the period ending now; starts the next period."""
        elapsed = max(now_us - self._period_start, 1) / 1e6
        s = self.status_t()
        s.utime = now_us
        s.backend = self.backend
        s.connection = self.connection
        s.frames = self.frames
        s.frame_rate = self._period_frames / elapsed
        s.max_interval = self._max_interval_us / 1e6
        s.gaps = self.gaps
        s.reconnects = self.reconnects
        s.last_error = self.last_error
        s.num_bodies = len(self.bodies)
        s.body_names = [b.name for b in self.bodies]
        s.body_ids = [b.id for b in self.bodies]
        s.body_age = self.ages(now_us)
        s.body_untracked = list(self.untracked)
        s.body_zero_offset = [0.0 if self.backend == "replay" else b.transform.zero_offset
                              for b in self.bodies]
        ages = ", ".join(f"{b.name} {'never' if a < 0 else f'{a * 1e3:.0f} ms'}"
                         for b, a in zip(self.bodies, s.body_age))
        state = {0: "connecting", 1: "running", 2: "reconnecting"}.get(s.connection, "?")
        line = (f"softarm-mocap: {state}, {s.frame_rate:.1f} Hz, longest interval "
                f"{s.max_interval * 1e3:.1f} ms, {s.frames} frames, {s.gaps} gaps, "
                f"{s.reconnects} reconnects; age: {ages}")
        self._period_start = now_us
        self._period_frames = 0
        self._max_interval_us = 0
        return s, line


class Bridge:
    def __init__(self, config: MocapConfig, lcm_url: Optional[str] = None, out=None, err=None):
        import lcm

        self.config = config
        self.lcm = lcm.LCM(lcm_url or config.lcm_url)
        self.out = out or sys.stdout
        self.err = err or sys.stderr
        self.builder = FrameBuilder(config)
        self.stop_event = threading.Event()

    def _say(self, text: str, error: bool = False) -> None:
        stream = self.err if error else self.out
        print(text, file=stream, flush=True)

    def request_stop(self, *_args) -> None:
        self.stop_event.set()

    def install_signal_handlers(self) -> None:
        signal.signal(signal.SIGTERM, self.request_stop)
        signal.signal(signal.SIGINT, self.request_stop)

    def _key(self, body: BodyConfig) -> str:
        return f"id {body.id}" if self.config.backend == "replay" else body.name

    def _startup_failure(self, source) -> int:
        c = self.config
        missing = [b for b in c.bodies if self._key(b) not in source.seen]
        seen = ", ".join(sorted(source.seen)) or "none"
        if missing:
            names = ", ".join(b.name if c.backend != "replay" else f"{b.name} (id {b.id})"
                              for b in missing)
            problem = (f"configured bodies never seen within startup_timeout "
                       f"({c.startup_timeout:g} s): {names}; bodies seen: {seen}")
        else:
            problem = "startup failed"
        if self.stats.last_error and not source.seen:
            problem += f" (no frame from {c.backend}: {self.stats.last_error})"
        self._say(f"softarm-mocap: error: {problem}", error=True)
        return STARTUP_FAILED

    def run(self) -> int:
        """Until SIGINT/SIGTERM (0), the end of a replay (0), or a failed start-up (1)."""
        c = self.config
        start = _now_us()
        self.stats = stats = BridgeStats(c, start)
        try:
            source = make_source(c)
        except SourceLost as e:
            self._say(f"softarm-mocap: error: {e}", error=True)
            return STARTUP_FAILED
        where = f" at {c.hostname}" if c.hostname else (f" of {c.replay.log}" if c.replay else "")
        self._say(f"softarm-mocap: {c.backend}{where} -> {c.mocap_channel}, "
                  f"{len(c.bodies)} bodies, status on {c.status_channel} every {c.report_period:g} s")
        started = False
        startup_deadline = time.monotonic() + c.startup_timeout
        delay = c.reconnect_initial
        lost = False
        next_report = time.monotonic() + c.report_period
        retry_at: Optional[float] = None  # after a loss: when to connect again
        source.start()
        try:
            while not self.stop_event.is_set():
                now = time.monotonic()
                if not started and now >= startup_deadline:
                    return self._startup_failure(source)
                if now >= next_report:  # also while waiting to reconnect
                    next_report = max(next_report + c.report_period, now)
                    status, line = stats.report(_now_us())
                    self.lcm.publish(c.status_channel, status.encode())
                    self._say(line)
                if retry_at is not None:
                    if now < retry_at:
                        self.stop_event.wait(min(0.1, retry_at - now))
                        continue
                    retry_at = None
                    source.start()
                try:
                    frame = source.get(0.1)
                except SourceLost as e:
                    stats.last_error = str(e)
                    stats.connection = stats.status_t.CONNECTION_RECONNECTING if started \
                        else stats.status_t.CONNECTION_CONNECTING
                    lost = True
                    self._say(f"softarm-mocap: connection lost: {e}; retrying in {delay:g} s",
                              error=True)
                    source.stop()
                    retry_at = time.monotonic() + delay
                    delay = min(2.0 * delay, c.reconnect_max)
                    continue
                except SourceEnded:
                    self._say(f"softarm-mocap: replay finished after {stats.frames} frames")
                    return 0
                if frame is not None:
                    message = self.builder.build(frame)
                    self.lcm.publish(c.mocap_channel, message.encode())
                    stats.on_frame(message)
                    if lost:
                        lost = False
                        delay = c.reconnect_initial
                        if started:
                            stats.reconnects += 1
                            self._say("softarm-mocap: reconnected")
                    stats.connection = stats.status_t.CONNECTION_RUNNING
                    if not started and all(self._key(b) in source.seen for b in c.bodies):
                        started = True
                        self._say("softarm-mocap: every configured body seen: "
                                  + ", ".join(b.name for b in c.bodies))
        finally:
            source.stop()
        self._say(f"softarm-mocap: stopped after {stats.frames} frames")
        return 0
