"""argparse with the project's error form: argparse's own error() prints the usage
and then the error (several lines); this prints one."""

from __future__ import annotations

import argparse
import re
import sys
from typing import NoReturn

from softarm.commandline.errors import fail

__all__ = ["ArgumentParser", "LCM_PROVIDERS", "add_version"]

LCM_PROVIDERS = ("udpm", "mpudpm", "tcpq", "file", "memq")  # what lcm_create() knows
_LCM_URL = re.compile(rf"^({'|'.join(LCM_PROVIDERS)})://\S*$")


class ArgumentParser(argparse.ArgumentParser):
    """Subparsers made by add_subparsers() are of this class too (argparse uses the
    parent's class), so every `softarm` subcommand errs the same way."""

    def parse_known_args(self, args=None, namespace=None):
        # --lcm-url of any subcommand, checked here once: the lcm library itself
        # prints its own line for a bad URL before the Python side can say which.
        namespace, extras = super().parse_known_args(args, namespace)
        url = getattr(namespace, "lcm_url", None)
        if isinstance(url, str) and not _LCM_URL.match(url):
            self.error(f"--lcm-url: must be an LCM URL such as udpm://239.255.76.67:7667?ttl=0 "
                       f"(providers {', '.join(LCM_PROVIDERS)}), got {url!r}")
        return namespace, extras

    def error(self, message: str) -> NoReturn:
        fail(f"{message} (see {self.prog} --help)", program=self.prog)
        sys.exit(2)


def add_version(parser: argparse.ArgumentParser) -> None:
    """--version: the program and the project version (softarm.__version__, which the
    package metadata takes from CMakeLists.txt's project version, as the binaries do)."""
    import softarm

    parser.add_argument("--version", action="version", version=f"{parser.prog} {softarm.__version__}")
