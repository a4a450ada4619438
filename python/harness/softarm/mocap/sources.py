"""Where softarm-mocap's frames come from: a rig through libmotioncapture, or a
recorded lcmlog (docs/MOCAP.md).

Both hand the bridge SourceFrames stamped on receipt, on CLOCK_REALTIME
(docs/TIME.md: a bridge stamps when the data reaches it), one per frame of the
source, and say when the connection is lost (SourceLost) or a replay is over
(SourceEnded).

RigSource: libmotioncapture's `connect(backend, options)` and
`waitForNextFrame()` both block inside the vendor SDKs for as long as the server
makes them (connect() even holding the GIL), so each connection runs in a reader
process of its own (forked), which stamps each frame the moment
waitForNextFrame() returns and sends it through a pipe. A connection that
fails, is not made within `connect_timeout`, or sends nothing for
`frame_timeout`, is lost: the bridge kills its process and connects afresh.
The reader dies with the bridge (PR_SET_PDEATHSIG).

ReplaySource: the mocap_frame_t of a recorded lcmlog, in order, each handed
over at its recorded spacing (the frames' own capture stamps, scheduled
against the monotonic clock from the first frame, so the spacing does not
drift) and stamped with the host's clock when handed over.
"""

from __future__ import annotations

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


def _read_rig(out, backend: str, options: Dict[str, str]) -> None:
    """The reader process: connect, then one ("frame", SourceFrame) per frame, stamped
    the moment waitForNextFrame() returns; ("error", text) and exit on any failure."""
    import ctypes
    import signal

    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the bridge's handlers
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: gone with the bridge
    except (OSError, AttributeError):
        pass
    try:
        import motioncapture

        rig = motioncapture.connect(backend, options)
        out.send(("connected", None))
        while True:
            rig.waitForNextFrame()
            receipt = _realtime_us()
            # Plain floats through the pipe (pickling arrays costs more than the frame).
            bodies = [(name, *map(float, body.position), body.rotation.w, body.rotation.x,
                       body.rotation.y, body.rotation.z) for name, body in rig.rigidBodies.items()]
            out.send(("frame", (receipt, bodies)))
    except Exception as e:  # noqa: BLE001 (anything the SDK raises is a lost connection)
        try:
            out.send(("error", f"{type(e).__name__}: {e}"))
        except OSError:
            pass


class RigSource:
    """A lab's mocap system (or libmotioncapture's `mock`) through `motioncapture`."""

    def __init__(self, config: MocapConfig):
        self.backend = config.backend
        self.options = dict(config.options)
        self.frame_timeout = config.frame_timeout
        self.connect_timeout = config.connect_timeout
        self.seen: Set[str] = set()
        self._process = None
        self._pipe = None
        self._connected = False

    def start(self) -> None:
        """Starts a connection attempt (in its reader process)."""
        import multiprocessing

        context = multiprocessing.get_context("fork")
        self._pipe, child_end = context.Pipe(duplex=False)
        self._process = context.Process(target=_read_rig, args=(child_end, self.backend, self.options),
                                        name=f"softarm-mocap {self.backend}", daemon=True)
        self._process.start()
        child_end.close()
        self._connected = False
        self._started = self._last = time.monotonic()

    def get(self, timeout: float) -> Optional[SourceFrame]:
        """The next frame, or None when `timeout` passes first. Raises SourceLost when the
        connection failed, was not made within connect_timeout, or has delivered nothing
        for frame_timeout."""
        assert self._pipe is not None, "start() first"
        deadline = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            if self._connected and now - self._last >= self.frame_timeout:
                raise SourceLost(f"no frame for {self.frame_timeout:g} s")
            if not self._connected and now - self._started >= self.connect_timeout:
                raise SourceLost(f"no answer from the server within connect_timeout "
                                 f"({self.connect_timeout:g} s)")
            wait = deadline - now
            if wait <= 0:
                return None
            if not self._pipe.poll(min(wait, 0.05)):
                continue
            try:
                kind, item = self._pipe.recv()
            except (EOFError, OSError):
                raise SourceLost("the reader process ended") from None
            if kind == "error":
                raise SourceLost(item)
            self._last = time.monotonic()
            if kind == "connected":
                self._connected = True
                continue
            receipt, bodies = item
            frame = SourceFrame(receipt, {b[0]: (np.array(b[1:4]), np.array(b[4:8])) for b in bodies})
            self.seen.update(frame.rig_bodies)
            return frame

    def stop(self) -> None:
        """Ends the reader process: it may be blocked inside the SDK, which nothing else
        interrupts (libmotioncapture's connect() even holds the GIL while it waits)."""
        if self._process is not None:
            self._process.kill()
            self._process.join(5.0)
            self._process = None
        if self._pipe is not None:
            self._pipe.close()
            self._pipe = None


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


def make_source(config: MocapConfig):
    return ReplaySource(config) if config.backend == "replay" else RigSource(config)
