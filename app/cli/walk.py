"""``rabbit-pin walk``: the walk from rest, its table, JSON summary, figures and record."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rabbit_pin.exceptions import ResultFileError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.scaling import derive_gait

from ._base import (
    EXIT_WALK_FAILED,
    Subcommand,
    add_robot_arguments,
    add_view_options,
    check_view_options,
    load_robot_from,
    writable,
)
from .view import check_drawable, show


def _add_arguments(p: argparse.ArgumentParser) -> None:
    add_robot_arguments(p)
    p.add_argument("--steps", type=int, default=10, help="steps to walk (default 10)")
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
                   help=f"t_f [s] ({scaled} {d.step_time:g} for RABBIT)")
    p.add_argument("--sample-time", type=float, default=None,
                   help=f"tau [s] ({scaled} {d.sample_time:g} for RABBIT: "
                   f"{d.samples_per_step} samples per step)")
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
        help="hip speed after impact [m/s]; default derived from the inverted pendulum",
    )
    p.add_argument("--json", type=Path, metavar="FILE", help="write the JSON summary")
    p.add_argument("--plots", type=Path, metavar="DIR", help="write figures 3-7 as PNG")
    p.add_argument("--save", type=Path, metavar="FILE.npz", help="save the walk record")
    p.add_argument(
        "--no-reach-check",
        action="store_true",
        help="skip the check, before walking, that the gait is within the robot's torque "
        "and friction limits for some input (about 2 s)",
    )
    add_view_options(p)


def _run(args: argparse.Namespace) -> int:
    from ..figures import write_figures
    from ..walk import check_reach, check_walk, format_table, simulation_options, walk

    # everything that can be checked is checked before the walk: robot, bounds, outputs,
    # meshes
    biped = load_robot_from(args)
    torso_rate = None if args.torso_rate is None else math.radians(args.torso_rate)
    source = derive_gait(
        biped,
        paper=args.gait == "paper",
        speed=args.speed,
        step_time=args.step_time,
        sample_time=args.sample_time,
        impact_velocity=args.impact_velocity,
        initial_torso_rate=torso_rate,
        post_impact_speed=args.post_impact_speed,
    )
    gait = source.gait
    steps, duration = check_walk(gait, args.steps, simulation_options(gait))
    check_view_options(args, duration)
    outputs = ((args.json, "JSON summary"), (args.save, "walk record"), (args.html, "HTML"))
    for path, what in outputs:
        if path is not None:
            writable(path, what)
    if args.plots is not None:
        try:
            args.plots.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            msg = f"cannot create the plots folder {str(args.plots)!r}: {exc}"
            raise ResultFileError(msg) from None
    check_drawable(biped, args)
    reach = None if args.no_reach_check else check_reach(biped, gait)
    w = walk(biped, source, steps=steps)
    if reach is not None:
        w.summary["reach"] = reach.as_dict()
    print(format_table(w.summary))
    try:
        if args.json is not None:
            args.json.write_text(json.dumps(w.summary, indent=2) + "\n")
        if args.save is not None:
            w.result.save(args.save)
    except OSError as exc:
        raise ResultFileError(f"cannot write output: {exc}") from None
    if args.plots is not None:
        for path in write_figures(w.result, args.plots):
            print(f"wrote {path}")
    show(biped, w.result, args)
    return 0 if w.succeeded else EXIT_WALK_FAILED


COMMAND = Subcommand(_add_arguments, _run, "walk from rest under Chemori's controller")
