"""A Modbus TCP server written out here from the protocol, for the bridge's tests.

Independent of libmodbus (the bridge's side) and of the project's emulator: it
parses the MBAP header and FC3 / FC4 / FC6 / FC16 by hand, answers from two
register tables, and records every request as it arrived (monotonic receipt
time, function code, address, count, written values). Faults on demand:
answer with an exception code, answer late, go away (connections closed, the
port closed) and come back on the same port. ``on_request(server, request)`` runs after each request, under the
lock, to play a terminal (e.g. the VTEM state machine).

Bind it after entering the test's network namespace (its socket lives there).
"""

from __future__ import annotations

import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple


@dataclass
class Request:
    t: float
    function: int
    address: int
    count: int
    values: Tuple[int, ...] = field(default_factory=tuple)


class ReferenceModbusServer:
    def __init__(self, port: int = 0):
        self.holding: Dict[int, int] = {}
        self.inputs: Dict[int, int] = {}
        self.requests: List[Request] = []
        self.lock = threading.Lock()
        self.exception_code = 0
        self.delay = 0.0
        self.refusing = False
        self.on_request: Optional[Callable[["ReferenceModbusServer", Request], None]] = None
        self._clients: List[socket.socket] = []
        self._stop = False
        self.port = port
        self._listen()

    def _listen(self) -> None:
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(("127.0.0.1", self.port))
        self._listener.listen(4)
        self._listener.settimeout(0.05)
        self.port = self._listener.getsockname()[1]
        self._thread = threading.Thread(target=self._accept, args=(self._listener,), daemon=True)
        self._thread.start()

    # ---- faults ----
    def _close_clients(self) -> None:
        with self.lock:
            for c in self._clients:
                try:
                    c.shutdown(socket.SHUT_RDWR)
                except OSError:
                    pass
                c.close()
            self._clients.clear()

    def drop(self) -> None:
        """The server goes away: every connection closed, the port closed (connects are
        refused) until restore() listens on the same port again."""
        self.refusing = True
        self._thread.join(timeout=2)
        self._listener.close()
        self._close_clients()

    def restore(self) -> None:
        self.refusing = False
        self._listen()

    def close(self) -> None:
        self._stop = True
        self.refusing = True
        self._thread.join(timeout=2)
        self._listener.close()
        self._close_clients()

    # ---- views ----
    def snapshot(self) -> List[Request]:
        with self.lock:
            return list(self.requests)

    def writes(self) -> List[Request]:
        return [r for r in self.snapshot() if r.function in (6, 16)]

    # ---- serving ----
    def _accept(self, listener: socket.socket) -> None:
        while not (self._stop or self.refusing):
            try:
                conn, _ = listener.accept()
            except socket.timeout:
                continue
            except OSError:
                return
            with self.lock:
                self._clients.append(conn)
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    @staticmethod
    def _read_exactly(conn: socket.socket, n: int) -> Optional[bytes]:
        data = b""
        while len(data) < n:
            try:
                chunk = conn.recv(n - len(data))
            except OSError:
                return None
            if not chunk:
                return None
            data += chunk
        return data

    def _serve(self, conn: socket.socket) -> None:
        while not self._stop:
            header = self._read_exactly(conn, 7)
            if header is None:
                return
            tid, proto, length, unit = struct.unpack(">HHHB", header)
            pdu = self._read_exactly(conn, length - 1)
            if pdu is None:
                return
            t = time.monotonic()
            fc = pdu[0]
            address, count = struct.unpack(">HH", pdu[1:5])
            values: Tuple[int, ...] = ()
            if fc == 6:
                values, count = (count,), 1
            elif fc == 16:
                values = struct.unpack(">%dH" % count, pdu[6:6 + 2 * count])
            request = Request(t, fc, address, count, values)
            if self.delay > 0:
                time.sleep(self.delay)
            with self.lock:
                self.requests.append(request)
                if self.exception_code:
                    answer = bytes([fc | 0x80, self.exception_code])
                elif fc in (3, 4):
                    table = self.holding if fc == 3 else self.inputs
                    words = [table.get(address + i, 0) for i in range(count)]
                    answer = bytes([fc, 2 * count]) + struct.pack(">%dH" % count, *words)
                elif fc == 6:
                    self.holding[address] = values[0]
                    answer = pdu[:5]
                elif fc == 16:
                    for i, v in enumerate(values):
                        self.holding[address + i] = v
                    answer = pdu[:5]
                else:
                    answer = bytes([fc | 0x80, 1])
                if not self.exception_code and self.on_request is not None:
                    self.on_request(self, request)
            try:
                conn.sendall(struct.pack(">HHHB", tid, proto, len(answer) + 1, unit) + answer)
            except OSError:
                return


def play_vtem(slots: int, output: int = 40001, inputs: int = 45392, start_reads: int = 2):
    """on_request for a VTEM terminal: mode 62 acknowledges, app 3 + control 3 runs
    (after `start_reads` status reads), mode 61 ends; setpoints count only while running."""
    reads = {"n": 0}

    def hook(server: ReferenceModbusServer, request: Request) -> None:
        for s in range(slots):
            command = server.holding.get(output + 3 * s, 0)
            status = server.inputs.get(inputs + 3 * s, 0)
            if command == 62:
                status = 62
            elif command == 61:
                status = 61
            elif command == (3 | 3 << 6):
                if request.function == 4:
                    reads["n"] += 1
                status = (3 | 3 << 6) if reads["n"] > start_reads else 3
            server.inputs[inputs + 3 * s] = status
            running = status == (3 | 3 << 6)
            for k in (1, 2):  # the outlet follows at once (no lag: register-level tests)
                server.inputs[inputs + 3 * s + k] = server.holding.get(output + 3 * s + k, 0) if running else 0

    return hook
