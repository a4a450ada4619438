"""Shared pieces of the sweep tests that run closed loops: a short study of the
cosine scenario on the lockstep engine (the real plant, daemon and recorder,
each run in a network namespace of its own)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Dict

import yaml

REPO = Path(__file__).resolve().parents[2]
CURVATURE = REPO / "config" / "scenarios" / "curvature_tracking.yaml"
I_Q = "controller_overrides.controller.curvature.integral_gain"
K_PLANT = "plant_overrides.robot.stiffness"
# 1.5 simulated seconds, E over [0.3, 1.2] s after the task at 0.2 s: a run is a few wall seconds.
SHORT = {"duration": 1.5, "metrics.window": [0.3, 1.2]}


def short_study(tmp_path: Path, body: Dict[str, Any], name: str = "short") -> Path:
    doc = {"name": name, "scenario": str(CURVATURE), "run": "with_integral", "engine": "lockstep",
           "overrides": dict(SHORT), "metrics": ["E", "rms", "faults"], "acceptance": {"max_E": 0.05}, **body}
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
