"""`softarm emulate-valves`: run a valve-terminal emulator until SIGINT/SIGTERM (exit 0).

With --config it reads a softarm-valves config file (docs/VALVES.md): the
profile and its section, port, unit id, scale, offset, the number of valves
(the highest valve of `chambers.valves` + 1) and the LCM url and channel
prefix, so bridge and emulator share one register map. Flags given on the
command line win. Prints one line when it listens (with the port), so a
harness can wait for it. A bad option or config key: one line naming it, exit 2.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path
from typing import Dict, Optional

from softarm.commandline import fail

__all__ = ["LISTENING", "add_arguments", "listening_port", "run_from_args"]

LISTENING = "listening on"   # the start-up line contains this, then host:port


def listening_port(line: str) -> Optional[int]:
    """The port of the start-up line (`... listening on 127.0.0.1:PORT; ...`), else None."""
    marker = f"{LISTENING} 127.0.0.1:"
    if marker not in line:
        return None
    digits = line.split(marker, 1)[1].split(";", 1)[0]
    return int(digits) if digits.isdigit() else None


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--profile", choices=("festo_cpx", "festo_vtem", "generic"), default=None,
                   help="terminal profile (default: terminal.profile of --config)")
    p.add_argument("--port", type=int, default=None,
                   help="TCP port on 127.0.0.1, 0 = a free one (default: terminal.port of --config, else 502)")
    p.add_argument("--valves", type=int, default=None,
                   help="number of valves (default: from --config's chambers.valves, else 10)")
    p.add_argument("--unit-id", type=int, default=None, help="Modbus unit id it answers (default 1)")
    p.add_argument("--time-constant", type=float, default=0.02,
                   help="first-order time constant of every valve [s] (default 0.02)")
    p.add_argument("--step", type=float, default=0.001,
                   help="the regulators' internal integration period [s] (default 0.001)")
    p.add_argument("--start-delay", type=float, default=0.05,
                   help="festo_vtem: app start -> running [s] (default 0.05)")
    p.add_argument("--start-in-error", action="store_true",
                   help="festo_vtem: slots start in an error that needs the acknowledge (mode 62)")
    p.add_argument("--publish-rate", type=float, default=1000.0,
                   help="SOFTARM_TERMINAL_PRESSURES rate [Hz] (default 1000)")
    p.add_argument("--lcm-url", default=None,
                   help="default: lcm.url of --config, else udpm://239.255.76.67:7667?ttl=0")
    p.add_argument("--fault", action="append", default=[], metavar="KIND@T[:DURATION][,key=value]",
                   help="inject a fault T s after listening (repeatable): drop, silence, exception "
                        "(code=), slow (delay=), leak (valve=, fraction=), burst (valve=), "
                        "supply_loss (supply=)")
    p.add_argument("--config", type=Path, default=None,
                   help="a softarm-valves config file (docs/VALVES.md) to match")


class _Bad(Exception):
    """One line for the user, exit 2."""


def _from_config(path: Path) -> Dict[str, object]:
    """The emulator's options found in a softarm-valves config file."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text())
    except OSError as e:
        raise _Bad(f"--config {path}: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise _Bad(f"--config {path}: not YAML ({str(e).splitlines()[0]})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("terminal"), dict):
        raise _Bad(f"{path}: terminal: missing (a softarm-valves config has a terminal section)")
    terminal = doc["terminal"]
    profile = terminal.get("profile", "festo_cpx")
    out: Dict[str, object] = {"profile": profile}
    for key in ("port", "unit_id", "scale", "offset"):
        if key in terminal:
            out[key] = terminal[key]
    section = terminal.get(profile, {})
    if not isinstance(section, dict):
        raise _Bad(f"{path}: terminal.{profile}: expected a mapping of the profile's keys")
    out["section"] = section
    valves = (doc.get("chambers") or {}).get("valves")
    if valves is not None:
        if (not isinstance(valves, list) or not valves
                or not all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in valves)):
            raise _Bad(f"{path}: chambers.valves: expected a list of valve indices >= 0")
        out["valves"] = max(valves) + 1
    lcm = doc.get("lcm") or {}
    if "url" in lcm:
        out["lcm_url"] = lcm["url"]
    if "channel_prefix" in lcm:
        out["channel_prefix"] = lcm["channel_prefix"]
    return out


def _pick(flag, config: Dict[str, object], key: str, default):
    return flag if flag is not None else config.get(key, default)


def run_from_args(args: argparse.Namespace) -> int:
    from softarm.emulators import FaultError, ProfileError, ValveTerminalEmulator, parse_fault
    from softarm.netns import DEFAULT_LCM_URL

    try:
        config = _from_config(args.config) if args.config is not None else {}
        profile = _pick(args.profile, config, "profile", None)
        if profile is None:
            raise _Bad("give --profile (festo_cpx, festo_vtem, generic) or --config")
        if args.profile is not None and config and args.profile != config["profile"]:
            raise _Bad(f"--profile {args.profile} differs from terminal.profile "
                       f"{config['profile']} of {args.config}")
        faults = [parse_fault(text) for text in args.fault]
        emulator = ValveTerminalEmulator(
            profile, port=int(_pick(args.port, config, "port", 502)),
            valves=_pick(args.valves, config, "valves", 10),
            time_constant=args.time_constant, step=args.step,
            unit_id=int(_pick(args.unit_id, config, "unit_id", 1)),
            section=config.get("section"), scale=float(config.get("scale", 10.0)),
            offset=float(config.get("offset", 0.0)), start_delay=args.start_delay,
            start_in_error=args.start_in_error, publish_rate=args.publish_rate,
            lcm_url=_pick(args.lcm_url, config, "lcm_url", DEFAULT_LCM_URL),
            channel_prefix=str(config.get("channel_prefix", "SOFTARM_")))
        for fault in faults:
            emulator.check_fault(fault)
    except (_Bad, FaultError, ProfileError, ValueError, TypeError) as e:
        return fail(str(e), program="softarm emulate-valves")

    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            emulator.start()
        except RuntimeError as e:
            return fail(str(e), program="softarm emulate-valves")
        for fault in faults:
            emulator.schedule(fault)
        print(f"softarm emulate-valves: {profile} terminal, {emulator.map.valves} valves, "
              f"unit id {emulator.unit_id}, {LISTENING} {emulator.host}:{emulator.port}; "
              f"{emulator.channel} at {emulator.publish_rate:g} Hz on {emulator.lcm_url}", flush=True)
        while not stop.wait(0.5):
            pass
        emulator.stop()
        counts = ", ".join(f"{k} {v}" for k, v in emulator.counters.items())
        faults_seen = ", ".join(f"{k} {v}" for k, v in emulator.fault_counts.items()) or "none"
        print(f"softarm emulate-valves: stopped after {emulator.elapsed():.1f} s; {counts}; "
              f"faults: {faults_seen}", file=sys.stderr, flush=True)
        return 0
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)

