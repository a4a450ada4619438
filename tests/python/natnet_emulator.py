"""A minimal OptiTrack Motive streaming server (NatNet 2.6 over UDP) for the
softarm-mocap tests: enough of the protocol for libmotioncapture's `optitrack`
client to connect, read the rigid-body names and receive frames.

- Command port (UDP, 127.0.0.1:`command_port`): NAT_CONNECT (0) is answered with
  NAT_SERVERINFO (1): NatNet 2.6, multicast on, the data group and port;
  NAT_REQUEST_MODELDEF (4) with NAT_MODELDEF (5): one rigid-body description
  (name, id, parent, offsets) per body.
- Data: NAT_FRAMEOFDATA (7) to the multicast group every `period`: no marker sets,
  no loose markers, the rigid bodies (id, x y z, qx qy qz qw, mean error, params
  with bit 0 "tracked"), no skeletons, no labelled markers, latency, timecode,
  timestamp (float), frame params, end tag.

`silence()` makes it stop sending and stop answering (the server gone: a cable
pulled, Motive closed); `resume()` brings it back. Run it inside the test's
network namespace (the multicast route on lo is the namespace's).
"""

from __future__ import annotations

import socket
import struct
import threading
from typing import List, Sequence, Tuple

GROUP = "239.255.42.99"  # Motive's default multicast group

NAT_CONNECT, NAT_SERVERINFO, NAT_REQUEST_MODELDEF, NAT_MODELDEF, NAT_FRAMEOFDATA = 0, 1, 4, 5, 7

# id, name, position (rig units), quaternion (qx, qy, qz, qw) as NatNet orders it
Body = Tuple[int, str, Sequence[float], Sequence[float]]


class NatNetEmulator:
    def __init__(self, bodies: List[Body], command_port: int = 1510, data_port: int = 1511,
                 period: float = 0.01):
        self.bodies = bodies
        self.data_port = data_port
        self.period = period
        self.frames_sent = 0
        self.commands: List[int] = []
        self._silent = threading.Event()
        self._stop = threading.Event()
        self._command = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._command.bind(("127.0.0.1", command_port))
        self._command.settimeout(0.05)
        self._data = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._data.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 0)
        self._threads = [threading.Thread(target=self._answer, daemon=True),
                         threading.Thread(target=self._stream, daemon=True)]
        for t in self._threads:
            t.start()

    def _server_info(self) -> bytes:
        version = bytes([2, 6, 0, 0])
        payload = (b"Motive".ljust(256, b"\0") + version + version + struct.pack("<Q", 1_000_000)
                   + struct.pack("<H", self.data_port) + bytes([1]) + socket.inet_aton(GROUP) + b"\0")
        return struct.pack("<HH", NAT_SERVERINFO, len(payload)) + payload

    def _model_def(self) -> bytes:
        payload = struct.pack("<i", len(self.bodies))
        for body_id, name, _, _ in self.bodies:
            payload += struct.pack("<i", 1) + name.encode() + b"\0" + struct.pack("<iifff", body_id, -1, 0, 0, 0)
        return struct.pack("<HH", NAT_MODELDEF, len(payload)) + payload

    def _frame(self) -> bytes:
        payload = struct.pack("<iiii", self.frames_sent, 0, 0, len(self.bodies))
        for body_id, _, p, q in self.bodies:
            payload += struct.pack("<i3f4ff", body_id, *p, *q, 0.0) + struct.pack("<h", 1)
        payload += struct.pack("<ii", 0, 0)            # skeletons, labelled markers
        payload += struct.pack("<fIIfhi", 0.0, 0, 0, 0.0, 0, 0)  # latency, timecode, timestamp, params, eod
        return struct.pack("<HH", NAT_FRAMEOFDATA, len(payload)) + payload

    def _answer(self) -> None:
        while not self._stop.is_set():
            try:
                data, sender = self._command.recvfrom(1024)
            except socket.timeout:
                continue
            if self._silent.is_set() or len(data) < 2:
                continue
            message = struct.unpack("<H", data[:2])[0]
            self.commands.append(message)
            if message == NAT_CONNECT:
                self._command.sendto(self._server_info(), sender)
            elif message == NAT_REQUEST_MODELDEF:
                self._command.sendto(self._model_def(), sender)

    def _stream(self) -> None:
        while not self._stop.wait(self.period):
            if not self._silent.is_set():
                self._data.sendto(self._frame(), (GROUP, self.data_port))
                self.frames_sent += 1

    def silence(self) -> None:
        self._silent.set()

    def resume(self) -> None:
        self._silent.clear()

    def close(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(2.0)
        self._command.close()
        self._data.close()
