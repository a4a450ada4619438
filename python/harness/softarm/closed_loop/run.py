"""softarm.closed_loop(): one run of a scenario through the in-process lockstep.

The run is prepared exactly as the harness prepares it (softarm.runconfig:
the effective configs written and loaded by the binaries' loaders, the task
messages built and checked against the Controller), its tasks go to the loop
as the plant's --tasks schedule would carry them, and its log is evaluated by
the harness's own functions (softarm.analysis.analyze, softarm.metrics).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

from softarm import metrics as M
from softarm.scenario import Scenario, ScenarioError, load_scenario, override_run

__all__ = ["ClosedLoopResult", "closed_loop"]


@dataclass
class ClosedLoopResult:
    scenario: Scenario          # the scenario reduced to this run, overrides applied
    run: str
    seed: int
    metrics: Dict[str, Any]     # as the harness's metrics.json of the run
    checks: List[Dict[str, Any]]  # the scenario's acceptance checks of this run
    sim_seconds: float
    wall_seconds: float         # the whole call: preparation, loop, evaluation
    loop_seconds: float         # the loop alone (C++)
    log: Optional[Path] = None  # the .lcmlog, when one was asked for
    events: Optional[List[Tuple[str, int, bytes]]] = None  # (channel, utime, payload), with keep_events
    plant_stats: Dict[str, Any] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(c["passed"] for c in self.checks)


def closed_loop(scenario: Union[Scenario, str, "os.PathLike[str]"], run: Optional[str] = None,
                overrides: Optional[Dict[str, Any]] = None, *, log: Union[str, "os.PathLike[str]", None] = None,
                keep_events: bool = False, directory: Union[str, "os.PathLike[str]", None] = None,
                plots: bool = False) -> ClosedLoopResult:
    """One run of `scenario` (a path or a softarm.scenario.Scenario) in-process.

    run: the run's name (None: the first); overrides: dotted paths as
    softarm.scenario.override_run takes them (``seed``, ``tasks[0].amplitude``,
    ``controller_overrides.controller.curvature.integral_gain``, ...).
    log: write the run's LCM log there (the plant's channels of a lockstep run —
    clocks with their tasks, mocap, contact, plant states, the valve commands
    applied — and the daemon's status), readable by softarm.logs.read_log and the
    other tools; keep_events: the same events in memory (result.events).
    directory: keep the run's files (effective configs, metrics.json, plots with
    plots=True) there; None: a temporary directory, removed afterwards.
    ScenarioError for a bad scenario, run, override or config (naming the key)."""
    from softarm import _core
    from softarm.analysis import analyze
    from softarm.runconfig import prepare_run

    started = time.monotonic()
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    one = override_run(scenario, run, dict(overrides or {}))
    spec = one.runs[0]
    source = f"{one.path}: runs[{spec.name}]"
    if one.clock != "sim":
        raise ScenarioError(f"{one.path}: clock: the in-process loop is the sim-clock lockstep, got {one.clock!r}")
    if spec.valves is not None:
        raise ScenarioError(f"{source}.valves: a run through the valve chain needs the real processes "
                            "(softarm run)")
    temporary = directory is None
    work = Path(tempfile.mkdtemp(prefix="softarm-closed-loop-")) if temporary else Path(directory)
    try:
        prepared = prepare_run(one, spec, work)
        log_path = Path(log) if log is not None else work / f"{one.name}-{spec.name}.lcmlog"
        log_path.parent.mkdir(parents=True, exist_ok=True)
        # The plant's --tasks schedule: each task at its scenario time [µs] (harness.write_task_schedule).
        tasks = [(int(round(t.at * 1e6)), t.message.encode()) for t in prepared.messages]
        try:
            out = _core.run_closed_loop(str(prepared.controller_config), str(prepared.plant_config), spec.seed,
                                        float(one.duration), tasks, str(log_path), keep_events)
        except ValueError as e:  # a config error names its key; configs that disagree
            raise ScenarioError(f"{source}: {e}") from None
        analysis = analyze(log_path, one.experiment, one.window, prepared.controller_config,
                           prepared.plant_config, work, spec.name, plots=plots)
        metrics = analysis.metrics
        wall = time.monotonic() - started
        metrics.update({"network": "in-process", "wall_seconds": wall, "sim_seconds": one.duration,
                        "clock": one.clock, "seed": spec.seed, "valves": "direct"})
        epsilon = prepared.contact.epsilon if one.experiment == "surface" else None
        checks = M.check_acceptance(one.experiment, one.acceptance, {spec.name: metrics}, epsilon)
        return ClosedLoopResult(one, spec.name, spec.seed, metrics, checks, float(out["sim_seconds"]), wall,
                                float(out["wall_seconds"]), log_path if log is not None else None,
                                list(out["events"]) if keep_events else None, dict(out["plant_stats"]))
    finally:
        if temporary:
            shutil.rmtree(work, ignore_errors=True)
