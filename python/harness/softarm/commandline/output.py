"""--out checked before the work: a fit or a benchmark that runs for minutes must
not find out at the end that it cannot write its result."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Optional

from softarm.commandline.errors import UsageError

__all__ = ["check_writable"]


def check_writable(path: Optional[Path], option: str = "--out", directory: bool = False,
                   create_parents: bool = False) -> None:
    """Raise UsageError naming `option` unless `path` can be written. None (the
    option not given) passes. directory: `path` is a directory the command fills.
    create_parents: the command creates missing parent directories itself, so the
    nearest existing ancestor is what must be writable; otherwise the parent must
    exist. Writability is probed with an unnamed temporary file (os.access says
    yes to root on a read-only mount); nothing is left behind."""
    if path is None:
        return
    path = Path(path)
    if path.is_dir() and not directory:
        raise UsageError(f"{option} {path}: is a directory, not a file")
    if path.exists() and not path.is_dir() and directory:
        raise UsageError(f"{option} {path}: is a file, not a directory")
    if path.exists() and not directory:
        if not os.access(path, os.W_OK):
            raise UsageError(f"{option} {path}: not writable")
        return
    where = path if path.is_dir() else path.absolute().parent
    if not where.exists():
        if not (create_parents or directory):
            raise UsageError(f"{option} {path}: no such directory {where}")
        while not where.exists():
            where = where.parent
    if not where.is_dir():
        raise UsageError(f"{option} {path}: {where} is not a directory")
    try:
        with tempfile.TemporaryFile(dir=where):
            pass
    except OSError as e:
        raise UsageError(f"{option} {path}: cannot write in {where} ({e.strerror or e})") from None
