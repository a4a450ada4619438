"""Shared pieces of the harness and scenario tests (test_harness.py,
test_scenarios.py): where the scenarios live, and the skip when the programs
a closed-loop run starts are not built or installed."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from softarm import paths

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "config" / "scenarios"


def require_binaries() -> None:
    """Skip the test unless softarm-plant, softarm-controller, softarm-recorder and lcm-logger are there."""
    try:
        for name in paths.BINARIES:
            paths.binary(name)
        paths.system_program("lcm-logger", "liblcm-bin")
    except paths.MissingBinary as e:
        pytest.skip(str(e))


def scenario_copy(tmp_path: Path, name: str, edit, suffix: str = "edited") -> Path:
    """A copy of a shipped scenario (config paths made absolute), changed by edit(doc)."""
    doc = yaml.safe_load((SCENARIOS / f"{name}.yaml").read_text())
    doc["controller"] = str(REPO / "config" / "controller.yaml")
    doc["plant"] = str(REPO / "config" / "plant.yaml")
    if "valve_bridge" in doc:
        doc["valve_bridge"] = str(REPO / "config" / "valves.yaml")
    edit(doc)
    path = tmp_path / f"{name}-{suffix}.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path
