"""What every `softarm` subcommand shares on its command line: a bad input is one
line naming the problem on stderr and exit 2 (no traceback), and --out is checked
for writability before any long work."""

from softarm.commandline.errors import UsageError, fail, guarded
from softarm.commandline.output import check_writable
from softarm.commandline.parser import ArgumentParser, add_version

__all__ = ["ArgumentParser", "UsageError", "add_version", "check_writable", "fail", "guarded"]
