"""What every subcommand shares: the :class:`Subcommand` record, common options, exit codes."""

from __future__ import annotations

import argparse
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

from rabbit_pin.exceptions import ResultFileError

PROG = "rabbit-pin"
#: Exit status of a usage error or of any RabbitPinError.
EXIT_ERROR = 2
#: Exit status of a walk that did not walk every requested step.
EXIT_WALK_FAILED = 1
#: Exit status of Ctrl-C (SIGINT), as a shell reports a process it interrupted: 128 + 2.
EXIT_INTERRUPTED = 130

AddArguments = Callable[[argparse.ArgumentParser], None]
Run = Callable[[argparse.Namespace], int]

#: A command-line word that is a negative number: ``-3``, ``-0.5``, ``-.5``, ``-1e3``,
#: ``-1.5E-2``, ``-inf``, ``-nan``.
NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)$", re.IGNORECASE
)


class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` that reads every negative number as a value.

    argparse tells a negative number from an option by a private pattern,
    ``_negative_number_matcher``, that up to Python 3.12 accepts only digits and a point:
    ``--torso-rate -1e3`` was read as an option and refused ("expected one argument").
    The attribute has had the same name and use, ``matcher.match(word)``, from Python 2.7
    to 3.13; :data:`NEGATIVE_NUMBER` takes its place (``tests/test_hardening.py`` checks
    it). No option of rabbit-pin looks like a number, so every such word is a value.
    Sub-parsers are of this class too (argparse makes them of the parent's class).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER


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


def add_urdf_argument(
    parser: argparse.ArgumentParser,
    help: str = "URDF of a planar five-link biped (default: the built-in RABBIT)",
) -> None:
    """Add the common ``--urdf PATH`` option."""
    parser.add_argument("--urdf", type=Path, default=None, metavar="PATH", help=help)


def add_view_options(p: argparse.ArgumentParser) -> None:
    """``--view``, ``--html FILE`` and ``--rate``, shared by ``walk`` and ``view``."""
    p.add_argument("--view", action="store_true", help="play the walk in Meshcat (127.0.0.1)")
    p.add_argument("--html", type=Path, metavar="FILE", help="write a self-contained HTML")
    p.add_argument("--rate", type=float, default=1.0, help="playback speed factor")


def check_view_options(args: argparse.Namespace, duration: float) -> None:
    """Check ``--rate`` and, when the walk is to be shown, its number of frames.

    Parameters
    ----------
    args
        The parsed options (``rate``, ``html``, ``view``).
    duration
        The longest the walk can be [s].

    Raises
    ------
    ParameterError
        ``--rate`` is not positive and finite, or the animation would have more than
        ``rabbit_pin.viewer.MAX_FRAMES`` frames.
    """
    from rabbit_pin.viewer.frames import DEFAULT_FPS, check_rate, frame_count

    check_rate(args.rate, DEFAULT_FPS)
    if args.html is not None or args.view:
        frame_count(duration, args.rate)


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
