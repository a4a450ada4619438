"""Helpers for tests that run the real binaries over real LCM (SPEC 5).

Every such test runs in a private network namespace of its own: loopback up
and the multicast route ``224.0.0.0/4 dev lo``, so the test's LCM traffic
neither reaches nor sees anything else on the machine (another test, a demo,
the lab), and a process left over by one test cannot talk to the next.

The namespace is entered by the calling thread (pytest's main thread) with
``unshare(CLONE_NEWNET)``; every process started afterwards (``subprocess``)
inherits it, and the Python LCM objects created in the test live in it too.
When the test ends the thread returns to the namespace it came from. As root
this needs nothing else; otherwise an unprivileged user namespace is tried
once (``unshare -rn`` style: root inside, the caller's uid outside). Where
neither is permitted the test is skipped, naming the reason.

Use::

    from lcm_netns import LCM_URL, Bus, Processes, find_binary, netns  # noqa: F401 (fixture)

    def test_something(netns, tmp_path):
        procs = Processes(tmp_path)
        procs.start("plant", [find_binary("softarm-plant"), "--config", ...])
        bus = Bus()
        clocks = bus.collect("SOFTARM_SIM_CLOCK", sim_clock_t)
        bus.wait_until(lambda: clocks, timeout=5.0)

``Processes`` stops what it started (SIGTERM, then SIGKILL) when the fixture
ends; ``Processes.stderr(name)`` is included in assertion messages.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import time
from pathlib import Path
from typing import Callable, Dict, List, Optional, Sequence

import pytest

# A 4 MiB receive buffer (the host's rmem_max): on a loaded machine the default
# ~200 KiB overflows and a listener silently drops datagrams.
LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
REPO_ROOT = Path(__file__).resolve().parents[2]

# The namespace mechanics are the package's (the harness uses the same).
from softarm.netns import NetnsUnavailable, enter_private_netns, leave_netns  # noqa: E402


@pytest.fixture
def netns():
    """A private network namespace for this test (skips where none can be made)."""
    try:
        previous = enter_private_netns()
    except NetnsUnavailable as e:
        pytest.skip(f"no private network namespace for the LCM test: {e}")
    try:
        yield LCM_URL
    finally:
        leave_netns(previous)


# ---- binaries -----------------------------------------------------------------------
def build_dir() -> Path:
    """$SOFTARM_BUILD_DIR, else build/ of the checkout (scripts/setup.sh builds there)."""
    env = os.environ.get("SOFTARM_BUILD_DIR")
    return Path(env) if env else REPO_ROOT / "build"


def find_binary(name: str) -> str:
    """Path of a built executable; skips the test (naming where it looked) if missing."""
    path = build_dir() / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        pytest.skip(f"{path} is not built (set SOFTARM_BUILD_DIR to a CMake build with the apps)")
    return str(path)


# ---- processes ----------------------------------------------------------------------
class Processes:
    """Processes a test started, with stdout/stderr in files under `directory`."""

    def __init__(self, directory: Path):
        self.directory = Path(directory)
        self.procs: Dict[str, subprocess.Popen] = {}
        self._files: Dict[str, tuple] = {}

    def start(self, name: str, argv: Sequence[str], env: Optional[Dict[str, str]] = None,
              extra_env: Optional[Dict[str, str]] = None, pass_fds: Sequence[int] = ()) -> subprocess.Popen:
        if name in self.procs and self.procs[name].poll() is None:
            raise RuntimeError(f"{name} is already running")
        out = open(self.directory / f"{name}.stdout", "wb")
        err = open(self.directory / f"{name}.stderr", "wb")
        full_env = dict(os.environ if env is None else env)
        if extra_env:
            full_env.update(extra_env)
        proc = subprocess.Popen(list(map(str, argv)), stdout=out, stderr=err, env=full_env,
                                stdin=subprocess.DEVNULL, pass_fds=tuple(pass_fds))
        self.procs[name] = proc
        self._files[name] = (out, err)
        return proc

    def stdout(self, name: str) -> str:
        return (self.directory / f"{name}.stdout").read_text(errors="replace")

    def stderr(self, name: str) -> str:
        return (self.directory / f"{name}.stderr").read_text(errors="replace")

    def describe(self) -> str:
        """Every process's exit state and stderr tail, for assertion messages."""
        parts = []
        for name, proc in self.procs.items():
            state = "running" if proc.poll() is None else f"exit {proc.returncode}"
            parts.append(f"--- {name} ({state}) stderr:\n{self.stderr(name)[-3000:]}")
        return "\n".join(parts)

    def signal(self, name: str, sig: int = signal.SIGTERM) -> None:
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(sig)

    def wait(self, name: str, timeout: float) -> int:
        return self.procs[name].wait(timeout=timeout)

    def stop(self, name: str, timeout: float = 5.0) -> Optional[int]:
        """SIGTERM, then SIGKILL after `timeout`; returns the exit code."""
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=timeout)
        for f in self._files.get(name, ()):
            f.close()
        return proc.returncode

    def stop_all(self) -> None:
        for name in list(self.procs):
            self.stop(name)


# ---- the LCM side of the test -------------------------------------------------------
class Bus:
    """An LCM instance of the test (PyPI `lcm`) with helpers to collect and wait.

    Must be created after the namespace is entered (it binds its sockets then).
    """

    def __init__(self, url: str = LCM_URL):
        import lcm  # the PyPI runtime

        self.lcm = lcm.LCM(url)
        self._subscriptions = []

    # LCM queues at most 30 messages per subscription between two handle() calls and drops
    # the rest; a test process descheduled for a few tens of ms on a loaded machine would
    # then miss messages it counts. The test's own listener keeps everything instead.
    QUEUE_CAPACITY = 1_000_000

    def _subscribe(self, channel: str, handler: Callable[[str, bytes], None]) -> None:
        subscription = self.lcm.subscribe(channel, handler)
        subscription.set_queue_capacity(self.QUEUE_CAPACITY)
        self._subscriptions.append(subscription)

    def collect(self, channel: str, message_type=None, keep: Optional[List] = None,
                with_time: bool = False) -> List:
        """Appends every message on `channel` (decoded if a type is given) to a list.

        with_time: items are (time.monotonic() at receipt, message).
        """
        received = [] if keep is None else keep

        def handler(_channel, data):
            item = message_type.decode(data) if message_type is not None else data
            received.append((time.monotonic(), item) if with_time else item)

        self._subscribe(channel, handler)
        return received

    def subscribe(self, channel: str, handler: Callable[[str, bytes], None]) -> None:
        self._subscribe(channel, handler)

    def publish(self, channel: str, message) -> None:
        self.lcm.publish(channel, message if isinstance(message, (bytes, bytearray)) else message.encode())

    def handle(self, timeout: float) -> int:
        """Handles messages for up to `timeout` seconds; returns how many."""
        handled = 0
        deadline = time.monotonic() + timeout
        fd = self.lcm.fileno()
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return handled
            readable, _, _ = select.select([fd], [], [], remaining)
            if readable:
                self.lcm.handle()
                handled += 1

    def drain(self) -> int:
        """Handles what is already queued, without waiting."""
        handled = 0
        fd = self.lcm.fileno()
        while select.select([fd], [], [], 0)[0]:
            self.lcm.handle()
            handled += 1
        return handled

    def wait_until(self, predicate: Callable[[], bool], timeout: float,
                   alive: Optional[Callable[[], bool]] = None) -> bool:
        """Handles messages until predicate() holds (True) or `timeout` passes (False).

        alive: checked too; when it returns False the wait ends early (False).
        """
        deadline = time.monotonic() + timeout
        fd = self.lcm.fileno()
        while not predicate():
            if alive is not None and not alive():
                return predicate()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            if select.select([fd], [], [], min(remaining, 0.05))[0]:
                self.lcm.handle()
        return True

    def close(self) -> None:
        for s in self._subscriptions:
            try:
                self.lcm.unsubscribe(s)
            except Exception:  # noqa: BLE001 (teardown: keep closing)
                pass
        self._subscriptions.clear()
