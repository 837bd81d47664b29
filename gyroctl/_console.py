"""The ``gyroctl`` console script: the command line, with a Ctrl-C at any point quiet.

The script imports this small module (the package's ``__init__`` imports almost
nothing), and this module imports the command line inside its ``try``: a Ctrl-C while
the command line is still loading ends with ``gyroctl: interrupted`` and exit 130, like
one during a command, not with a traceback.
"""

from __future__ import annotations

import sys


def main() -> None:  # pragma: no cover - the console script's entry point
    """Run :func:`gyroctl.cli.main` on ``sys.argv`` and exit with its code."""
    try:
        # deferred: inside the try, so that a Ctrl-C while the command line (argparse
        # and gyroctl.cli) loads is caught too; see the module docstring.
        from .cli import main as cli_main

        code = cli_main()
    except KeyboardInterrupt:
        print("gyroctl: interrupted", file=sys.stderr)
        code = 130
    sys.exit(code)
