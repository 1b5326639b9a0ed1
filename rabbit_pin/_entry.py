"""The ``rabbit-pin`` console script: the command line, with its own import guarded.

The command's modules import Pinocchio, SciPy and the controller (about half a second).
A Ctrl-C in that time would end in a ``KeyboardInterrupt`` traceback before
:func:`rabbit_pin.app.cli.main` could report it; here it is reported as the command
reports one later: one line, exit status 130. This module imports only the standard
library (and the package's light ``__init__``).
"""

from __future__ import annotations

import sys

#: As :data:`rabbit_pin.app.cli.PROG` and :data:`rabbit_pin.app.cli.EXIT_INTERRUPTED`
#: (not imported from there: that import is what is guarded; a test checks they agree).
PROG = "rabbit-pin"
EXIT_INTERRUPTED = 130


def main() -> int:
    """Import the command line and run it; a Ctrl-C during the import exits 130."""
    try:
        from rabbit_pin.app.cli import main as cli_main
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return cli_main()
