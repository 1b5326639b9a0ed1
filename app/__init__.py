"""The application layer of rabbit-pin: the walk from rest (and, later, the gait analyses).

It is the one package that uses all three others: :mod:`rabbit_pin` (model and control),
:mod:`rabbit_pin.sim` (the plant) and :mod:`rabbit_pin.viewer`; none of them imports it. The
command line, :mod:`rabbit_pin.app.cli`, is a thin shell over this Python API::

    from rabbit_pin import load_biped
    from rabbit_pin.app import walk

    w = walk(load_biped(), steps=10)
    print(w.summary["status"], w.summary["mean_speed"])
"""

from __future__ import annotations

from .walk import (
    MAX_STEPS,
    MAX_WALK_DURATION,
    Walk,
    check_walk,
    format_table,
    simulation_options,
    summarize,
    time_limit,
    walk,
)

__all__ = [
    "MAX_STEPS",
    "MAX_WALK_DURATION",
    "Walk",
    "check_walk",
    "format_table",
    "simulation_options",
    "summarize",
    "time_limit",
    "walk",
]
