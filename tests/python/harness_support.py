"""Shared pieces of the harness and scenario tests (test_harness.py,
test_scenarios.py): where the scenarios live, and the skip when the programs
a closed-loop run starts are not built or installed."""

from __future__ import annotations

from pathlib import Path

import pytest

from softarm import paths

REPO = Path(__file__).resolve().parents[2]
SCENARIOS = REPO / "config" / "scenarios"


def require_binaries() -> None:
    """Skip the test unless softarm-plant, softarm-controller and lcm-logger are there."""
    try:
        paths.binary("softarm-plant")
        paths.binary("softarm-controller")
        paths.system_program("lcm-logger", "liblcm-bin")
    except paths.MissingBinary as e:
        pytest.skip(str(e))
