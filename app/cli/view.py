"""``rabbit-pin view``: show a saved walk in Meshcat or as a self-contained HTML file."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from rabbit_pin.exceptions import ParameterError, RobotMismatchError
from rabbit_pin.model import Biped
from rabbit_pin.sim import WalkResult, load_result
from rabbit_pin.sim.result import load_record_robot

from ._base import (
    Output,
    Subcommand,
    add_robot_arguments,
    add_view_options,
    check_outputs,
    check_view_options,
    load_robot_from,
    path_argument,
)

if TYPE_CHECKING:
    from rabbit_pin.viewer.trajectory import WalkTrajectory


def show(biped: Biped, result: WalkTrajectory, args: argparse.Namespace) -> None:
    """Export and/or play ``result`` as ``args.html`` / ``args.view`` ask.

    The live viewer plays until Ctrl-C and then returns (its API); for the command line
    that is an interruption, so it is raised again here: exit status 130.
    """
    if args.html is None and not args.view:
        return
    from rabbit_pin import viewer

    if args.html is not None:
        path = viewer.export_html(biped, result, args.html, rate=args.rate)
        print(f"wrote {path}")
    if args.view:
        viewer.animate(biped, result, rate=args.rate, loop=True)
        raise KeyboardInterrupt


def check_drawable(biped: Biped, args: argparse.Namespace) -> None:
    """When the walk is to be shown, check that meshcat is there and the meshes are found."""
    if args.html is not None or args.view:
        from rabbit_pin import viewer

        viewer.check_drawable(biped)


def record_robot(result: WalkResult, args: argparse.Namespace) -> Biped:
    """The robot of a record, loaded as the options say, and refused if it is another one.

    With ``--robot`` (or ``--urdf`` with ``--lock``/``--feet``) the robot is loaded as the
    options say and must have the recorded SHA-256; ``--lock``/``--feet`` alone are refused
    (the record says how its robot was reduced). Without them
    :func:`~rabbit_pin.sim.result.load_record_robot` finds it (``--urdf``, the recorded
    path, or a named robot) and loads it as the record says it was (its locked joints and
    feet: Bolt needs no options).

    Raises
    ------
    RobotMismatchError
        The robot given is not the record's.
    ParameterError
        ``--lock`` or ``--feet`` without ``--robot`` or ``--urdf``.
    """
    recorded = str(result.metadata["urdf_sha256"])
    if args.robot is None and args.urdf is None and (args.lock or args.feet):
        raise ParameterError(
            "--lock/--feet", ",".join(args.lock) if args.lock else args.feet,
            "apply to the robot given by --robot or --urdf; without them the record's robot "
            "is loaded as it was recorded, with its own locked joints and feet",
        )
    if args.robot is not None or args.lock is not None or args.feet is not None:
        biped = load_robot_from(args)
        if biped.urdf_sha256 != recorded:
            raise RobotMismatchError(
                str(result.metadata["urdf"]),
                recorded,
                str(biped.urdf),
                biped.urdf_sha256,
                f"the robot {biped.name!r} ({str(biped.urdf)!r}, SHA-256 "
                f"{biped.urdf_sha256[:12]}…) is not the robot of this record (SHA-256 "
                f"{recorded[:12]}…)",
            )
        return biped
    return load_record_robot(result, args.urdf, package_dirs=args.package_dirs or ())


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("result", type=path_argument, metavar="RESULT.npz",
                   help="a walk record (--save)")
    add_robot_arguments(
        p,
        urdf_help=(
            "where the record's robot is now, if its URDF has moved (it must be the same "
            "robot: the same SHA-256 as recorded)"
        ),
    )
    add_view_options(p)


def drawable(result: WalkResult, nq: int) -> WalkTrajectory:
    """The part of ``result`` that can be drawn: all of it, or up to its last finite state.

    A walk that failed as ``"non-finite"`` ends with samples that are not finite; they are
    cut, with a note on stderr (:func:`rabbit_pin.viewer.trajectory.finite_prefix`).
    """
    from rabbit_pin.viewer.trajectory import finite_prefix

    shown, cut = finite_prefix(result, nq)
    if cut:
        print(
            f"note: the last {cut} sample(s) of the record are not finite (the walk failed: "
            f"{result.failure.kind if result.failure else 'no failure recorded'}); showing "
            f"it up to t = {shown.time[-1]:.6g} s",
            file=sys.stderr,
        )
        return shown
    return result


def _run(args: argparse.Namespace) -> int:
    result = load_result(args.result)
    if args.html is None and not args.view:
        args.view = True
    shown = drawable(result, 7)
    check_view_options(args, float(shown.time[-1] - shown.time[0]))
    biped = record_robot(result, args)  # reads the robot, writes nothing
    check_outputs((Output(args.html, "HTML", "--html"),),
                  ((args.result, "the walk record to show"), (biped.urdf, "the robot's URDF")))
    check_drawable(biped, args)
    show(biped, shown, args)
    return 0


COMMAND = Subcommand(_add_arguments, _run, "show a saved walk in Meshcat or HTML")
