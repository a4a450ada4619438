"""The whole valve chain, for real: daemon → SOFTARM_VALVE_CMD → softarm-valves → Modbus TCP →
the terminal emulator → SOFTARM_TERMINAL_PRESSURES → plant, in a private network namespace.

- config/scenarios/valve_terminal.yaml through the harness: the paper's cosine
  tracking through both Festo profiles, E within 25 % of the direct path's;
- the daemon watching the bridge: a leak and a lost supply injected in the
  emulator while the arm tracks are FAULTs naming the chamber; the emulator
  going away is a stale bridge; restarted on its port, the bridge reconnects
  and the arm can track again.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from daemon_support import (CONTROLLER_CONFIG, PLANT_CONFIG, S, WALL_DAEMON_ARGS, WALL_PLANT_PRIORITY,
                            fifo_permitted, session_fixture)
from harness_support import REPO, require_binaries
from lcm_netns import LCM_URL, find_binary, netns  # noqa: F401 (fixture)
from softarm.harness import Harness
from softarm.valve_state_t import valve_state_t as VS

HERE = Path(__file__).resolve().parent


def test_valve_terminal_scenario_tracks_through_both_festo_profiles(netns, tmp_path):  # noqa: F811
    require_binaries()
    find_binary("softarm-valves")
    result = Harness(tmp_path / "runs", progress=lambda line: None, plots=False).run(
        REPO / "config" / "scenarios" / "valve_terminal.yaml")
    assert result.passed, result.checks
    direct = result.runs["direct"].metrics
    assert direct["valves"] == "direct"
    for profile in ("festo_cpx", "festo_vtem"):
        m = result.runs[profile].metrics
        assert m["valves"] == profile
        assert abs(m["E"] - direct["E"]) <= 0.25 * direct["E"], (profile, m["E"], direct["E"])
        counters = m["valve_bridge_counters"]
        # The bridge applied the daemon's commands, about one per cycle for 20 s.
        assert counters["commands_applied"] > 2000, counters
        assert counters["rejected_size"] == counters["rejected_nonfinite"] == counters["rejected_range"] == 0
        assert not m["faults"], m["faults"]
    assert {c["run"] for c in result.checks} == {"festo_cpx", "festo_vtem"}


# ---- faults injected in the emulator reach the daemon ---------------------------------------------
@pytest.fixture
def session(netns, tmp_path):  # noqa: F811 (the fixture above)
    yield from session_fixture(netns, tmp_path)


class Emulator:
    """tests/python/valve_emulator_process.py: the emulator in a process of its own, steered on stdin."""

    def __init__(self, tmp_path: Path, port: int = 0):
        argv = [sys.executable, str(HERE / "valve_emulator_process.py"), "festo_cpx", str(port), LCM_URL]
        if fifo_permitted():
            argv = ["chrt", "-f", "12", *argv]
        self.stderr = open(tmp_path / f"emulator-{time.monotonic_ns()}.stderr", "wb")
        self.proc = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self.stderr,
                                     text=True)
        line = self.proc.stdout.readline()
        assert line.startswith("port "), f"the emulator did not start: {line!r}"
        self.port = int(line.split()[1])

    def command(self, **command) -> None:
        self.proc.stdin.write(json.dumps(command) + "\n")
        self.proc.stdin.flush()
        assert self.proc.stdout.readline().strip() == "ok"

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.stderr.close()


def _configs(tmp_path: Path, port: int):
    bridge = yaml.safe_load((REPO / "config" / "valves.yaml").read_text())
    bridge["terminal"]["port"] = port
    bridge_path = tmp_path / "valves.yaml"
    bridge_path.write_text(yaml.safe_dump(bridge, sort_keys=False))
    controller = yaml.safe_load(CONTROLLER_CONFIG.read_text())
    controller["robot_file"] = str((CONTROLLER_CONFIG.parent / controller["robot_file"]).resolve())
    controller["controller"]["rate"] = 200.0  # real time on a shared machine, as the scenario
    controller["controller"]["safety"]["mocap_timeout"] = 0.5
    controller["controller"]["valves"].update({"monitor": True, "timeout": 0.5})
    controller_path = tmp_path / "controller.yaml"
    controller_path.write_text(yaml.safe_dump(controller, sort_keys=False))
    plant = yaml.safe_load(PLANT_CONFIG.read_text())
    plant["plant"]["valves"]["input"] = "terminal"
    plant["surfaces"] = [{"name": "out_of_reach", "type": "circle", "center": [0.0, -2.0], "radius": 0.1}]
    plant_path = tmp_path / "plant.yaml"
    plant_path.write_text(yaml.safe_dump(plant, sort_keys=False))
    return bridge_path, controller_path, plant_path


def test_leak_supply_loss_and_a_lost_terminal_reach_the_daemon(session, tmp_path):
    require_binaries()
    from softarm.client import Client

    emulator = Emulator(tmp_path)
    try:
        bridge, controller, plant = _configs(tmp_path, emulator.port)
        states = session.bus.collect("SOFTARM_VALVE_STATE", VS)
        argv = [find_binary("softarm-valves"), "--config", bridge]
        session.procs.start("bridge", ["chrt", "-f", "18", *argv] if fifo_permitted() else argv)
        assert session.bus.wait_until(lambda: states and states[-1].connection == VS.CONNECTION_RUNNING, 15.0), \
            f"no cyclic exchange of the bridge with the emulator\n{session.procs.describe()}"
        session.start_daemon(controller, clock_mode="wall", extra_args=WALL_DAEMON_ARGS)
        session.start_plant(plant, clock_mode="wall", fifo_priority=WALL_PLANT_PRIORITY)
        session.wait_status(lambda s: s.mocap_age < 0.1, 15.0, "a fresh estimate")
        with Client(LCM_URL, config=controller, timeout=5.0) as arm:

            def track_then(what: str, fault: dict, reason: str) -> str:
                arm.curvature(constant=0.1)
                session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, f"TRACKING before the {what}")
                emulator.command(op="inject", **fault)
                st = session.wait_status(lambda s: s.state == S.STATE_FAULT, 10.0, f"FAULT on the {what}")
                assert reason in st.fault_reason, st.fault_reason
                emulator.command(op="clear")
                session.wait_status(lambda s: s.state != S.STATE_FAULT, 10.0, f"recovery after the {what}")
                return st.fault_reason

            leak = track_then("leak", {"kind": "leak", "params": {"valve": 2, "fraction": 0.6}},
                              "chamber 2 (segment 2 a)")
            assert "leak, burst or lost supply" in leak
            track_then("lost supply", {"kind": "supply_loss", "params": {"supply": 0.0}},
                       "leak, burst or lost supply")

            # The terminal goes away: the bridge reconnects with back-off, the daemon sees it stale.
            arm.curvature(constant=0.1)
            session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING before the loss")
            port = emulator.port
            emulator.stop()
            st = session.wait_status(lambda s: s.state == S.STATE_FAULT, 10.0, "FAULT on the lost terminal")
            assert "valve bridge stale" in st.fault_reason, st.fault_reason
            session.wait(lambda: states[-1].connection == VS.CONNECTION_RECONNECTING, 5.0, "RECONNECTING")
            emulator = Emulator(tmp_path, port)
            session.wait(lambda: states[-1].connection == VS.CONNECTION_RUNNING, 15.0, "the bridge back")
            session.wait_status(lambda s: s.state != S.STATE_FAULT, 10.0, "recovery once the bridge is fresh")
            arm.curvature(constant=0.1)
            session.wait_status(lambda s: s.state == S.STATE_TRACKING, 5.0, "TRACKING again")
        counters = dict(zip(states[-1].counter_names, states[-1].counter_values))
        assert counters["disconnects"] >= 1 and counters["reconnects"] >= 1, counters
    finally:
        emulator.stop()
