"""`softarm demo`: the paper's two experiments, closed loop, on the simulated arm.

softarm-plant (the "true" arm: stiffness +20 %, damping +30 %, actuator gain
−10 %, masses +10 % off the controller's nominal model), the real daemon
softarm-controller, both in sim clock (lockstep: deterministic, independent of
the machine's load), and softarm-recorder (in the lockstep too: the bus log is
complete), started and wired by the harness from
config/scenarios/curvature_tracking.yaml and surface_following.yaml:

1. curvature tracking of q̄_i(t) = π/20 − π/24 cos(2πt/3) without and with the
   integral term: per-segment RMS and E, next to the paper's hardware figures;
2. surface following (Algorithm 1) on the circle and on the wall.

Writes runs/<timestamp>-demo/<scenario>/<run>/ (the .lcmlog, the configs used,
metrics.json, plots) and prints the tables. Exit code 0 when every acceptance
check passed.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Optional

from softarm import paths

__all__ = ["run_demo", "DEMO_SCENARIOS"]

DEMO_SCENARIOS = ("curvature_tracking", "surface_following")

# The notes' hardware results (5-segment arm, mocap feedback), for comparison.
PAPER_E_WITHOUT, PAPER_E_WITH = 0.1311, 0.0935


def run_demo(out_root: Optional[Path] = None, build: bool = True, network_mode: str = "auto",
             plots: bool = True, say: Callable[[str], None] = print) -> int:
    from softarm.harness import Harness
    from softarm.metrics import format_checks
    from softarm.processes import still_running

    start = time.monotonic()
    say("softarm demo: the paper's experiments closed loop — softarm-plant + softarm-controller "
        "+ softarm-recorder (sim clock, lockstep)")
    if build:
        say(f"build: checking {', '.join(paths.BINARIES)} in {paths.build_dir()}")
        paths.ensure_built(say=lambda line: say(f"build: {line}"))
    root = Path(out_root) if out_root is not None else paths.repo_root() / "runs"
    directory = root / f"{time.strftime('%Y%m%d-%H%M%S')}-demo"

    def progress(line: str) -> None:
        say("  " + line)

    harness = Harness(progress=progress, network_mode=network_mode, plots=plots)
    results = []
    for number, name in enumerate(DEMO_SCENARIOS, start=1):
        scenario = paths.scenario_path(name)
        say("")
        say(f"== {number}. {name} ({scenario.relative_to(paths.repo_root())}) ==")
        result = harness.run(scenario, directory=directory / name)
        results.append(result)
        say("")
        say(result.table())
        if name == "curvature_tracking":
            runs = result.runs
            e0, e1 = runs["without_integral"].metrics["E"], runs["with_integral"].metrics["E"]
            say(f"  paper (hardware, notes): E = {PAPER_E_WITHOUT} rad without, {PAPER_E_WITH} rad with the "
                f"integral ({100 * (PAPER_E_WITH / PAPER_E_WITHOUT - 1):+.0f} %); here: {e0:.4f} -> {e1:.4f} rad "
                f"({100 * (e1 / e0 - 1):+.0f} %)")
        say(format_checks(result.checks))
    say("")
    started = harness.started
    left = [p.pid for p in still_running(started)]
    passed = all(r.passed for r in results)
    say(f"processes: {len(started)} started, {len(left)} left running" +
        (f" ({left})" if left else ""))
    say(f"files: {directory}/ (logs *.lcmlog, configs, metrics.json, plots *.png)")
    for r in results:
        for p in r.plots:
            say(f"  {p}")
        for run in r.runs.values():
            for p in run.analysis.plots:
                say(f"  {p}")
    say(f"demo {'passed' if passed and not left else 'FAILED'}: every acceptance check "
        f"{'passed' if passed else 'did not pass'}; {time.monotonic() - start:.1f} s wall")
    return 0 if passed and not left else 1
