"""`softarm estop [--reset]`: publish estop_t on SOFTARM_ESTOP (SPEC 11).

softarm-valves obeys it directly: STOP vents every chamber at once and latches
(every valve command ignored) until a RESET. The message goes out `repeats`
times a few milliseconds apart, since LCM is UDP and a lost datagram would be
a stop not taken; STOP and RESET are idempotent at the bridge, so repeats are
harmless. `source` says who sent it (user@host), for the bridge's log.
"""

from __future__ import annotations

import argparse
import getpass
import socket
import time

__all__ = ["REPEATS", "add_arguments", "make_message", "run_from_args", "send"]

REPEATS = 5
INTERVAL = 0.01   # [s] between repeats


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--reset", action="store_true", help="release a latched e-stop (ACTION_RESET)")
    p.add_argument("--lcm-url", default=None, help="default: udpm://239.255.76.67:7667?ttl=0")
    p.add_argument("--channel-prefix", default="SOFTARM_", help="LCM channel prefix (default SOFTARM_)")


def source() -> str:
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = "unknown"
    return f"{user}@{socket.gethostname()}"


def make_message(reset: bool):
    from softarm.lcmtypes import estop_t

    message = estop_t()
    message.utime = time.time_ns() // 1000
    message.action = estop_t.ACTION_RESET if reset else estop_t.ACTION_STOP
    message.source = source()
    return message


def send(reset: bool, url: str, channel: str, repeats: int = REPEATS):
    """Publishes the e-stop `repeats` times (one utime: the same request); returns the message."""
    import lcm  # the PyPI runtime

    bus = lcm.LCM(url)
    message = make_message(reset)
    data = message.encode()
    for i in range(repeats):
        if i:
            time.sleep(INTERVAL)
        bus.publish(channel, data)
    return message


def run_from_args(args: argparse.Namespace) -> int:
    from softarm.netns import DEFAULT_LCM_URL

    url = args.lcm_url or DEFAULT_LCM_URL
    channel = f"{args.channel_prefix}ESTOP"
    try:
        message = send(args.reset, url, channel)
    except (OSError, RuntimeError) as e:   # the lcm module raises RuntimeError on a bad URL
        from softarm.commandline import fail

        return fail(f"cannot publish on {url}: {e}", program="softarm estop")
    what = "RESET" if args.reset else "STOP"
    print(f"softarm estop: sent {what} on {channel} ({REPEATS} times) via {url}, source "
          f"{message.source}, utime {message.utime}")
    return 0
