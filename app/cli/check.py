"""``rabbit-pin check``: is a URDF (or a named robot) a usable planar biped, and why not."""

from __future__ import annotations

import argparse

from rabbit_pin.exceptions import ParameterError

from ._base import EXIT_ERROR, Subcommand, add_robot_arguments, path_argument, robot_options


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser, positional=True)
    # the option of walk, info and analyze, as well as the positional URDF
    parser.add_argument("--urdf", dest="urdf_option", type=path_argument, default=None,
                        metavar="PATH",
                        help="URDF of a planar biped, as the positional URDF (give one of the two)")
    parser.add_argument(
        "--gait",
        choices=("derived", "paper"),
        default="derived",
        help="the gait whose final state is checked: derived from the robot's size "
        "(default) or the paper's literal values",
    )
    parser.add_argument(
        "--no-reach-check",
        action="store_true",
        help="skip the reach check, the least peak torque and friction ratio of the gait's "
        "steps (1.5-2.5 s): usable once the gait has a final state",
    )


def _run(args: argparse.Namespace) -> int:
    from rabbit_pin.check import check_robot, format_check

    if args.urdf_option is not None:
        if args.urdf is not None:
            raise ParameterError(
                "--urdf", str(args.urdf_option), "names the URDF, and so does the positional "
                f"URDF {str(args.urdf)!r}: give it once, as URDF or as --urdf PATH",
            )
        args.urdf = args.urdf_option
    if args.urdf is not None and args.robot is not None:  # as walk's options say it
        raise ParameterError("--robot", args.robot, "give a URDF or --robot, not both")
    report = check_robot(
        args.urdf, robot=args.robot, paper=args.gait == "paper",
        reach=not args.no_reach_check, **robot_options(args)
    )
    notes = []
    if report.biped is not None:  # what --html and --view read: every <visual> (the
        # meshcat package they also need is the viewer extra's, not the URDF's concern)
        from rabbit_pin.exceptions import RabbitPinError
        from rabbit_pin.viewer.geometry import visual_model

        try:
            visual_model(report.biped)
        except RabbitPinError as exc:
            notes.append(f"drawing: walk --html or --view would fail (walking would not): "
                         f"{' '.join(str(exc).split())}")
    print(format_check(report, notes))
    return 0 if report.usable else EXIT_ERROR


COMMAND = Subcommand(
    _add_arguments,
    _run,
    "check a robot: usable planar biped or not (and why), parameters, torso model, gait; "
    "exit 0 if usable, 2 if not",
)
