"""``rabbit-pin view``: show a saved walk in Meshcat or as a self-contained HTML file."""

from __future__ import annotations

import argparse
from pathlib import Path

from rabbit_pin.model import Biped, load_biped
from rabbit_pin.sim import WalkResult, load_result

from ._base import Subcommand, add_view_options, check_rate, writable


def show(biped: Biped, result: WalkResult, args: argparse.Namespace) -> None:
    """Export and/or play ``result`` as ``args.html`` / ``args.view`` ask."""
    if args.html is None and not args.view:
        return
    from rabbit_pin import viewer

    if args.html is not None:
        path = viewer.export_html(biped, result, args.html, rate=args.rate)
        print(f"wrote {path}")
    if args.view:
        viewer.animate(biped, result, rate=args.rate, loop=True)


def _add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("result", type=Path, metavar="RESULT.npz", help="a walk record (--save)")
    add_view_options(p)


def _run(args: argparse.Namespace) -> int:
    check_rate(args)
    result = load_result(args.result)
    urdf = result.metadata.get("urdf")
    biped = load_biped(urdf)
    if args.html is None and not args.view:
        args.view = True
    if args.html is not None:
        writable(args.html, "HTML")
    show(biped, result, args)
    return 0


COMMAND = Subcommand(_add_arguments, _run, "show a saved walk in Meshcat or HTML")
