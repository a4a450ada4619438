"""One-line errors with exit 2 for the `softarm` command line (SPEC 13)."""

from __future__ import annotations

import sys
from typing import Callable

__all__ = ["UsageError", "fail", "guarded"]


class UsageError(ValueError):
    """A problem with what the user gave (an argument, a file, a log): its message
    names the problem in one line. A ValueError, so callers that caught the
    ValueErrors these sites raised before still catch it."""


def fail(message: str, code: int = 2, program: str = "softarm") -> int:
    """Print `program: message` as exactly one line on stderr and return code."""
    line = " ".join(str(message).split())  # a message with newlines still makes one line
    print(f"{program}: {line}", file=sys.stderr)
    return code


def guarded(run: Callable[[], int], program: str = "softarm") -> int:
    """run(), with what the user got wrong (UsageError, a missing or unreadable file)
    turned into one line and exit 2 instead of a traceback. Anything else is a bug
    and keeps its traceback."""
    try:
        return run()
    except UsageError as e:
        return fail(str(e), program=program)
    except (FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as e:
        return fail(_os_error_line(e), program=program)


def _os_error_line(e: OSError) -> str:
    if e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror.lower()}"
    return str(e)
