"""The identification's error: a record it cannot fit, said in one line."""

from __future__ import annotations

__all__ = ["IdentificationError"]


class IdentificationError(ValueError):
    """The log (or config) cannot give a fit: no excitation, the wrong arm, a
    missing channel, the arm in contact... The message says which and why."""
