"""Installing the build (cmake --install) and checking systemd units on an install root.

systemd is not PID 1 where the tests run: the units are judged offline, by the
host's systemd-analyze on a directory holding the installed files (--root),
which loads each unit with its drop-ins as systemd would.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path
from typing import Dict, List, Tuple

import pytest

UNITS = ("softarm-controller.service", "softarm-valves.service", "softarm-mocap.service")
EXPOSURE_TARGET = 2.5  # SPEC 13: "OK" or better


def systemd_analyze() -> str:
    path = shutil.which("systemd-analyze")
    if path is None:
        pytest.skip("systemd-analyze is not installed")
    return path


def cmake_install(build: Path, prefix: str, destdir: Path = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if destdir is not None:
        env["DESTDIR"] = str(destdir)
    else:
        env.pop("DESTDIR", None)
    done = subprocess.run(["cmake", "--install", str(build), "--prefix", prefix],
                          capture_output=True, text=True, env=env)
    assert done.returncode == 0, done.stderr
    return done


def unit_settings(text: str) -> Dict[str, List[str]]:
    """KEY -> every value it is given (systemd keys may repeat)."""
    out: Dict[str, List[str]] = {}
    for line in text.splitlines():
        line = line.strip()
        if "=" in line and not line.startswith(("#", ";", "[")):
            key, value = line.split("=", 1)
            out.setdefault(key.strip(), []).append(value.strip())
    return out


def exposure(unit, root: Path = None) -> Tuple[float, str, str]:
    """(exposure, rating, full report) of `systemd-analyze security --offline=yes`: a unit
    by name in an install root, or a unit file with its directory's drop-ins."""
    argv = [systemd_analyze(), "security", "--offline=yes", "--no-pager", str(unit)]
    if root is not None:
        argv.insert(3, f"--root={root}")
    done = subprocess.run(argv, capture_output=True, text=True)
    report = done.stdout + done.stderr
    found = re.search(r"Overall exposure level for \S+: (\d+\.\d+) (\w+)", report)
    assert found, report
    return float(found.group(1)), found.group(2), report


def verify(unit, root: Path = None) -> subprocess.CompletedProcess:
    """`systemd-analyze verify` of a unit: by name in an install root holding systemd's own
    units too, or a unit file (its directory's drop-ins included) against this machine's."""
    argv = [systemd_analyze(), "verify", "--man=no", "--no-pager", str(unit)]
    if root is not None:
        argv.insert(2, f"--root={root}")
    return subprocess.run(argv, capture_output=True, text=True)
