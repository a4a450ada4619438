"""Emulators of the arm's hardware, for running the whole chain without it (SPEC 11).

- :mod:`softarm.emulators.valve_terminal` — a Modbus TCP valve terminal
  (`festo_cpx`, `festo_vtem`, `generic`, docs/VALVES.md) with first-order
  regulators, injectable faults, and the outlet pressures published on
  SOFTARM_TERMINAL_PRESSURES; `softarm emulate-valves` runs one.
"""

from softarm.emulators.faults import Fault, FaultError, parse_fault
from softarm.emulators.profiles import PROFILES, ProfileError, RegisterMap, build_map


def __getattr__(name):
    # Lazily: `softarm` (every subcommand) imports this package's command module,
    # and only the emulator itself needs pymodbus.
    if name == "ValveTerminalEmulator":
        from softarm.emulators.valve_terminal import ValveTerminalEmulator

        return ValveTerminalEmulator
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")

__all__ = ["PROFILES", "Fault", "FaultError", "ProfileError", "RegisterMap", "ValveTerminalEmulator",
           "build_map", "parse_fault"]
