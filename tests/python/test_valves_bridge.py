"""softarm-valves, the real binary over real LCM (private netns) and real TCP.

The terminal is tests/python/modbus_reference_server.py: a Modbus TCP server
written from the protocol, independent of libmodbus and of the emulator, that
records what arrives (function code, address, words, receipt time). The
references are docs/VALVES.md's register map (festo_cpx: setpoints in one FC16
at 40001 + 2, mbar = 10 x kPa) and SPEC 11's safety rules:

- no valid command for command_timeout -> vent written, reported (source);
- SOFTARM_ESTOP latches: vent within one cycle, every command ignored until
  a RESET;
- bad commands and over-limit pressures never reach the terminal, counted;
- a lost connection: counted, VALVE_STATE keeps coming every cycle
  (RECONNECTING), commands keep being received; reconnect and resume;
- SIGTERM: vent, the profile's shut-down sequence (VTEM: 0 kPa for
  exhaust_time, end mode 61), exit 0; a VTEM that never acknowledges -> exit 1
  naming the slot and its status word;
- bad configs exit 2 with one line naming the key;
- no heap allocation in the cycle after start-up (LD_PRELOAD counter).

Timing verdicts carry slack for a busy machine (the bound is the rule plus
0.15 s); the orders, words and counts are exact.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import time
from pathlib import Path
from typing import Dict, List

import pytest

from softarm.estop_t import estop_t
from softarm.valve_command_t import valve_command_t
from softarm.valve_state_t import valve_state_t
from softarm.valves_startup_t import valves_startup_t

from lcm_netns import LCM_URL, Bus, Processes, build_dir, find_binary, netns  # noqa: F401 (fixture)
from modbus_reference_server import ReferenceModbusServer, play_vtem

N = 4
VENT = 50.0
CMD, STATE, ESTOP = "SOFTARM_VALVE_CMD", "SOFTARM_VALVE_STATE", "SOFTARM_ESTOP"
STARTUP = "SOFTARM_VALVES_STARTUP"
S = valve_state_t
CPX_OUT = 40001 + 2
SLACK = 0.15  # [s] scheduling slack of this shared machine


def bridge_binary() -> str:
    return find_binary("softarm-valves")


def config(port: int, profile: str = "festo_cpx", **overrides) -> Dict:
    c = {
        "terminal": {"host": "127.0.0.1", "port": port, "profile": profile, "rate": 100.0,
                     "response_timeout": 0.2},
        "chambers": {"valves": list(range(N))},
        "limits": {"max_pressure": 150.0, "slew_rate": 1e6, "vent_pressure": VENT},
        "safety": {"command_timeout": 0.1, "reconnect_initial": 0.05, "reconnect_max": 0.2},
        "lcm": {"url": LCM_URL},
    }
    for dotted, value in overrides.items():
        node = c
        keys = dotted.split(".")
        for k in keys[:-1]:
            node = node.setdefault(k, {})
        node[keys[-1]] = value
    return c


def write(path: Path, document: Dict) -> Path:
    path.write_text(json.dumps(document))  # JSON is YAML
    return path


def command(pressures, seq: int = 0) -> valve_command_t:
    m = valve_command_t()
    m.utime = int(time.time() * 1e6)
    m.seq = seq
    m.mode = valve_command_t.MODE_CONTROL
    m.pressures = list(pressures)
    m.num_chambers = len(m.pressures)
    m.mocap_utime = 0
    return m


def estop(action: int) -> estop_t:
    m = estop_t()
    m.utime = int(time.time() * 1e6)
    m.action = action
    m.source = "test"
    return m


def counters(state: valve_state_t) -> Dict[str, int]:
    return dict(zip(state.counter_names, state.counter_values))


def words(kpa: float) -> tuple:
    return (round(kpa * 10),) * N


class Rig:
    def __init__(self, tmp_path: Path, document: Dict, server: ReferenceModbusServer, env=None):
        self.server = server
        self.procs = Processes(tmp_path)
        self.bus = Bus()
        self.states: List = self.bus.collect(STATE, valve_state_t, with_time=True)
        self.startups: List = self.bus.collect(STARTUP, valves_startup_t)
        path = write(tmp_path / "valves.yaml", document)
        self.config_path = Path(path)
        self.procs.start("valves", [bridge_binary(), "--config", path], extra_env=env)

    def alive(self) -> bool:
        return self.procs.procs["valves"].poll() is None

    def wait(self, predicate, timeout: float = 10.0) -> bool:
        return self.bus.wait_until(predicate, timeout, alive=self.alive)

    def running(self) -> bool:
        return bool(self.states) and self.states[-1][1].connection == S.CONNECTION_RUNNING

    def send(self, pressures, seq: int = 0) -> float:
        self.bus.publish(CMD, command(pressures, seq))
        return time.monotonic()

    def stream(self, pressures, seconds: float, rate: float = 100.0) -> float:
        """Sends the command at `rate` for `seconds`; returns the time of the last send."""
        end = time.monotonic() + seconds
        seq, last = 0, 0.0
        while time.monotonic() < end:
            last = self.send(pressures, seq)
            seq += 1
            self.bus.handle(1.0 / rate)
        self.sent = seq
        return last

    def last(self) -> valve_state_t:
        return self.states[-1][1]

    def describe(self) -> str:
        return self.procs.describe()

    def close(self) -> None:
        self.procs.stop_all()
        self.bus.close()
        self.server.close()


@pytest.fixture
def rig_factory(netns, tmp_path):
    rigs = []

    def make(document=None, server=None, env=None, **overrides):
        server = server or ReferenceModbusServer()
        rig = Rig(tmp_path, document or config(server.port, **overrides), server, env)
        rigs.append(rig)
        return rig

    yield make
    for r in rigs:
        r.close()


# ---- configs -------------------------------------------------------------------------------
BAD_CONFIGS = [
    ("terminal.host", lambda c: c["terminal"].pop("host")),
    ("terminal.festo_cpx.output_offset", lambda c: c["terminal"].update(festo_cpx={"output_offset": -1})),
    ("terminal.festo_cpx.bogus", lambda c: c["terminal"].update(festo_cpx={"bogus": 1})),
    ("terminal.festo_cpx.write_function", lambda c: c["terminal"].update(festo_cpx={"write_function": 5})),
    ("terminal.festo_vtem", lambda c: c["terminal"].update(festo_vtem={})),
    ("terminal.rate", lambda c: c["terminal"].update(rate=0)),
    ("terminal.profile", lambda c: c["terminal"].update(profile="siemens")),
    ("terminal.generic", lambda c: c["terminal"].update(profile="generic")),
    ("chambers.valves[1]", lambda c: c["chambers"].update(valves=[0, 0, 2, 3])),
    ("limits.max_pressure", lambda c: c["limits"].update(max_pressure=[100, 100])),
    ("limits.vent_pressure", lambda c: c["limits"].update(vent_pressure=200.0)),
    ("limits.slew_rate", lambda c: c["limits"].pop("slew_rate")),
    ("safety.reconnect_max", lambda c: c["safety"].update(reconnect_max=0.01)),
    ("lcm.url", lambda c: c["lcm"].update(url="nope")),
    ("surprise", lambda c: c.update(surprise=1)),
]


@pytest.mark.parametrize("key,mutate", BAD_CONFIGS, ids=[k for k, _ in BAD_CONFIGS])
def test_bad_config_exits_2_naming_the_key(tmp_path, key, mutate):
    c = config(1502)
    mutate(c)
    done = subprocess.run([bridge_binary(), "--config", str(write(tmp_path / "v.yaml", c))],
                          capture_output=True, text=True, timeout=30)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert f": {key}:" in lines[0], lines[0]


def test_print_config_reads_back_to_itself(tmp_path):
    first = subprocess.run([bridge_binary(), "--config", str(Path(__file__).parents[2] / "config/valves.yaml"),
                            "--print-config"], capture_output=True, text=True, check=True).stdout
    assert "output_offset: 2" in first and "host: \"127.0.0.1\"" in first
    (tmp_path / "again.yaml").write_text(first)
    again = subprocess.run([bridge_binary(), "--config", str(tmp_path / "again.yaml"), "--print-config"],
                           capture_output=True, text=True, check=True).stdout
    assert again.splitlines()[1:] == first.splitlines()[1:]


# ---- the cycle, command timeout ----------------------------------------------------------
def test_commands_reach_the_registers_and_timeout_vents(rig_factory):
    rig = rig_factory()
    assert rig.wait(rig.running), rig.describe()
    for k in range(N):
        rig.server.inputs[45392 + 3 + 3 * k] = 700 + k  # actual of valve k [mbar]
    last_send = rig.stream([80.0, 81.0, 82.5, 83.0], 0.5)
    writes = rig.server.writes()
    assert all(w.function == 16 and w.address == CPX_OUT and w.count == N for w in writes)
    assert (800, 810, 825, 830) in {w.values for w in writes}
    assert rig.wait(lambda: rig.last().source == S.SOURCE_VENT_TIMEOUT, 5.0), rig.describe()
    # The vent's first write: after command_timeout, within command_timeout + one cycle.
    vent = [w for w in rig.server.writes() if w.t > last_send and w.values == words(VENT)]
    assert vent, rig.describe()
    late = vent[0].t - last_send
    assert 0.1 - 0.02 <= late <= 0.1 + 0.01 + SLACK, late
    s = rig.last()
    assert s.command_seq == -1 and list(s.setpoints) == [VENT] * N
    assert list(s.actual) == pytest.approx([70.0, 70.1, 70.2, 70.3])
    c = counters(s)
    assert c["command_timeouts"] == 1 and c["rejected_size"] == 0


def test_startup_message_says_which_bridge_drives_which_terminal(rig_factory):
    import os
    import socket

    from softarm import __version__

    rig = rig_factory()
    assert rig.wait(lambda: bool(rig.startups) and rig.running()), rig.describe()
    assert len(rig.startups) == 1
    m = rig.startups[0]
    assert (m.profile, m.terminal, m.unit_id, m.num_chambers) == ("festo_cpx", f"127.0.0.1:{rig.server.port}", 1, N)
    assert m.rate == pytest.approx(config(rig.server.port)["terminal"]["rate"])
    assert m.version == __version__ and m.config_path == str(rig.config_path.resolve())
    assert m.pid == rig.procs.procs["valves"].pid and m.host == socket.gethostname()
    assert abs(m.utime / 1e6 - time.time()) < 60.0 and os.path.isabs(m.config_path)


# ---- e-stop ----------------------------------------------------------------------------------
def test_estop_latches_vents_within_a_cycle_and_ignores_commands_until_reset(rig_factory):
    rig = rig_factory(**{"safety.command_timeout": 1.0})
    assert rig.wait(rig.running), rig.describe()
    rig.stream([100.0] * N, 0.3)
    assert words(100.0) in {w.values for w in rig.server.writes()}
    rig.bus.publish(ESTOP, estop(estop_t.ACTION_STOP))
    t_stop = time.monotonic()
    rig.stream([120.0] * N, 0.5)  # ignored: latched
    after = [w for w in rig.server.writes() if w.t > t_stop]
    # A cycle already past its LCM drain when the e-stop came writes the
    # command once more; the next one vents.
    vents = [i for i, w in enumerate(after) if w.values == words(VENT)]
    assert vents and vents[0] <= 1, after[:3]
    first_vent = after[vents[0]]
    assert first_vent.t - t_stop <= 0.01 + SLACK
    assert all(w.values == words(VENT) for w in after if w.t > first_vent.t)
    assert words(120.0) not in {w.values for w in rig.server.writes()}
    s = rig.last()
    assert s.estop_latched and s.source == S.SOURCE_VENT_ESTOP
    assert counters(s)["ignored_estop"] > 10 and counters(s)["estops"] == 1
    rig.bus.publish(ESTOP, estop(estop_t.ACTION_RESET))
    rig.bus.handle(0.1)
    rig.stream([120.0] * N, 0.3)
    assert words(120.0) in {w.values for w in rig.server.writes()}, rig.describe()
    assert not rig.last().estop_latched and counters(rig.last())["estop_resets"] == 1


# ---- bad commands ----------------------------------------------------------------------------
def test_bad_and_over_limit_commands_never_reach_the_terminal(rig_factory):
    rig = rig_factory(**{"limits.max_pressure": [150.0, 150.0, 150.0, 90.0], "safety.command_timeout": 2.0})
    assert rig.wait(rig.running), rig.describe()
    rig.stream([60.0] * N, 0.2)
    bad = [
        [60.0] * (N - 1),                 # size
        [60.0] * (N + 2),                 # size
        [60.0, math.nan, 60.0, 60.0],     # non-finite
        [60.0, math.inf, 60.0, 60.0],
        [60.0, 60.0, 60.0, 95.0],         # above chamber 3's max_pressure (90)
        [-1.0, 60.0, 60.0, 60.0],         # below 0
        [151.0, 60.0, 60.0, 60.0],
    ]
    for p in bad:
        rig.send(p)
        rig.bus.handle(0.02)
    rig.bus.publish(CMD, b"\x00" * 40)    # malformed
    rig.bus.handle(0.3)
    values = {w.values for w in rig.server.writes()}
    assert values <= {words(VENT), words(60.0)}, values
    c = counters(rig.last())
    assert (c["rejected_size"], c["rejected_nonfinite"], c["rejected_range"], c["rejected_malformed"]) == (2, 2, 3, 1), c
    assert rig.last().source == S.SOURCE_COMMAND  # the previous valid command stays in force


# ---- connection loss ------------------------------------------------------------------------
def test_lost_connection_keeps_lcm_served_and_reconnects(rig_factory):
    rig = rig_factory(**{"safety.command_timeout": 5.0})
    assert rig.wait(rig.running), rig.describe()
    rig.stream([70.0] * N, 0.2)
    rig.server.drop()
    assert rig.wait(lambda: rig.last().connection == S.CONNECTION_RECONNECTING, 5.0), rig.describe()
    n0, received0 = len(rig.states), counters(rig.last())["commands_received"]
    rig.stream([75.0] * N, 0.5)
    during = [s for _, s in rig.states[n0:]]
    assert len(during) >= 20, len(during)  # ~50 at 100 Hz: published every cycle while down
    assert all(s.connection == S.CONNECTION_RECONNECTING for s in during)
    assert all(all(math.isnan(a) for a in s.actual) for s in during)
    rig.bus.handle(0.1)  # the states of the cycles that took the last commands
    assert counters(rig.last())["commands_received"] - received0 == rig.sent
    assert counters(rig.last())["disconnects"] == 1
    rig.server.restore()
    assert rig.wait(rig.running, 5.0), rig.describe()
    t = time.monotonic()
    rig.stream([75.0] * N, 0.2)
    assert any(w.values == words(75.0) for w in rig.server.writes() if w.t > t)
    assert counters(rig.last())["reconnects"] == 1


def test_exceptions_and_slow_answers_are_counted_without_stalling_lcm(rig_factory):
    rig = rig_factory(**{"safety.command_timeout": 5.0, "terminal.response_timeout": 0.02})
    assert rig.wait(rig.running), rig.describe()
    rig.server.exception_code = 4
    n0 = len(rig.states)
    rig.stream([70.0] * N, 0.3)
    rig.server.exception_code = 0
    c = counters(rig.last())
    assert c["modbus_exceptions"] >= 10 and c["write_errors"] >= 10, c
    assert len(rig.states) - n0 >= 15
    assert rig.last().last_error
    rig.server.delay = 0.05  # every answer later than response_timeout
    n1 = len(rig.states)
    rig.stream([70.0] * N, 0.5)
    rig.server.delay = 0.0
    c = counters(rig.last())
    assert c["timeouts"] >= 3, c
    assert len(rig.states) - n1 >= 5  # the LCM side still published
    assert rig.wait(lambda: counters(rig.last())["timeouts"] == c["timeouts"] and rig.running(), 3.0)


# ---- SIGTERM, VTEM --------------------------------------------------------------------------
def test_vtem_start_up_order_and_sigterm_shut_down_sequence(rig_factory):
    server = ReferenceModbusServer()
    server.on_request = play_vtem(slots=2)
    rig = rig_factory(server=server, profile="festo_vtem",
                      **{"terminal.festo_vtem": {"exhaust_time": 0.2}, "safety.command_timeout": 5.0})
    assert rig.wait(rig.running), rig.describe()
    writes = server.writes()
    assert writes[0].values == (62, 0, 0, 62, 0, 0), writes[:3]
    assert writes[1].values == (195, 500, 500, 195, 500, 500), writes[:3]
    acknowledged = [r for r in server.snapshot() if r.function == 4 and r.t < writes[1].t]
    assert acknowledged, "the app starts only after the acknowledge was read back"
    rig.stream([90.0] * N, 0.3)
    assert (195, 900, 900, 195, 900, 900) in {w.values for w in server.writes()}
    t_term = time.monotonic()
    rig.procs.signal("valves", signal.SIGTERM)
    assert rig.procs.wait("valves", 10.0) == 0, rig.describe()
    tail = [w for w in server.writes() if w.t > t_term]
    if tail[0].values == (195, 900, 900, 195, 900, 900):
        tail = tail[1:]  # the cycle the signal interrupted finishes its write first
    assert tail[0].values == (195, 500, 500, 195, 500, 500), tail[:3]  # vent
    exhaust = [w for w in tail[1:-1]]
    assert exhaust and all(w.values == (195, 0, 0, 195, 0, 0) for w in exhaust), tail
    assert tail[-1].values == (61, 0, 0, 61, 0, 0)
    # Held exhaust_time from the first exhaust write (2 ms for the receipt stamps' own jitter).
    assert tail[-1].t - exhaust[0].t >= 0.2 - 0.002


def test_vtem_restart_runs_the_start_up_again_and_resumes(rig_factory):
    server = ReferenceModbusServer()
    server.on_request = play_vtem(slots=2)
    rig = rig_factory(server=server, profile="festo_vtem", **{"safety.command_timeout": 5.0})
    assert rig.wait(rig.running), rig.describe()
    rig.stream([90.0] * N, 0.2)
    server.drop()
    for s in range(2):
        server.inputs[45392 + 3 * s] = 0  # the restarted terminal: no app running
    assert rig.wait(lambda: rig.last().connection == S.CONNECTION_RECONNECTING, 5.0), rig.describe()
    t_back = time.monotonic()
    server.restore()
    assert rig.wait(rig.running, 5.0), rig.describe()
    after = [w.values for w in server.writes() if w.t > t_back]
    assert after[0] == (62, 0, 0, 62, 0, 0), after[:3]           # acknowledge first
    assert after[1] == (195, 500, 500, 195, 500, 500), after[:3]  # app start with the vent
    t = time.monotonic()
    rig.stream([90.0] * N, 0.2)
    assert (195, 900, 900, 195, 900, 900) in {w.values for w in server.writes() if w.t > t}
    assert counters(rig.last())["reconnects"] == 1 and counters(rig.last())["disconnects"] == 1


def test_vtem_that_never_acknowledges_exits_1_naming_the_slot(rig_factory):
    rig = rig_factory(profile="festo_vtem", **{"terminal.festo_vtem": {"acknowledge_timeout": 0.2}})
    assert rig.procs.wait("valves", 10.0) == 1, rig.describe()
    err = rig.procs.stderr("valves")
    assert "slot 0" in err and "status word 0" in err, err


# ---- allocation ----------------------------------------------------------------------------
def test_cycle_does_not_allocate(rig_factory):
    preload = build_dir() / "libsoftarm_alloc_preload.so"
    if not preload.is_file():
        pytest.skip(f"{preload} is not built")
    rig = rig_factory(env={"LD_PRELOAD": str(preload)}, **{"safety.command_timeout": 0.05})
    assert rig.wait(rig.running), rig.describe()
    assert "heap_allocations" in counters(rig.last()), "the bridge did not find the preload's counter"
    rig.stream([80.0] * N, 0.3)
    rig.bus.publish(ESTOP, estop(estop_t.ACTION_STOP))
    rig.stream([80.0, math.nan, 1.0, 2.0], 0.2)
    rig.bus.publish(ESTOP, estop(estop_t.ACTION_RESET))
    rig.stream([80.0] * (N + 1), 0.2)
    rig.stream([70.0] * N, 0.2)
    rig.bus.handle(0.2)  # and a command timeout
    c = counters(rig.last())
    assert c["cycles"] > 50 and c["rejected_size"] > 0 and c["command_timeouts"] >= 1, c
    assert c["heap_allocations"] == 0, c


# ---- sd_notify ------------------------------------------------------------------------------
def test_sd_notify_ready_watchdog_stopping(rig_factory, tmp_path):
    import socket as socket_module

    path = str(tmp_path / "notify.sock")
    sock = socket_module.socket(socket_module.AF_UNIX, socket_module.SOCK_DGRAM)
    sock.bind(path)
    sock.settimeout(0.1)
    rig = rig_factory(env={"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "200000"})
    seen: List[str] = []

    def receive_until(text: str, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                seen.extend(sock.recv(4096).decode().split("\n"))
            except socket_module.timeout:
                pass
            if text in seen:
                return True
        return False

    assert receive_until("READY=1", 10.0), seen
    assert receive_until("WATCHDOG=1", 5.0), seen
    seen.clear()
    assert receive_until("WATCHDOG=1", 5.0), "the cycle keeps pinging"
    rig.procs.signal("valves", signal.SIGTERM)
    assert receive_until("STOPPING=1", 10.0), seen
    assert rig.procs.wait("valves", 10.0) == 0, rig.describe()
    sock.close()
