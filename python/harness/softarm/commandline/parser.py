"""argparse with the project's error form: argparse's own error() prints the usage
and then the error (several lines); this prints one."""

from __future__ import annotations

import argparse
import sys
from typing import NoReturn

from softarm.commandline.errors import fail

__all__ = ["ArgumentParser", "add_version"]


class ArgumentParser(argparse.ArgumentParser):
    """Subparsers made by add_subparsers() are of this class too (argparse uses the
    parent's class), so every `softarm` subcommand errs the same way."""

    def error(self, message: str) -> NoReturn:
        fail(f"{message} (see {self.prog} --help)", program=self.prog)
        sys.exit(2)


def add_version(parser: argparse.ArgumentParser) -> None:
    """--version: the program and the project version (softarm.__version__, which the
    package metadata takes from CMakeLists.txt's project version, as the binaries do)."""
    import softarm

    parser.add_argument("--version", action="version", version=f"{parser.prog} {softarm.__version__}")
