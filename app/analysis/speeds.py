r"""Speed and step-time maps: which gaits of the controller walk, and at what cost.

One job per cell of a grid of mean speed × step time. Each cell walks ``steps`` steps from
rest (:func:`rabbit_pin.app.walk`) with the setup's gait at that speed and step time, and
records whether it walked them all or the failure kind, the peak torque and peak friction
ratio over the walk, the last cycle error (the change of the post-impact state over the
gait's period, :func:`rabbit_pin.symmetry.cycle_error`), the mechanical cost of transport over the
last steps,

.. math:: \mathrm{CoT} = \frac{\int \sum_i |u_i\,\dot q_i|\,dt}{m\,g\,d},

(``d`` the distance walked in those steps), and, with ``eigenvalues=True`` (expensive:
some 60 step maps a cell), the spectral radius of the step map at the cell's fixed point
and how far its eigenvalues moved between the two difference steps (``eigenvalue_change``,
as in :func:`~.fixed_point.analyze_gait`: a large one says the radius is not to be trusted).
A step time must be a whole number of sample times (``GaitParameters``); every cell's
gait is checked before the sweep starts.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rabbit_pin.exceptions import ParameterError, RabbitPinError
from rabbit_pin.gait import MAX_SAMPLES_PER_STEP, GaitParameters, whole_samples
from rabbit_pin.sim import WalkResult
from rabbit_pin.symmetry import cycle_error
from rabbit_pin.validation import require_int

from .ranges import Range, require_cells
from .setup import Setup
from .sweep import Sweep

DEFAULT_SPEEDS = Range(0.05, 0.40, 8, "speeds")
DEFAULT_STEP_TIMES = Range(0.6, 1.6, 6, "step_times")
DEFAULT_STEPS = 10
RESULT_COLUMNS = ("walks", "failure", "failure_step", "mean_speed", "max_abs_torque",
                  "max_friction_ratio", "cycle_error", "cost_of_transport", "spectral_radius",
                  "eigenvalue_change")


def cost_of_transport(result: WalkResult, mass: float, gravity: float, steps: int) -> float:
    """Mechanical cost of transport over the last ``steps`` steps (module docstring)."""
    td = result.touchdowns
    if td.shape[0] < 2:
        return float("nan")
    k = min(steps, td.shape[0] - 1)
    t0, t1 = td[-1 - k, 0], td[-1, 0]
    inside = (result.time >= t0) & (result.time <= t1)
    power = np.sum(np.abs(result.torque[inside] * result.v[inside, 3:]), axis=1)
    energy = float(np.trapezoid(power, result.time[inside]))
    return energy / (mass * gravity * float(td[-1, 2] - td[-1 - k, 2]))


@dataclass(frozen=True)
class SpeedsContext:
    """What every cell needs (picklable)."""

    setup: Setup
    steps: int
    eigenvalues: bool


def _common_sample_time(step_times: list[float], near: float) -> float | None:
    """The sample time nearest ``near`` [s] that divides every step time [s], or ``None``.

    Searched as the shortest step time over a whole number ``n`` of samples (every common
    one is such), each step at most :data:`~rabbit_pin.gait.MAX_SAMPLES_PER_STEP` samples.
    """
    shortest = min(step_times)
    found = [shortest / n for n in range(2, MAX_SAMPLES_PER_STEP + 1)
             if all(whole_samples(t * n / shortest) for t in step_times)]
    return min(found, key=lambda tau: abs(tau - near)) if found else None


def check_sample_time(gait: GaitParameters, step_times: Range) -> None:
    """Refuse a grid with a step time that is no whole number of the setup's ``τ``.

    Every cell keeps the setup's sample time (eq. 53: ``t_f = N τ``, at most
    :data:`~rabbit_pin.gait.MAX_SAMPLES_PER_STEP` samples); the message suggests one that
    divides every step time of the grid and the setup's own (its gait is built with it).

    Raises
    ------
    ParameterError
        A step time that ``τ`` does not divide.
    """
    values = [float(t) for t in step_times.values()]
    tau = gait.sample_time
    bad = next((t for t in values if not whole_samples(t / tau)), None)
    if bad is None:
        return
    common = _common_sample_time([*values, gait.step_time], tau)
    hint = (f"give a --sample-time that divides every step time of the grid and the "
            f"setup's {gait.step_time:g} s, such as {common:.12g} s" if common is not None else
            f"give step times that one --sample-time divides, with the setup's "
            f"{gait.step_time:g} s, in at most {MAX_SAMPLES_PER_STEP} samples each "
            "(none divides these)")
    raise ParameterError(
        "step_times", str(step_times),
        f"the step time {bad:.6g} s is no whole number (2 to {MAX_SAMPLES_PER_STEP}) of the "
        f"sample time {tau:g} s, which every cell keeps (t_f = N·τ, eq. 53); {hint}",
    )


def cell_gait(gait: GaitParameters, speed: float, step_time: float) -> GaitParameters:
    """The gait of one cell."""
    return dataclasses.replace(gait, speed=float(speed), step_time=float(step_time))


def run_cell(context: SpeedsContext, params: Mapping[str, Any]) -> dict[str, Any]:
    """Walk one cell from rest (a job)."""
    from ..walk import MEAN_SPEED_STEPS, walk
    from .fixed_point import analyze_gait

    biped = context.setup.biped()
    gait = cell_gait(context.setup.gait, params["speed"], params["step_time"])
    w = walk(biped, gait, steps=context.steps,
             options=context.setup.options)
    summary = w.summary
    failure = summary["failure"] or {}
    steps = w.result.steps
    radius = change = None
    if context.eigenvalues and w.succeeded:
        last = steps[-1]
        try:
            gait_analysis = analyze_gait(biped, gait, initial=last.z_post_impact,
                                         stance=1 - last.stance_leg,
                                         options=context.setup.options)
        except RabbitPinError:
            pass
        else:  # the radius, and how much the eigenvalues moved between the two steps h
            radius, change = gait_analysis.spectral_radius, gait_analysis.eigenvalue_change
    ratios = [s.max_friction_ratio for s in steps if np.isfinite(s.max_friction_ratio)]
    posts = [s.z_post_impact for s in steps if s.z_post_impact is not None]
    return {
        "walks": w.succeeded,
        "failure": failure.get("kind", ""),
        "failure_step": failure.get("step"),
        "mean_speed": summary["mean_speed"],
        "max_abs_torque": max((s.max_abs_torque for s in steps), default=None),
        "max_friction_ratio": max(ratios, default=None),
        "cycle_error": cycle_error(posts, context.setup.period),
        "cost_of_transport": cost_of_transport(w.result, biped.total_mass, biped.gravity,
                                               MEAN_SPEED_STEPS),
        "spectral_radius": radius,
        "eigenvalue_change": change,
        "message": failure.get("message", ""),
    }


def speeds_sweep(
    setup: Setup,
    speeds: Range = DEFAULT_SPEEDS,
    step_times: Range = DEFAULT_STEP_TIMES,
    *,
    steps: int = DEFAULT_STEPS,
    eigenvalues: bool = False,
) -> Sweep:
    """One job per (speed, step time) cell (module docstring).

    Raises
    ------
    ParameterError
        A cell's gait is not valid (for example a step time that is not a whole number of
        sample times), or a bad number of steps.
    """
    from ..walk import check_walk

    steps = require_int(steps, "steps", minimum=2, maximum=1000)
    require_cells("speeds, step_times", speeds, step_times)
    check_sample_time(setup.gait, step_times)
    jobs = []
    for t in step_times.values():
        for v in speeds.values():
            check_walk(cell_gait(setup.gait, v, t), steps)
            jobs.append({"speed": float(v), "step_time": float(t)})
    definition = {"setup": setup.describe(), "speeds": str(speeds),
                  "step_times": str(step_times), "steps": steps, "eigenvalues": eigenvalues}
    return Sweep("speeds", definition, ("speed", "step_time"), RESULT_COLUMNS, run_cell,
                 SpeedsContext(setup, steps, bool(eigenvalues)), jobs,
                 seconds_per_job=0.13 * steps + (20.0 if eigenvalues else 0.0))
