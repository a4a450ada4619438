"""A valve terminal on 127.0.0.1, for the bridge to drive without hardware (SPEC 11).

`ValveTerminalEmulator` is a real Modbus TCP server (pymodbus) that behaves as
one profile of docs/VALVES.md — the register map, the VTEM slot state
machine, first-order regulators clamped to the range — publishes the outlet
pressures it regulates to on SOFTARM_TERMINAL_PRESSURES (terminal_pressures_t)
at `publish_rate`, and takes faults on demand::

    with ValveTerminalEmulator("festo_cpx", valves=10) as emu:   # port 0: a free one
        ... connect to 127.0.0.1:emu.port ...
        emu.inject("drop", duration=1.0)
        emu.inject("leak", valve=3, fraction=0.3)
        emu.clear()

The server runs its own asyncio loop in a thread; the publisher is a second
thread on absolute deadlines of the monotonic clock. Both read the one
Terminal under its lock, so a test's own calls see the same device.
Every fault is logged with its time since start (stderr) and counted.
"""

from __future__ import annotations

import asyncio
import logging
import math
import socket
import sys
import threading
import time
from typing import Callable, Dict, List, Mapping, Optional

from softarm.emulators.faults import CONNECTION_KINDS, Fault, make_fault
from softarm.emulators.profiles import build_map
from softarm.emulators.server import TerminalServer
from softarm.emulators.terminal import Terminal
from softarm.netns import DEFAULT_LCM_URL

__all__ = ["ValveTerminalEmulator"]

HOST = "127.0.0.1"   # a test or a lab bench machine: never another address

# pymodbus logs a failed bind as a warning of its own; start() reports it once, in its error.
logging.getLogger("pymodbus.logging").setLevel(logging.ERROR)


def _bind_error(port: int) -> str:
    """Why binding HOST:port fails (pymodbus only says that it did), or ''."""
    with socket.socket() as s:
        try:
            s.bind((HOST, port))
        except OSError as e:
            return e.strerror or str(e)
    return ""


def _stderr(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


class ValveTerminalEmulator:
    def __init__(self, profile: str = "festo_cpx", port: int = 0, valves: int = 10, *,
                 time_constant: float = 0.02, step: float = 0.001, unit_id: int = 1,
                 section: Optional[Mapping] = None, scale: float = 10.0, offset: float = 0.0,
                 start_delay: float = 0.05, start_in_error: bool = False,
                 publish_rate: float = 1000.0, lcm_url: Optional[str] = DEFAULT_LCM_URL,
                 channel_prefix: str = "SOFTARM_", log: Callable[[str], None] = _stderr):
        """profile/section/scale/offset/valves: the register map (profiles.build_map);
        time_constant, step: the regulators [s]; start_delay: VTEM start -> running [s];
        start_in_error: VTEM slots start in an error that needs the acknowledge;
        lcm_url None: publish nothing."""
        if not 0 <= port <= 65535:
            raise ValueError(f"port: {port} is outside 0..65535")
        if not 0 <= unit_id <= 255:
            raise ValueError(f"unit_id: {unit_id} is outside 0..255")
        if not (math.isfinite(publish_rate) and publish_rate > 0):
            raise ValueError(f"publish_rate: expected a positive rate [Hz], got {publish_rate!r}")
        if not (math.isfinite(start_delay) and start_delay >= 0):
            raise ValueError(f"start_delay: expected >= 0 s, got {start_delay!r}")
        self.map = build_map(profile, valves, section, scale, offset)
        self.terminal = Terminal(self.map, time_constant, step, start_delay, start_in_error)
        self.requested_port = port
        self.unit_id = unit_id
        self.publish_rate = float(publish_rate)
        self.lcm_url = lcm_url
        self.channel = f"{channel_prefix}TERMINAL_PRESSURES"
        self.log = log
        self.fault_counts: Dict[str, int] = {}
        self.active: Dict[str, Fault] = {}
        self.published = 0
        self.missed_publications = 0
        self._server: Optional[TerminalServer] = None
        self._loop: Optional[asyncio.AbstractEventLoop] = None
        self._threads: List[threading.Thread] = []
        self._stop = threading.Event()
        self._timers: Dict[str, asyncio.TimerHandle] = {}
        self._t0 = time.monotonic()

    # ---- life cycle ----
    def start(self) -> "ValveTerminalEmulator":
        """Listens (port 0: a free port, see .port) and starts publishing; returns self."""
        ready = threading.Event()
        failure: List[BaseException] = []

        def serve() -> None:
            loop = asyncio.new_event_loop()
            asyncio.set_event_loop(loop)
            self._loop = loop

            async def listen() -> None:
                self._server = TerminalServer(self.terminal, self.unit_id, HOST, self.requested_port)
                await self._server.serve_forever(background=True)

            try:
                loop.run_until_complete(listen())
            except BaseException as e:  # noqa: BLE001 (reported to the starting thread)
                failure.append(e)
                ready.set()
                loop.close()
                return
            ready.set()
            loop.run_forever()
            loop.run_until_complete(self._server.shutdown())
            pending = asyncio.all_tasks(loop)    # answers still waiting (slow fault)
            for task in pending:
                task.cancel()
            loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
            loop.close()

        thread = threading.Thread(target=serve, name="valve-terminal-modbus", daemon=True)
        thread.start()
        self._threads.append(thread)
        ready.wait()
        if failure:
            raise RuntimeError(f"cannot listen on {HOST}:{self.requested_port}: {_bind_error(self.requested_port) or failure[0]}")
        self._t0 = time.monotonic()
        if self.lcm_url is not None:
            import lcm  # the PyPI runtime

            bus = lcm.LCM(self.lcm_url)   # made here: in the caller's network namespace
            publisher = threading.Thread(target=self._publish, args=(bus,),
                                         name="valve-terminal-publish", daemon=True)
            publisher.start()
            self._threads.append(publisher)
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._serving():
            self._loop.call_soon_threadsafe(self._loop.stop)
        for thread in self._threads:
            thread.join(timeout=10.0)
        self._threads.clear()

    def _serving(self) -> bool:
        # Not is_running(): start() returns just before the loop's run_forever(), and
        # callbacks queued before it runs are run by it.
        return self._loop is not None and not self._loop.is_closed() and bool(self._threads)

    def __enter__(self) -> "ValveTerminalEmulator":
        return self.start()

    def __exit__(self, *_exc) -> None:
        self.stop()

    @property
    def port(self) -> int:
        return self._server.port

    @property
    def host(self) -> str:
        return HOST

    @property
    def counters(self) -> Dict[str, int]:
        """Modbus-side counters (requests, answered, silenced, ...) and publications."""
        counters = dict(self._server.counters) if self._server else {}
        counters["published"] = self.published
        counters["missed_publications"] = self.missed_publications
        return counters

    def elapsed(self) -> float:
        return time.monotonic() - self._t0

    def pressures(self) -> List[float]:
        """Outlet pressures now [kPa]."""
        return self.terminal.pressures()

    # ---- faults ----
    def inject(self, kind: str, duration: Optional[float] = None, **params) -> Fault:
        """Starts a fault now (see softarm.emulators.faults); a second of a kind replaces the first."""
        fault = self.check_fault(make_fault(kind, duration, **params))
        self._call(self._begin, fault)
        return fault

    def check_fault(self, fault: Fault) -> Fault:
        """ValueError when the fault names a valve this terminal does not have."""
        valve = fault.params.get("valve")
        if valve is not None and valve >= self.map.valves:
            raise ValueError(f"fault {fault.kind}: valve {valve} is not one of the "
                             f"{self.map.valves} valves (0..{self.map.valves - 1})")
        return fault

    def clear(self, kind: Optional[str] = None) -> None:
        """Ends every active fault (or the one of `kind`) now."""
        self._call(self._end_all if kind is None else self._end, kind)

    def schedule(self, fault: Fault) -> None:
        """Starts `fault` at fault.at seconds after start (the CLI's --fault)."""
        self.check_fault(fault)
        delay = max(0.0, fault.at - self.elapsed())
        if not self._serving():
            raise RuntimeError("the emulator is not running (start() it first)")
        self._loop.call_soon_threadsafe(lambda: self._loop.call_later(delay, self._begin, fault))

    def _call(self, function, argument) -> None:
        """Runs function(argument) on the server's loop and waits for it."""
        if not self._serving():
            raise RuntimeError("the emulator is not running (start() it first)")
        done = threading.Event()

        def run() -> None:
            try:
                function(argument)
            finally:
                done.set()

        self._loop.call_soon_threadsafe(run)
        done.wait(timeout=10.0)

    def _begin(self, fault: Fault) -> None:
        if fault.kind in self.active:
            self._end(fault.kind)
        self.active[fault.kind] = fault
        self.fault_counts[fault.kind] = self.fault_counts.get(fault.kind, 0) + 1
        self._switch(fault, True)
        self.log(f"emulate-valves: t={self.elapsed():.3f} s: fault {fault.describe()} started "
                 f"(#{self.fault_counts[fault.kind]} of its kind)")
        if fault.duration is not None:
            self._timers[fault.kind] = self._loop.call_later(fault.duration, self._end, fault.kind)

    def _end(self, kind: str) -> None:
        fault = self.active.pop(kind, None)
        timer = self._timers.pop(kind, None)
        if timer is not None:
            timer.cancel()
        if fault is None:
            return
        self._switch(fault, False)
        self.log(f"emulate-valves: t={self.elapsed():.3f} s: fault {fault.kind} ended")

    def _end_all(self, _kind=None) -> None:
        for kind in list(self.active):
            self._end(kind)

    def _switch(self, fault: Fault, on: bool) -> None:
        server = self._server
        if fault.kind in CONNECTION_KINDS:
            if fault.kind == "drop":
                server.refusing = on
                if on:
                    n = server.drop_connections()
                    self.log(f"emulate-valves: t={self.elapsed():.3f} s: closed {n} connection(s)")
            elif fault.kind == "silence":
                server.silent = on
            elif fault.kind == "exception":
                server.exception_code = fault.params["code"] if on else None
            elif fault.kind == "slow":
                server.delay = fault.params["delay"] if on else None
            return
        with self.terminal.lock:
            self.terminal.set_physical(fault.kind, fault.params, on)

    # ---- publication ----
    def _publish(self, bus) -> None:
        from softarm.lcmtypes import terminal_pressures_t

        period = 1.0 / self.publish_rate
        message = terminal_pressures_t()
        message.num_valves = self.map.valves
        deadline = time.monotonic()
        while not self._stop.is_set():
            message.utime = time.time_ns() // 1000
            message.pressures = self.terminal.pressures()
            bus.publish(self.channel, message.encode())
            self.published += 1
            deadline += period
            late = time.monotonic() - deadline
            if late > period:   # a stall: skip the deadlines already past, count them
                skipped = int(late / period)
                self.missed_publications += skipped
                deadline += skipped * period
            self._stop.wait(max(0.0, deadline - time.monotonic()))
