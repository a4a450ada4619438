"""pymodbus's Modbus TCP server in front of a Terminal, with the connection faults.

pymodbus 3.16 (its datastore became SimDevice/SimCore in 3.10) decodes the
frames and builds the responses; this module replaces two of its pieces:

- the request handler (`ServerRequestHandler`), so each request passes the
  fault switchboard first (silence: no answer; exception: an exception
  response; slow: the answer after a delay) and is answered with its own
  transaction id even when late (pymodbus's handler reads the connection's
  newest request when its task runs);
- the datastore: the PDUs' `datastore_update(context, device_id)` is handed a
  small context over the Terminal (FC3/FC4/FC6/FC16 at the profile's
  addresses), with the unit id checked. pymodbus's server still wants a
  datastore at construction; it gets a one-word SimDevice no request reaches.
"""

from __future__ import annotations

import asyncio
from typing import Optional

from pymodbus.constants import ExcCodes
from pymodbus.pdu import ExceptionResponse
from pymodbus.server import ModbusTcpServer
from pymodbus.server.requesthandler import ServerRequestHandler
from pymodbus.simulator import DataType, SimData, SimDevice

from softarm.emulators.terminal import Terminal

__all__ = ["SUPPORTED_FUNCTIONS", "TerminalServer"]

SUPPORTED_FUNCTIONS = (3, 4, 6, 16)


class _TerminalContext:
    """The datastore interface pymodbus's PDUs call, over one Terminal."""

    def __init__(self, terminal: Terminal):
        self.terminal = terminal

    async def async_getValues(self, device_id, func_code, address, count=1):  # noqa: N802 (pymodbus)
        with self.terminal.lock:
            result = self.terminal.read(func_code, address, count)
        return ExcCodes(result) if isinstance(result, int) else result

    async def async_setValues(self, device_id, func_code, address, values):  # noqa: N802 (pymodbus)
        with self.terminal.lock:
            result = self.terminal.write(func_code, address, list(values))
        return None if result is None else ExcCodes(result)

    def device_ids(self):
        return [1]


class _Handler(ServerRequestHandler):
    """One client connection."""

    def callback_connected(self) -> None:
        super().callback_connected()
        owner: TerminalServer = self.server
        owner.counters["connections"] += 1
        if owner.refusing:
            # A dropped terminal: the connection is closed as soon as it is made.
            owner.counters["refused_connections"] += 1
            self.close()

    # pymodbus decodes one frame per received chunk (a second one in the same
    # segment waits for more data) and its handle_request() reads the connection's
    # newest frame when it runs. Here every complete frame is decoded at once and
    # answered by its own task.
    def callback_data(self, data: bytes, addr: tuple | None = None) -> int:
        used = 0
        while used < len(data):
            n = super().callback_data(data[used:], addr)
            if self.last_pdu:
                self.loop.create_task(self._answer(self.last_pdu, self.last_addr))
            if n <= 0:
                break       # an incomplete frame: the rest comes with the next chunk
            used += n
        return used

    def handle_later(self) -> None:
        """Replaced by callback_data's own task."""

    async def _answer(self, pdu, addr) -> None:
        owner: TerminalServer = self.server
        response = await owner.respond(pdu)
        if response is None or not self.transport:
            return
        response.transaction_id = pdu.transaction_id
        response.dev_id = pdu.dev_id
        self.server_send(response, addr)


class TerminalServer(ModbusTcpServer):
    """A Modbus TCP server for one Terminal at (host, port), faults switched by the emulator."""

    def __init__(self, terminal: Terminal, unit_id: int, host: str, port: int):
        super().__init__(SimDevice(0, simdata=[SimData(0, values=0, datatype=DataType.REGISTERS)]),
                         address=(host, port))
        self.terminal = terminal
        self.unit_id = unit_id
        self.datastore = _TerminalContext(terminal)
        # switched by the emulator (its faults); read here on every request
        self.refusing = False
        self.silent = False
        self.exception_code: Optional[int] = None
        self.delay: Optional[float] = None
        self.counters = {"connections": 0, "refused_connections": 0, "dropped_connections": 0,
                         "requests": 0, "answered": 0, "silenced": 0, "fault_exceptions": 0,
                         "delayed": 0, "unit_id_errors": 0, "modbus_exceptions": 0}

    def callback_new_connection(self):
        return _Handler(self, self.trace_packet, self.trace_pdu, self.trace_connect)

    @property
    def port(self) -> int:
        return self.transport.sockets[0].getsockname()[1]

    def drop_connections(self) -> int:
        """Closes every client connection now; returns how many."""
        connections = list(self.active_connections.values())
        for connection in connections:
            connection.close()
        self.counters["dropped_connections"] += len(connections)
        return len(connections)

    async def respond(self, pdu):
        """The response to one request, or None (no answer)."""
        self.counters["requests"] += 1
        if self.silent:
            self.counters["silenced"] += 1
            return None
        if self.delay is not None:
            self.counters["delayed"] += 1
            await asyncio.sleep(self.delay)
            if self.silent or self.refusing:
                self.counters["silenced"] += 1
                return None
        fc = pdu.function_code
        if self.exception_code is not None:
            self.counters["fault_exceptions"] += 1
            response = ExceptionResponse(fc, self.exception_code)
        elif fc not in SUPPORTED_FUNCTIONS:
            response = ExceptionResponse(fc, ExcCodes.ILLEGAL_FUNCTION)
        elif pdu.dev_id != self.unit_id:
            # As a gateway does for a unit behind it that is not there (and as
            # pymodbus does for an unknown device id).
            self.counters["unit_id_errors"] += 1
            response = ExceptionResponse(fc, ExcCodes.GATEWAY_NO_RESPONSE)
        else:
            response = await pdu.datastore_update(self.datastore, pdu.dev_id)
        if isinstance(response, ExceptionResponse):
            self.counters["modbus_exceptions"] += 1
        self.counters["answered"] += 1
        return response
