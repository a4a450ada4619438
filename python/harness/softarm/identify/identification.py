"""One identification: read the record, check it, regress, refine by output
error."""

from __future__ import annotations

import os
from typing import Callable, Optional, Sequence, Union

from softarm.identify.arm import Arm
from softarm.identify.measurement import measure
from softarm.identify.output_error import fit_output_error
from softarm.identify.record import Record, read_log
from softarm.identify.regression import RegressionProblem, regress
from softarm.identify.result import IdentificationResult

__all__ = ["identify"]


def identify(
    log: Union[str, "os.PathLike[str]", Record],
    config: Union[str, "os.PathLike[str]", Arm],
    body_ids: Optional[Sequence[int]] = None,
    plane: str = "xy",
    channel_prefix: str = "SOFTARM_",
    progress: Optional[Callable[[str], None]] = None,
    workers: Optional[int] = None,
    max_simulations: Optional[int] = None,
) -> IdentificationResult:
    """k_i, d_i, α_i of the arm from a pulse-train record.

    log: an LCM log with the standard channels (offline plant or closed-loop
        harness), or a Record. config: the robot config with the known
        lengths and masses (or an Arm). body_ids / plane: how mocap sees the
        arm (default ids [-1, 1, ..., n], plane xy). max_simulations: the
        output-error fit's budget (default output_error.simulation_budget(n)).
    Raises IdentificationError (a ValueError) when the record cannot give a
    fit. A fit that does not converge within its budget is returned with
    result.converged False (its values are not an answer).
    """
    arm = config if isinstance(config, Arm) else Arm.from_config(os.fspath(config), body_ids, plane)
    record = log if isinstance(log, Record) else read_log(log, channel_prefix)
    say = progress or (lambda _msg: None)
    meas = measure(record, arm)
    say(f"{meas.source}: {len(meas.index)} frames over {meas.duration:.2f} s, "
        f"{len(meas.schedule)} command changes")
    problem = RegressionProblem(meas)
    start = regress(meas, problem)
    say("regression start: k " + " ".join(f"{v:.4g}" for v in start.stiffness))
    fit = fit_output_error(meas, start, progress=say, workers=workers, budget=max_simulations,
                           problem=problem)
    return IdentificationResult(arm=arm, measurements=meas, regression=start, fit=fit)
