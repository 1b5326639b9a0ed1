"""The walk from rest under Chemori's controller: run, summarise, tabulate.

This is the application of the library to the paper's scenario (section V). It glues
:mod:`rabbit_pin` (model, controller, scenario) to :mod:`sim` (the plant); the viewer and
figures are added by the command line.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from rabbit_pin.controller import ChemoriController
from rabbit_pin.effort import TERMINAL_REFUSAL, Reach, format_reach, reach_verdict
from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped
from rabbit_pin.scaling import DerivedGait, derive_gait
from rabbit_pin.scenario import standing_start
from rabbit_pin.sim import SimulationOptions, WalkResult, simulate
from rabbit_pin.sim.result import MAX_RECORD_SAMPLES, StepRecord
from rabbit_pin.symmetry import cycle_error, leg_symmetry
from rabbit_pin.validation import (
    require_biped,
    require_bool,
    require_gait,
    require_instance,
    require_int,
)

#: Number of final steps over which the mean speed is measured.
MEAN_SPEED_STEPS = 5
#: Most steps one walk may ask for.
MAX_STEPS = 1000
#: Longest simulated time one walk may need [s]: its time limit is
#: ``steps · step_time · 1.5 + 1 s`` (:func:`time_limit`). 600 s is 500 steps of the
#: paper's gait, about 4 minutes of computing; its record stays well under
#: :data:`~rabbit_pin.sim.result.MAX_RECORD_SAMPLES`.
MAX_WALK_DURATION = 600.0


@dataclass(frozen=True)
class Walk:
    """A finished walk: the record, the controller that produced it, and its summary."""

    result: WalkResult
    controller: ChemoriController
    summary: dict[str, Any]
    requested_steps: int

    @property
    def succeeded(self) -> bool:
        """All requested steps were walked with no failure of any kind."""
        return bool(self.summary["status"] == "ok")


#: A walk whose last cycle error is below this has reached its cycle, as the table says
#: (the controller issue's criterion); above it the walk succeeded but is still converging.
CONVERGED_CYCLE_ERROR = 1e-6


def simulation_options(gait: GaitParameters, **overrides: Any) -> SimulationOptions:
    """Simulator options consistent with the gait (friction, touchdown distance)."""
    gait = require_gait(gait)
    kw: dict[str, Any] = {"mu0": gait.mu0, "min_step_length": 0.5 * gait.step_length}
    kw.update(overrides)
    return SimulationOptions(**kw)


def last_steps_speed(touchdowns: np.ndarray) -> float | None:
    """Mean speed over the last :data:`MEAN_SPEED_STEPS` steps [m/s] (``None`` below two).

    ``touchdowns``: the simulator's rows ``(t, …, x, …)`` (:attr:`WalkResult.touchdowns`).
    """
    if touchdowns.shape[0] < 2:
        return None
    k = min(MEAN_SPEED_STEPS, touchdowns.shape[0] - 1)
    t, x = touchdowns[:, 0], touchdowns[:, 2]
    return float((x[-1] - x[-1 - k]) / (t[-1] - t[-1 - k]))


def time_limit(gait: GaitParameters, steps: int) -> float:
    """Simulated time a walk of ``steps`` steps is given: ``steps · step_time · 1.5 + 1`` [s]."""
    return steps * gait.step_time * 1.5 + 1.0


def check_walk(
    gait: GaitParameters, steps: int, options: SimulationOptions | None = None
) -> tuple[int, float]:
    """Check that a walk is within its bounds, before any of it is computed.

    Parameters
    ----------
    gait
        Gait parameters.
    steps
        Number of steps to walk: an integer in ``[1, MAX_STEPS]``.
    options
        Simulator options (their ``output_step`` sets the size of the record).

    Returns
    -------
    steps : int
        ``steps`` as an ``int``.
    duration : float
        The walk's time limit [s] (:func:`time_limit`), at most :data:`MAX_WALK_DURATION`.

    Raises
    ------
    ParameterError
        ``steps`` is out of ``[1, MAX_STEPS]``, the time limit is above
        :data:`MAX_WALK_DURATION`, or the record would have more than
        :data:`~rabbit_pin.sim.result.MAX_RECORD_SAMPLES` samples.
    ParameterTypeError
        A wrong type (``steps`` not an integer, ``gait`` not a ``GaitParameters``).
    """
    gait = require_gait(gait)
    steps = require_int(steps, "steps", minimum=1, maximum=MAX_STEPS)
    duration = time_limit(gait, steps)
    if duration > MAX_WALK_DURATION:
        most = int((MAX_WALK_DURATION - 1.0) / (1.5 * gait.step_time))
        longest = (MAX_WALK_DURATION - 1.0) / (1.5 * steps)
        advice = (f"walk at most {most} steps" if most >= 1 else
                  f"a step time of at most {longest:.4g} s walks {steps}")
        raise ParameterError(
            "steps",
            steps,
            f"{steps} steps of {gait.step_time:g} s are given {duration:g} s of simulated "
            f"time, more than the {MAX_WALK_DURATION:g} s a walk may take; {advice}",
        )
    if options is not None:
        options = require_instance(options, "options", SimulationOptions)
        # output grid, plus both ends of every controller interval
        grid, ends = duration / options.output_step, 2.0 * duration / gait.sample_time
        samples = grid + ends
        if samples > MAX_RECORD_SAMPLES:
            name, value = (("options.output_step", options.output_step) if grid >= ends
                           else ("sample_time", gait.sample_time))  # the larger share
            raise ParameterError(
                name,
                value,
                f"a walk of up to {duration:g} s would record about {samples:.3g} samples "
                f"(one every output_step = {options.output_step:g} s and both ends of every "
                f"{gait.sample_time:g} s controller interval), more than the "
                f"{MAX_RECORD_SAMPLES} a record may have; use a larger sample time, fewer "
                "steps or a larger output_step",
            )
    return steps, duration


def walk(
    biped: Biped,
    gait: GaitParameters | DerivedGait | None = None,
    steps: int = 10,
    options: SimulationOptions | None = None,
) -> Walk:
    """Walk ``steps`` steps from rest under the paper's controller.

    Parameters
    ----------
    biped
        The robot.
    gait
        Gait parameters; by default the gait derived from the robot's size
        (:func:`rabbit_pin.scaling.derive_gait`: the paper's section V gait for RABBIT).
        A :class:`~rabbit_pin.scaling.DerivedGait` is walked with its parameters and its
        record of what was derived goes into the summary (``gait.source``).
    steps
        Number of steps to walk, in ``[1, MAX_STEPS]``; the walk's simulated time is at
        most :data:`MAX_WALK_DURATION` (see :func:`check_walk`).
    options
        Simulator options; by default :func:`simulation_options`.

    Returns
    -------
    Walk
        The record, the controller and the JSON summary (see :func:`summarize`).

    Raises
    ------
    ParameterTypeError, ParameterError
        A wrong type or an out-of-bounds value, before anything is computed.
    """
    biped = require_biped(biped)
    if gait is None:
        gait = derive_gait(biped)
    source = gait if isinstance(gait, DerivedGait) else None
    gait = require_gait(source.gait if source is not None else gait)
    opts = options if options is not None else simulation_options(gait)
    steps, duration = check_walk(gait, steps, opts)
    wall = time.perf_counter()
    controller = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(controller.dyn, gait)
    result = simulate(biped, controller, q0, v0, stance, duration, opts, max_steps=steps)
    wall = time.perf_counter() - wall
    summary = summarize(biped, gait, controller, result, steps, wall, source)
    return Walk(result=result, controller=controller, summary=summary, requested_steps=steps)


def check_reach(biped: Biped, gait: GaitParameters, least: bool = False,
                steps: int | None = None) -> Reach:
    """Whether the gait's steps are within the robot's reach; refuse one beyond it.

    Parameters
    ----------
    biped, gait
        The robot and the gait.
    least
        ``False`` (what ``rabbit-pin walk`` runs): a step is within reach when inputs are
        found that meet every row (:func:`rabbit_pin.effort.inputs_within_rows`), and only
        a step without them is searched for its least peaks. ``True``: every step is
        searched (what ``rabbit-pin check`` reports, 1.5–2.5 s for RABBIT).
    steps
        The steps the walk will take: ``1`` checks the first step only (a one-step walk
        takes no step of the cycle); ``None`` (default) or more, both.

    Returns
    -------
    Reach
        The peaks of the first step from rest and of the cycle's step (not with
        ``steps=1``: ``cycle_step`` is ``None``) (:func:`rabbit_pin.effort.gait_reach`;
        :attr:`~rabbit_pin.effort.PeakEffort.least` says which kind).

    Raises
    ------
    InfeasibleGaitError
        When no input sequence of the controller keeps a step within the effort limits
        and ``μ0`` (or meets its other rows): the message gives the least peak that binds;
        when inputs meet every row but none is found that ends a step at ``Zf`` (no limit
        binds: "no inputs found that end a step at Zf", with how near they end);
        or the final pose is outside the joint ranges (the joint and its angle), or the
        standing start is.
    """
    biped = require_biped(biped)
    gait = require_gait(gait)
    one = steps is not None and require_int(steps, "steps", minimum=1) == 1
    reach, why = reach_verdict(biped, gait, least=require_bool(least, "least"), cycle=not one)
    if why or reach is None:
        if reach is not None and reach.terminal_only(gait):
            raise InfeasibleGaitError(TERMINAL_REFUSAL, why)
        raise InfeasibleGaitError("the gait is beyond the robot", why)
    return reach


def _num(x: Any) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _step_peaks(s: StepRecord) -> dict[str, Any]:
    """A step's index, duration and peaks, as the summary gives them (``None`` for NaN)."""
    return {
        "index": s.index,
        "duration": s.duration,
        "max_abs_torque": _num(s.max_abs_torque),
        "min_normal_force": _num(s.min_normal_force),
        "max_friction_ratio": _num(s.max_friction_ratio),
        "min_swing_clearance": _num(s.min_swing_clearance),
    }


def summarize(
    biped: Biped,
    gait: GaitParameters,
    controller: ChemoriController,
    result: WalkResult,
    requested_steps: int,
    wall_time: float,
    source: DerivedGait | None = None,
) -> dict[str, Any]:
    """The JSON summary of a walk (the README's "The JSON summary" lists its parts).

    ``gait.source`` says how the gait was made: the fields derived from the robot's size
    and those given (``source``, a :class:`~rabbit_pin.scaling.DerivedGait`), or
    ``{"derived": [], "given": "all"}`` for a gait passed as ``GaitParameters``.

    A step's ``cycle_error`` is the norm of the change of its post-impact state over the
    gait's period: one step when the legs are the same in the sagittal plane and in their
    effort limits and joint ranges, two when they
    differ (:func:`rabbit_pin.symmetry.leg_symmetry`; ``cycle`` says which, and why);
    ``step_error`` is always the change since the step before, ``double_period_error``
    the change over twice the period (below 1e-6 while ``cycle_error`` is not: the walk
    alternates two different steps, a period doubling).

    ``controller`` counts the QPs (54): ``qp_solves`` every solve (a sample's QP after
    each added round of rows counts again), ``qp_without_rows`` those with no row to hold
    (the Cholesky solve alone), ``qp_exact_starts`` those with rows that the exact
    active-set start solved without PIQP; ``qp_iterations`` and ``qp_time`` [s] are
    PIQP's over the others (its set-up/update and solve calls, not the whole solve).
    """
    dyn = controller.dyn
    symmetry = leg_symmetry(biped)
    period = symmetry.period
    steps = []
    posts: list[np.ndarray] = []
    for s in result.steps:
        if not s.ended_by_impact:
            continue
        assert s.z_post_impact is not None and s.v_post is not None and s.q_pre is not None
        posts.append(s.z_post_impact)
        change = [cycle_error(posts, p) for p in (period, 1, 2 * period)]
        hip_v = dyn.hip_jacobian(s.q_pre) @ s.v_post
        steps.append({
            **_step_peaks(s),
            "cycle_error": change[0],
            "step_error": change[1],
            "double_period_error": change[2],
            "hip_velocity_after_impact": float(hip_v[0]),
            "torso_rate_after_impact": float(s.v_post[2]),
        })
    # a failure at a step's first instant still has its step; after the last touchdown of
    # a walk that stopped there, the next step has not begun
    unfinished = next((_step_peaks(s) for s in result.steps[-1:] if not s.ended_by_impact
                       and (s.duration > 0.0 or result.failure is not None)), None)
    mean_speed = last_steps_speed(result.touchdowns)
    failure = None if result.failure is None else result.failure.to_dict()
    if failure is not None:
        status = str(result.failure.kind) if result.failure is not None else "failed"
    elif len(steps) < requested_steps:
        status = "incomplete"
        failure = {
            "kind": "incomplete",
            "step": len(steps),
            "time": float(result.time[-1]),
            "message": f"walked {len(steps)} of {requested_steps} steps before the time limit",
        }
    else:
        status = "ok"
    stats = controller.stats
    return {
        "status": status,
        "failure": failure,
        "robot": {
            "name": biped.name,
            "urdf": str(biped.urdf),
            "total_mass": biped.total_mass,
            "leg_length": biped.leg_length,
            "locked": dict(biped.locked),
        },
        "gait": {
            "speed": gait.speed,
            "step_time": gait.step_time,
            "sample_time": gait.sample_time,
            "impact_velocity": gait.impact_velocity,
            "post_impact_speed": controller.final_state.post_impact_speed,
            "mu0": gait.mu0,
            "alpha": gait.alpha,
            "initial_torso_rate": gait.initial_torso_rate,
            "swing_clearance": gait.swing_clearance,
            "source": source.summary() if source is not None else {"derived": [], "given": "all"},
        },
        "linear_model": {
            "a": controller.linear_model.a,
            "L0": controller.linear_model.L0.tolist(),
            "L2": controller.linear_model.L2.tolist(),
        },
        "controller": {
            "qp_solves": stats.solves,
            "qp_without_rows": stats.unconstrained,
            "qp_exact_starts": stats.exact_starts,
            "qp_iterations": stats.iterations,
            "qp_time": stats.solve_time,
            "replans": stats.replans,
            "softened": stats.softened,
            "fallbacks": stats.fallbacks,
            "torque_saturations": stats.saturations,
            "coast_samples": stats.coasts,
        },
        "cycle": {
            "period": period,
            "leg_asymmetry": symmetry.asymmetry,
            "largest_leg_difference": symmetry.largest,
            "tolerance": symmetry.tolerance,
        },
        "steps": steps,
        "unfinished_step": unfinished,
        "mean_speed": mean_speed,
        "simulated_time": float(result.time[-1]) if result.time.size else 0.0,
        "wall_time": wall_time,
    }


def _reach_lines(reach: dict[str, Any] | None) -> list[str]:
    """The peaks of :func:`check_reach` (:func:`~rabbit_pin.effort.format_reach`), if any."""
    return [format_reach(reach)] if reach else []


def _cycle_lines(cycle: dict[str, Any] | None) -> list[str]:
    """What the cycle error is measured over, when it is not one step."""
    if not cycle or cycle["period"] == 1:
        return []
    return [f"cycle err over {cycle['period']} steps: the legs differ in the sagittal plane "
            "or in their limits "
            f"(relative {cycle['leg_asymmetry']:.2g} > {cycle['tolerance']:.0e}; "
            f"{cycle['largest_leg_difference']}), so the gait repeats every "
            f"{cycle['period']} steps"]


def _period_doubled(errors: list[float], double: float | None) -> bool:
    """Whether the walk has settled into a cycle of twice its period, from its last steps.

    The change over twice the period is below :data:`CONVERGED_CYCLE_ERROR` and a
    thousandth of the cycle error, and the cycle error has stalled (within 1 % over the last
    two steps). A walk still converging to its own cycle, whose errors shrink by ``|λ|`` a
    step, has a two-period change of ``|1 + λ|/|λ|`` times its error (0.25 at λ = −0.8):
    not that.
    """
    return (double is not None and len(errors) >= 2 and double < CONVERGED_CYCLE_ERROR
            and double < 1e-3 * errors[-1] and abs(errors[-1] - errors[-2]) <= 1e-2 * errors[-1])


def format_table(summary: dict[str, Any]) -> str:
    """The gait (derived or given), one row per step, then whether the walk succeeded."""

    def f(x: Any, fmt: str) -> str:
        return format(x, fmt) if x is not None else "-".rjust(int(fmt.split(".")[0] or 0))

    gait = summary["gait"]
    source = gait.get("source", {})
    given = f"; given: {', '.join(source['given'])}" if source.get("given") else ""
    if source.get("base") == "derived":
        how = (
            f"derived from the leg length {source['leg_length']:.3f} m "
            f"(the paper's gait at this size: {len(source['derived'])} fields derived{given})"
        )
    elif source.get("base") == "paper":
        how = f"the paper's values ({given[2:] or 'as printed'})"
    else:
        how = "as given"
    lines = [
        f"gait {how}: speed {gait['speed']:.4f} m/s, step time {gait['step_time']:.4f} s, "
        f"sample time {gait['sample_time']:.4f} s, v_p {gait['impact_velocity']:.4f} m/s, "
        f"torso rate {math.degrees(gait['initial_torso_rate']):.2f} deg/s",
        *_reach_lines(summary.get("reach")),
        *_cycle_lines(summary.get("cycle")),
        f"{'step':>4} {'duration':>9} {'cycle err':>10} {'max|u|':>8} {'min λn':>8} "
        f"{'max|λt|/λn':>10} {'min clear':>10}",
        f"{'':>4} {'[s]':>9} {'[-]':>10} {'[N m]':>8} {'[N]':>8} {'[-]':>10} {'[m]':>10}",
    ]
    def row(s: dict[str, Any], error: str) -> str:
        return (f"{s['index']:>4} {f(s['duration'], '9.4f')} {error:>10} "
                f"{f(s['max_abs_torque'], '8.2f')} {f(s['min_normal_force'], '8.1f')} "
                f"{f(s['max_friction_ratio'], '10.4f')} {f(s['min_swing_clearance'], '10.4f')}")

    lines += [row(s, f(s["cycle_error"], "10.2e")) for s in summary["steps"]]
    rest = summary.get("unfinished_step")
    if rest is not None:  # the step a failure (or the time limit) cut short
        lines.append(row(rest, "(no end)" if summary["status"] in ("ok", "incomplete")
                         else "(failed)"))
    n = len(summary["steps"])
    ctl = summary["controller"]
    unusual = [
        f"{ctl[key]} {one if ctl[key] == 1 else many}"
        for key, one, many in (
            ("replans", "re-plan by SLP", "re-plans by SLP"),
            ("softened", "softened QP", "softened QPs"),
            ("fallbacks", "QP fallback", "QP fallbacks"),
            ("torque_saturations", "sample with clipped torques",
             "samples with clipped torques"),
        )
        if ctl[key]
    ]
    steps_txt = f"{n} step" if n == 1 else f"{n} steps"
    if unusual:
        lines.append("controller: " + ", ".join(unusual))
    speed = summary["mean_speed"]
    speed_txt = "n/a" if speed is None else f"{speed:.4f} m/s"
    if summary["status"] == "ok":
        last = min(MEAN_SPEED_STEPS, n - 1)
        over = ("(it needs two steps or more)" if speed is None
                else "over the last step" if last == 1 else f"over the last {last} steps")
        line = f"walk succeeded: {steps_txt}, mean speed {speed_txt} {over}"
        errors = [s["cycle_error"] for s in summary["steps"] if s["cycle_error"] is not None]
        double = summary["steps"][-1].get("double_period_error") if n else None
        if errors and not errors[-1] < CONVERGED_CYCLE_ERROR:
            if _period_doubled(errors, double):
                p = summary["cycle"]["period"]
                what = "two different steps" if p == 1 else f"two different {p}-step stretches"
                line += (f"; at a cycle of {2 * p} steps, not of {p} (it alternates {what}: "
                         f"the change over {2 * p} steps is {double:.2e}, over {p} "
                         f"{errors[-1]:.2e})")
            else:
                line += (f"; not at a cycle yet (cycle error {errors[-1]:.2e} at the last step, "
                         f"not below {CONVERGED_CYCLE_ERROR:g})")
        lines.append(line)
    else:
        fail = summary["failure"] or {}
        lines.append(
            f"walk FAILED ({summary['status']}) after {steps_txt} at t = "
            f"{f(fail.get('time'), '.3f')} s: {fail.get('message', '')}; "
            f"mean speed {speed_txt}"
        )
    return "\n".join(lines)
