"""`softarm-mocap --config FILE [--lcm-url URL]`: the motion-capture bridge.

Exit codes: 0 stopped by SIGINT/SIGTERM or at the end of a replay; 1 start-up
failed (a configured body never seen within startup_timeout, an unreadable
replay log); 2 a bad config or usage (one line naming the key).
"""

from __future__ import annotations

import sys
from typing import List, Optional

__all__ = ["main"]


def main(argv: Optional[List[str]] = None) -> int:
    from softarm.commandline import ArgumentParser, add_version, fail
    from softarm.mocap.bridge import Bridge
    from softarm.mocap.config import MocapConfigError, load_config

    p = ArgumentParser(prog="softarm-mocap", description=__doc__.splitlines()[0])
    p.add_argument("--config", required=True, help="the bridge's config (config/mocap.yaml)")
    p.add_argument("--lcm-url", default=None, help="LCM URL (default: the config's lcm.url)")
    add_version(p)
    args = p.parse_args(argv)
    try:
        config = load_config(args.config)
    except MocapConfigError as e:
        return fail(f"error: {e}", program="softarm-mocap")
    bridge = Bridge(config, args.lcm_url)
    bridge.install_signal_handlers()
    return bridge.run()


if __name__ == "__main__":
    sys.exit(main())
