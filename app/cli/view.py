"""``rabbit-pin view``: show a saved walk in Meshcat or as a self-contained HTML file."""

from __future__ import annotations

import argparse
from pathlib import Path

from rabbit_pin.model import Biped
from rabbit_pin.sim import WalkResult, load_result
from rabbit_pin.sim.result import load_record_robot

from ._base import Subcommand, add_urdf_argument, add_view_options, check_view_options, writable


def show(biped: Biped, result: WalkResult, args: argparse.Namespace) -> None:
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


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("result", type=Path, metavar="RESULT.npz", help="a walk record (--save)")
    add_urdf_argument(
        p,
        "where the record's robot is now, if its URDF has moved (it must be the same robot: "
        "the same SHA-256 as recorded)",
    )
    add_view_options(p)


def _run(args: argparse.Namespace) -> int:
    result = load_result(args.result)
    if args.html is None and not args.view:
        args.view = True
    check_view_options(args, float(result.time[-1] - result.time[0]))
    if args.html is not None:
        writable(args.html, "HTML")
    biped = load_record_robot(result, args.urdf)
    check_drawable(biped, args)
    show(biped, result, args)
    return 0


COMMAND = Subcommand(_add_arguments, _run, "show a saved walk in Meshcat or HTML")
