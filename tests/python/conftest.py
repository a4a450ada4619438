"""Fixtures shared by the Python tests."""

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The repository checkout (tests/python/ lives two levels below it)."""
    return Path(__file__).resolve().parents[2]
