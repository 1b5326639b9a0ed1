"""Gait analysis: the periodic gait, basin, mismatch, pushes and speed maps, as sweeps.

The sweeps run on a local process pool or a Dask cluster.

The Python API (the command line ``rabbit-pin analyze`` is a thin shell over it)::

    from rabbit_pin import load_biped
    from rabbit_pin.app.analysis import Setup, analyze_gait, basin_sweep, open_executor
    from rabbit_pin.app.analysis import periodic_state, run_sweep

    a = analyze_gait(load_biped())                  # Z*, eigenvalues at two steps
    print(a.spectral_radius, a.residual)

    setup = Setup()                                 # built-in RABBIT, the paper's gait
    # Setup(RobotChoice(robot="bolt")): Bolt, its derived gait, period 2
    z, stance, _ = periodic_state(setup.biped(), setup.gait, setup.simulation_options())
    with open_executor(workers=2) as ex:            # or open_executor(dask="local")
        report = run_sweep(basin_sweep(setup, z, stance), "basin.csv", ex)

See ``docs/analysis.md``.
"""

from __future__ import annotations

from .adapters import MidWalkController, ResumedController
from .basin import basin_sweep, converged_fraction
from .executors import InlineExecutor, check_dask_address, open_executor
from .fixed_point import (
    GaitAnalysis,
    NoiseFloor,
    analyze_gait,
    find_fixed_point,
    jacobian,
    noise_floor,
    periodic_state,
)
from .manifold import COMPONENTS, PostImpactChart, component_direction, impact_map_rank
from .mismatch import Case, case_options, default_cases, mismatch_sweep, perturbed_plant
from .push import largest_push, push_sweep, simulate_push
from .ranges import Range, parse_named_range, parse_range
from .setup import Setup, gait_period
from .speeds import cost_of_transport, speeds_sweep
from .stepmap import StepMap, StepOutcome, walk_from
from .sweep import Sweep, SweepReport, run_sweep
from .table import ResultTable, read_table

__all__ = [
    "COMPONENTS",
    "Case",
    "GaitAnalysis",
    "InlineExecutor",
    "MidWalkController",
    "NoiseFloor",
    "PostImpactChart",
    "Range",
    "ResultTable",
    "ResumedController",
    "Setup",
    "StepMap",
    "StepOutcome",
    "Sweep",
    "SweepReport",
    "analyze_gait",
    "basin_sweep",
    "case_options",
    "check_dask_address",
    "component_direction",
    "converged_fraction",
    "cost_of_transport",
    "default_cases",
    "find_fixed_point",
    "gait_period",
    "impact_map_rank",
    "jacobian",
    "largest_push",
    "mismatch_sweep",
    "noise_floor",
    "open_executor",
    "parse_named_range",
    "parse_range",
    "periodic_state",
    "perturbed_plant",
    "push_sweep",
    "read_table",
    "run_sweep",
    "simulate_push",
    "speeds_sweep",
    "walk_from",
]
