"""What every subcommand shares: the :class:`Subcommand` record, common options, exit codes."""

from __future__ import annotations

import argparse
import math
import os
import re
import shlex
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, NoReturn

from rabbit_pin.exceptions import ParameterError, ResultFileError
from rabbit_pin.validation import resolved_path

if TYPE_CHECKING:
    from rabbit_pin.model import Biped
    from rabbit_pin.robots import RobotChoice
    from rabbit_pin.scaling import DerivedGait

PROG = "rabbit-pin"
#: Exit status of a usage error or of any RabbitPinError.
EXIT_ERROR = 2
#: Exit status of a walk that did not walk every requested step.
EXIT_WALK_FAILED = 1
#: Exit status of Ctrl-C (SIGINT), as a shell reports a process it interrupted: 128 + 2.
EXIT_INTERRUPTED = 130
#: The reader of the output closed it (``rabbit-pin check … | head -1``): 128 + SIGPIPE, as a
#: shell reports a program stopped by a closed pipe.
EXIT_PIPE_CLOSED = 141

AddArguments = Callable[[argparse.ArgumentParser], None]
Run = Callable[[argparse.Namespace], int]

#: A command-line word that is a negative number: ``-3``, ``-0.5``, ``-.5``, ``-1e3``,
#: ``-1.5E-2``, ``-inf``, ``-nan``; or a range that starts with one, ``-1:0.5:3``.
NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf|infinity|nan)(?::\S*)?$", re.IGNORECASE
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

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        """:meth:`argparse.ArgumentParser.parse_args`, pointing a bare URDF to ``--urdf``.

        A URDF given as a bare word where the command takes none (``rabbit-pin walk
        robot.urdf``) is named in the error with the ``--urdf`` to use; one given besides
        a robot already named is said to be one too many.
        """
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            message = "unrecognized arguments: " + " ".join(extras)
            urdf = next((w for w in extras if w.lower().endswith((".urdf", ".xml"))), None)
            named = any(getattr(parsed, key, None) is not None
                        for key in ("urdf", "urdf_option", "robot"))
            if urdf is not None:
                message += ("; a command takes one robot, and one is given already" if named
                            else f"; give the robot as --urdf {shlex.quote(urdf)}")
            # the subcommand's options are what the words were meant for
            words = [getattr(parsed, key, None) for key in ("command", "analysis")]
            where = " ".join([self.prog] + [w for w in words if isinstance(w, str)])
            self.exit(2, f"{PROG}: error: {message} (see '{where} --help')\n")
        return parsed

    def error(self, message: str) -> NoReturn:
        """A usage error as one line, like every other error of the CLI, and exit 2."""
        self.exit(2, f"{PROG}: error: {message} (see '{self.prog} --help')\n")


def path_argument(text: str) -> Path:
    """A path option's value (argparse ``type``); an empty one is refused.

    ``Path("")`` is the current folder: ``--html ""`` would be read as "write the HTML over
    the folder ``.``", ``--urdf ""`` as the folder of the command.
    """
    if text == "":
        raise argparse.ArgumentTypeError("an empty path: give the file or folder to use")
    return Path(text)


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
    parser.add_argument("--urdf", type=path_argument, default=None, metavar="PATH", help=help)


def add_robot_arguments(
    parser: argparse.ArgumentParser,
    *,
    positional: bool = False,
    urdf_help: str = "URDF of a planar biped (default: the built-in RABBIT)",
) -> None:
    """The options that choose and reduce the robot, shared by ``walk``, ``info``, ``check``.

    ``--urdf PATH`` (or the positional ``URDF`` with ``positional=True``) or ``--robot
    NAME``; ``--lock NAME=VALUE,...`` (repeatable), ``--feet A,B`` and ``--package-dir DIR``
    (repeatable) are passed to the loader (:func:`load_robot_from`).
    """
    from rabbit_pin.robots import robots

    if positional:
        parser.add_argument("urdf", nargs="?", type=path_argument, default=None, metavar="URDF",
                            help=urdf_help)
    else:
        add_urdf_argument(parser, urdf_help)
    parser.add_argument("--robot", metavar="NAME", default=None,
                        help=f"a built-in robot: {', '.join(robots())}")
    parser.add_argument("--lock", metavar="JOINT=VALUE,...", action="append", default=None,
                        help="lock joints at values [rad], e.g. FL_HAA=0,FR_HAA=0 "
                        "(repeatable: the joints of every --lock together)")
    parser.add_argument("--feet", metavar="FRAME,FRAME", default=None,
                        help="names of the two foot frames, e.g. FL_FOOT,FR_FOOT")
    parser.add_argument("--package-dir", dest="package_dirs", action="append", type=path_argument,
                        default=[], metavar="DIR",
                        help="folder in which package:// mesh names resolve (repeatable)")


def parse_lock(text: str | list[str]) -> dict[str, float]:
    """``"FL_HAA=0,FR_HAA=0.1"`` → ``{"FL_HAA": 0.0, "FR_HAA": 0.1}``.

    A list (``--lock`` given several times) is read as its parts joined: every joint of
    every ``--lock``.

    Raises
    ------
    ParameterError
        A part that is not ``NAME=NUMBER``, or a name given twice.
    """
    locked: dict[str, float] = {}
    for part in (text if isinstance(text, str) else ",".join(text)).split(","):
        name, sep, raw = part.partition("=")
        name = name.strip()
        try:
            value = float(raw)
        except ValueError:
            value = math.nan
        if not (sep and name and math.isfinite(value)):
            raise ParameterError(
                "--lock", part, "must be JOINT=VALUE[,JOINT=VALUE...] with finite values [rad]"
            )
        if name in locked:
            raise ParameterError("--lock", name, "names the joint twice")
        locked[name] = value
    return locked


def parse_feet(text: str) -> tuple[str, str]:
    """``"FL_FOOT,FR_FOOT"`` → ``("FL_FOOT", "FR_FOOT")``.

    Raises
    ------
    ParameterError
        Not two non-empty names.
    """
    names = [n.strip() for n in text.split(",")]
    if len(names) != 2 or not all(names):
        raise ParameterError("--feet", text, "must be two frame names, FRAME,FRAME")
    return names[0], names[1]


def robot_options(args: argparse.Namespace) -> dict[str, Any]:
    """The loader's keyword arguments from ``--lock``, ``--feet`` and ``--package-dir``."""
    return {
        "locked": parse_lock(args.lock) if args.lock is not None else None,
        "feet": parse_feet(args.feet) if args.feet is not None else None,
        "package_dirs": list(args.package_dirs),
    }


def robot_choice(args: argparse.Namespace, *, resolve: bool = False) -> RobotChoice:
    """The robot the options name (:func:`add_robot_arguments`), not yet loaded.

    Parameters
    ----------
    args
        The parsed options.
    resolve
        Make the URDF path absolute (for work that other processes do).

    Raises
    ------
    ParameterError
        Both ``--urdf`` and ``--robot``, or a malformed ``--lock`` / ``--feet``.
    """
    from rabbit_pin.robots import RobotChoice

    options = robot_options(args)
    urdf = None
    if args.urdf is not None:
        urdf = str(args.urdf.expanduser().resolve() if resolve else args.urdf)
    return RobotChoice(
        robot=args.robot,
        urdf=urdf,
        locked=tuple((options["locked"] or {}).items()),
        feet=options["feet"],
        package_dirs=tuple(str(d) for d in options["package_dirs"]),
    )


def load_robot_from(args: argparse.Namespace) -> Biped:
    """Load the robot the options name (:func:`add_robot_arguments`).

    Raises
    ------
    ParameterError
        Both ``--urdf`` and ``--robot``, or a malformed ``--lock`` / ``--feet``.
    RabbitPinError
        What the loader raises.
    """
    return robot_choice(args).load()


def add_gait_arguments(p: argparse.ArgumentParser) -> None:
    """The gait options of ``walk`` and ``analyze``: ``--gait derived|paper`` and overrides.

    :func:`gait_from` turns them into the gait (:func:`rabbit_pin.scaling.derive_gait`).
    """
    from rabbit_pin.gait import GaitParameters

    p.add_argument(
        "--gait",
        choices=("derived", "paper"),
        default="derived",
        help="derived: the paper's gait scaled to the robot's leg length (default; for "
        "RABBIT the paper's values); paper: the paper's literal values (0.132 m/s, 1.2 s, "
        "0.05 s, -0.07 m/s, 6 deg/s). The options below override either.",
    )
    d = GaitParameters()  # RABBIT's derived gait is the paper's section V exactly
    scaled = "default: scaled to the robot;"
    p.add_argument("--speed", type=float, default=None,
                   help=f"mean speed [m/s] ({scaled} {d.speed:g} for RABBIT)")
    p.add_argument("--step-time", type=float, default=None,
                   help=f"t_f [s] ({scaled} {d.step_time:g} for RABBIT; alone, with the "
                   "derived gait, it moves tau to keep a whole number of samples: see "
                   "--sample-time)")
    p.add_argument("--sample-time", type=float, default=None,
                   help=f"tau [s] ({scaled} {d.sample_time:g} for RABBIT: "
                   f"{d.samples_per_step} samples per step; with --step-time alone and the "
                   "derived gait, the scaled tau if it divides t_f, else t_f over the nearest "
                   "whole number of them)")
    p.add_argument("--impact-velocity", type=float, default=None,
                   help=f"v_p < 0 [m/s] ({scaled} {d.impact_velocity:g} for RABBIT)")
    p.add_argument(
        "--torso-rate", type=float, default=None,
        help=f"initial torso rate q1dot(0) [deg/s] ({scaled} "
        f"{math.degrees(d.initial_torso_rate):g} for RABBIT)",
    )
    p.add_argument(
        "--post-impact-speed",
        type=float,
        default=None,
        metavar="V",
        help="centre-of-mass horizontal speed after impact (eq. 43) [m/s]; default derived "
        "from the inverted pendulum",
    )
    p.add_argument(
        "--mu0", type=float, default=None, metavar="MU",
        help=f"friction coefficient of the ground (default {d.mu0:g}): the controller keeps "
        f"|lambda_t| <= alpha*mu0*lambda_n (alpha = {d.alpha:g}), and a foot that slips "
        "(|lambda_t| > mu0*lambda_n) ends the walk",
    )


def gait_from(args: argparse.Namespace, biped: Biped) -> DerivedGait:
    """The gait the options of :func:`add_gait_arguments` give for ``biped``.

    Raises
    ------
    ParameterError
        A value the gait refuses.
    """
    from rabbit_pin.gait import MAX_INITIAL_TORSO_RATE
    from rabbit_pin.scaling import derive_gait

    # refused in the unit it was typed in (the gait's is rad/s)
    if args.torso_rate is not None and not math.isfinite(args.torso_rate):
        raise ParameterError("--torso-rate", args.torso_rate, "must be a finite number [°/s]")
    if args.torso_rate is not None and not abs(args.torso_rate) <= math.degrees(
            MAX_INITIAL_TORSO_RATE):
        raise ParameterError(
            "--torso-rate", args.torso_rate,
            f"must be at most {math.degrees(MAX_INITIAL_TORSO_RATE):g}°/s in magnitude: "
            "faster, the torso passes the 45° fall limit within 0.125 s",
        )
    torso_rate = None if args.torso_rate is None else math.radians(args.torso_rate)
    return derive_gait(
        biped,
        paper=args.gait == "paper",
        speed=args.speed,
        step_time=args.step_time,
        sample_time=args.sample_time,
        impact_velocity=args.impact_velocity,
        initial_torso_rate=torso_rate,
        post_impact_speed=args.post_impact_speed,
        mu0=args.mu0,
    )


def add_view_options(p: argparse.ArgumentParser) -> None:
    """``--view``, ``--html FILE`` and ``--rate``, shared by ``walk`` and ``view``."""
    p.add_argument("--view", action="store_true", help="play the walk in Meshcat (127.0.0.1)")
    p.add_argument("--html", type=path_argument, metavar="FILE", help="write a self-contained HTML")
    p.add_argument("--rate", type=float, default=None,
                   help="playback speed factor of --view or --html (default 1)")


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
        ``--rate`` is not positive and finite, or given with nothing to play, or the
        animation would have more than ``rabbit_pin.viewer.MAX_FRAMES`` frames.
    """
    from rabbit_pin.viewer.frames import DEFAULT_FPS, check_rate, frame_count

    if args.rate is None:
        args.rate = 1.0
    elif args.html is None and not args.view:
        raise ParameterError("--rate", args.rate, "sets the playback speed of --view or "
                             "--html; give one of them, or leave --rate out")
    check_rate(args.rate, DEFAULT_FPS)
    if args.html is not None or args.view:
        frame_count(duration, args.rate)


def _resolved(path: Path, what: str) -> Path:
    """``path`` made absolute, its links followed; a link loop is a :class:`ResultFileError`."""
    return resolved_path(
        path, lambda why: ResultFileError(f"cannot write the {what} {str(path)!r}: {why}"))


def writable(path: Path, what: str) -> None:
    """Fail before the walk, not after it, when an output file cannot be written."""
    target = path.expanduser()
    parent = _resolved(path, what).parent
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


def make_folder(path: Path, what: str) -> None:
    """Create the output folder ``path`` (or keep it), in a folder that exists."""
    parent = _resolved(path, what).parent
    if not parent.is_dir():
        raise ResultFileError(f"cannot create the {what} {str(path)!r}: its parent folder "
                              f"{str(parent)!r} does not exist; create it first")
    try:
        path.expanduser().mkdir(exist_ok=True)
    except OSError as exc:
        raise ResultFileError(f"cannot create the {what} {str(path)!r}: "
                              f"{exc.strerror or exc}") from None


class Output(NamedTuple):
    """A file a command writes, for :func:`check_outputs`.

    Attributes
    ----------
    path
        Where; ``None``: not asked for.
    what
        What it is, e.g. ``"JSON summary"``, ``"table's sidecar"``.
    option
        The option that names it (``"--json"``), or from which it is derived (``"--table"``
        for the table's sidecar).
    given
        The option's value as given, when ``path`` is derived from it (the sidecar's table).
    """

    path: Path | None
    what: str
    option: str
    given: Path | None = None


def _same_file(a: Path, b: Path, what: str) -> bool:
    """``a`` and ``b`` name one file: the same resolved path, or one file under two names."""
    ra, rb = _resolved(a, what), _resolved(b, what)
    if ra == rb:
        return True
    try:
        return ra.exists() and rb.exists() and os.path.samefile(ra, rb)
    except OSError:
        return False


def check_outputs(
    outputs: Sequence[Output], inputs: Sequence[tuple[Path | None, str]] = ()
) -> None:
    """Each output writable, no two outputs one file, and no output an input file.

    Parameters
    ----------
    outputs
        The files the command would write (:class:`Output`).
    inputs
        ``(path, name)`` of the files it reads, e.g. ``(biped.urdf, "the robot's URDF")``;
        a ``None`` path is none.

    Raises
    ------
    ResultFileError
        An output cannot be written (:func:`writable`).
    ParameterError
        Two outputs name the same file, or an output names an input: writing it would
        overwrite the other, or the file the command reads.
    """
    given = [o for o in outputs if o.path is not None]
    read = [(path, name) for path, name in inputs if path is not None]

    def where(o: Output) -> str:  # the output, and the option's value it comes from
        assert o.path is not None
        return f"the {o.what}" if o.given is None else f"the {o.what} {str(o.path)!r}"

    for i, out in enumerate(given):
        path = out.path
        assert path is not None
        shown = str(out.given if out.given is not None else path)
        for source, name in read:
            if _same_file(path, source, out.what):
                raise ParameterError(
                    out.option, shown, f"{where(out)} would be written over {name}, which "
                    f"this command reads: give {out.option} another name",
                )
        writable(path, out.what)
        for other in given[:i]:
            assert other.path is not None
            if _same_file(path, other.path, out.what):
                options = (out.option if other.option == out.option
                           else f"{other.option}, {out.option}")
                same = "" if shown == str(path) else f", {str(path)!r}"
                raise ParameterError(
                    options, shown, f"the {other.what} and the {out.what} would be one "
                    f"file{same}: give each its own name",
                )
