"""``rabbit-pin info``: describe a biped (bodies, masses, legs, limits) and its gait."""

from __future__ import annotations

import argparse

from ._base import Subcommand, add_robot_arguments, load_robot_from


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)


def _run(args: argparse.Namespace) -> int:
    from rabbit_pin.info import format_gait, format_info
    from rabbit_pin.scaling import derive_gait

    biped = load_robot_from(args)
    print(format_info(biped))
    print(format_gait(derive_gait(biped)))
    return 0


COMMAND = Subcommand(
    _add_arguments, _run, "describe a biped: bodies, masses, legs, limits, derived gait"
)
