"""What every subcommand shares: the :class:`Subcommand` record, common options, exit codes."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

from rabbit_pin.exceptions import ResultFileError, ViewerError

PROG = "rabbit-pin"
#: Exit status of a usage error or of any RabbitPinError.
EXIT_ERROR = 2
#: Exit status of a walk that did not walk every requested step.
EXIT_WALK_FAILED = 1

AddArguments = Callable[[argparse.ArgumentParser], None]
Run = Callable[[argparse.Namespace], int]


class Subcommand(NamedTuple):
    """One subcommand of ``rabbit-pin``.

    Attributes
    ----------
    add_arguments
        Adds the subcommand's options to its parser.
    run
        Executes it; returns the exit status.
    help
        One-line description shown by ``rabbit-pin --help``.
    """

    add_arguments: AddArguments
    run: Run
    help: str = ""


def add_urdf_argument(parser: argparse.ArgumentParser) -> None:
    """Add the common ``--urdf PATH`` option (default: the built-in RABBIT)."""
    parser.add_argument(
        "--urdf",
        type=Path,
        default=None,
        metavar="PATH",
        help="URDF of a planar five-link biped (default: the built-in RABBIT)",
    )


def add_view_options(p: argparse.ArgumentParser) -> None:
    """``--view``, ``--html FILE`` and ``--rate``, shared by ``walk`` and ``view``."""
    p.add_argument("--view", action="store_true", help="play the walk in Meshcat (127.0.0.1)")
    p.add_argument("--html", type=Path, metavar="FILE", help="write a self-contained HTML")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")

def writable(path: Path, what: str) -> None:
    """Fail before the walk, not after it, when an output file cannot be written."""
    target = path.expanduser()
    parent = target.resolve().parent
    if not parent.is_dir():
        raise ResultFileError(f"cannot write the {what} {str(path)!r}: no folder {str(parent)!r}")
    if target.is_dir():
        raise ResultFileError(f"cannot write the {what} {str(path)!r}: it is a folder")
    existed = target.exists()
    try:
        with open(target, "a"):
            pass
    except OSError as exc:
        raise ResultFileError(f"cannot write the {what} {str(path)!r}: {exc.strerror}") from None
    if not existed:
        target.unlink()


def check_rate(args: argparse.Namespace) -> None:
    if not (math.isfinite(args.rate) and args.rate > 0):
        raise ViewerError(f"--rate must be a finite number > 0, got {args.rate}")

