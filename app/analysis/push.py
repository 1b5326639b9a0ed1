r"""Pushes: the largest horizontal impulse on the torso that the gait survives.

A push is an impulse ``p`` [N·s] along x (forward for ``p > 0``) at the torso's centre of
mass, at a phase of the first step from the fixed point ``Z*``. It changes the velocity at
once, with the stance foot kept pinned (the contact impulse ``Λ`` of the stance foot):

.. math:: \begin{bmatrix} M & J_c^T \\ J_c & 0 \end{bmatrix}
          \begin{bmatrix} \Delta v \\ -\Lambda \end{bmatrix}
          = \begin{bmatrix} J_p^T\,(p, 0) \\ 0 \end{bmatrix}

(:func:`push_velocity`). The push is *survived* when the plant then walks
``steps_after`` more touchdowns without failure. :func:`largest_push` bisects on ``|p|``
between 0 and ``max_impulse`` to ``tolerance``, assuming that every push smaller than a
survived one is survived too; it reports the bracket ``[survived, failed]``.

**Where the simulator call is.** :func:`simulate_push` is the one function that simulates
a push. The simulator has no impulses yet; until it has (the interface asked for is
``SimulationOptions(pushes=((t, impulse_x),))``, an impulse ``impulse_x`` [N·s] at the
torso's centre of mass at time ``t`` [s], applied by the contact impulse solve above),
it splits the walk at the push: one run to the push time, the velocity change, and a
second run in which the same controller goes on with its step
(:class:`~.adapters.ResumedController`). That split is exact only at a controller sample
instant, so the push is applied at the sample nearest the requested phase and the
table reports the phase used (``phase_used``). When ``SimulationOptions`` has a
``pushes`` field, :func:`simulate_push` uses it instead, at the exact phase.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rabbit_pin.controller import ChemoriController
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import ParameterError
from rabbit_pin.model import Biped
from rabbit_pin.sim import SimulationOptions, WalkResult, pinned_initial_state, simulate
from rabbit_pin.sim.pushes import push_response
from rabbit_pin.validation import require_int, require_number

from .adapters import MidWalkController, ResumedController
from .ranges import Range
from .setup import Setup
from .stepmap import TIME_FACTOR, walk_from
from .sweep import Sweep

DEFAULT_PHASES = Range(0.1, 0.9, 9, "phases")
#: Largest impulse tried [N·s] and the bisection's resolution [N·s].
DEFAULT_MAX_IMPULSE = 20.0
DEFAULT_TOLERANCE = 0.25
#: Touchdowns after the push that make it survived.
DEFAULT_STEPS_AFTER = 4
DIRECTIONS = {"forward": 1.0, "backward": -1.0}
RESULT_COLUMNS = ("phase_used", "largest_survived", "smallest_failed", "failure",
                  "evaluations")


def pushes_supported() -> bool:
    """Whether the simulator applies impulses itself (``SimulationOptions.pushes``)."""
    return "pushes" in {f.name for f in dataclasses.fields(SimulationOptions)}


def push_velocity(
    biped: Biped, q: np.ndarray, v: np.ndarray, stance: int, impulse_x: float
) -> np.ndarray:
    """The velocity right after an impulse ``impulse_x`` [N·s] on the torso's centre of mass.

    The stance foot stays still: :func:`rabbit_pin.sim.pushes.push_response`, the solve the
    simulator applies its pushes with.
    """
    return v + push_response(BipedDynamics(biped), q, stance, (float(impulse_x), 0.0)).dv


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
    plant: Biped, model: Biped, setup: Setup, z: np.ndarray, stance: int, sample: int,
    impulse_x: float, steps_after: int,
) -> tuple[WalkResult, float]:
    """Walk from ``Z`` with a push at the controller's sample ``sample`` of the first step.

    Returns the record after the push and the push time [s] (module docstring for how).
    """
    gait, options = setup.gait, setup.simulation_options()
    t_push = sample * gait.sample_time
    controller = ChemoriController(model, gait)
    if pushes_supported():  # pragma: no cover - the simulator's own impulses
        opts = dataclasses.replace(options, pushes=((t_push, float(impulse_x)),))  # type: ignore[call-arg]
        return walk_from(plant, controller, z, stance, steps_after + 1, opts), t_push
    q0, v0 = pinned_initial_state(plant, z, stance)
    before = simulate(plant, MidWalkController(controller), q0, v0, stance, t_push, options,
                      max_steps=1)
    if before.failure is not None or before.touchdowns.shape[0]:
        return before, t_push
    q, v = before.q[-1], before.v[-1]
    v = push_velocity(plant, q, v, stance, impulse_x)
    duration = (steps_after + 1) * gait.step_time * TIME_FACTOR + 1.0
    after = simulate(plant, ResumedController(controller, sample, first_step=1), q, v, stance,
                     duration, options, max_steps=steps_after + 1)
    return after, t_push


def survives(context: PushContext, sample: int, impulse_x: float) -> tuple[bool, str]:
    """Whether a push is survived, and the failure kind when it is not."""
    biped = context.setup.biped()
    result, _ = simulate_push(biped, biped, context.setup, np.array(context.fixed_point),
                              context.stance, sample, impulse_x, context.steps_after)
    if result.failure is not None:
        return False, result.failure.kind
    if result.touchdowns.shape[0] < context.steps_after + 1:
        return False, "incomplete"
    return True, ""


def largest_push(context: PushContext, params: Mapping[str, Any]) -> dict[str, Any]:
    """Bisect the largest push survived at one phase and direction (a job)."""
    gait = context.setup.gait
    sign = DIRECTIONS[str(params["direction"])]
    sample = int(round(float(params["phase"]) * gait.samples_per_step))
    sample = min(max(sample, 1), gait.samples_per_step - 1)
    lo, hi = 0.0, context.max_impulse
    evaluations = 1
    ok, kind = survives(context, sample, sign * hi)
    failure = ""
    if ok:
        hi_out: float | None = None
        lo = hi
    else:
        failure = kind
        while hi - lo > context.tolerance:
            mid = 0.5 * (lo + hi)
            ok, kind = survives(context, sample, sign * mid)
            evaluations += 1
            if ok:
                lo = mid
            else:
                hi, failure = mid, kind
        hi_out = hi
    period = float(params.get("step_time", gait.step_time))
    return {
        "phase_used": sample * gait.sample_time / period,
        "largest_survived": lo,
        "smallest_failed": hi_out,
        "failure": failure,
        "evaluations": evaluations,
    }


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
    """One bisection job per phase and direction (module docstring).

    Parameters
    ----------
    setup
        Robot, gait, options.
    fixed_point, stance, step_time
        ``Z*``, its stance leg and the periodic step time [s].
    phases
        Phases of the step in ``(0, 1)``.
    max_impulse, tolerance
        Bisection range ``[0, max_impulse]`` and resolution [N·s].
    steps_after
        Touchdowns after the push that make it survived.
    directions
        ``forward`` and/or ``backward``.

    Raises
    ------
    ParameterError
        A phase outside ``(0, 1)``, a non-positive impulse or tolerance, an unknown direction.
    """
    max_impulse = require_number(max_impulse, "max_impulse", "[N·s]", positive=True)
    tolerance = require_number(tolerance, "tolerance", "[N·s]", positive=True)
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
        "phases": str(phases), "max_impulse": max_impulse, "tolerance": tolerance,
        "steps_after": steps_after, "directions": list(directions),
        "simulator_pushes": pushes_supported(),
    }
    return Sweep("push", definition, ("phase", "direction", "step_time"), RESULT_COLUMNS,
                 largest_push, context, jobs, seconds_per_job=8.0)
