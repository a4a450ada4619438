"""The valve-terminal chain of a wall-clock harness run (SPEC 11, docs/VALVES.md).

A run with `valves: PROFILE` does not let the plant take the daemon's valve
commands itself: the real bridge, softarm-valves, drives a Modbus TCP valve
terminal — here softarm.emulators.valve_terminal behaving as PROFILE — and the
plant takes the pressures the emulator regulates to (plant.valves.input:
terminal) with no valve lag of its own, the emulator's first-order response
having the plant's time constant: the same valve dynamics as the direct path,
modelled once. The daemon watches the bridge (controller.valves.monitor).

prepare() edits the run's configs and checks the bridge config against the
controller's (chambers, vent pressure) before any process starts; start()
brings the emulator and the bridge up inside the run's network (the bridge is
ready once it reports the cyclic exchange on SOFTARM_VALVE_STATE); stop()
ends them in the order that vents the arm.
"""

from __future__ import annotations

import copy
import socket
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Dict, Optional

import yaml

from softarm.scenario import VALVE_PROFILES, ScenarioError

__all__ = ["ValveChain", "prepare", "free_port"]


@dataclass
class ValveChain:
    profile: str
    bridge_doc: Dict[str, Any]   # softarm-valves' config for this run; host/port set at start
    time_constant: float         # the emulator's valve lag: the plant's own [s]
    chambers: int
    config_path: Optional[Path] = None  # written by start()


def prepare(profile: str, bridge_file: Path, controller_doc: Dict[str, Any], plant_doc: Dict[str, Any],
            n: int, p_bias: float, source: str, key: str) -> ValveChain:
    """The chain of one run; edits controller_doc and plant_doc for it in place."""
    try:
        bridge = yaml.safe_load(Path(bridge_file).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise ScenarioError(f"{source}: valve_bridge: cannot read {bridge_file}: {e}") from None
    if not isinstance(bridge, dict) or not isinstance(bridge.get("terminal"), dict):
        raise ScenarioError(f"{source}: valve_bridge: {bridge_file}: terminal: is missing")
    bridge = copy.deepcopy(bridge)
    terminal = bridge["terminal"]
    terminal["profile"] = profile
    for other in VALVE_PROFILES:  # the bridge takes only the chosen profile's section
        if other != profile:
            terminal.pop(other, None)
    valves = (bridge.get("chambers") or {}).get("valves")
    if not isinstance(valves, list) or len(valves) != 2 * n:
        raise ScenarioError(f"{source}: {key}: {bridge_file}: chambers.valves must map the arm's {2 * n} "
                            f"chambers, got {valves!r}")
    vent = (bridge.get("limits") or {}).get("vent_pressure")
    if not isinstance(vent, (int, float)) or abs(float(vent) - p_bias) > 1e-9:
        raise ScenarioError(f"{source}: {key}: {bridge_file}: limits.vent_pressure is {vent!r} but the "
                            f"controller's p_bias is {p_bias:g} kPa: the bridge's vent must be the daemon's")
    plant_valves = plant_doc["plant"]["valves"]
    plant_valves["input"] = "terminal"
    controller_doc["controller"].setdefault("valves", {})["monitor"] = True
    return ValveChain(profile, bridge, float(plant_valves["time_constant"]), 2 * n)


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (in the run's own network namespace, it stays so)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_listening(port: int, timeout: float, alive: Callable[[], bool]) -> bool:
    """Until something accepts TCP connections on 127.0.0.1:port."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if not alive():
            return False
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.05)
    return False


def write_config(chain: ValveChain, directory: Path, port: int) -> Path:
    doc = copy.deepcopy(chain.bridge_doc)
    doc["terminal"]["host"] = "127.0.0.1"
    doc["terminal"]["port"] = port
    path = directory / "valves.yaml"
    header = (f"# softarm-valves config of this run (profile {chain.profile}), written by the harness:\n"
              f"# the terminal is the emulator on 127.0.0.1:{port}\n")
    path.write_text(header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100))
    chain.config_path = path
    return path


def emulator_argv(chain: ValveChain, port: int, url: str) -> list:
    return [sys.executable, "-m", "softarm", "emulate-valves", "--config", str(chain.config_path),
            "--profile", chain.profile, "--port", str(port), "--time-constant", repr(chain.time_constant),
            "--lcm-url", url]
