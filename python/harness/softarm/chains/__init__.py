"""Process chains a harness run can put between the daemon and the plant.

valve_terminal: daemon → SOFTARM_VALVE_CMD → softarm-valves → Modbus TCP →
the valve-terminal emulator → SOFTARM_TERMINAL_PRESSURES → plant (SPEC 11).
"""
