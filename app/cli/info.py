"""``rabbit-pin info``: describe a biped (bodies, masses, legs, limits)."""

from __future__ import annotations

import argparse

from ._base import Subcommand, add_urdf_argument


def _add_arguments(parser: argparse.ArgumentParser) -> None:
    add_urdf_argument(parser)


def _run(args: argparse.Namespace) -> int:
    from rabbit_pin.info import format_info
    from rabbit_pin.model import load_biped

    print(format_info(load_biped(args.urdf)))
    return 0


COMMAND = Subcommand(_add_arguments, _run, "describe a biped: bodies, masses, legs, limits")
