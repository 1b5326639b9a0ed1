r"""The periodic gait: the fixed point of the step map, its Jacobian and eigenvalues.

The fixed point ``Z*`` of ``P`` (:class:`~.stepmap.StepMap`) is found by Newton's method on
the nine coordinates ``p`` of a chart of the post-impact manifold ``S⁺``
(:class:`~.manifold.PostImpactChart`): ``F(p) = p(P(Z(p))) − p``. The Jacobian
``DP`` (9 × 9) is computed by central differences in ``p`` with the same absolute step ``h``
in every coordinate [rad or rad/s],

.. math:: DP_{:,j} \approx \frac{p(P(Z(p^* + h e_j))) - p(P(Z(p^* - h e_j)))}{2h},

whose error is ``O(h²)`` from the truncation plus ``ε/h`` from the noise ``ε`` of ``P``.
:func:`noise_floor` measures ``ε`` (second differences of ``P`` for starts ``1e-10 … 1e-4``
apart); on the default RABBIT gait it is about 9e-14 with the simulator's default
tolerance 1e-10, so the default steps ``h = 1e-6`` and ``1e-5`` have a noise error below
1e-5. :func:`analyze_gait` computes the Jacobian with two steps, ten times apart, and
reports how far their eigenvalues differ (:attr:`GaitAnalysis.eigenvalue_change`).

The eigenvalues of ``DP`` on ``S⁺`` (dimension 9, :func:`~.manifold.impact_map_rank`) are
those of the Poincaré map of the gait; they do not depend on the chart.

``P`` is the gait's *return map*: the map of ``p`` steps back to the same stance leg,
``p`` the period of the gait (:func:`~.setup.gait_period`, the walk's
:func:`rabbit_pin.symmetry.leg_symmetry`): one step for identical legs (RABBIT), two for
legs that differ (Bolt, ``P₂ = P(stance 1) ∘ P(stance 0)``). Its fixed point is a point of
the period-``p`` cycle, its eigenvalues are the cycle's Floquet multipliers; the step time
and speed are averaged over the ``p`` steps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped
from rabbit_pin.sim import SimulationOptions
from rabbit_pin.validation import require_biped, require_gait, require_number

from .manifold import PostImpactChart, impact_map_rank
from .setup import gait_period
from .stepmap import StepMap, StepOutcome

#: Default difference steps of the Jacobian [rad, rad/s]: the second is ten times the first.
DIFFERENCE_STEPS = (1e-6, 1e-5)
#: Largest central-difference step accepted [rad, rad/s]: a difference, not a perturbation
#: (RABBIT's map is smooth within about 6e-5 of ``Z*``, docs/analysis.md; a step of 1 fails
#: its step).
MAX_DIFFERENCE_STEP = 1e-2
#: The eigenvalues at the two difference steps agree when they differ by at most this: else
#: the step map is not smooth at the larger step, and the Jacobian is not to be trusted.
EIGENVALUE_AGREEMENT = 1e-3
#: Newton stops when ``‖P(Z) − Z‖∞`` is below this.
NEWTON_TOLERANCE = 1e-11
MAX_NEWTON_STEPS = 8
#: Steps walked from rest to find the first guess of the fixed point.
WARMUP_STEPS = 8
#: Scales of :func:`noise_floor` [rad, rad/s].
NOISE_SCALES = (1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4)
#: Step-map evaluations per job when the Jacobian is computed on an executor (≈0.25 s).
EVALUATIONS_PER_JOB = 2


@dataclass(frozen=True)
class NoiseFloor:
    """How smooth the step map is: second differences at several scales.

    Attributes
    ----------
    scales
        Distances ``δ`` of the starts from the centre [rad, rad/s].
    second_differences
        ``max ‖P(Z+δd) + P(Z−δd) − 2P(Z)‖∞`` over the directions, per scale: a smooth map
        gives ``δ²·|P''|``, noise gives a floor.
    first_differences
        ``max ‖P(Z+δd) − P(Z)‖∞`` per scale.
    floor
        The noise ``ε``: the largest second difference at the three smallest scales.
    """

    scales: tuple[float, ...]
    second_differences: tuple[float, ...]
    first_differences: tuple[float, ...]
    floor: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "scales": list(self.scales),
            "second_differences": list(self.second_differences),
            "first_differences": list(self.first_differences),
            "floor": self.floor,
        }


@dataclass(frozen=True)
class GaitAnalysis:
    """The periodic gait of a controller and its stability.

    Attributes
    ----------
    fixed_point
        ``Z*`` (10,), post-impact, in the new stance leg's labels [rad, rad/s].
    residual
        ``‖P(Z*) − Z*‖∞`` [rad, rad/s], ``P`` the return map (``period`` steps).
    difference_steps
        The two steps ``h`` of the Jacobians.
    jacobians
        ``DP`` (9 × 9) in the chart's coordinates, one per step.
    eigenvalues
        The eigenvalues of each Jacobian, matched pairwise and sorted by decreasing modulus.
    eigenvalue_change
        ``max |λ_i(h₁) − λ_i(h₂)|`` over the matched pairs.
    spectral_radius
        Largest ``|λ|`` at the first step.
    manifold_dimension
        Rank of the impact map on the guard at ``Z*``'s touchdown: the dimension of ``S⁺``.
    impact_singular_values
        Its singular values.
    chart_free, chart_dependent
        The chart: which entries of ``Z`` are its coordinates and which one is solved.
    step_time
        Duration of the periodic step [s], averaged over the period.
    step_length
        Its length [m], averaged over the period.
    mean_speed
        ``step_length / step_time`` [m/s].
    newton
        ``‖P(Z) − Z‖∞`` at each Newton iterate, from the first guess on.
    evaluations
        Number of evaluations of the return map (each of ``period`` steps).
    noise
        The noise floor of the return map, when measured.
    period
        Steps of the return map: the gait's period (module docstring).
    stance
        True index of the stance leg ``Z*`` is the post-impact state of.
    step_times
        Duration of each of the ``period`` steps from ``Z*`` [s].
    """

    fixed_point: np.ndarray
    residual: float
    difference_steps: tuple[float, float]
    jacobians: tuple[np.ndarray, np.ndarray]
    eigenvalues: tuple[np.ndarray, np.ndarray]
    eigenvalue_change: float
    spectral_radius: float
    manifold_dimension: int
    impact_singular_values: np.ndarray
    chart_free: tuple[int, ...]
    chart_dependent: int
    step_time: float
    step_length: float
    mean_speed: float
    newton: tuple[float, ...]
    evaluations: int
    noise: NoiseFloor | None = field(default=None)
    period: int = 1
    stance: int = 0
    step_times: tuple[float, ...] = ()

    @property
    def stable(self) -> bool:
        """The spectral radius is below 1: the gait is locally exponentially stable."""
        return self.spectral_radius < 1.0

    @property
    def eigenvalues_agree(self) -> bool:
        """The two difference steps give the same eigenvalues (:data:`EIGENVALUE_AGREEMENT`)."""
        return self.eigenvalue_change <= EIGENVALUE_AGREEMENT

    def to_dict(self) -> dict[str, Any]:
        """The JSON document of ``rabbit-pin analyze gait``."""

        def eig(values: np.ndarray) -> list[dict[str, float]]:
            return [{"real": float(v.real), "imag": float(v.imag)} for v in values]

        return {
            "period": self.period,
            "stance": self.stance,
            "fixed_point": self.fixed_point.tolist(),
            "residual": self.residual,
            "eigenvalues": eig(self.eigenvalues[0]),
            "spectral_radius": self.spectral_radius,
            "step_time": self.step_time,
            "mean_speed": self.mean_speed,
            "step_length": self.step_length,
            "step_times": list(self.step_times),
            "difference_steps": list(self.difference_steps),
            "eigenvalues_second_step": eig(self.eigenvalues[1]),
            "eigenvalue_change": self.eigenvalue_change,
            "eigenvalues_agree": self.eigenvalues_agree,
            "manifold_dimension": self.manifold_dimension,
            "impact_singular_values": self.impact_singular_values.tolist(),
            "chart": {"free": list(self.chart_free), "dependent": self.chart_dependent},
            "newton_residuals": list(self.newton),
            "step_map_evaluations": self.evaluations,
            "noise": None if self.noise is None else self.noise.to_dict(),
        }


def _evaluate(step_map: StepMap, states: Sequence[np.ndarray]) -> list[np.ndarray]:
    """``P`` at each state; NaN where the step fails (a picklable job)."""
    return [step_map.next_state(z) for z in states]


def evaluate_many(
    step_map: StepMap, states: Sequence[np.ndarray], executor: Executor | None = None
) -> list[np.ndarray]:
    """``P`` at many states, in order, on ``executor`` (batched) or here."""
    before = step_map.evaluations
    if executor is None:
        out = _evaluate(step_map, states)
    else:
        n = EVALUATIONS_PER_JOB
        batches = [list(states[i : i + n]) for i in range(0, len(states), n)]
        futures = [executor.submit(_evaluate, step_map, b) for b in batches]
        out = [z for f in futures for z in f.result()]
    # an executor in this process counts on step_map itself, one in workers on copies
    step_map.evaluations = before + len(states)
    return out


class NoMapAround(InfeasibleGaitError):
    """A start ``h`` away from a point fails its step: no central difference of step ``h``.

    :func:`analyze_gait`, whose difference steps they are, reports it as a
    :class:`~rabbit_pin.exceptions.ParameterError` that says to take smaller ones.
    """

    def __init__(self, h: float) -> None:
        self.h = h
        super().__init__("a step map defined around the point",
                         f"a start {h:g} (rad, rad/s) away fails its step")


def jacobian(
    step_map: StepMap,
    chart: PostImpactChart,
    z: np.ndarray,
    h: float,
    executor: Executor | None = None,
) -> np.ndarray:
    """``DP`` (9 × 9) at ``z`` in the chart's coordinates, by central differences of step ``h``.

    Raises
    ------
    NoMapAround
        A perturbed step fails: the map is not defined on both sides at this ``h``.
    """
    p = chart.coordinates(z)
    starts = []
    for j in range(p.size):
        for sign in (1.0, -1.0):
            pj = p.copy()
            pj[j] += sign * h
            starts.append(chart.embed(pj))
    ends = evaluate_many(step_map, starts, executor)
    if not all(np.isfinite(e).all() for e in ends):
        raise NoMapAround(h)
    cols = [
        (chart.coordinates(ends[2 * j]) - chart.coordinates(ends[2 * j + 1])) / (2.0 * h)
        for j in range(p.size)
    ]
    return np.array(cols).T


def noise_floor(
    step_map: StepMap,
    chart: PostImpactChart,
    z: np.ndarray,
    scales: Sequence[float] = NOISE_SCALES,
    directions: int = 2,
    seed: int = 0,
    executor: Executor | None = None,
) -> NoiseFloor:
    """Second differences of ``P`` around ``z`` along seeded random chart directions.

    Parameters
    ----------
    step_map, chart
        The map and a chart of ``S⁺``.
    z
        Centre state (10,).
    scales
        Distances of the starts [rad, rad/s].
    directions
        Number of random unit directions in the chart's coordinates.
    seed
        Seed of the directions.
    executor
        Where to run the evaluations (default: here).
    """
    rng = np.random.default_rng(seed)
    p = chart.coordinates(z)
    dirs = rng.standard_normal((directions, p.size))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    starts = [chart.embed(p)]
    for d in dirs:
        for s in scales:
            starts += [chart.embed(p + s * d), chart.embed(p - s * d)]
    ends = [chart.coordinates(e) for e in evaluate_many(step_map, starts, executor)]
    centre = ends[0]
    second = np.zeros((directions, len(scales)))
    first = np.zeros((directions, len(scales)))
    i = 1
    for a in range(directions):
        for b in range(len(scales)):
            plus, minus = ends[i], ends[i + 1]
            i += 2
            second[a, b] = np.max(np.abs(plus + minus - 2.0 * centre))
            first[a, b] = np.max(np.abs(plus - centre))
    sec = tuple(float(x) for x in second.max(axis=0))
    return NoiseFloor(
        scales=tuple(float(s) for s in scales),
        second_differences=sec,
        first_differences=tuple(float(x) for x in first.max(axis=0)),
        floor=float(max(sec[:3])),
    )


def match_eigenvalues(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Pair the eigenvalues of two spectra (least total distance), sorted by ``|a|``.

    Returns the two arrays in matched order and the largest distance of a pair.
    """
    cost = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(cost)
    a, b = a[rows], b[cols]
    order = np.lexsort((-a.imag, -np.abs(a)))
    a, b = a[order], b[order]
    return a, b, float(np.max(np.abs(a - b))) if a.size else 0.0


def _sup(x: np.ndarray) -> float:
    return float(np.max(np.abs(x))) if np.isfinite(x).all() else math.inf


def find_fixed_point(
    step_map: StepMap,
    chart: PostImpactChart,
    z0: np.ndarray,
    h: float = DIFFERENCE_STEPS[0],
    tolerance: float = NEWTON_TOLERANCE,
    executor: Executor | None = None,
) -> tuple[np.ndarray, StepOutcome, list[float]]:
    """Newton's method on ``F(p) = p(P(Z(p))) − p`` from ``z0``.

    The Jacobian of ``F`` (``DP − I``) is computed once, at the first guess (a chord
    method: ``P`` is a strong contraction on the default gait, so its Jacobian changes
    little between iterates); it is recomputed when an iterate does not reduce the residual.

    Returns
    -------
    z : ndarray (10,)
        The fixed point.
    outcome : StepOutcome
        ``P`` there.
    residuals : list of float
        ``‖P(Z) − Z‖∞`` at each iterate.

    Raises
    ------
    InfeasibleGaitError
        A step from an iterate fails, or Newton does not reach ``tolerance``.
    """
    z = chart.project(np.asarray(z0, dtype=float))
    residuals: list[float] = []
    J: np.ndarray | None = None
    for _ in range(MAX_NEWTON_STEPS + 1):
        out = step_map(z)
        if out.z is None:
            kind = out.failure.kind if out.failure is not None else "no touchdown"
            raise InfeasibleGaitError("no periodic gait found near the walk",
                                      f"a step from a Newton iterate fails ({kind})")
        F = chart.coordinates(out.z) - chart.coordinates(z)
        residuals.append(_sup(out.z - z))
        if residuals[-1] <= tolerance:
            return z, out, residuals
        if J is None or (len(residuals) > 1 and residuals[-1] > 0.5 * residuals[-2]):
            J = jacobian(step_map, chart, z, h, executor) - np.eye(F.size)
        z = chart.embed(chart.coordinates(z) - np.linalg.solve(J, F))
    raise InfeasibleGaitError(
        "no periodic gait found near the walk",
        f"Newton's method on the step map left a residual of {residuals[-1]:.3g} after "
        f"{MAX_NEWTON_STEPS} steps; a walk that settles into a cycle of twice the map's steps "
        "(rabbit-pin walk says so on its last line) has no fixed point of this map",
    )


def first_guess(
    biped: Biped, gait: GaitParameters, steps: int = WARMUP_STEPS
) -> tuple[np.ndarray, int]:
    """The last post-impact state of a walk from rest, and its stance leg.

    Raises
    ------
    InfeasibleGaitError
        The walk from rest does not walk ``steps`` steps.
    """
    from ..walk import walk

    w = walk(biped, gait, steps=steps)
    if not w.succeeded:
        fail = w.summary["failure"] or {}
        raise InfeasibleGaitError(
            "a walk from rest to start Newton's method from",
            f"{fail.get('kind', 'failed')} in step {fail.get('step')}: {fail.get('message', '')}",
        )
    last = w.result.steps[-1]
    assert last.z_post_impact is not None
    return last.z_post_impact.copy(), 1 - last.stance_leg


def analyze_gait(
    biped: Biped,
    gait: GaitParameters | None = None,
    *,
    options: SimulationOptions | None = None,
    difference_steps: tuple[float, float] = DIFFERENCE_STEPS,
    initial: np.ndarray | None = None,
    stance: int = 0,
    noise: bool = False,
    executor: Executor | None = None,
) -> GaitAnalysis:
    """The fixed point of the step map, its Jacobian at two steps, and its eigenvalues.

    Parameters
    ----------
    biped
        The robot (plant and controller model).
    gait
        Gait parameters (the paper's by default).
    options
        Simulator options; by default :func:`rabbit_pin.app.simulation_options`.
    difference_steps
        The two steps ``h`` of the central differences [rad, rad/s]; each positive, and
        different.
    initial
        First guess of ``Z*`` (10,); by default the last post-impact state of a walk of
        :data:`WARMUP_STEPS` steps from rest.
    stance
        The stance leg of ``initial`` (true index).
    noise
        Also measure the map's noise floor (:func:`noise_floor`) at ``Z*``.
    executor
        Where the step-map evaluations of the Jacobians run (default: here).

    Raises
    ------
    ParameterError, ParameterTypeError
        Bad arguments, or difference steps so large that a perturbed step fails
        (:class:`NoMapAround`).
    InfeasibleGaitError
        No periodic gait is found.
    """
    from ..walk import simulation_options

    biped = require_biped(biped)
    gait = require_gait(gait) if gait is not None else GaitParameters()
    if len(difference_steps) != 2:
        raise ParameterError("difference_steps", difference_steps, "must be two steps")
    h1, h2 = (
        require_number(h, "difference_steps", "[rad]", positive=True) for h in difference_steps
    )
    if h1 == h2:
        raise ParameterError("difference_steps", tuple(difference_steps), "must be two "
                             "different steps: the eigenvalues of the two are compared")
    if max(h1, h2) > MAX_DIFFERENCE_STEP:
        raise ParameterError("difference_steps", tuple(difference_steps), f"each must be at "
                             f"most {MAX_DIFFERENCE_STEP:g} (rad, rad/s): a difference step, "
                             f"not a perturbation (the default: {DIFFERENCE_STEPS[0]:g} and "
                             f"{DIFFERENCE_STEPS[1]:g})")
    opts = options if options is not None else simulation_options(gait)
    if initial is None:
        z0, stance = first_guess(biped, gait)
    else:
        z0 = np.asarray(initial, dtype=float)
    period = gait_period(biped)
    step_map = StepMap(biped, gait, opts, stance=stance, period=period)
    chart = PostImpactChart(biped, stance, z0)
    try:  # Newton's Jacobians too are differences of step h1
        z, out, residuals = find_fixed_point(step_map, chart, z0, h1, executor=executor)
        assert out.z is not None and out.z_pre is not None
        J1 = jacobian(step_map, chart, z, h1, executor)
        J2 = jacobian(step_map, chart, z, h2, executor)
    except NoMapAround as exc:
        raise ParameterError(
            "difference_steps", tuple(difference_steps),
            f"a start {exc.h:g} (rad, rad/s) away from a point of the search fails its step: "
            f"central differences need the step map on both sides; try smaller steps (the "
            f"default: {DIFFERENCE_STEPS[0]:g} and {DIFFERENCE_STEPS[1]:g})",
        ) from None
    e1, e2, change = match_eigenvalues(np.linalg.eigvals(J1), np.linalg.eigvals(J2))
    # the touchdown that ends the period: the last step's, with the other leg in stance
    rank, sv = impact_map_rank(biped, out.z_pre, (stance + period - 1) % 2, gait.mu0)
    floor = noise_floor(step_map, chart, z, executor=executor) if noise else None
    return GaitAnalysis(
        fixed_point=z,
        residual=_sup(out.z - z),
        difference_steps=(h1, h2),
        jacobians=(J1, J2),
        eigenvalues=(e1, e2),
        eigenvalue_change=change,
        spectral_radius=float(np.max(np.abs(e1))),
        manifold_dimension=rank,
        impact_singular_values=sv,
        chart_free=tuple(int(i) for i in chart.free),
        chart_dependent=chart.dependent,
        step_time=out.duration / period,
        step_length=out.step_length / period,
        mean_speed=out.step_length / out.duration,
        newton=tuple(residuals),
        evaluations=step_map.evaluations,
        noise=floor,
        period=period,
        stance=int(stance),
        step_times=tuple(float(s.duration) for s in out.steps),
    )


def periodic_state(
    biped: Biped, gait: GaitParameters, options: SimulationOptions
) -> tuple[np.ndarray, int, StepOutcome]:
    """The fixed point alone (no eigenvalues): ``Z*``, its stance leg and ``P(Z*)``.

    ``P`` is the return map (module docstring): ``P(Z*).steps`` are the period's steps
    from ``Z*``, and their post-impact states the other points of the cycle.

    Raises
    ------
    InfeasibleGaitError
        No periodic gait is found.
    """
    z0, stance = first_guess(biped, gait)
    step_map = StepMap(biped, gait, options, stance=stance, period=gait_period(biped))
    z, out, _ = find_fixed_point(step_map, PostImpactChart(biped, stance, z0), z0)
    return z, stance, out
