r"""The least peak effort any input sequence of one step can achieve.

For a step that starts at a given state and must end at ``Zf`` (hard, all ten terminal
conditions), two numbers say whether the gait is within the robot's reach:

* the **least peak torque**, as a fraction of the effort limits,
  ``σ* = min_ṽ max_{i,t} |u_i(t)|/limit_i``, with the controller's friction rows
  (``|λt| ≤ αμ0 λn``) and every other row held;
* the **least peak friction ratio**, ``ρ* = min_ṽ max_t |λt(t)|/λn(t)``, with the torques
  within their limits (less the torque margin) and every other row held.

The rows are the controller's own (:mod:`rabbit_pin.rows`), at the collocation points of
the first hold and at both sides of every later sample instant; the prediction is the
controller's (the linear model (20) corrected by the model's torso residual,
:mod:`rabbit_pin.controller`), so ``ṽ`` ranges over the controller's input sequences (its
move blocking included). Each minimisation is a sequential linear program with a trust
region (:mod:`rabbit_pin.slp`): the rows are linearised exactly at the current inputs
(Pinocchio derivatives, :mod:`rabbit_pin.pinned`), an LP gives the step, and the step is
kept when the exact merit falls. Both start from the controller's own answer at sample 0
(which meets the rows) and end where no step within the trust region lowers the merit by
more than the tolerance: near a first-order stationary point of the true peak, and at one
unless rejected steps have shrunk the region (RABBIT's friction searches end with it at
1/64 of its first size; searched on until no step of the first size helps, its
first-step ratio falls from 0.0538 to 0.0523, by 2.7 %). That is what the controller's
inputs can do at best near its own plan: a local answer that can differ by a few per cent
with the path the search takes, and not a global bound over every input. A search that
ends outside its rows (an SLP can stall where a row's gradient vanishes) starts again
from the other search's answer when that answer meets its rows, as it does when its own
peak is within the first search's bound (the friction search's ``ρ* ≤ αμ0``, the torque
search's ``σ* ≤ 1 − margin``).

``σ* > 1`` or ``ρ* > μ0`` means the gait is beyond the robot for the controller's inputs.
When no input meets the other rows at all, the row that stays violated is named
(:meth:`PeakEffort.binding` says which limit binds, in words).

A verdict needs less than the least peaks: inputs that meet every row and the terminal
conditions prove the step within reach (``σ ≤ 1 − margin`` and ``ρ ≤ αμ0`` there, to the
rows' tolerance :data:`~rabbit_pin.slp.FEASIBILITY`; a proof whose peaks exceed ``1`` or
``μ0`` is not taken), and :func:`inputs_within_rows` finds them with one feasibility LP or
a few, where the two searches take about 30 a step between them. ``rabbit-pin walk``
asks for that proof (:func:`gait_reach` with ``least=False``) and searches only a step
without one, so that a refusal still gives the least peak that binds; ``rabbit-pin check``
searches both steps.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .controller import LIFT_ROW, ChemoriController
from .conventions import NZ1, state_from_z, xc_joint_names, z_from_state
from .joint_ranges import FINAL_POSE_IN_RANGES, final_pose_outside_ranges
from .rows import ROW_DESCRIPTIONS, ROW_NAMES, ROW_UNITS
from .scenario import standing_start
from .slp import FEASIBILITY, Linearised, minimise_peak
from .validation import require_bool

if TYPE_CHECKING:
    from .gait import GaitParameters
    from .model import Biped

_FRICTION_PLUS = ROW_NAMES.index("friction+")
_FRICTION_MINUS = ROW_NAMES.index("friction-")
_TORQUES = tuple(ROW_NAMES.index(name) for name in
                 ("u_hip_st", "u_hip_sw", "u_knee_st", "u_knee_sw"))
#: First trust radius on the inputs, relative to ``1 + max|ṽ|`` of the plan [-].
_FIRST_RADIUS = 0.25
#: LPs that :func:`inputs_within_rows` may take before it gives up [-].
PROOF_LPS = 8
#: Added to the first trust radius of :func:`inputs_within_rows` [input units: m/s², rad/s²].
PROOF_RADIUS_FLOOR = 1e-3


@dataclass(frozen=True)
class PeakEffort:
    """What the best input sequence of one step needs at its worst instant.

    Attributes
    ----------
    torque_fraction
        ``σ*``: the least achievable ``max |u_i|/limit_i`` [-], with the friction rows
        held at ``αμ0`` (``inf`` when the other rows cannot all be met).
    torque_time
        When that peak occurs [s from the step's start].
    friction_ratio
        ``ρ*``: the least achievable ``max |λt|/λn`` [-], with the torques held within
        their limits less the torque margin (``inf`` likewise). Where the friction search
        met no input but the torque search's inputs hold its rows (``σ* ≤ 1 − margin``) and
        ``Zf``, the ratio at those inputs, an upper bound on ``ρ*``.
    friction_time
        When that peak occurs [s].
    torque_unmet, friction_unmet
        Empty, or the row that the search for ``σ*`` (``ρ*``) could not meet, when and by
        how much.
    linear_programs
        LPs solved, both minimisations together (or the feasibility search's).
    least
        ``True``: the least peaks that the two searches found. ``False``: the peaks of
        inputs found to meet every row and the terminal conditions
        (:func:`inputs_within_rows`), an upper bound on the least ones that proves the
        step within reach.
    inputs
        Those inputs (the controller's segment inputs of sample 0), when ``least`` is
        ``False``; else ``None``.
    torque_joint
        The URDF name of the joint whose torque sets ``torque_fraction`` (``""`` when
        none was found).
    """

    torque_fraction: float
    torque_time: float
    friction_ratio: float
    friction_time: float
    torque_unmet: str = ""
    friction_unmet: str = ""
    linear_programs: int = 0
    least: bool = True
    inputs: np.ndarray | None = dataclasses.field(default=None, compare=False, repr=False)
    torque_joint: str = ""

    def binding(self, gait: GaitParameters) -> str:
        """The limit the gait is beyond, with the number that binds, or ``""``.

        Parameters
        ----------
        gait
            The gait whose bounds apply (``μ0``, ``α`` and the torque margin).
        """
        joint = f" of {self.torque_joint}" if self.torque_joint else ""
        torque = (f"the least peak torque found over the controller's inputs is "
                  f"{100 * self.torque_fraction:.1f}% of the effort limit{joint} "
                  f"(at t = {self.torque_time:.3f} s)")
        friction = (f"the least peak friction ratio found over the controller's inputs is "
                    f"{self.friction_ratio:.3f} (at t = {self.friction_time:.3f} s)")
        parts = []
        if np.isfinite(self.torque_fraction) and self.torque_fraction > 1.0:
            parts.append(torque)
        if np.isfinite(self.friction_ratio) and self.friction_ratio > gait.mu0:
            parts.append(f"{friction} > mu0 = {gait.mu0:g}")
        if parts:
            return "; ".join(parts)
        if self.torque_unmet and self.friction_unmet:
            return f"no input found meets {self.torque_unmet}"
        # one search met every row it holds: the other failed only through the rows the
        # first one bounds (the friction rows at αμ0, or the torques less their margin)
        am = gait.alpha * gait.mu0
        if self.torque_unmet and np.isfinite(self.friction_ratio) and self.friction_ratio > am:
            return f"{friction} > alpha*mu0 = {am:g}"
        usable = 1.0 - gait.torque_margin
        if (self.friction_unmet and np.isfinite(self.torque_fraction)
                and self.torque_fraction > usable):
            return f"{torque}, more than the {100 * usable:.0f}% the controller may use"
        return ""

    @property
    def terminal_only(self) -> bool:
        """Whether both searches met every row and missed only ``Z_N = Zf``: no limit binds."""
        return all(unmet.startswith(_TERMINAL_UNMET)
                   for unmet in (self.torque_unmet, self.friction_unmet))


def least_peak_effort(
    controller: ChemoriController,
    q: np.ndarray,
    v: np.ndarray,
    stance: int,
    step: int = 0,
    max_iterations: int = 40,
    tolerance: float = 1e-4,
) -> PeakEffort:
    """``σ*`` and ``ρ*`` of the step that starts at ``(q, v)`` (module docstring).

    Parameters
    ----------
    controller
        The controller (its plan is replaced; call ``start_step`` again before walking).
    q, v
        The step's initial Pinocchio state, ``stance`` the stance leg.
    step
        The step's index (0: the walk's first, whose first input is compared with rest).
    max_iterations
        Linear programs allowed for each of the two minimisations.
    tolerance
        Stop when an LP predicts a decrease of the peak below ``tolerance·(1 + peak)``
        within its trust region (:func:`rabbit_pin.slp.minimise_peak`). After rejected
        steps have shrunk the region, the peak can still be a few per cent above the
        stationary point's (module docstring).

    Returns
    -------
    PeakEffort
        The two least peaks, when they occur, and the rows that cannot be met, if any.
    """
    ctl = controller
    x0, rows_at = _from_sample_zero(ctl, q, v, stance, step)
    alpha_mu = ctl.gait.alpha * ctl.gait.mu0
    scale = np.append(ctl.rows[stance].scale, ctl.biped.gravity)

    def torques(x: np.ndarray) -> Linearised:
        return _torque_forms(rows_at(x))

    def friction(x: np.ndarray) -> Linearised:
        return _friction_forms(rows_at(x), alpha_mu)

    radius = _FIRST_RADIUS * (1.0 + float(np.abs(x0).max(initial=0.0)))
    # each peak in units of its value at the start (when above 1): the merit's penalty
    # weight stays above the peak's sensitivity to the rows, so that the search does not
    # buy a lower peak with a missed row (RABBIT at 1 N·m starts at 8.8 times its limit)
    torque_search, friction_search = _InStartUnits(torques), _InStartUnits(friction)
    sigma = minimise_peak(torque_search, x0, radius, max_iterations, tolerance=tolerance)
    rho = minimise_peak(friction_search, x0, radius, max_iterations, tolerance=tolerance)
    # a search that stalled outside its rows starts again from the other's answer where
    # that answer meets them (the friction search's at ρ* ≤ αμ0 holds the torque search's
    # rows; the torque search's at σ* ≤ 1 − margin holds the friction search's)
    best_s, again_s = _restart(torque_search, sigma.at, rho.at, radius, max_iterations,
                               tolerance)
    best_r, again_r = _restart(friction_search, rho.at, sigma.at, radius, max_iterations,
                               tolerance)
    lps = sigma.linear_programs + rho.linear_programs + again_s + again_r
    (s, s_t), unmet_s = _answer(best_s, scale)
    (r, r_t), unmet_r = _answer(best_r, scale)
    s, r = s * (torque_search.unit or 1.0), r * (friction_search.unit or 1.0)
    if unmet_r and not unmet_s and s <= 1.0 - ctl.gait.torque_margin:
        # the friction search met no input, but the torque search's inputs meet every row
        # of it (its torques within their limits less the margin) and Zf: their ratio
        # (≤ αμ0) bounds ρ* from above. Its restart from them re-linearises with another
        # call history, which can put a row a hair outside (the clearance, by 2.5e-3)
        (r, r_t), unmet_r = _friction_forms(best_s, alpha_mu).peak(), ""
    return PeakEffort(torque_fraction=s, torque_time=s_t, friction_ratio=r, friction_time=r_t,
                      torque_unmet=unmet_s, friction_unmet=unmet_r, linear_programs=lps,
                      torque_joint="" if unmet_s else _torque_joint(ctl, stance, best_s))


def inputs_within_rows(
    controller: ChemoriController,
    q: np.ndarray,
    v: np.ndarray,
    stance: int,
    step: int = 0,
    max_iterations: int = PROOF_LPS,
) -> PeakEffort | None:
    """Inputs of the step that meet every row and ``Z_N = Zf``, and their peaks, if found.

    A proof that the step is within reach, far cheaper than the least peaks of
    :func:`least_peak_effort` (RABBIT's default gait: one LP a step, against about 30).
    The controller's answer at sample 0 meets the rows, but the terminal conditions only
    through its cost; a feasibility search (:func:`rabbit_pin.slp.minimise_peak` without
    peak forms, stopped at the first inputs that meet every row and condition) moves it to
    inputs that meet them too. Its first trust radius is twice the largest entry of the
    least-norm step that meets the conditions alone, plus :data:`PROOF_RADIUS_FLOOR`: the
    inputs stay near the controller's own, and so do their peaks.

    Parameters
    ----------
    controller, q, v, stance, step
        As :func:`least_peak_effort`.
    max_iterations
        Linear programs allowed.

    Returns
    -------
    PeakEffort or None
        The peak torque fraction and friction ratio at those inputs (``least`` is
        ``False``: upper bounds on the least peaks), and the inputs; ``None`` when the
        search found none, or only inputs whose peaks :meth:`PeakEffort.binding` calls
        beyond the gait's limits (the rows hold to :data:`~rabbit_pin.slp.FEASIBILITY`, so
        with a torque margin of 0 a peak can exceed the limit by that much): either proves
        nothing.
    """
    ctl = controller
    x0, rows_at = _from_sample_zero(ctl, q, v, stance, step)
    start = rows_at(x0)
    d = np.linalg.lstsq(start.A, start.b - start.A @ x0, rcond=None)[0]
    radius = 2.0 * float(np.abs(d).max(initial=0.0)) + PROOF_RADIUS_FLOOR
    found = minimise_peak(rows_at, x0, radius, max_iterations, stop_when_feasible=True)
    at = found.at
    if not at.feasible():
        return None
    torques = _torque_forms(at)
    s, s_t = torques.peak()
    r, r_t = _friction_forms(at, ctl.gait.alpha * ctl.gait.mu0).peak()
    proof = PeakEffort(torque_fraction=s, torque_time=s_t, friction_ratio=r, friction_time=r_t,
                       linear_programs=found.linear_programs, least=False, inputs=at.x.copy(),
                       torque_joint=_torque_joint(ctl, stance, torques))
    # the rows hold to FEASIBILITY, not exactly: with no torque margin a proof's peak can
    # sit a hair above the limit that binding() judges, which proves nothing
    return None if proof.binding(ctl.gait) else proof


def _from_sample_zero(ctl: ChemoriController, q: np.ndarray, v: np.ndarray, stance: int,
                      step: int) -> tuple[np.ndarray, Callable[[np.ndarray], Linearised]]:
    """The controller's segment inputs at sample 0 of the step, and its row linearisation.

    The searches start from that answer: it meets the rows (a search only lowers the
    merit, so it stays within them), where the row-free plan may be far outside them and a
    search could stall on a local minimum of the violation.
    """
    ctl.start_step(step, 0.0, q, v, stance)
    z = z_from_state(ctl.biped, q, v, stance)
    plan = ctl._plan
    assert plan is not None
    index, before = ctl._cost_index(0, plan), plan.v_before
    first_plan = plan.V  # the row-free plan of start_step
    ctl.update(0, 0.0, q, v, stance)
    plan.v_before = before  # sample 0 again, as it was
    # after a fallback (no input found even softened) the search starts from the row-free plan
    start = plan.V if plan.V is not None else first_plan
    assert start is not None
    return ctl.cost.segments[index].gather(start), ctl.row_linearisation(0, z, plan)


def _torque_forms(at: Linearised) -> Linearised:
    """``at`` with the torque rows as peak forms: ``u_i/limit_i`` (the rows' scaling)."""
    peak = np.isin(at.kind, _TORQUES)
    return _split(at, peak, at.g[peak], at.G[peak], f_kind=at.kind[peak])


def _torque_joint(ctl: ChemoriController, stance: int, torques: Linearised) -> str:
    """The URDF name of the joint whose torque row sets the peak of ``torques``."""
    kind = torques.peak_kind()
    if kind is None:
        return ""
    return xc_joint_names(ctl.biped, stance)[_TORQUES.index(kind)]


def _friction_forms(at: Linearised, alpha_mu: float) -> Linearised:
    """``at`` with the friction rows as peak forms: ``λt/λn`` at each point (``αμ0``)."""
    plus, minus = at.kind == _FRICTION_PLUS, at.kind == _FRICTION_MINUS
    # the rows are (±λt − αμ0 λn)/(m g), in pairs at each point
    g, G = at.g, at.G
    lt, G_lt = 0.5 * (g[plus] - g[minus]), 0.5 * (G[plus] - G[minus])
    ln = -0.5 * (g[plus] + g[minus]) / alpha_mu
    G_ln = -0.5 * (G[plus] + G[minus]) / alpha_mu
    # the normal-force row (held) keeps λn ≥ λ_min > 0 where the rows are met
    ln = np.maximum(ln, 1e-9)
    ratio = lt / ln
    J = (G_lt - ratio[:, None] * G_ln) / ln[:, None]
    return _split(at, plus | minus, ratio, J, at.time[plus])


class _InStartUnits:
    """``search`` with its peak forms in units of their first peak, when that is above 1.

    :attr:`unit` is that peak (1 when it is not above 1), read at the search's own first
    evaluation: the controller's row linearisation keeps state between calls, so an extra
    call would move the search (HERON's cycle step found 0.0770 instead of 0.0764).
    """

    def __init__(self, search: Callable[[np.ndarray], Linearised]) -> None:
        self.search = search
        self.unit: float | None = None

    def __call__(self, x: np.ndarray) -> Linearised:
        at = self.search(x)
        if self.unit is None:
            self.unit = max(1.0, at.peak()[0])
        if self.unit == 1.0:
            return at
        return dataclasses.replace(at, f=at.f / self.unit, J=at.J / self.unit)


def _restart(search: Callable[[np.ndarray], Linearised], stalled: Linearised,
             other: Linearised, radius: float, max_iterations: int, tolerance: float,
             ) -> tuple[Linearised, int]:
    """``stalled``, or the search run again from ``other``'s inputs, and the LPs it took.

    Only a search that ended outside its rows is run again, and only from inputs that
    meet them; those inputs bound the peak if the new search ends outside again.
    """
    if stalled.feasible() or not other.feasible():
        return stalled, 0
    start = search(other.x)
    if not start.feasible():
        return stalled, 0
    again = minimise_peak(search, start.x, radius, max_iterations, tolerance=tolerance)
    return (again.at if again.at.feasible() else start), again.linear_programs


def _split(at: Linearised, peak: np.ndarray, f: np.ndarray, J: np.ndarray,
           f_time: np.ndarray | None = None, f_kind: np.ndarray | None = None) -> Linearised:
    """``at`` with the rows ``peak`` taken out of the rows and ``(f, J)`` as peak forms."""
    rest = ~peak
    return Linearised(f=f, J=J, f_time=at.time[peak] if f_time is None else f_time,
                      g=at.g[rest], G=at.G[rest], lo=at.lo[rest], hi=at.hi[rest],
                      kind=at.kind[rest], time=at.time[rest], A=at.A, b=at.b, x=at.x,
                      f_kind=f_kind)


#: How a search that met every row but not ``Z_N = Zf`` says what it could not meet.
_TERMINAL_UNMET = "the terminal conditions Z_N = Zf together with every other row"
#: The refusal of a gait for that alone (:meth:`Reach.terminal_only`): no limit binds.
TERMINAL_REFUSAL = "no inputs found that end a step at Zf"


def _answer(at: Linearised, scale: np.ndarray) -> tuple[tuple[float, float], str]:
    """The peak at the SLP's answer, or ``inf`` and what it could not meet."""
    if at.feasible():
        return at.peak(), ""
    violation = at.violation()
    if violation.max(initial=0.0) <= FEASIBILITY:
        # every row met, Zf not: the rows bind together with the end of the step
        return (np.inf, float("nan")), (
            f"{_TERMINAL_UNMET} (the inputs found that meet the rows end the step "
            f"{at.condition_miss():.3g} rad or rad/s from Zf)")
    i = int(np.argmax(violation))
    k = int(at.kind[i])
    name, unit = (("swing-foot lift", "m/s²") if k == LIFT_ROW
                  else (ROW_DESCRIPTIONS[k], ROW_UNITS[k]))
    side = "short" if at.g[i] < at.lo[i] else "over"
    return (np.inf, float(at.time[i])), (f"the {name} row at t = {at.time[i]:.3f} s "
                                         f"({side} by {violation[i] * scale[k]:.3g} {unit})")




@dataclass(frozen=True)
class Reach:
    """The peaks of a gait's two kinds of step: the first from rest, and the cycle's.

    Least peaks, or those of inputs that prove a step within reach
    (:attr:`PeakEffort.least`).

    Attributes
    ----------
    first_step
        From the standing start (:func:`rabbit_pin.scenario.standing_start`) to ``Zf``.
    cycle_step
        From the post-impact state of ``Zf`` (relabeled) to ``Zf``: every step of the cycle;
        ``None`` when not searched (the first step already beyond the robot, or
        ``cycle=False`` in :func:`gait_reach`: a walk of one step).
    """

    first_step: PeakEffort
    cycle_step: PeakEffort | None

    def _binding(self, gait: GaitParameters) -> list[tuple[str, PeakEffort]]:
        """Each step's reason it is beyond (with its step's name), and the step's peaks."""
        parts = []
        for name, effort in (("the first step from rest", self.first_step),
                             ("a step of the cycle", self.cycle_step)):
            why = "" if effort is None else effort.binding(gait)
            if why:
                assert effort is not None
                parts.append((f"{name}: {why}", effort))
        return parts

    def terminal_only(self, gait: GaitParameters) -> bool:
        """Whether the gait is refused only for ``Z_N = Zf``: every row met, no limit binding."""
        parts = self._binding(gait)
        return bool(parts) and all(effort.terminal_only for _, effort in parts)

    def binding(self, gait: GaitParameters) -> str:
        """Why the gait is beyond the robot, with the numbers, or ``""`` when it is not."""
        parts = self._binding(gait)
        if not parts:
            return ""
        why = "; ".join(text for text, _ in parts)
        if self.terminal_only(gait):  # the rows are met, the end of the step is not
            where = ("" if self.cycle_step is not None else
                     " in the first step from rest (a step of the cycle was not searched)")
            return why + (
                f"; no torque or friction limit binds{where}: the controller holds Zf only "
                "through its cost and may walk this gait near Zf (rabbit-pin walk "
                "--no-reach-check walks it)"
            )
        return why + (
            "; a lower speed, another step time, impact velocity or torso rate, or larger "
            "effort limits or friction may bring it within reach (rabbit-pin walk "
            "--no-reach-check walks it anyway, to see where it fails)"
        )

    def as_dict(self) -> dict[str, dict[str, float | str | bool | None]]:
        """JSON-ready numbers (``inf`` as ``None``), and whether they are least peaks."""

        def num(x: float) -> float | None:
            return float(x) if np.isfinite(x) else None

        return {
            name: {
                "torque_fraction": num(e.torque_fraction), "torque_time": num(e.torque_time),
                "friction_ratio": num(e.friction_ratio), "friction_time": num(e.friction_time),
                "torque_unmet": e.torque_unmet, "friction_unmet": e.friction_unmet,
                "least": e.least, "torque_joint": e.torque_joint,
            }
            for name, e in (("first_step", self.first_step), ("cycle_step", self.cycle_step))
            if e is not None
        }


#: What the peaks of a step are, by :attr:`PeakEffort.least`.
_PEAKS_ARE = {True: "least peaks found over the controller's inputs",
              False: "inputs found that meet every row"}
#: What inputs found are to the least peaks.
_UPPER_BOUNDS = "upper bounds on the least peaks"


def format_reach(reach: dict[str, dict[str, float | str | bool | None]]) -> str:
    """One line of :meth:`Reach.as_dict`: the peaks of each step, and what they are.

    Least peaks (:func:`least_peak_effort`), or those of inputs that prove the step within
    reach (:func:`inputs_within_rows`): upper bounds on the least. A record written before
    the ``least`` entry has least peaks.
    """

    def one(e: dict[str, float | str | bool | None]) -> str:
        t, r = e["torque_fraction"], e["friction_ratio"]
        # a search that met no input for its other rows says which row it missed
        torque = (f"torque {100 * t:.1f}% of the limit" if isinstance(t, float)
                  else f"torque not found (no input met {e['torque_unmet']})")
        friction = (f"|λt|/λn {r:.3f}" if isinstance(r, float)
                    else f"|λt|/λn not found (no input met {e['friction_unmet']})")
        return f"{torque}, {friction}"

    shown = [(key, label) for key, label in
             (("first_step", "first step"), ("cycle_step", "a cycle step")) if key in reach]
    kinds = [bool(reach[key].get("least", True)) for key, _ in shown]
    if len(set(kinds)) == 1:  # one kind of peaks: said once
        steps = [f"{label} {one(reach[key])}" for key, label in shown]
        tail = "" if kinds[0] else f" ({_UPPER_BOUNDS})"
        return f"within reach: {_PEAKS_ARE[kinds[0]]}, " + "; ".join(steps) + tail
    steps = [f"{label} ({_PEAKS_ARE[least]}{'' if least else ': ' + _UPPER_BOUNDS}) "
             f"{one(reach[key])}" for (key, label), least in zip(shown, kinds, strict=True)]
    return "within reach: " + "; ".join(steps)


def gait_reach(controller: ChemoriController, stop_beyond: GaitParameters | None = None,
               least: bool = True, cycle: bool = True) -> Reach:
    """:class:`Reach` of the controller's gait on its robot.

    ``stop_beyond``: a gait whose limits the first step is judged by
    (:meth:`PeakEffort.binding`); when the first step is already beyond them, the cycle's
    step is not searched (``Reach.cycle_step`` is ``None``): a refusal needs one reason.
    ``least``: search each step for its least peaks (:func:`least_peak_effort`, 1.5–2.5 s
    for RABBIT); ``False``: first look for inputs that prove it within reach
    (:func:`inputs_within_rows`, about 0.1 s), and search only a step where none are
    found, so that a refusal still gives the least peak that binds. ``cycle=False``: the
    first step only (a walk of one step takes no other; ``Reach.cycle_step`` is ``None``).
    The controller's plan is replaced; start a step before walking with it.
    """
    ctl = controller
    least, cycle = require_bool(least, "least"), require_bool(cycle, "cycle")

    def effort(q: np.ndarray, v: np.ndarray, stance: int, step: int) -> PeakEffort:
        found = None if least else inputs_within_rows(ctl, q, v, stance, step=step)
        return found if found is not None else least_peak_effort(ctl, q, v, stance, step=step)

    _, q0, v0, stance = standing_start(ctl.dyn, ctl.gait)
    first = effort(q0, v0, stance, 0)
    if not cycle or (stop_beyond is not None and first.binding(stop_beyond)):
        return Reach(first_step=first, cycle_step=None)
    # the cycle's step starts at the post-impact state of Zf, the new stance leg 1 − stance
    qc, vc = state_from_z(ctl.biped, ctl.dyn.data, ctl.final_state.z_post, 1 - stance, 0.0)
    return Reach(first_step=first, cycle_step=effort(qc, vc, 1 - stance, 1))


def reach_verdict(biped: Biped, gait: GaitParameters, least: bool = True,
                  cycle: bool = True) -> tuple[Reach | None, str]:
    """:func:`gait_reach` of ``gait`` on ``biped``, and why the gait is beyond it (or ``""``).

    What ``rabbit-pin walk`` (which refuses a gait beyond reach: ``least=False``, a proof
    of reach where one is found, :func:`gait_reach`) and ``rabbit-pin check`` (whose verdict
    it is, with the least peaks) both ask; the cycle's step is not searched once the first
    step is beyond the robot. The first condition, before any search, is the final pose inside
    the joint ranges less the range margin
    (:func:`rabbit_pin.joint_ranges.final_pose_outside_ranges`): no input sequence meets
    the range rows at ``Zf`` otherwise, and the :class:`Reach` is then ``None``.

    Raises
    ------
    InfeasibleGaitError
        A standing start outside the joint ranges (checked first, as the walk does).
    """
    controller = ChemoriController(biped, gait)
    standing_start(controller.dyn, gait)
    outside = final_pose_outside_ranges(biped, gait, controller.final_state.z[:NZ1])
    if outside:
        return None, (f"{FINAL_POSE_IN_RANGES}: {outside} (a condition of the reach check, "
                      "which --no-reach-check skips)")
    reach = gait_reach(controller, stop_beyond=gait, least=least, cycle=cycle)
    return reach, reach.binding(gait)


__all__ = ["PROOF_LPS", "PROOF_RADIUS_FLOOR", "PeakEffort", "Reach", "format_reach",
           "gait_reach", "inputs_within_rows", "least_peak_effort", "reach_verdict"]
