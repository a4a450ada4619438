"""A private network namespace for LCM runs (SPEC 5).

Inside a fresh network namespace with loopback up and the multicast route
``224.0.0.0/4 dev lo``, the plant, the daemon, the logger and the harness talk
over udpm without reaching or hearing any other LCM traffic on the machine
(another run, a test, the lab's rig). The namespace is entered by the calling
thread with ``unshare(CLONE_NEWNET)``; every process started from that thread
afterwards inherits it, and LCM objects created by it live in it too. When the
thread leaves (``leave_netns``) it returns to the namespace it came from; the
private one disappears with its last process.

As root this needs nothing else; otherwise an unprivileged user namespace is
tried once per process (``unshare -rn`` style: root inside, the caller's uid
outside), after which the thread cannot go back. Where neither is permitted,
:class:`NetnsUnavailable` says why and the caller falls back to the host
network (``ttl=0``: multicast never leaves the host).
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import random
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Optional

__all__ = ["DEFAULT_LCM_URL", "MULTICAST_ROUTE", "Network", "NetnsUnavailable",
           "enter_private_netns", "leave_netns", "network"]

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
MULTICAST_ROUTE = "224.0.0.0/4"

_CLONE_NEWNET = 0x40000000
_CLONE_NEWUSER = 0x10000000
_libc = ctypes.CDLL(None, use_errno=True)
_user_namespace_entered = False


class NetnsUnavailable(RuntimeError):
    """A private network namespace cannot be created here (the reason is the message)."""


def _unshare(flags: int) -> int:
    """0 on success, else the errno."""
    if _libc.unshare(ctypes.c_int(flags)) == 0:
        return 0
    return ctypes.get_errno()


def _setns(fd: int) -> int:
    if _libc.setns(ctypes.c_int(fd), ctypes.c_int(_CLONE_NEWNET)) == 0:
        return 0
    return ctypes.get_errno()


def _enter_user_namespace() -> None:
    """Become root of a new user namespace (once per process), mapping our ids."""
    global _user_namespace_entered
    uid, gid = os.getuid(), os.getgid()
    err = _unshare(_CLONE_NEWUSER)
    if err:
        raise NetnsUnavailable(f"unshare(CLONE_NEWUSER) failed: {os.strerror(err)} "
                               "(unprivileged user namespaces disabled?)")
    Path("/proc/self/setgroups").write_text("deny")
    Path("/proc/self/uid_map").write_text(f"0 {uid} 1")
    Path("/proc/self/gid_map").write_text(f"0 {gid} 1")
    _user_namespace_entered = True


def _ip(*args: str) -> None:
    ip = shutil.which("ip") or next((p for p in ("/usr/sbin/ip", "/sbin/ip") if os.path.exists(p)), None)
    if ip is None:
        raise NetnsUnavailable("the `ip` command (iproute2) is not installed")
    done = subprocess.run([ip, *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise NetnsUnavailable(f"`ip {' '.join(args)}` failed: {done.stderr.strip()}")


def enter_private_netns() -> Optional[int]:
    """Moves the calling thread into a fresh network namespace set up for LCM.

    Returns a file descriptor of the previous namespace (for leave_netns), or
    None when the thread cannot go back (it entered through a user namespace).
    Raises NetnsUnavailable with the reason when no namespace can be made.
    """
    previous = os.open("/proc/self/ns/net", os.O_RDONLY | os.O_CLOEXEC)
    err = _unshare(_CLONE_NEWNET)
    if err in (errno.EPERM, errno.EACCES) and not _user_namespace_entered:
        try:
            _enter_user_namespace()
        except (NetnsUnavailable, OSError) as e:
            os.close(previous)
            raise NetnsUnavailable(f"unshare(CLONE_NEWNET) not permitted and {e}") from None
        err = _unshare(_CLONE_NEWNET)
    if err:
        os.close(previous)
        raise NetnsUnavailable(f"unshare(CLONE_NEWNET) failed: {os.strerror(err)}")
    if _user_namespace_entered:
        # The old namespace belongs to a user namespace we have no rights in.
        os.close(previous)
        previous = None
    try:
        _ip("link", "set", "lo", "up")
        _ip("route", "add", MULTICAST_ROUTE, "dev", "lo")
    except NetnsUnavailable:
        leave_netns(previous)
        raise
    return previous


def leave_netns(previous: Optional[int]) -> None:
    """Returns the calling thread to the namespace enter_private_netns() left."""
    if previous is None:
        return
    try:
        err = _setns(previous)
        if err:
            raise OSError(err, f"setns back to the original network namespace: {os.strerror(err)}")
    finally:
        os.close(previous)


@dataclass(frozen=True)
class Network:
    """Where a run's processes talk: the LCM URL and a sentence saying which network."""

    url: str
    private: bool
    description: str


def _host_url() -> str:
    # Another port than the default: our traffic and the host's default LCM
    # bus (a lab's rig, lcm-spy) do not mix; ttl=0 keeps it on this host.
    port = random.SystemRandom().randrange(20000, 30000)
    return f"udpm://239.255.76.67:{port}?ttl=0"


@contextlib.contextmanager
def network(mode: str = "auto", host_url: Optional[str] = None) -> Iterator[Network]:
    """The network of one run, for the duration of the ``with`` block.

    mode: "private" (a private namespace, or NetnsUnavailable), "host" (the
    host network, ttl=0), "auto" (private when possible, else host).
    host_url: the URL on the host network (default: a random port, so the run
    and the host's default LCM bus do not mix).
    """
    if mode not in ("auto", "private", "host"):
        raise ValueError(f"network mode must be auto, private or host, got {mode!r}")
    if mode == "host":
        url = host_url or _host_url()
        yield Network(url, False, f"host network (requested), LCM {url}")
        return
    try:
        previous = enter_private_netns()
    except NetnsUnavailable as e:
        if mode == "private":
            raise
        url = host_url or _host_url()
        yield Network(url, False, f"host network, ttl=0 (no private namespace: {e}), LCM {url}")
        return
    try:
        yield Network(DEFAULT_LCM_URL, True,
                      f"private network namespace (unshare -n, lo up, {MULTICAST_ROUTE} on lo), "
                      f"LCM {DEFAULT_LCM_URL}")
    finally:
        leave_netns(previous)
