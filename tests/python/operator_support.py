"""The arm the operator tests drive: the real daemon and the real plant, wall clock,
in a private network namespace shared by one test module (test_client.py,
test_operator_cli.py).

The daemon runs a config that differs from the shipped one the client checks
with (config/controller.yaml), on purpose:

- controller.curvature_limit 1.0 (shipped 3.14): a curvature of 2 rad passes
  the in-process check and the daemon refuses it;
- controller.safety.recovery reset: a FAULT stays until RESET_FAULT;
- controller.rate 200 Hz and mocap_timeout 0.5 s: real time on a shared VM
  (see test_determinism.py) — a stall of the machine is no FAULT.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

import pytest

from daemon_support import (CONTROLLER_CONFIG, N, PLANT_CONFIG, WALL_DAEMON_ARGS, WALL_PLANT_PRIORITY,
                            controller_binary, edited_controller_config, fifo_permitted, plant_binary)
from lcm_netns import LCM_URL, REPO_ROOT, Processes

DAEMON_EDITS = {
    "controller.curvature_limit": "1.0",
    "controller.safety.recovery": "reset",
    "controller.rate": "200.0",
    "controller.safety.mocap_timeout": "0.5",
}
DAEMON_CURVATURE_LIMIT = 1.0


class Arm:
    """The daemon + plant of a test module."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.procs = Processes(directory)
        self.config = edited_controller_config(directory, "daemon", DAEMON_EDITS)
        self.url = LCM_URL

    def start_daemon(self):
        self.procs.start("daemon", [controller_binary(), "--config", str(self.config), "--clock", "wall",
                                    "--lcm-url", self.url, *WALL_DAEMON_ARGS])

    def start_plant(self):
        argv = [plant_binary(), "--config", str(PLANT_CONFIG), "--clock", "wall", "--lcm-url", self.url,
                "--expect-segments", str(N)]
        if fifo_permitted():
            argv = ["chrt", "-f", str(WALL_PLANT_PRIORITY), *argv]
        self.procs.start("plant", argv)

    def stop_plant(self):
        self.procs.stop("plant")

    def alive(self) -> bool:
        return self.procs.procs["daemon"].poll() is None

    def describe(self) -> str:
        return self.procs.describe()

    def close(self):
        self.procs.stop_all()


def arm_fixture(tmp_path_factory):
    """Body of a module-scoped fixture: a namespace, the daemon and the plant."""
    from softarm.netns import NetnsUnavailable, enter_private_netns, leave_netns

    try:
        previous = enter_private_netns()
    except NetnsUnavailable as e:
        pytest.skip(f"no private network namespace for the LCM test: {e}")
    arm = Arm(tmp_path_factory.mktemp("arm"))
    try:
        arm.start_daemon()
        arm.start_plant()
        yield arm
    finally:
        arm.close()
        leave_netns(previous)


def make_ready(client, arm: Arm, timeout: float = 20.0):
    """The daemon with fresh mocap and in IDLE (a FAULT from start-up, or a stall, reset)."""
    end = time.monotonic() + timeout
    while True:
        assert arm.alive(), arm.describe()
        s = client.status(timeout=10.0)
        if s.mocap_age < 0.1 and s.channels["mocap"].accepted > 0:
            break
        assert time.monotonic() < end, f"no fresh mocap: {s.line()}\n{arm.describe()}"
    if s.state == "FAULT":
        client.reset_fault()
    client.idle()
    return client.wait_for("IDLE", timeout=5.0)


def softarm_cli(args: Sequence[str], timeout: float = 60.0) -> subprocess.CompletedProcess:
    """`softarm ARGS` as a user runs it (in the test's namespace: it inherits it)."""
    return subprocess.run([sys.executable, "-m", "softarm.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO_ROOT)


__all__ = ["Arm", "CONTROLLER_CONFIG", "DAEMON_CURVATURE_LIMIT", "arm_fixture", "make_ready", "softarm_cli"]
