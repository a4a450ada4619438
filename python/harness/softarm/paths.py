"""Where the harness finds the repository, its configs and the built binaries.

The package is installed into .venv (not editable), so its own location says
nothing about the checkout. The repository is, in order: $SOFTARM_ROOT, the
first ancestor of the working directory holding config/controller.yaml and
CMakeLists.txt, the parent of the virtualenv the interpreter runs in
(scripts/setup.sh makes <repo>/.venv). The binaries are in
$SOFTARM_BUILD_DIR, else <repo>/build (scripts/setup.sh builds there).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

__all__ = ["BINARIES", "MissingBinary", "binary", "build_dir", "ensure_built", "repo_root",
           "scenario_path"]

BINARIES = ("softarm-plant", "softarm-controller", "softarm-recorder")


class MissingBinary(RuntimeError):
    """A program the harness needs is not there (the message says what to do)."""


def _is_repo(path: Path) -> bool:
    return (path / "config" / "controller.yaml").is_file() and (path / "CMakeLists.txt").is_file()


def repo_root() -> Path:
    env = os.environ.get("SOFTARM_ROOT")
    if env:
        root = Path(env).resolve()
        if not _is_repo(root):
            raise FileNotFoundError(f"SOFTARM_ROOT={env} is not a softarm checkout "
                                    "(no config/controller.yaml and CMakeLists.txt)")
        return root
    cwd = Path.cwd().resolve()
    for candidate in (cwd, *cwd.parents, Path(sys.prefix).resolve().parent,
                      *Path(__file__).resolve().parents):
        if _is_repo(candidate):
            return candidate
    raise FileNotFoundError("cannot find the softarm checkout: run from inside it or set SOFTARM_ROOT")


def build_dir() -> Path:
    env = os.environ.get("SOFTARM_BUILD_DIR")
    return Path(env).resolve() if env else repo_root() / "build"


def binary(name: str) -> Path:
    """The path of a built program, or MissingBinary naming the fix."""
    path = build_dir() / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise MissingBinary(f"{path} is not built: run scripts/setup.sh (or set SOFTARM_BUILD_DIR "
                            "to a CMake build of this repository)")
    return path


def system_program(name: str, package: str) -> str:
    path = shutil.which(name)
    if path is None:
        raise MissingBinary(f"`{name}` is not installed (Debian package {package}): run scripts/setup.sh")
    return path


def scenario_path(name_or_path: str) -> Path:
    """A scenario file: a path, or a name of config/scenarios/ (with or without .yaml)."""
    path = Path(name_or_path)
    if path.is_file():
        return path.resolve()
    scenarios = repo_root() / "config" / "scenarios"
    for candidate in (scenarios / name_or_path, scenarios / f"{name_or_path}.yaml"):
        if candidate.is_file():
            return candidate
    known = ", ".join(sorted(p.stem for p in scenarios.glob("*.yaml")))
    raise FileNotFoundError(f"no scenario {name_or_path!r} (a file, or one of: {known})")


def ensure_built(targets: Sequence[str] = BINARIES,
                 say: Callable[[str], None] = print, jobs: Optional[int] = None) -> None:
    """Builds the binaries if they are missing or out of date.

    With a configured build directory (CMakeCache.txt) this is `cmake --build`
    of the targets, a quick no-op when they are current. Without one: the
    configure step of scripts/setup.sh first. Without cmake: MissingBinary if a
    binary is absent.
    """
    build = build_dir()
    cmake = shutil.which("cmake")
    missing = [t for t in targets if not (build / t).is_file()]
    if cmake is None:
        if missing:
            raise MissingBinary(f"{', '.join(missing)} not built in {build} and cmake is not "
                                "installed: run scripts/setup.sh")
        return
    jobs = jobs or min(2, os.cpu_count() or 1)
    if not (build / "CMakeCache.txt").is_file():
        if not missing:
            return  # a prebuilt tree without CMake state: use it as it is
        say(f"configuring the C++ build in {build}")
        done = subprocess.run([cmake, "-S", str(repo_root()), "-B", str(build),
                               "-DCMAKE_BUILD_TYPE=Release"], capture_output=True, text=True)
        if done.returncode != 0:
            raise MissingBinary(f"cmake configure failed in {build} (run scripts/setup.sh):\n"
                                f"{done.stdout[-2000:]}{done.stderr[-2000:]}")
    done = subprocess.run([cmake, "--build", str(build), "-j", str(jobs), "--target", *targets],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise MissingBinary(f"building {', '.join(targets)} in {build} failed (run scripts/setup.sh):\n"
                            f"{done.stdout[-3000:]}{done.stderr[-3000:]}")
    built = [line for line in done.stdout.splitlines() if "Linking" in line]
    if built:
        say(f"built {', '.join(Path(line.rsplit(' ', 1)[-1]).name for line in built)} in {build}")
    for t in targets:
        binary(t)
