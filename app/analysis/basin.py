"""The basin of attraction: which perturbed starts converge to the periodic gait.

Each job starts the plant at the fixed point ``Z*`` moved by amounts of two named
components (:data:`~.manifold.COMPONENTS`; by default ``torso`` × ``torso_rate``, the torso
alone turned, legs still), projected back onto the post-impact manifold, walks
``steps`` steps under a fresh controller (started mid-walk, at step index 1), and records
whether it *converges*: no failure, and the last post-impact state within ``tolerance``
(max norm) of the point of the periodic gait it should be at: ``Z*`` itself when the
gait repeats every step, and for a gait of period ``p`` (legs that differ,
:attr:`~.setup.Setup.period`) the cycle's post-impact state ``(steps mod p)`` steps after
``Z*`` (:func:`cycle_states`). The starts are a grid (every pair of the two ranges) or ``samples``
seeded uniform draws inside the ranges.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rabbit_pin.conventions import xc_limits
from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError, StateError
from rabbit_pin.gait import MAX_INITIAL_TORSO_RATE
from rabbit_pin.model import Biped
from rabbit_pin.sim import SimulationOptions
from rabbit_pin.sim.events import JOINT_RANGE_TOL
from rabbit_pin.validation import require_int, require_number

from .manifold import COMPONENTS, Z_NAMES, PostImpactChart
from .ranges import Range, require_cells
from .setup import Setup
from .stepmap import StepMap, StepOutcome, walk_from
from .sweep import Sweep

#: Default components and ranges [rad, rad/s].
DEFAULT_X = ("torso", Range(-0.2, 0.2, 9, "x"))
DEFAULT_Y = ("torso_rate", Range(-1.5, 1.5, 9, "y"))
#: Steps walked from each start.
DEFAULT_STEPS = 8
#: Distance to ``Z*`` below which a start has converged (max norm) [rad, rad/s].
DEFAULT_TOLERANCE = 1e-6
RESULT_COLUMNS = ("converged", "steps_walked", "failure", "failure_step", "distance")
#: Largest change of an angle component [rad] and of a rate component [rad/s]: a quarter
#: turn, and 360°/s (the largest initial torso rate a gait accepts).
MAX_ANGLE_CHANGE = math.pi / 2
MAX_RATE_CHANGE = MAX_INITIAL_TORSO_RATE
#: Steps walked from a start, at most.
MAX_STEPS = 200


def is_rate(component: str) -> bool:
    """Whether a component is a rate [rad/s] (else an angle [rad])."""
    return component in Z_NAMES[len(Z_NAMES) // 2 :] or component == "torso_rate"


def check_basin(
    x: tuple[str, Range],
    y: tuple[str, Range],
    *,
    samples: int | None,
    seed: int | None,
    steps: int,
    names: tuple[str, str, str, str, str] = ("x", "y", "samples", "seed", "steps"),
) -> tuple[int, int | None, int | None]:
    """The basin's components, ranges, draws and steps, checked before any work.

    ``names``: what the options are called in the messages (the CLI's). Returns ``steps``,
    ``samples`` and ``seed`` (0 when drawing without one; ``None`` for a grid).

    Raises
    ------
    ParameterError
        An unknown or repeated component; a change beyond :data:`MAX_ANGLE_CHANGE` or
        :data:`MAX_RATE_CHANGE`; steps outside ``[1, MAX_STEPS]``; too many cells or draws;
        a ``seed`` without ``samples`` (the grid draws nothing).
    """
    (a, ra), (b, rb) = x, y
    for name in (a, b):
        if name not in COMPONENTS:
            raise ParameterError("component", name, f"must be one of {', '.join(COMPONENTS)}")
    if a == b:
        raise ParameterError("components", (a, b), "the two components must differ")
    for label, (name, r) in zip(names[:2], (x, y), strict=True):
        bound, words = ((MAX_RATE_CHANGE, "2π rad/s (360°/s)") if is_rate(name)
                        else (MAX_ANGLE_CHANGE, "π/2 rad (a quarter turn)"))
        if max(abs(r.start), abs(r.stop)) > bound:
            raise ParameterError(label, f"{name}={r}", f"a change of {name} is at most "
                                 f"{words} in magnitude")
    steps = require_int(steps, names[4], minimum=1, maximum=MAX_STEPS)
    if samples is None:
        if seed is not None:
            raise ParameterError(names[3], seed, f"draws nothing without {names[2]}: the "
                                 f"grid is not random; give {names[2]} N or drop {names[3]}")
        require_cells(f"{names[0]}, {names[1]}", ra, rb)
        return steps, None, None
    samples = require_int(samples, names[2], minimum=1, maximum=100_000)
    return steps, samples, require_int(0 if seed is None else seed, names[3], minimum=0)


@dataclass(frozen=True)
class BasinContext:
    """What every basin job needs (picklable).

    ``cycle`` holds the post-impact states of the period's steps from ``Z*``, ``Z*`` first
    (:func:`cycle_states`).
    """

    setup: Setup
    cycle: tuple[tuple[float, ...], ...]
    stance: int
    components: tuple[str, str]
    steps: int
    tolerance: float

    @property
    def fixed_point(self) -> tuple[float, ...]:
        """``Z*``, the cycle's first state."""
        return self.cycle[0]


def cycle_states(
    setup: Setup, fixed_point: np.ndarray, stance: int, outcome: StepOutcome | None = None
) -> tuple[np.ndarray, ...]:
    """The post-impact states of the periodic gait, one per step of its period, ``Z*`` first.

    ``(Z*, P(Z*), …)`` with ``P`` one step (:attr:`~.setup.Setup.period` states); just
    ``(Z*,)`` when the gait repeats every step. ``outcome``: the return map already
    evaluated at ``Z*`` (:func:`~.fixed_point.periodic_state` gives it), else it is
    simulated here.

    Raises
    ------
    InfeasibleGaitError
        A step of the period from ``Z*`` fails.
    """
    z = np.asarray(fixed_point, dtype=float)
    period = setup.period
    if period == 1:
        return (z,)
    out = outcome if outcome is not None else StepMap(
        setup.biped(), setup.gait, setup.simulation_options(), stance=stance, period=period
    )(z)
    if out.z is None:
        kind = out.failure.kind if out.failure is not None else "no touchdown"
        raise InfeasibleGaitError("no periodic gait found near the walk",
                                  f"a step of the cycle fails ({kind})")
    return (z, *(np.asarray(step.z) for step in out.steps[:-1]))


def require_a_start(biped: Biped, z: np.ndarray, stance: int,
                    options: SimulationOptions) -> None:
    """Refuse a start the robot cannot be in.

    That is a joint outside its URDF range (by more than the simulator's
    :data:`~rabbit_pin.sim.events.JOINT_RANGE_TOL`, when its range policy checks ranges),
    or the torso already beyond the angle of a fall.

    Raises
    ------
    StateError
        Which joint or the torso, its angle and the bound.
    """
    if options.range_policy == "fail":
        lim = xc_limits(biped, stance)
        for i, name in enumerate(Z_NAMES[1:5]):
            x, lo, hi = float(z[1 + i]), float(lim.lower[i]), float(lim.upper[i])
            if not lo - JOINT_RANGE_TOL <= x <= hi + JOINT_RANGE_TOL:
                raise StateError(f"the start has {name} = {x:.4g} rad, outside its URDF range "
                                 f"[{lo:.4g}, {hi:.4g}] rad: not a state of the robot")
    if abs(float(z[0])) > options.max_torso_angle:
        raise StateError(f"the start has q1 = {float(z[0]):.4g} rad, beyond the torso angle "
                         f"of a fall ({options.max_torso_angle:.4g} rad): already fallen")


def run_start(context: BasinContext, params: Mapping[str, Any]) -> dict[str, Any]:
    """Walk from one perturbed start (a job); a start the robot cannot be in is an error."""
    from rabbit_pin.controller import ChemoriController

    setup = context.setup
    biped = setup.biped()
    z_star = np.array(context.fixed_point)
    chart = PostImpactChart(biped, context.stance, z_star)
    a, b = context.components
    z = chart.perturb(z_star, {a: float(params[a]), b: float(params[b])})
    options = setup.simulation_options()
    require_a_start(biped, z, context.stance, options)
    result = walk_from(biped, ChemoriController(biped, setup.gait), z, context.stance,
                       context.steps, options)
    walked = int(result.touchdowns.shape[0])
    cycle = context.cycle
    target = np.array(cycle[walked % len(cycle)])  # where the cycle is after `walked` steps
    last = result.steps[-1].z_post_impact if walked else None
    distance = float(np.max(np.abs(last - target))) if last is not None else float("nan")
    failure = result.failure
    return {
        "converged": failure is None and walked == context.steps
        and distance <= context.tolerance,
        "steps_walked": walked,
        "failure": failure.kind if failure is not None else "",
        "failure_step": failure.step if failure is not None else None,
        "distance": distance,
        "message": failure.message if failure is not None else "",
    }


def basin_sweep(
    setup: Setup,
    fixed_point: np.ndarray,
    stance: int,
    x: tuple[str, Range] = DEFAULT_X,
    y: tuple[str, Range] = DEFAULT_Y,
    *,
    samples: int | None = None,
    seed: int | None = None,
    steps: int = DEFAULT_STEPS,
    tolerance: float = DEFAULT_TOLERANCE,
    outcome: StepOutcome | None = None,
) -> Sweep:
    """The basin sweep (module docstring).

    Parameters
    ----------
    setup
        Robot, gait, options.
    fixed_point, stance
        ``Z*`` and its stance leg (:func:`~.fixed_point.periodic_state`).
    x, y
        The two components and their ranges.
    samples
        ``None``: the grid of the two ranges; otherwise this many seeded uniform draws.
    seed
        Seed of the draws (0 by default); only with ``samples``.
    steps
        Steps walked from each start.
    tolerance
        Convergence distance [rad, rad/s].
    outcome
        The return map at ``Z*``, if known (the third value of
        :func:`~.fixed_point.periodic_state`): the cycle's other states are read from it.

    Raises
    ------
    ParameterError
        As :func:`check_basin`.
    """
    steps, samples, seed = check_basin(x, y, samples=samples, seed=seed, steps=steps)
    (a, ra), (b, rb) = x, y
    tolerance = require_number(tolerance, "tolerance", positive=True)
    if samples is None:
        grid = [(u, v) for v in rb.values() for u in ra.values()]
    else:
        rng = np.random.default_rng(seed)
        grid = list(zip(rng.uniform(ra.start, ra.stop, samples),
                        rng.uniform(rb.start, rb.stop, samples), strict=True))
    jobs = [{"sample": i, a: float(u), b: float(v)} for i, (u, v) in enumerate(grid)]
    states = cycle_states(setup, fixed_point, stance, outcome)
    cycle = tuple(tuple(float(c) for c in z) for z in states)
    context = BasinContext(setup, cycle, int(stance), (a, b), steps, tolerance)
    definition = {
        "setup": setup.describe(),
        "fixed_point": list(context.fixed_point),
        "period": len(cycle),
        "x": [a, str(ra)],
        "y": [b, str(rb)],
        "samples": samples,
        "seed": seed,
        "steps": steps,
        "tolerance": tolerance,
    }
    return Sweep("basin", definition, ("sample", a, b), RESULT_COLUMNS, run_start, context,
                 jobs, seconds_per_job=0.13 * steps)


def start_outcome(row: Mapping[str, str]) -> str:
    """What became of one start, as its table row says.

    ``"converged"``, its failure kind, ``"not converged"`` (it walked every step without
    reaching the cycle) or ``"error"``.
    """
    if row["converged"] == "true":
        return "converged"
    if row["failure"]:
        return row["failure"]
    return "not converged" if row["status"] == "ok" else row["status"]


def converged_fraction(rows: list[dict[str, str]]) -> float:
    """Fraction of the rows whose start converged."""
    return sum(r["converged"] == "true" for r in rows) / len(rows) if rows else float("nan")
