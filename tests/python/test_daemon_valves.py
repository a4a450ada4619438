"""softarm-controller watching the valve bridge (controller.valves.monitor).

The real daemon and the real plant in wall-clock mode, in a private network
namespace; the test plays softarm-valves: it publishes valve_state_t every
10 ms whose setpoints are the daemon's newest command and whose actual
pressures are healthy (equal), deviating (a burst chamber at 0 kPa) or absent
(a silent bridge). Healthy: tracking continues. Deviating: FAULT naming the
chamber and values. Silent: FAULT "valve bridge stale". Before the first
state the closed-loop task is refused. Config errors exit 2 naming the key.
"""

from __future__ import annotations

import re
import subprocess
import time

import pytest

from softarm.valve_state_t import valve_state_t

from daemon_support import (N, TASK, WALL_DAEMON_ARGS, WALL_PLANT_PRIORITY, S, Session, V, constant_curvature,
                            controller_binary, counters, edited_controller_config, mocap_frame)
from lcm_netns import netns  # noqa: F401 (fixture)

VALVE_STATE = "SOFTARM_VALVE_STATE"
TIMEOUT = 0.5  # [s] generous: the test's publisher shares a busy machine
TOLERANCE_TIME = 0.3


@pytest.fixture
def session(netns, tmp_path):  # noqa: F811
    s = Session(tmp_path)
    yield s
    s.close()


def channel(status, name):
    return {c.name: c for c in status.channels}[name]


def valve_state(setpoints, actual, cycle: int) -> valve_state_t:
    m = valve_state_t()
    m.utime = int(time.time() * 1e6)
    m.cycle, m.command_seq, m.command_utime = cycle, -1, 0
    m.connection, m.source, m.estop_latched = valve_state_t.CONNECTION_RUNNING, valve_state_t.SOURCE_COMMAND, False
    n = len(setpoints)
    m.num_chambers = n
    m.requested, m.setpoints, m.actual = list(setpoints), list(setpoints), list(actual)
    m.limited = [False] * n
    m.status_word, m.num_valves, m.diagnostics = 0, n, [0] * n
    m.last_error = ""
    m.counter_names, m.counter_values, m.num_counters = ["cycles"], [cycle], 1
    return m


class Bridge:
    """The test as softarm-valves: states every 10 ms while waiting."""

    def __init__(self, session: Session):
        self.session = session
        self.cycle = 0
        self.burst = None  # chamber reading 0 kPa
        self.last_stamp = 0

    def publish(self) -> None:
        commands = self.session.commands
        setpoints = list(commands[-1].pressures) if commands else [50.0] * (2 * N)
        actual = list(setpoints)
        if self.burst is not None:
            actual[self.burst] = 0.0
        m = valve_state(setpoints, actual, self.cycle)
        self.session.send(VALVE_STATE, m)
        self.last_stamp = m.utime
        self.cycle += 1

    def wait_status(self, predicate, timeout: float, what: str):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.publish()
            self.session.bus.handle(0.01)
            if self.session.statuses and predicate(self.session.statuses[-1]):
                return self.session.statuses[-1]
            assert self.session.daemon_alive(), self.session.procs.describe()
        raise AssertionError(f"timed out after {timeout} s waiting for {what}\n{self.session.procs.describe()}")


def test_daemon_watches_the_bridge_healthy_deviating_silent(session, tmp_path):
    config = edited_controller_config(tmp_path, "valves", {
        "controller.valves.monitor": "true",
        "controller.valves.timeout": str(TIMEOUT),
        "controller.valves.tolerance_time": str(TOLERANCE_TIME),
        # Faults here are the valves': a machine stall must not make mocap stale.
        "controller.safety.mocap_timeout": "1.0",
    })
    session.start_daemon(config, "wall", extra_args=WALL_DAEMON_ARGS)
    session.start_plant(clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
    session.wait_status(lambda s: s.mocap_age < 0.05, 10.0, "mocap from the wall-clock plant")

    # No bridge heard yet: the closed-loop task is refused, with the reason.
    first = constant_curvature([-0.1] * N, True, utime=session.now_utime())
    session.send(TASK, first)
    status = session.wait_status(lambda s: s.task_refused_id == first.id, 5.0, "the refusal")
    assert "no valve state" in status.task_refused_reason, status.task_refused_reason
    assert status.state == S.STATE_IDLE

    # Healthy: the task runs and keeps running.
    bridge = Bridge(session)
    bridge.wait_status(lambda s: channel(s, "valves").accepted > 10, 5.0, "valve states accepted")
    task = constant_curvature([-0.1] * N, True, utime=session.now_utime())
    session.send(TASK, task)
    start = bridge.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING")
    # A datagram of another type on the channel: counted, nothing else.
    session.send(VALVE_STATE, mocap_frame(session.now_utime(), [0.0] * N))
    healthy = bridge.wait_status(lambda s: s.utime >= start.utime + 1_500_000, 10.0, "1.5 s of tracking")
    assert healthy.state == S.STATE_TRACKING, healthy.fault_reason
    assert counters(healthy)["valves.bad_fingerprint"] == 1
    assert channel(healthy, "valves").rejected >= 1
    assert counters(healthy)["valves.accepted"] >= 100

    # A burst chamber: FAULT naming it, after more than tolerance_time.
    bridge.burst = 3
    burst_at = time.time()
    fault = bridge.wait_status(lambda s: s.state == S.STATE_FAULT, 5.0, "the deviation FAULT")
    reason = fault.fault_reason
    match = re.fullmatch(r"chamber 3 \(segment 2 b\): actual 0\.0 kPa vs setpoint ([0-9.]+) kPa for "
                         r"([0-9.]+) s: leak, burst or lost supply", reason)
    assert match, reason
    assert float(match.group(1)) > 20.0 and float(match.group(2)) > TOLERANCE_TIME
    assert time.time() - burst_at > TOLERANCE_TIME
    assert counters(fault)["valves.deviation_faults"] == 1
    # The existing FAULT path: VENT commanded, the integrators frozen.
    vent = next(c for c in reversed(session.commands) if c.mode == V.MODE_VENT)
    assert list(vent.pressures) == [50.0] * (2 * N)
    frozen = list(fault.integral_q)
    later = bridge.wait_status(lambda s: s.utime >= fault.utime + 300_000, 5.0, "0.3 s in FAULT")
    assert later.state == S.STATE_FAULT and list(later.integral_q) == frozen

    # Healthy again: automatic recovery to IDLE; a new task tracks.
    bridge.burst = None
    bridge.wait_status(lambda s: s.state == S.STATE_IDLE, 5.0, "recovery to IDLE")
    again = constant_curvature([-0.1] * N, True, utime=session.now_utime())
    session.send(TASK, again)
    bridge.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING again")

    # Silent: FAULT "valve bridge stale" once no state came for the timeout.
    silent_from = bridge.last_stamp
    stale = session.wait_status(lambda s: s.state == S.STATE_FAULT, 10.0, "the stale FAULT")
    assert stale.fault_reason.startswith("valve bridge stale"), stale.fault_reason
    assert "0.500 s" in stale.fault_reason
    fault_cmd = next(c for c in session.commands if c.mode == V.MODE_VENT and c.utime > silent_from)
    # Measured from the receipt, which is after the stamp (within max_clock_skew of it).
    assert fault_cmd.utime - silent_from >= TIMEOUT * 1e6 - 10_000
    assert counters(stale)["valves.stale_faults"] == 1
    assert session.daemon_alive()


def test_monitor_with_the_sim_clock_or_a_bad_key_exits_2(tmp_path):
    config = edited_controller_config(tmp_path, "sim", {"controller.valves.monitor": "true"})
    done = subprocess.run([controller_binary(), "--config", str(config), "--clock", "sim"],
                          capture_output=True, text=True, timeout=10)
    assert done.returncode == 2 and "controller.valves.monitor" in done.stderr, done
    for key, value in (("timeout", "0.0"), ("tolerance", "-3"), ("tolerance_time", "never")):
        bad = edited_controller_config(tmp_path, key, {f"controller.valves.{key}": value})
        done = subprocess.run([controller_binary(), "--config", str(bad), "--print-config"],
                              capture_output=True, text=True, timeout=10)
        assert done.returncode == 2 and f"controller.valves.{key}" in done.stderr, done
        assert len(done.stderr.splitlines()) == 1
