"""Commands an operator sends to a running arm (SPEC 12), one small module each.

- :mod:`softarm.operator.estop` — `softarm estop [--reset]`: the latched
  emergency stop softarm-valves obeys directly (SOFTARM_ESTOP, estop_t).
"""
