"""The ``graspctl`` console script: imports the CLI inside a guard, so Ctrl-C even while the
command modules load ends in one line and exit 130 rather than a traceback."""

from __future__ import annotations

import sys


def main() -> None:
    try:
        from graspctl.cli import main as cli_main
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    cli_main()
