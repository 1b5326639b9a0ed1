r"""Pushes: the largest horizontal impulse on the torso that the gait survives.

A push is an impulse ``p`` [N·s] along x (forward for ``p > 0``) at the torso's centre of
mass, at a phase ``φ`` of the first step from the fixed point ``Z*``: at the time
``φ · T*`` of that step (``T*`` its duration in the periodic gait: with legs that differ the
two steps of the cycle last a little differently, and ``Z*`` starts the one with its stance
leg), anywhere in a controller interval.
The simulator applies it (``SimulationOptions(pushes=((t, p),))``,
:mod:`rabbit_pin.sim.pushes`): the velocity changes at once, with the stance foot held by
the ground's impulse ``Λ``,

.. math:: \begin{bmatrix} M & J_c^T \\ J_c & 0 \end{bmatrix}
          \begin{bmatrix} \Delta v \\ -\Lambda \end{bmatrix}
          = \begin{bmatrix} J_p^T\,(p, 0) \\ 0 \end{bmatrix},

and fails at once when the ground cannot give ``Λ`` (``"lift-off-at-push"``: ``Λn < 0``;
``"slip-at-push"``: ``|Λt| > μ0 Λn``). The push is *survived* when the plant then walks
``steps_after`` more touchdowns without failure.

:func:`largest_push` walks the sizes ``δ, 2δ, …`` (``δ = tolerance``, up to ``max_impulse``)
from the smallest, and reports the last size survived with every smaller one, and the
first that fails: ``[survived, failed]``. It does not bisect, because survival is not
monotone in the size: RABBIT's default gait at phase 0.5, forward, survives 1.75 N·s, fails
2.0 and 2.25 N·s by an infeasible impact, survives 2.5 N·s and fails 2.6 N·s by a scuff (a
bisection from 20 N·s answered 2.5). Between two sizes of the grid nothing is walked. ``Λ``
is linear in ``p`` and the motion before the push does not depend on it, so a push that
fails *at the push* fails at every size in that direction and phase: the bracket is then
``[0, 0]`` with that failure, found by one walk.

:func:`simulate_push` is the one function that simulates a push.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rabbit_pin.controller import ChemoriController
from rabbit_pin.exceptions import ParameterError
from rabbit_pin.model import Biped
from rabbit_pin.sim import WalkResult
from rabbit_pin.validation import require_int, require_number

from .ranges import Range
from .setup import Setup
from .stepmap import walk_from
from .sweep import Sweep

DEFAULT_PHASES = Range(0.1, 0.9, 9, "phases")
#: Largest impulse walked [N·s] and the step between the sizes walked [N·s].
DEFAULT_MAX_IMPULSE = 20.0
DEFAULT_TOLERANCE = 0.25
#: Most sizes a job walks (``max_impulse / tolerance``): each is a walk.
MAX_SIZES = 1000
#: Touchdowns after the push that make it survived.
DEFAULT_STEPS_AFTER = 4
DIRECTIONS = {"forward": 1.0, "backward": -1.0}
RESULT_COLUMNS = ("push_time", "largest_survived", "smallest_failed", "failure",
                  "evaluations")
#: Failures at the push itself: they do not depend on the impulse's size (module docstring).
AT_PUSH = ("lift-off-at-push", "slip-at-push")


@dataclass(frozen=True)
class PushContext:
    """What every push job needs (picklable)."""

    setup: Setup
    fixed_point: tuple[float, ...]
    stance: int
    max_impulse: float
    tolerance: float
    steps_after: int


def simulate_push(
    plant: Biped, model: Biped, setup: Setup, z: np.ndarray, stance: int, t_push: float,
    impulse_x: float, steps_after: int,
) -> WalkResult:
    """Walk ``steps_after + 1`` steps from ``Z`` with a push ``impulse_x`` [N·s] at ``t_push``.

    The controller is built from ``model`` and started mid-walk; ``plant`` is simulated.
    """
    options = dataclasses.replace(setup.simulation_options(),
                                  pushes=((float(t_push), float(impulse_x)),))
    return walk_from(plant, ChemoriController(model, setup.gait), z, stance, steps_after + 1,
                     options)


def survives(context: PushContext, t_push: float, impulse_x: float) -> tuple[bool, str]:
    """Whether a push is survived, and the failure kind when it is not."""
    biped = context.setup.biped()
    result = simulate_push(biped, biped, context.setup, np.array(context.fixed_point),
                           context.stance, t_push, impulse_x, context.steps_after)
    if result.failure is not None:
        return False, result.failure.kind
    if result.touchdowns.shape[0] < context.steps_after + 1:
        return False, "incomplete"
    return True, ""


def push_sizes(max_impulse: float, tolerance: float) -> np.ndarray:
    """The sizes a job walks, increasing: ``δ, 2δ, …`` up to ``max_impulse``, which ends it.

    Rounded to 12 significant digits, as a grid's values are (``0.3``, not
    ``0.30000000000000004``); a last multiple of ``δ`` within ``1e-9 δ`` of
    ``max_impulse`` is ``max_impulse`` itself, not a second size next to it.
    """
    count = int(np.floor(max_impulse / tolerance + 1e-9))
    sizes = np.array([float(f"{tolerance * k:.12g}") for k in range(1, count + 1)])
    if sizes.size and sizes[-1] >= max_impulse - 1e-9 * tolerance:
        sizes[-1] = max_impulse
    else:
        sizes = np.append(sizes, max_impulse)
    return sizes


def largest_push(context: PushContext, params: Mapping[str, Any]) -> dict[str, Any]:
    """The largest size survived with every smaller one, at one phase and direction (a job).

    The sizes of :func:`push_sizes` are walked up to the first failure (module docstring).
    """
    sign = DIRECTIONS[str(params["direction"])]
    t_push = float(params["phase"]) * float(params["step_time"])
    survived, failed, failure = 0.0, None, ""
    evaluations = 0
    for size in push_sizes(context.max_impulse, context.tolerance):
        ok, kind = survives(context, t_push, sign * float(size))
        evaluations += 1
        if not ok:
            # a failure at the push holds for every size (module docstring): it can only
            # come at the first size; a later one (rounding at Λ's threshold) is kept as is
            at_push = kind in AT_PUSH and survived == 0.0
            failed, failure = (0.0 if at_push else float(size)), kind
            break
        survived = float(size)
    return {
        "push_time": t_push,
        "largest_survived": survived,
        "smallest_failed": failed,
        "failure": failure,
        "evaluations": evaluations,
    }


def check_scan(
    max_impulse: Any, tolerance: Any, names: tuple[str, str] = ("max_impulse", "tolerance")
) -> tuple[float, float]:
    """The scan's largest size ``max_impulse`` and its step ``tolerance``, both [N·s], checked.

    ``names``: what the two are called in the messages (the CLI's options).

    Raises
    ------
    ParameterError
        Either is not a positive number, the step is not below the largest size, or it
        would walk more than :data:`MAX_SIZES` sizes.
    """
    top, step = names
    max_impulse = require_number(max_impulse, top, "[N·s]", positive=True)
    tolerance = require_number(tolerance, step, "[N·s]", positive=True)
    if not tolerance < max_impulse:
        raise ParameterError(step, tolerance, f"must be smaller than {top} = {max_impulse:g} "
                             f"N·s: it is the step of the sizes walked up to {top}")
    if max_impulse / tolerance > MAX_SIZES:
        raise ParameterError(step, tolerance, f"walks up to {max_impulse / tolerance:.3g} "
                             f"sizes of push in each job, at most {MAX_SIZES}: make it at "
                             f"least {max_impulse / MAX_SIZES:g} N·s or {top} smaller")
    return max_impulse, tolerance


def push_sweep(
    setup: Setup,
    fixed_point: np.ndarray,
    stance: int,
    step_time: float,
    phases: Range = DEFAULT_PHASES,
    *,
    max_impulse: float = DEFAULT_MAX_IMPULSE,
    tolerance: float = DEFAULT_TOLERANCE,
    steps_after: int = DEFAULT_STEPS_AFTER,
    directions: tuple[str, ...] = ("forward", "backward"),
) -> Sweep:
    """One job per phase and direction: the sizes walked up to the first failure.

    See the module docstring.

    Parameters
    ----------
    setup
        Robot, gait, options.
    fixed_point, stance, step_time
        ``Z*``, its stance leg and the duration of the periodic gait's step from ``Z*`` [s]
        (``periodic_state(...)[2].steps[0].duration``).
    phases
        Phases of the step in ``(0, 1)``.
    max_impulse, tolerance
        The largest size walked and the step between sizes [N·s].
    steps_after
        Touchdowns after the push that make it survived.
    directions
        ``forward`` and/or ``backward``.

    Raises
    ------
    ParameterError
        A phase outside ``(0, 1)``, a non-positive impulse or tolerance, a tolerance not
        below the impulse, an unknown direction.
    """
    max_impulse, tolerance = check_scan(max_impulse, tolerance)
    steps_after = require_int(steps_after, "steps_after", minimum=1, maximum=100)
    if not (0.0 < phases.start and phases.stop < 1.0):
        raise ParameterError("phases", str(phases), "phases must lie in (0, 1)")
    for d in directions:
        if d not in DIRECTIONS:
            raise ParameterError("direction", d, "must be forward or backward")
    context = PushContext(setup, tuple(float(c) for c in fixed_point), int(stance),
                          max_impulse, tolerance, steps_after)
    jobs = [{"phase": float(p), "direction": d, "step_time": float(step_time)}
            for p in phases.values() for d in directions]
    definition = {
        "setup": setup.describe(), "fixed_point": list(context.fixed_point),
        "phases": str(phases), "sizes": "walked up from tolerance",
        "max_impulse": max_impulse, "tolerance": tolerance,
        "steps_after": steps_after, "directions": list(directions),
    }
    return Sweep("push", definition, ("phase", "direction", "step_time"), RESULT_COLUMNS,
                 largest_push, context, jobs, seconds_per_job=8.0)
