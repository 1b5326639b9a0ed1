"""The ``rabbit-pin`` command line: a thin shell over the application API.

One subcommand per module (``info``, ``check``, ``walk``, ``view``, ``analyze``), each a
:class:`Subcommand` ``(add_arguments, run, help)``; :data:`COMMANDS` is the registry.
Imports that are slow or optional (Meshcat, matplotlib) belong inside ``run``, so that
``rabbit-pin info`` stays fast and works without the extras.

Every :class:`~rabbit_pin.exceptions.RabbitPinError` raised by a ``run`` becomes one line
``rabbit-pin: error: <message>`` on stderr and exit status 2, never a traceback. Argument
errors also exit with status 2 (argparse's convention).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping, Sequence

from rabbit_pin.exceptions import RabbitPinError

from . import analyze, check, info, view, walk
from ._base import EXIT_ERROR, EXIT_INTERRUPTED, EXIT_PIPE_CLOSED, PROG, Parser, Subcommand

#: The registry: subcommand name -> (add_arguments, run, help).
COMMANDS: dict[str, Subcommand] = {
    "info": info.COMMAND,
    "check": check.COMMAND,
    "walk": walk.COMMAND,
    "view": view.COMMAND,
    "analyze": analyze.COMMAND,
}

__all__ = [
    "COMMANDS",
    "EXIT_ERROR",
    "EXIT_INTERRUPTED",
    "PROG",
    "Parser",
    "Subcommand",
    "build_parser",
    "main",
]


# --- main ---------------------------------------------------------------------------------


def build_parser(
    subcommands: Mapping[str, Subcommand] | None = None,
) -> argparse.ArgumentParser:
    """Return the top-level parser with one sub-parser per subcommand (default registry)."""
    from rabbit_pin import __version__

    parser = Parser(
        prog=PROG,
        description="Simulation and discrete-time walking control of planar bipeds.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, command in (COMMANDS if subcommands is None else subcommands).items():
        sub_parser = sub.add_parser(name, help=command.help, description=command.help)
        command.add_arguments(sub_parser)
        sub_parser.set_defaults(_run=command.run)
    return parser


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def main(
    argv: Sequence[str] | None = None,
    *,
    subcommands: Mapping[str, Subcommand] | None = None,
) -> int:
    """Run ``rabbit-pin`` with ``argv`` (default ``sys.argv[1:]``) and return the exit status.

    Parameters
    ----------
    argv
        Command-line arguments, without the program name.
    subcommands
        The registry to dispatch on; default :data:`COMMANDS`.

    Returns
    -------
    int
        0 on success; 2 on a usage error or a :class:`RabbitPinError` (reported on stderr
        as one line ``rabbit-pin: error: <message>``); 130 on Ctrl-C; 141 when the
        reader closed the output early (``| head``), quietly.
    """
    parser = build_parser(subcommands)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on errors and 0 on --help / --version
        return 0 if exc.code is None else exc.code if isinstance(exc.code, int) else EXIT_ERROR
    try:
        status = int(args._run(args))
        sys.stdout.flush()  # here, not at exit, so that a closed pipe is caught below
        return status
    except BrokenPipeError:
        # the rest of the output goes nowhere (also what is still buffered at exit)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_PIPE_CLOSED
    except RabbitPinError as exc:
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
