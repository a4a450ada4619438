"""Commissioning (SPEC 11, 12): is the arm wired the way the config says?

A swapped chamber pair is positive feedback, a wrong body→segment map makes
the controller push the wrong segment: neither may reach a closed loop.
`softarm commission` pulses each chamber of each segment in turn with a small
pressure step (PRESSURE tasks through the running daemon), judges from the
daemon's mocap estimate that the configured segment moved and bent the
configured way (procedure.py), and writes a commissioning record (record.py)
with the config's hash; a daemon whose config requires commissioning refuses
closed-loop tasks, and `softarm run --hardware` refuses to start, until a
passing record matches its config.
"""

from softarm.commission.procedure import ChamberResult, Pulse, judge, plan
from softarm.commission.record import Record, check_record, read_record, write_record

__all__ = ["ChamberResult", "Pulse", "Record", "check_record", "judge", "plan", "read_record", "write_record"]
