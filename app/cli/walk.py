"""``rabbit-pin walk``: the walk from rest, its table, JSON summary, figures and record."""

from __future__ import annotations

import argparse
import json

from rabbit_pin.exceptions import ResultFileError

from ._base import (
    EXIT_WALK_FAILED,
    Output,
    Subcommand,
    add_gait_arguments,
    add_robot_arguments,
    add_view_options,
    check_outputs,
    check_view_options,
    gait_from,
    load_robot_from,
    make_folder,
    path_argument,
)
from .view import check_drawable, show


def _add_arguments(p: argparse.ArgumentParser) -> None:
    add_robot_arguments(p)
    p.add_argument("--steps", type=int, default=10, help="steps to walk (default 10)")
    add_gait_arguments(p)
    p.add_argument("--json", type=path_argument, metavar="FILE", help="write the JSON summary")
    p.add_argument("--plots", type=path_argument, metavar="DIR", help="write figures 3-7 as PNG")
    p.add_argument("--save", type=path_argument, metavar="FILE.npz", help="save the walk record")
    p.add_argument(
        "--no-reach-check",
        action="store_true",
        help="skip the check, before walking, that the gait is within the robot's torque "
        "and friction limits for some input (about 0.1 s; 1-7 s for a gait it refuses)",
    )
    add_view_options(p)


def _run(args: argparse.Namespace) -> int:
    from ..figures import write_figures
    from ..walk import check_reach, check_walk, format_table, simulation_options, walk

    # everything that can be checked is checked before the walk: robot, bounds, outputs,
    # meshes
    biped = load_robot_from(args)
    source = gait_from(args, biped)
    gait = source.gait
    steps, duration = check_walk(gait, args.steps, simulation_options(gait))
    check_view_options(args, duration)
    check_outputs(
        (Output(args.json, "JSON summary", "--json"), Output(args.save, "walk record", "--save"),
         Output(args.html, "HTML", "--html")),
        ((biped.urdf, "the robot's URDF"),),
    )
    if args.plots is not None:
        make_folder(args.plots, "plots folder")
    check_drawable(biped, args)
    reach = None if args.no_reach_check else check_reach(biped, gait, steps=steps)
    w = walk(biped, source, steps=steps)
    w.summary["reach"] = None if reach is None else reach.as_dict()  # null: not checked
    print(format_table(w.summary))
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(w.summary, indent=2) + "\n")
            print(f"wrote {args.json}")
        if args.save is not None:
            w.result.save(args.save)
            print(f"wrote {args.save}")
    except OSError as exc:
        raise ResultFileError(f"cannot write output: {exc}") from None
    if args.plots is not None:
        for path in write_figures(w.result, args.plots):
            print(f"wrote {path}")
    show(biped, w.result, args)
    return 0 if w.succeeded else EXIT_WALK_FAILED


COMMAND = Subcommand(_add_arguments, _run, "walk from rest under Chemori's controller")
