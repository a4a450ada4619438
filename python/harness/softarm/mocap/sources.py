"""Where softarm-mocap's frames come from: a rig through libmotioncapture, or a
recorded lcmlog (docs/MOCAP.md).

Both hand the bridge SourceFrames stamped on receipt, on CLOCK_REALTIME
(docs/TIME.md: a bridge stamps when the data reaches it), one per frame of the
source, and say when the connection is lost (SourceLost) or a replay is over
(SourceEnded).

RigSource: libmotioncapture's `connect(backend, options)` and
`waitForNextFrame()` both block (in C++, with the GIL released), for as long
as the server makes them, so they run in a reader thread of their own, one per
connection. The bridge waits on the thread's queue with a timeout: a
connection that raises, or sends nothing for `frame_timeout`, is lost; the
bridge abandons its thread (it cannot be interrupted inside the SDK; whatever it
still delivers is dropped with its queue) and connects afresh.

ReplaySource: the mocap_frame_t of a recorded lcmlog, in order, each handed
over at its recorded spacing (the frames' own capture stamps, scheduled
against the monotonic clock from the first frame, so the spacing does not
drift) and stamped with the host's clock when handed over.
"""

from __future__ import annotations

import queue
import threading
import time
from dataclasses import dataclass
from typing import Dict, List, Optional, Set, Tuple

import numpy as np

from softarm.mocap.config import MocapConfig

__all__ = ["RigSource", "ReplaySource", "SourceEnded", "SourceFrame", "SourceLost", "make_source"]

Pose = Tuple[np.ndarray, np.ndarray]  # position (3,), quaternion (4,) w, x, y, z, as the rig gives them


class SourceLost(RuntimeError):
    """The connection failed or went quiet; the message says how."""


class SourceEnded(Exception):
    """A replay reached the end of its log (and does not loop)."""


@dataclass
class SourceFrame:
    receipt_utime: int                         # CLOCK_REALTIME when it reached us [µs]
    rig_bodies: Optional[Dict[str, Pose]]      # RigSource: rig name → raw pose
    recorded: Optional[object] = None          # ReplaySource: the recorded mocap_frame_t


def _realtime_us() -> int:
    return time.time_ns() // 1000


class RigSource:
    """A lab's mocap system (or libmotioncapture's `mock`) through `motioncapture`."""

    def __init__(self, config: MocapConfig):
        self.backend = config.backend
        self.options = dict(config.options)
        self.frame_timeout = config.frame_timeout
        self.seen: Set[str] = set()
        self._queue: Optional[queue.Queue] = None
        self._abandoned: Optional[threading.Event] = None
        self._connected = False
        self._threads: List[threading.Thread] = []

    def start(self) -> None:
        """Starts a connection attempt (in its reader thread)."""
        self._queue = queue.Queue()
        self._abandoned = threading.Event()
        self._connected = False
        thread = threading.Thread(target=self._read, args=(self._queue, self._abandoned),
                                  name=f"softarm-mocap {self.backend}", daemon=True)
        thread.start()
        self._threads = [t for t in self._threads if t.is_alive()] + [thread]

    def _read(self, out: queue.Queue, abandoned: threading.Event) -> None:
        try:
            import motioncapture

            rig = motioncapture.connect(self.backend, self.options)
            out.put(("connected", None))
            while not abandoned.is_set():
                rig.waitForNextFrame()
                receipt = _realtime_us()
                bodies = {name: (np.array(body.position, dtype=float),
                                 np.array([body.rotation.w, body.rotation.x, body.rotation.y,
                                           body.rotation.z], dtype=float))
                          for name, body in rig.rigidBodies.items()}
                out.put(("frame", SourceFrame(receipt, bodies)))
        except Exception as e:  # noqa: BLE001 (anything the SDK raises is a lost connection)
            out.put(("error", f"{type(e).__name__}: {e}"))

    def get(self, timeout: float) -> Optional[SourceFrame]:
        """The next frame, or None when `timeout` passes first. Raises SourceLost when the
        connection failed, or has delivered nothing for frame_timeout once connected."""
        assert self._queue is not None, "start() first"
        deadline = time.monotonic() + timeout
        while True:
            wait = deadline - time.monotonic()
            if wait <= 0:
                return None
            try:
                kind, item = self._queue.get(timeout=min(wait, self.frame_timeout))
            except queue.Empty:
                if self._connected and time.monotonic() - self._last >= self.frame_timeout:
                    raise SourceLost(f"no frame for {self.frame_timeout:g} s") from None
                continue
            if kind == "error":
                raise SourceLost(item)
            self._last = time.monotonic()
            if kind == "connected":
                self._connected = True
                continue
            self.seen.update(item.rig_bodies)
            return item

    def stop(self) -> None:
        if self._abandoned is not None:
            self._abandoned.set()
        self._queue = None

    def join(self, timeout: float) -> bool:
        """Waits up to `timeout` for every reader thread to return (a live rig's next frame
        ends it); False if one is still blocked in the SDK. Python must then not finalise
        with it (the thread would be unwound through pybind11's GIL guard: std::terminate),
        so the caller ends the process with os._exit."""
        deadline = time.monotonic() + timeout
        for t in self._threads:
            t.join(max(0.0, deadline - time.monotonic()))
        return not any(t.is_alive() for t in self._threads)


class ReplaySource:
    """The mocap frames of a recorded lcmlog, re-stamped at their recorded spacing."""

    def __init__(self, config: MocapConfig):
        from softarm.lcmtypes import mocap_frame_t

        assert config.replay is not None
        self.backend = "replay"
        self.loop = config.replay.loop
        self.seen: Set[str] = set()
        self._frames: List[object] = []
        try:
            import lcm

            log = lcm.EventLog(str(config.replay.log), "r")
        except (IOError, OSError) as e:
            raise SourceLost(f"cannot open replay log {config.replay.log}: {e}") from None
        for event in log:
            if event.channel == config.replay.channel:
                self._frames.append(mocap_frame_t.decode(event.data))
        log.close()
        if not self._frames:
            raise SourceLost(f"replay log {config.replay.log} has no frames on {config.replay.channel}")
        stamps = np.array([f.utime for f in self._frames], dtype=np.int64)
        # Seconds after the first frame; a stamp that does not advance keeps the previous
        # one's time (the frame follows at once), so a torn clock cannot stall the replay.
        self._offsets = np.maximum.accumulate(stamps - stamps[0]) / 1e6
        steps = np.diff(self._offsets)
        self._period = float(np.median(steps[steps > 0])) if np.any(steps > 0) else 0.01
        self._stop = threading.Event()

    @property
    def frame_count(self) -> int:
        return len(self._frames)

    def start(self) -> None:
        self._next = 0
        self._t0 = time.monotonic()

    def get(self, timeout: float) -> Optional[SourceFrame]:
        if self._next == len(self._frames):
            if not self.loop:
                raise SourceEnded()
            # The next pass starts one recorded period after this one's last frame.
            self._t0 += self._offsets[-1] + self._period
            self._next = 0
        wait = self._t0 + self._offsets[self._next] - time.monotonic()
        if wait > timeout:
            self._stop.wait(timeout)
            return None
        if wait > 0 and self._stop.wait(wait):
            return None
        frame = self._frames[self._next]
        self._next += 1
        self.seen.update(f"id {b.id}" for b in frame.bodies)
        return SourceFrame(_realtime_us(), None, frame)

    def stop(self) -> None:
        self._stop.set()

    def join(self, timeout: float) -> bool:
        return True


def make_source(config: MocapConfig):
    return ReplaySource(config) if config.backend == "replay" else RigSource(config)
