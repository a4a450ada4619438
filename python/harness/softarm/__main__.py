"""`python -m softarm …` is the `softarm` command (the harness starts its own
Python tools this way, with the interpreter it runs on)."""

import sys

from softarm.cli import main

sys.exit(main())
