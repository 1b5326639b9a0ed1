"""``rabbit-pin walk``: the walk from rest, its table, JSON summary, figures and record."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from rabbit_pin.exceptions import ResultFileError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import load_biped

from ._base import (
    EXIT_WALK_FAILED,
    Subcommand,
    add_urdf_argument,
    add_view_options,
    check_view_options,
    writable,
)
from .view import check_drawable, show


def _add_arguments(p: argparse.ArgumentParser) -> None:
    add_urdf_argument(p)
    d = GaitParameters()  # the paper's section V; --help shows its values
    p.add_argument("--steps", type=int, default=10, help="steps to walk (default 10)")
    p.add_argument(
        "--speed", type=float, default=d.speed, help=f"mean speed [m/s] (default {d.speed:g})"
    )
    p.add_argument(
        "--step-time", type=float, default=d.step_time, help=f"t_f [s] (default {d.step_time:g})"
    )
    p.add_argument(
        "--sample-time",
        type=float,
        default=d.sample_time,
        help=f"tau [s] (default {d.sample_time:g}: {d.samples_per_step} samples per step)",
    )
    p.add_argument(
        "--impact-velocity",
        type=float,
        default=d.impact_velocity,
        help=f"v_p < 0 [m/s] (default {d.impact_velocity:g})",
    )
    p.add_argument(  # None: the gait's own value, exactly (degrees and back lose a bit)
        "--torso-rate",
        type=float,
        default=None,
        help="initial torso rate q1dot(0) [deg/s] "
        f"(default {math.degrees(d.initial_torso_rate):g})",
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
    add_view_options(p)


def _run(args: argparse.Namespace) -> int:
    from ..figures import write_figures
    from ..walk import check_walk, format_table, simulation_options, walk

    # everything that can be checked is checked before the walk: bounds, outputs, meshes
    gait = GaitParameters(
        speed=args.speed,
        step_time=args.step_time,
        sample_time=args.sample_time,
        impact_velocity=args.impact_velocity,
        initial_torso_rate=(
            GaitParameters.initial_torso_rate  # the field's default
            if args.torso_rate is None
            else math.radians(args.torso_rate)
        ),
        post_impact_speed=args.post_impact_speed,
    )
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
    biped = load_biped(args.urdf)
    check_drawable(biped, args)
    w = walk(biped, gait, steps=steps)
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
