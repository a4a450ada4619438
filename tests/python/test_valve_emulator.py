"""The valve-terminal emulator (softarm.emulators, docs/VALVES.md) over real TCP on 127.0.0.1.

Requests go out through pymodbus's own client, and one frame through a raw
socket built by hand (independent of pymodbus). References are the register
maps as docs/VALVES.md writes them, the closed form of a first-order lag, and
the VTEM sequence of the docs. No verdict depends on the machine's speed:
time-dependent values are bracketed by the client's own send/receive times,
and waits are for conditions with generous timeouts.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import struct
import subprocess
import sys
import time

import pytest

pymodbus = pytest.importorskip("pymodbus")

from pymodbus.client import ModbusTcpClient  # noqa: E402
from pymodbus.exceptions import ModbusException  # noqa: E402

from lcm_netns import Bus, netns  # noqa: E402,F401 (fixture)
from softarm.emulators import ValveTerminalEmulator, build_map, parse_fault  # noqa: E402
from softarm.emulators.command import listening_port  # noqa: E402
from softarm.emulators.faults import FaultError  # noqa: E402
from softarm.emulators.regulator import Regulator  # noqa: E402
from softarm.lcmtypes import estop_t, terminal_pressures_t  # noqa: E402

TAU = 0.05
WAIT = 20.0    # generous: a busy machine


def emulator(profile="festo_cpx", valves=4, **kw) -> ValveTerminalEmulator:
    kw.setdefault("lcm_url", None)
    kw.setdefault("time_constant", TAU)
    return ValveTerminalEmulator(profile, port=0, valves=valves, log=lambda line: None, **kw)


def client(emu, timeout=2.0) -> ModbusTcpClient:
    c = ModbusTcpClient("127.0.0.1", port=emu.port, timeout=timeout, retries=0)
    assert c.connect()
    return c


def wait_for(predicate, timeout=WAIT, period=0.01):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period)
    return predicate()


def read_inputs(c, address, count, fc=4, unit=1):
    r = (c.read_input_registers if fc == 4 else c.read_holding_registers)(address, count=count, device_id=unit)
    assert not r.isError(), r
    return r.registers


# ---- register maps ------------------------------------------------------------------
def test_cpx_register_map_at_documented_addresses():
    """Setpoints FC16 at 40001+2+k; [actual, setpoint, diagnostic] at 45392+3+3k (docs/VALVES.md)."""
    with emulator("festo_cpx", valves=3) as emu:
        c = client(emu)
        assert not c.write_registers(40003, [1500, 2500, 3500], device_id=1).isError()
        # settles within 10 tau to 1 word (0.1 kPa) of the setpoint
        assert wait_for(lambda: all(abs(read_inputs(c, 45395, 9)[3 * k] - sp) <= 1
                                    for k, sp in enumerate((1500, 2500, 3500))))
        words = read_inputs(c, 45395, 9)
        assert words[1::3] == [1500, 2500, 3500]        # read-back setpoints
        assert words[2::3] == [0, 0, 0]                 # diagnostics
        assert read_inputs(c, 45395, 9, fc=3)[1::3] == [1500, 2500, 3500]   # FC3 reads inputs too
        # the words before the VPPMs belong to other modules: writable, read back
        assert not c.write_registers(40001, [7, 8], device_id=1).isError()
        assert read_inputs(c, 40001, 5, fc=3) == [7, 8, 1500, 2500, 3500]
        # FC6, one valve
        assert not c.write_register(40004, 1000, device_id=1).isError()
        assert read_inputs(c, 45395 + 3 + 1, 1) == [1000]
        c.close()


@pytest.mark.parametrize("request_", [
    ("write", 45395, [1]),            # an input word: illegal address, like a device
    ("write", 40006, [1]),            # past the last valve
    ("fc4", 40003, 1),                # FC4 reads inputs only
    ("fc3", 45395 + 9, 1),            # past the last input
    ("fc4", 45391, 3),                # straddles the start of the map (45392)
])
def test_cpx_outside_the_map_is_exception_2(request_):
    with emulator("festo_cpx", valves=3) as emu:
        c = client(emu)
        kind, address, arg = request_
        if kind == "write":
            r = c.write_registers(address, arg, device_id=1)
        elif kind == "fc4":
            r = c.read_input_registers(address, count=arg, device_id=1)
        else:
            r = c.read_holding_registers(address, count=arg, device_id=1)
        assert r.isError() and r.exception_code == 2, r
        c.close()


def test_unit_id_is_checked():
    with emulator("festo_cpx", valves=2, unit_id=5) as emu:
        c = client(emu)
        r = c.read_input_registers(45395, count=1, device_id=1)
        assert r.isError() and r.exception_code == 11
        assert not c.read_input_registers(45395, count=1, device_id=5).isError()
        assert emu.counters["unit_id_errors"] == 1
        c.close()


def test_scaling_offset_and_clamp():
    # scale 100 units/kPa, offset 500: 123.45 kPa -> 12845; range 0..200 kPa
    with emulator("festo_cpx", valves=2, scale=100.0, offset=500.0,
                  section={"range": [0.0, 200.0]}) as emu:
        c = client(emu)
        over = round(250.0 * 100 + 500)                 # 250 kPa: above the range
        assert not c.write_registers(40003, [12845, over], device_id=1).isError()
        with emu.terminal.lock:
            assert emu.terminal.regulator.setpoints == pytest.approx([123.45, 200.0])
        words = read_inputs(c, 45395, 6)
        assert words[1] == 12845 and words[4] == 20500  # clamped read-back
        assert words[2] == 0 and words[5] == 1          # diagnostic bit 0: clamped
        assert wait_for(lambda: read_inputs(c, 45395 + 3, 1)[0] == 20500)   # actual: at the clamp
        assert emu.pressures()[1] <= 200.0
        c.close()


def test_generic_map_from_keys():
    section = {"setpoint_address": 100, "setpoint_stride": 1, "actual_address": 300,
               "actual_stride": 2, "diagnostic_offset": 1, "read_function": 3, "range": [0.0, 300.0]}
    with emulator("generic", valves=3, section=section) as emu:
        c = client(emu)
        assert not c.write_registers(100, [400, 800, 1200], device_id=1).isError()
        assert wait_for(lambda: abs(read_inputs(c, 300, 5, fc=3)[4] - 1200) <= 1)
        words = read_inputs(c, 300, 6, fc=3)
        assert [words[0], words[2], words[4]] == pytest.approx([400, 800, 1200], abs=1)
        assert words[5] == 0 and words[1] == 0
        r = c.read_holding_registers(306, count=1, device_id=1)
        assert r.isError() and r.exception_code == 2
        c.close()


def test_map_errors_name_the_key():
    with pytest.raises(ValueError, match=r"terminal\.festo_cpx\.outptu_offset: unknown key"):
        build_map("festo_cpx", 2, {"outptu_offset": 2})
    with pytest.raises(ValueError, match=r"terminal\.generic\.setpoint_address: missing"):
        build_map("generic", 2, {"actual_address": 10, "range": [0, 100]})
    with pytest.raises(ValueError, match=r"terminal\.festo_vtem\.range"):
        build_map("festo_vtem", 2, {"range": [100, 10]})


# ---- a frame by hand ----------------------------------------------------------------
def _recv_exactly(s: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = s.recv(n - len(data))
        assert chunk, "connection closed"
        data += chunk
    return data


def test_raw_fc16_frame_and_fc4_reply():
    """An MBAP + PDU built by hand; the reply parsed by hand (Modbus Application Protocol v1.1b3)."""
    with emulator("festo_cpx", valves=2) as emu:
        with socket.create_connection(("127.0.0.1", emu.port), timeout=5.0) as s:
            values = [1234, 4321]
            pdu = struct.pack(">BHHB", 16, 40003, 2, 4) + struct.pack(">2H", *values)
            s.sendall(struct.pack(">HHHB", 0x1A2B, 0, len(pdu) + 1, 1) + pdu)
            reply = _recv_exactly(s, 12)
            assert reply == struct.pack(">HHHBBHH", 0x1A2B, 0, 6, 1, 16, 40003, 2)
            pdu = struct.pack(">BHH", 4, 45395, 6)
            s.sendall(struct.pack(">HHHB", 0x0102, 0, len(pdu) + 1, 1) + pdu)
            head = _recv_exactly(s, 9)
            tid, pid, length, unit, fc, count = struct.unpack(">HHHBBB", head)
            assert (tid, pid, length, unit, fc, count) == (0x0102, 0, 3 + 12, 1, 4, 12)
            words = struct.unpack(">6H", _recv_exactly(s, 12))
            assert (words[1], words[4]) == (1234, 4321)
            # two requests in one segment: two answers, each with its own transaction id
            one = struct.pack(">HHHBBHH", 7, 0, 6, 1, 4, 45396, 1)   # valve 0's setpoint word
            two = struct.pack(">HHHBBHH", 8, 0, 6, 1, 4, 45399, 1)   # valve 1's
            s.sendall(one + two)
            replies = {}
            for _ in range(2):
                tid, _pid, _len, _unit, fc, count, word = struct.unpack(">HHHBBBH", _recv_exactly(s, 11))
                replies[tid] = (fc, count, word)
            assert replies == {7: (4, 2, 1234), 8: (4, 2, 4321)}


# ---- first-order response -----------------------------------------------------------
def test_regulator_change_between_boundaries_is_exact():
    """A target changed mid-step: the closed form from the change instant, at the next boundaries."""
    h, tau = 0.001, 0.02
    r = Regulator(1, tau, (0.0, 600.0), h, start=0.0)
    r.change_at(0.0104)
    r.setpoints[0] = 100.0
    r.advance(0.0201)                 # boundary 20
    assert r.pressures[0] == pytest.approx(100.0 * (1 - math.exp(-(0.020 - 0.0104) / tau)), rel=1e-12)
    r.change_at(0.02035)
    r.setpoints[0] = 40.0
    r.advance(0.0300)                 # boundary 30
    p1 = 100.0 * (1 - math.exp(-(0.02035 - 0.0104) / tau))
    assert r.pressures[0] == pytest.approx(40.0 + (p1 - 40.0) * math.exp(-(0.030 - 0.02035) / tau), rel=1e-12)


def test_regulator_exact_steps_whatever_the_calls():
    """At every boundary the closed form; the same after one big advance or many small ones."""
    h, tau, u = 0.001, 0.02, 100.0
    a = Regulator(1, tau, (0.0, 600.0), h, start=0.0)
    b = Regulator(1, tau, (0.0, 600.0), h, start=0.0)
    a.setpoints[0] = b.setpoints[0] = u
    a.advance(0.0734)                           # a stalled caller: one call
    t = 0.0
    while t < 0.0734:                           # a busy one: irregular calls
        t += 0.00037
        b.advance(min(t, 0.0734))
    assert a.steps == b.steps == 73
    closed = u * (1.0 - math.exp(-73 * h / tau))
    assert a.pressures[0] == pytest.approx(closed, rel=1e-12)
    assert b.pressures[0] == pytest.approx(closed, rel=1e-12)


def test_first_order_response_against_closed_form():
    """A step through Modbus; each read is bracketed by the client's own clock.

    The response starts at the instant the emulator takes the write (between
    the write's send w0 and its reply w1), and a read reports the pressure as
    of the last internal step boundary (at most h before it arrives), with one
    word of rounding (0.05 kPa). So a read sent at r0 and answered at r1 lies
    within [closed(r0 - h - w1) - 0.05, closed(r1 - w0) + 0.05] kPa.
    """
    h, u = 0.001, 300.0
    with emulator("festo_cpx", valves=1, step=h) as emu:
        c = client(emu)
        closed = lambda t: 0.0 if t <= 0 else u * (1.0 - math.exp(-t / TAU))  # noqa: E731
        w0 = time.monotonic()
        assert not c.write_registers(40003, [int(u * 10)], device_id=1).isError()
        w1 = time.monotonic()
        samples = 0
        while time.monotonic() - w1 < 6 * TAU or samples < 10:
            r0 = time.monotonic()
            word = read_inputs(c, 45395, 1)[0]
            r1 = time.monotonic()
            p = word / 10.0
            assert closed(r0 - h - w1) - 0.05 - 1e-9 <= p <= closed(r1 - w0) + 0.05 + 1e-9, \
                (p, r0 - w1, r1 - w0)
            samples += 1
        c.close()


# ---- VTEM ---------------------------------------------------------------------------
def test_vtem_state_machine():
    """Error -> acknowledge (62) -> start (3 | 3<<6) -> running after start_delay -> end (61)."""
    delay = 0.3
    with emulator("festo_vtem", valves=4, start_delay=delay, start_in_error=True) as emu:
        c = client(emu)

        def slot(s):
            return read_inputs(c, 45392 + 3 * s, 3)     # [status, actual 1, actual 2]

        mode = lambda status: status & 0x3F          # noqa: E731
        state = lambda status: (status >> 6) & 3     # noqa: E731
        assert [state(slot(s)[0]) for s in (0, 1)] == [1, 1]        # error, waits for the ack
        # a start in error is refused, and so are setpoints
        assert not c.write_registers(40001, [195, 1000, 2000, 195, 3000, 4000], device_id=1).isError()
        time.sleep(delay + 5 * TAU)
        assert [slot(s) for s in (0, 1)] == [[1 << 6, 0, 0], [1 << 6, 0, 0]]
        # acknowledge: mode 62, no error
        assert not c.write_registers(40001, [62, 0, 0, 62, 0, 0], device_id=1).isError()
        assert [slot(s)[0] for s in (0, 1)] == [62, 62]
        # start the proportional-pressure app: setpoints refused until it runs
        assert not c.write_registers(40001, [195, 1000, 2000, 195, 3000, 4000], device_id=1).isError()
        seen_starting = False
        deadline = time.monotonic() + WAIT
        while time.monotonic() < deadline:
            status, a1, a2 = slot(0)
            assert mode(status) == 3
            if state(status) != 3:
                assert state(status) == 2 and (a1, a2) == (0, 0)   # starting: still exhausted
                seen_starting = True
            else:
                break
        assert seen_starting or emu.elapsed() > delay   # (a stalled machine may miss it)
        assert wait_for(lambda: slot(1) == [3 | 3 << 6, 3000, 4000]
                        and slot(0) == [3 | 3 << 6, 1000, 2000])
        # end the app: exhausts
        assert not c.write_registers(40001, [61, 1000, 2000, 61, 3000, 4000], device_id=1).isError()
        assert slot(0)[0] == 61
        assert wait_for(lambda: slot(0)[1:] == [0, 0] and slot(1)[1:] == [0, 0])
        c.close()


def test_vtem_running_transition_is_timed_by_the_emulator():
    """Running begins at start + start_delay exactly: the outlet is the closed form from then."""
    delay, u = 0.2, 200.0
    with emulator("festo_vtem", valves=2, start_delay=delay) as emu:
        c = client(emu)
        assert not c.write_registers(40001, [62, 0, 0], device_id=1).isError()
        w0 = time.monotonic()
        assert not c.write_registers(40001, [195, int(u * 10), 0], device_id=1).isError()
        w1 = time.monotonic()
        assert wait_for(lambda: read_inputs(c, 45392, 1)[0] == 195)
        t = time.monotonic()
        p = emu.pressures()[0]
        h = emu.terminal.regulator.step
        closed = lambda s: 0.0 if s <= 0 else u * (1 - math.exp(-s / TAU))  # noqa: E731
        assert closed(t - h - w1 - delay) - 1e-9 <= p <= closed(time.monotonic() - w0 - delay) + 1e-9
        c.close()


# ---- faults -------------------------------------------------------------------------
def test_fault_drop_closes_and_refuses_for_the_duration():
    with emulator() as emu:
        with socket.create_connection(("127.0.0.1", emu.port), timeout=5.0) as s:
            s.sendall(struct.pack(">HHHBBHH", 1, 0, 6, 1, 4, 45395, 1))
            assert len(_recv_exactly(s, 11)) == 11         # answered: the server has it
            emu.inject("drop", duration=1.0)
            assert s.recv(1) == b""                        # closed by the terminal
        with socket.create_connection(("127.0.0.1", emu.port), timeout=5.0) as s:
            assert s.recv(1) == b""                        # refused while dropped
        assert wait_for(lambda: "drop" not in emu.active)
        c = client(emu)
        assert not c.read_input_registers(45395, count=1, device_id=1).isError()
        c.close()
        assert emu.fault_counts == {"drop": 1}
        assert emu.counters["dropped_connections"] == 1 and emu.counters["refused_connections"] >= 1


def test_fault_silence_never_answers():
    with emulator() as emu:
        c = client(emu, timeout=0.5)
        emu.inject("silence")
        with pytest.raises(ModbusException):
            r = c.read_input_registers(45395, count=1, device_id=1)
            if r.isError():   # pymodbus may return the timeout as an error object
                raise ModbusException(str(r))
        assert emu.counters["silenced"] >= 1
        emu.clear()
        c.close()
        c = client(emu)
        assert not c.read_input_registers(45395, count=1, device_id=1).isError()
        c.close()


@pytest.mark.parametrize("params, code", [({}, 4), ({"code": 6}, 6)])
def test_fault_exception_code(params, code):
    with emulator() as emu:
        c = client(emu)
        emu.inject("exception", **params)
        for r in (c.read_input_registers(45395, count=1, device_id=1),
                  c.write_registers(40003, [10], device_id=1)):
            assert r.isError() and r.exception_code == code
        emu.clear("exception")
        assert not c.read_input_registers(45395, count=1, device_id=1).isError()
        assert emu.counters["fault_exceptions"] == 2
        c.close()


def test_fault_slow_answers_after_the_delay():
    delay = 0.3
    with emulator() as emu:
        c = client(emu)
        emu.inject("slow", delay=delay)
        t0 = time.monotonic()
        r = c.read_input_registers(45395, count=1, device_id=1)
        assert not r.isError()
        assert time.monotonic() - t0 >= delay              # never earlier
        emu.clear()
        assert emu.counters["delayed"] == 1
        c.close()


def _settled(emu, value, k=0, tol=0.05):
    return wait_for(lambda: abs(emu.pressures()[k] - value) < tol)


def test_physical_faults_leak_burst_supply_loss():
    with emulator(valves=3) as emu:
        c = client(emu)
        assert not c.write_registers(40003, [1000, 2000, 3000], device_id=1).isError()
        assert _settled(emu, 300.0, k=2)
        emu.inject("leak", valve=1, fraction=0.25)
        assert _settled(emu, 150.0, k=1)                   # 25 % below 200
        assert emu.pressures()[0] == pytest.approx(100.0, abs=0.05)
        assert wait_for(lambda: read_inputs(c, 45395 + 3, 2) == [1500, 2000])  # actual low, setpoint as written
        emu.inject("burst", valve=0)
        assert _settled(emu, 0.0, k=0)
        emu.inject("supply_loss", supply=120.0)
        assert _settled(emu, 120.0, k=2) and _settled(emu, 120.0, k=1)
        emu.clear()
        assert _settled(emu, 100.0, k=0) and _settled(emu, 200.0, k=1) and _settled(emu, 300.0, k=2)
        assert emu.fault_counts == {"leak": 1, "burst": 1, "supply_loss": 1}
        c.close()


def test_fault_spec_parsing():
    f = parse_fault("leak@2.5:3,valve=4,fraction=0.3")
    assert (f.kind, f.at, f.duration, f.params) == ("leak", 2.5, 3.0, {"valve": 4, "fraction": 0.3})
    assert parse_fault("drop@1").duration is None
    assert parse_fault("exception@0:1").params == {"code": 4}
    for bad in ("leak", "bogus@1", "slow@x", "leak@1,valve", "slow@1,speed=3", "drop@1:-2"):
        with pytest.raises(FaultError):
            parse_fault(bad)


# ---- LCM ----------------------------------------------------------------------------
def test_publishes_terminal_pressures(netns):
    bus = Bus(netns)
    got = bus.collect("SOFTARM_TERMINAL_PRESSURES", terminal_pressures_t)
    with emulator(valves=3, lcm_url=netns, publish_rate=500.0) as emu:
        c = client(emu)
        assert not c.write_registers(40003, [500, 1000, 1500], device_id=1).isError()
        assert bus.wait_until(lambda: got and got[-1].pressures[2] > 149.9, timeout=WAIT)
        c.close()
    assert all(m.num_valves == 3 for m in got)
    assert got[-1].pressures == pytest.approx([50.0, 100.0, 150.0], abs=0.1)
    assert all(b.utime >= a.utime for a, b in zip(got, got[1:]))
    assert len(got) >= 20
    bus.close()


# ---- the CLI ------------------------------------------------------------------------
def _cli(*args):
    return [sys.executable, "-u", "-m", "softarm.cli", *args]


def _wait_listening(proc):
    """The start-up line: '... listening on 127.0.0.1:PORT; ...' -> PORT."""
    line = proc.stdout.readline()
    port = listening_port(line)
    assert port is not None and port > 0, line + proc.stderr.read()
    return port


def test_cli_starts_listens_injects_and_exits_0_on_sigterm(netns, tmp_path):
    bus = Bus(netns)
    got = bus.collect("SOFTARM_TERMINAL_PRESSURES", terminal_pressures_t)
    proc = subprocess.Popen(_cli("emulate-valves", "--profile", "festo_vtem", "--port", "0", "--valves", "4",
                                 "--lcm-url", netns, "--fault", "exception@0:600"),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = _wait_listening(proc)
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=2.0, retries=0)
        assert c.connect()
        # the fault scheduled at t = 0 (it may begin just after the first request)
        def error_response():
            r = c.read_input_registers(45392, count=6, device_id=1)
            return r if r.isError() else None

        r = wait_for(error_response)
        assert r is not None and r.exception_code == 4
        assert bus.wait_until(lambda: got, timeout=WAIT)
        assert got[0].num_valves == 4
        c.close()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=WAIT) == 0
        err = proc.stderr.read()
        assert "fault exception" in err and "started" in err, err
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        bus.close()


VALVES_YAML = """\
terminal:
  host: 127.0.0.1
  port: 0
  unit_id: 3
  profile: generic
  scale: 10.0
  offset: 0.0
  generic:
    setpoint_address: 10
    actual_address: 20
    range: [0.0, 200.0]
chambers:
  valves: [0, 1, 2, 3, 5, 4]
limits:
  max_pressure: 120.0
"""


def test_cli_takes_the_bridge_config(netns, tmp_path):
    path = tmp_path / "valves.yaml"
    path.write_text(VALVES_YAML)
    proc = subprocess.Popen(_cli("emulate-valves", "--config", str(path), "--lcm-url", netns),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        port = _wait_listening(proc)
        c = ModbusTcpClient("127.0.0.1", port=port, timeout=2.0, retries=0)
        assert c.connect()
        assert not c.write_registers(10, [100] * 6, device_id=3).isError()   # 6 valves, unit 3
        r = c.write_registers(10, [100] * 7, device_id=3)
        assert r.isError() and r.exception_code == 2
        assert not c.read_input_registers(20, count=6, device_id=3).isError()
        c.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=WAIT) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


@pytest.mark.parametrize("args, key", [
    (["--profile", "festo_cpx", "--port", "0", "--fault", "flood@1"], "fault kind 'flood'"),
    (["--profile", "festo_vtem", "--port", "0", "--valves", "0"], "valves"),
    (["--profile", "festo_cpx", "--port", "0", "--valves", "2", "--fault", "burst@1,valve=2"], "valve 2"),
])
def test_cli_bad_options_exit_2(args, key):
    done = subprocess.run(_cli("emulate-valves", *args, "--lcm-url", "udpm://239.255.76.67:7667?ttl=0"),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and key in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_cli_config_unknown_key_exit_2(tmp_path):
    path = tmp_path / "valves.yaml"
    path.write_text(VALVES_YAML.replace("actual_address: 20", "actual_adress: 20"))
    done = subprocess.run(_cli("emulate-valves", "--config", str(path)), capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 2 and "terminal.generic.actual_adress" in done.stderr, done.stderr


# ---- softarm estop ------------------------------------------------------------------
@pytest.mark.parametrize("reset", [False, True])
def test_estop_is_received_on_the_bus(netns, reset):
    bus = Bus(netns)
    got = bus.collect("SOFTARM_ESTOP", estop_t)
    done = subprocess.run(_cli("estop", *(["--reset"] if reset else []), "--lcm-url", netns),
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert bus.wait_until(lambda: got, timeout=WAIT)
    bus.handle(0.2)
    action = estop_t.ACTION_RESET if reset else estop_t.ACTION_STOP
    assert {m.action for m in got} == {action}
    assert len({m.utime for m in got}) == 1                  # repeats of one request
    user = os.environ.get("USER") or ""
    assert "@" in got[0].source and got[0].source.startswith(user)
    assert ("RESET" if reset else "STOP") in done.stdout
    bus.close()


# ---- libmodbus, the bridge's client library ----------------------------------------
def _libmodbus():
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("modbus")
    if name is None:
        pytest.skip("libmodbus is not installed (scripts/setup.sh installs libmodbus-dev)")
    lib = ctypes.CDLL(name, use_errno=True)
    lib.modbus_new_tcp.restype = ctypes.c_void_p
    lib.modbus_new_tcp.argtypes = [ctypes.c_char_p, ctypes.c_int]
    for f in ("modbus_connect", "modbus_close", "modbus_free"):
        getattr(lib, f).argtypes = [ctypes.c_void_p]
    lib.modbus_set_slave.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.modbus_set_response_timeout.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32]
    lib.modbus_write_registers.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                                           ctypes.POINTER(ctypes.c_uint16)]
    lib.modbus_write_register.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint16]
    for f in ("modbus_read_registers", "modbus_read_input_registers"):
        getattr(lib, f).argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_int,
                                    ctypes.POINTER(ctypes.c_uint16)]
    return lib, ctypes


@pytest.mark.parametrize("profile", ["festo_cpx", "festo_vtem"])
def test_libmodbus_client_cycles(profile):
    """The bridge's cycle (one FC16 write + one FC4 read) from libmodbus itself, 200 times."""
    lib, ctypes = _libmodbus()
    with emulator(profile, valves=4, start_delay=0.0) as emu:
        ctx = lib.modbus_new_tcp(b"127.0.0.1", emu.port)
        assert ctx
        try:
            assert lib.modbus_set_slave(ctx, 1) == 0
            assert lib.modbus_set_response_timeout(ctx, 2, 0) == 0
            assert lib.modbus_connect(ctx) == 0, os.strerror(ctypes.get_errno())
            if profile == "festo_cpx":
                out, values, inp, count = 40003, [1000, 1100, 1200, 1300], 45395, 12
            else:
                assert lib.modbus_write_register(ctx, 40001, 62) == 1
                assert lib.modbus_write_register(ctx, 40004, 62) == 1
                out, values, inp, count = 40001, [195, 1000, 1100, 195, 1200, 1300], 45392, 6
            words = (ctypes.c_uint16 * len(values))(*values)
            dest = (ctypes.c_uint16 * count)()
            for _ in range(200):
                assert lib.modbus_write_registers(ctx, out, len(values), words) == len(values)
                assert lib.modbus_read_input_registers(ctx, inp, count, dest) == count
            assert lib.modbus_read_registers(ctx, out, len(values), dest) == len(values)
            assert list(dest)[:len(values)] == values
            # an exception reaches libmodbus as one (errno EMBXILADD = 112345678 + 2)
            assert lib.modbus_write_register(ctx, inp, 1) == -1
            assert ctypes.get_errno() == 112345678 + 2
        finally:
            lib.modbus_close(ctx)
            lib.modbus_free(ctx)
        assert emu.counters["answered"] >= 400
