"""`softarm run SCENARIO --hardware`: a scenario's tasks on a real arm (SPEC 12).

The arm is whatever is on the bus — bridges and daemon running as services.
softarm.hardware.run starts no plant and no daemon: it refuses when no daemon
reports, shows what it will do and asks for confirmation, records the bus with
lcm-logger, sends the tasks at their times and confirms each by its id from the
daemon's status, evaluates what needs no ground truth (the daemon's estimate),
and on Ctrl-C sends IDLE before it exits 130.
"""

from softarm.hardware.run import HardwareRefused, run_hardware

__all__ = ["HardwareRefused", "run_hardware"]
