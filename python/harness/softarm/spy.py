"""`softarm spy`: lcm-spy with the softarm types, without Debian's launcher.

Debian's /usr/bin/lcm-spy passes -Xincgc, which Java 17 refuses; lcm-spy is
started here as the class it is, with LCM's jar, jchart2d (its plots) and our
types jar (installed in the package: softarm.lcmtypes.JAR) on the class path,
so it decodes every softarm channel. It is a Swing window: without a display
(DISPLAY unset) it cannot start, which is said plainly instead of a Java stack.

Runs of the harness live in a private network namespace where they can: to
watch one, run it on the host network (`softarm run SCENARIO --network host
--lcm-url URL`) and give spy the same URL.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path
from typing import List, Optional, Sequence

from softarm.netns import DEFAULT_LCM_URL

__all__ = ["LCM_JAR", "JCHART2D_JAR", "SpyUnavailable", "spy_command", "run_spy"]

LCM_JAR = Path("/usr/share/java/lcm.jar")            # Debian liblcm-java
JCHART2D_JAR = Path("/usr/share/java/jchart2d.jar")  # Debian libjchart2d-java


class SpyUnavailable(RuntimeError):
    """lcm-spy cannot start here (the message says why and what to do)."""


def types_jar() -> Path:
    from softarm.lcmtypes import JAR

    return JAR


def spy_command(url: str = DEFAULT_LCM_URL, jar: Optional[Path] = None) -> List[str]:
    """The java command line of lcm-spy with our types; SpyUnavailable if a piece is missing."""
    java = shutil.which("java")
    if java is None:
        raise SpyUnavailable("java is not installed (Debian default-jdk-headless): run scripts/setup.sh")
    jar = Path(jar) if jar is not None else types_jar()
    for path, package in ((LCM_JAR, "liblcm-java"), (JCHART2D_JAR, "libjchart2d-java")):
        if not path.is_file():
            raise SpyUnavailable(f"{path} is missing (Debian package {package}): run scripts/setup.sh")
    if not jar.is_file():
        raise SpyUnavailable(f"the softarm types jar {jar} is missing (built with the package by "
                             "scripts/setup.sh; needs a JDK)")
    return [java, "-cp", f"{LCM_JAR}:{JCHART2D_JAR}:{jar}", "lcm.spy.Spy", f"--lcm-url={url}"]


def run_spy(url: str = DEFAULT_LCM_URL, print_only: bool = False, extra: Sequence[str] = ()) -> int:
    """Starts lcm-spy and waits for it; returns its exit code (2: cannot start)."""
    if not print_only and not os.environ.get("DISPLAY"):
        print("softarm spy: lcm-spy opens a window and needs a display, but DISPLAY is not set "
              "(run it in a desktop session, over `ssh -X`, or under xvfb-run); "
              "`softarm spy --print-command` shows the command")
        return 2
    try:
        argv = spy_command(url) + list(extra)
    except SpyUnavailable as e:
        print(f"softarm spy: {e}")
        return 2
    if print_only:
        print(" ".join(argv))
        return 0
    return subprocess.call(argv)
