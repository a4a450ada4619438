"""The closed loop in one process (SPEC 14): ``softarm.closed_loop(scenario, run, overrides)``.

The daemon's Controller and per-tick input handling and the plant's lockstep,
from the same configs, scenario files and seeds, without LCM or processes —
bit-identical to the sim-clock lockstep of softarm-plant and softarm-controller
(cpp/src/loop/closed_loop.hpp). The result carries the metrics the harness
computes for the run (softarm.analysis), the scenario's acceptance checks of
that run (softarm.metrics.check_acceptance) and, optionally, the log.
"""

from softarm.closed_loop.run import ClosedLoopResult, closed_loop

__all__ = ["ClosedLoopResult", "closed_loop"]
