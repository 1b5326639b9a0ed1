r"""Chemori's discrete-time walking controller (section IV): the shrinking-horizon QP (54).

At every sample ``k = 0 … N−1`` of a step the controller measures ``Z(k)``, predicts the
linear torso system (39)–(40) with its exact zero-order-hold transition matrices (53),
and solves with PIQP, over the remaining inputs ``ṽ = (v_k, …, v_{N−1})``, the QP of
:mod:`rabbit_pin.horizon` (the paper's soft terminal condition (54) plus a transient
cost) under the constraints of :mod:`rabbit_pin.rows`: friction cone with the margin
``α``, minimum normal force, effort limits, joint ranges and swing-foot clearance.

* **The constraints hold along the whole hold, for the plant.** The hold about to be
  applied is checked at ``GaitParameters.collocation_points`` points (both ends
  included), and so is the next hold (its interior points along the plan: a plan that
  dipped below a bound inside it would leave the next sample an input jump to undo it);
  the later holds at their ends, with the input on either side of each sample instant.
  Every row is linearised along the predicted trajectory with the exact
  derivatives of :class:`~rabbit_pin.pinned.PinnedChain` (no finite differences): the
  applied hold's points at its states from the measured ``Z(k)`` and the input planned for
  it, each one kept from the sample before (where it was linearised as the next hold's
  interior point or as a sample instant) unless the measurement or the plan has moved it
  by more than :data:`REFRESH_TOLERANCE` (a kept point's rows are first order at the new
  point, and its torso residual is carried there to first order: the QP's answer is off
  the fresh linearisation's by the square of the move; a kept point also keeps whether
  its clearance row applies, decided by the swing foot's place at its old point). All
  are linearised anew at a step's first sample, after a re-plan, in a re-linearisation
  pass, and with two points a hold (no interior points to keep); the later sample instants
  along the plan, the next two and every one the plan has left
  by more than :data:`REFRESH_TOLERANCE` at every sample (all of them in the last
  :data:`FULL_REFRESH` samples). After the solve, the rows of the
  applied hold that come within :data:`CHECK_MARGIN` of a bound are evaluated on the
  *nonlinear* model at the input found; the hold is re-linearised there while one misses
  by more than :data:`NONLINEAR_TOLERANCE`.
* **The prediction is corrected along the plan** (``GaitParameters.correct_prediction``):
  the torso acceleration that the model's own pinned dynamics has beyond the linear
  model (20), at the same linearisation points, enters the prediction of (53) as a
  known drift, one value per hold.
* **Only the rows that can bind enter PIQP.** A row is kept when the plan comes within
  :data:`SCREEN_MARGIN` of it; every other row is checked at the solution and added if
  broken (then the QP is solved again). An exact active-set search from the unconstrained
  minimiser is tried first (:data:`EXACT_START_ROUNDS`); where it meets the KKT
  conditions, that is the minimiser and PIQP is not called (``stats.exact_starts``).
  Otherwise PIQP solves the QP's dual, whose unknowns are the few rows' multipliers
  (:func:`rabbit_pin.qp.solve_through_dual`), and the answer is polished on its active
  set to machine precision.
* **The QP follows the shrinking horizon**: ``4(N−k)`` unknowns at sample ``k``; PIQP keeps
  one solver per size (:class:`~rabbit_pin.qp.QPWorkspace`), set up once and updated.
* **Smooth starts and ends**: the change of input between samples is penalised, the
  first input against the one applied before it (zero at the start of the walk, from a
  robot held still; none after an impact).
* **An infeasible QP re-plans once per step**: when the rows, linearised along the plan,
  admit no input, a trust-region SLP (:mod:`rabbit_pin.slp`) looks for inputs that meet
  every row on the nonlinear model, the rows are re-linearised along them and the QP is
  solved again (``"replanned"`` event).
* An infeasible QP is never silent: after that, the controller re-solves with every row
  softened into an exact penalty, then falls back to the reference acceleration, and
  records each such event in :attr:`ChemoriController.events`.

The inner law is the exact input–output linearisation ``u`` with ``Ẍc = v`` and the
stance foot pinned (:meth:`~rabbit_pin.pinned.PinnedChain.outputs`), clipped to the URDF
effort limits (``stats.saturations`` counts the samples that clipped). After ``t_f``
without touchdown the controller coasts with ``v = 0`` until the swing foot lands.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .conventions import NZ1, labeling, xc_limits
from .dynamics import BipedDynamics
from .exceptions import ParameterError
from .final_state import FinalState, solve_final_state
from .gait import GaitParameters
from .horizon import HorizonCost, Prediction
from .linear_model import TorsoLinearModel, linearize_torso
from .model import Biped
from .pinned import QDD1, PinnedChain
from .qp import QPWorkspace, QuadraticProgram, polish, solve_through_dual
from .reference import StepReference
from .rows import (
    CLEARANCE,
    N_ROWS,
    OUTPUT_ROWS,
    REC_QDD1,
    REC_QDD1_ZV,
    REC_ZV,
    RECORD_WIDTH,
    ROW_NAMES,
    ConstraintRows,
    PointData,
    RowBlock,
)
from .slp import Linearised, minimise_peak
from .validation import require_biped, require_gait

_NX = 2 * NZ1
_NU = 4
#: Memory the controller may allocate for its per-sample matrices [bytes]
#: (:meth:`rabbit_pin.horizon.HorizonCost.estimated_bytes`), checked before it does.
MEMORY_BUDGET = 2**30
#: A row enters PIQP when the plan comes this close to its bound (scaled units: m·g for
#: forces, the effort limit for torques, 1 cm for clearance, 0.1 rad for joint ranges).
SCREEN_MARGIN = np.array(
    [0.025, 0.025, 0.025, 0.04, 0.04, 0.04, 0.04, 0.075, 0.075, 0.075, 0.075, 0.075]
)
#: Largest violation of a row by the solution (scaled units) before it is added.
ROW_TOLERANCE = 1e-9
#: Rows of the applied hold this close to a bound at the solution (scaled units) are
#: evaluated on the nonlinear model.
CHECK_MARGIN = 0.02
#: Largest violation of the applied hold's rows by the nonlinear model at the input found
#: before the hold is re-linearised there (scaled units; 1e-6·m·g ≈ 0.3 mN for RABBIT).
NONLINEAR_TOLERANCE = 1e-6
#: Re-linearisations of the applied hold per sample, and row additions per solve.
MAX_PASSES = 4
#: Smallest half-width of the trust region on ``v_k`` of a re-linearisation [rad/s²].
TRUST_FLOOR = 0.05
MAX_ROW_ROUNDS = 4
#: Rounds of the exact active-set search from the unconstrained minimiser before PIQP is
#: called (:func:`rabbit_pin.qp.solve_through_dual`); 0: PIQP solves every QP with rows.
EXACT_START_ROUNDS = 3
#: With this many samples left, every later sample instant is re-linearised at every
#: sample (the last holds decide how well ``Zf`` is met).
FULL_REFRESH = 4
#: A later sample instant is re-linearised when the plan's state or input there is farther
#: from its linearisation point than (positions [rad], velocities [rad/s], inputs [rad/s²]).
REFRESH_TOLERANCE = (1e-3, 1e-2, 1.0)
#: per entry of (Z1, Z2, v)
_REFRESH_ZV = np.repeat(REFRESH_TOLERANCE, (NZ1, NZ1, 4))
#: A swing foot lower than this [m] and slower upwards than this [m/s] at the start of a
#: step rests on the ground: the first input must lift it (its vertical acceleration ≥ 0).
LIFT_HEIGHT = 1e-4
LIFT_RATE = 1e-3
#: Layout index given to that lift row where rows are listed (after :data:`ROW_NAMES`).
LIFT_ROW = N_ROWS
#: A re-plan (:meth:`ChemoriController._replan`): LPs allowed, and the first trust radius
#: relative to ``1 + max|ṽ|`` of the plan.
REPLAN_LPS = 30
REPLAN_RADIUS = 0.25
#: Exact-penalty weights of the slacks of a softened QP (linear, quadratic).
_SLACK_LINEAR = 1e6
_SLACK_QUADRATIC = 1.0
#: Rows that depend on the input at a point whose state is fixed (the measured one).
_DYNAMIC = np.zeros(N_ROWS, dtype=bool)
_DYNAMIC[OUTPUT_ROWS] = True


@dataclass(frozen=True)
class ControllerEvent:
    """Something the controller did that is not the nominal QP solution.

    Attributes
    ----------
    step, sample
        Where it happened.
    kind
        ``"replanned"`` (an SLP moved the plan to inputs that meet the rows),
        ``"softened"`` (rows turned into a penalty), ``"fallback"`` (reference
        acceleration used), ``"coast"`` (past ``t_f`` without touchdown) or
        ``"saturated"`` (a torque was clipped to its effort limit).
    detail
        Solver status or numbers.
    """

    step: int
    sample: int
    kind: str
    detail: str


@dataclass
class ControllerStats:
    """Counters of the controller's work (per walk)."""

    updates: int = 0  # calls of update, coasts included
    solves: int = 0  # QPs (54) solved: one per round of rows, per pass
    iterations: int = 0  # PIQP's, over the QPs that reached it
    solve_time: float = 0.0  # PIQP's set-up/update and solve calls [s]
    rows: int = 0  # rows that entered a QP, summed over the samples
    row_rounds: int = 0  # re-solves because the answer broke a row left out
    passes: int = 0  # linearisations of the applied hold (one, plus re-linearisations)
    hold_points: int = 0  # applied-hold points linearised anew (re-linearisation passes too)
    polished: int = 0  # answers that are exact: the exact start's or PIQP's, polished
    unconstrained: int = 0  # QPs with no row to hold: the Cholesky solve alone
    exact_starts: int = 0  # QPs with rows that the exact active-set start solved, no PIQP
    replans: int = 0
    softened: int = 0
    fallbacks: int = 0
    saturations: int = 0
    coasts: int = 0


@dataclass
class _Instants:
    """Linearisations and rows at the sample instants ``i = 0 … N`` of the step.

    ``rows`` keeps them as one record per instant (:class:`~rabbit_pin.rows.RowBlock`);
    the other attributes are views of it.
    """

    rows: RowBlock  # (N+1) points
    zv: np.ndarray  # (N+1, 14) linearisation states and inputs (the one held from the instant on)
    a: np.ndarray  # (N+1, R) rows
    G: np.ndarray  # (N+1, R, 14)
    lo: np.ndarray  # (N+1, R)
    hi: np.ndarray  # (N+1, R)
    qdd1: np.ndarray  # (N+1,) the model's q̈1 there [rad/s²]
    qdd1_zv: np.ndarray  # (N+1, 14) its gradient in (Z, v)

    @classmethod
    def empty(cls, N: int) -> _Instants:
        return cls.of(RowBlock.of_record(np.zeros((N + 1, RECORD_WIDTH))))

    @classmethod
    def of(cls, rows: RowBlock) -> _Instants:
        """The instants kept in ``rows`` (views of its records)."""
        rec = rows.record
        return cls(rows=rows, zv=rec[:, REC_ZV], a=rows.a, G=rows.G, lo=rows.lo, hi=rows.hi,
                   qdd1=rec[:, REC_QDD1], qdd1_zv=rec[:, REC_QDD1_ZV])

    def __reduce__(self) -> tuple[object, tuple[RowBlock]]:
        # a copy or a pickle keeps the arrays views of the records
        return _Instants.of, (self.rows,)

    @property
    def z(self) -> np.ndarray:
        """(N+1, 10) linearisation states (a view)."""
        return self.zv[:, :_NX]

    @property
    def v(self) -> np.ndarray:
        """(N+1, 4) linearisation inputs (a view)."""
        return self.zv[:, _NX:]

    def store(self, index: np.ndarray, block: RowBlock, first: int = 0) -> None:
        """The points ``first, first + 1, …`` of ``block`` as the instants ``index``."""
        i: np.ndarray | slice = index
        if index.size and index[-1] - index[0] == index.size - 1:  # a range: copy, not scatter
            i = slice(int(index[0]), int(index[-1]) + 1)
        self.rows.record[i] = block.record[first:]


@dataclass(frozen=True, eq=False)
class _HoldPoints:
    """The rows at some of a hold's collocation points, and the model's ``q̈1`` there.

    ``zv`` (P, 14): the states and inputs they were linearised at; ``qdd1`` (P,) and
    ``qdd1_zv`` (P, 14): ``q̈1`` and its gradient in ``(Z, v)`` there. All views of the
    points' records (``block.record``).
    """

    zv: np.ndarray
    block: RowBlock
    qdd1: np.ndarray
    qdd1_zv: np.ndarray

    @classmethod
    def of(cls, block: RowBlock) -> _HoldPoints:
        """The points of ``block`` (views of its records)."""
        rec = block.record
        return cls(zv=rec[:, REC_ZV], block=block, qdd1=rec[:, REC_QDD1],
                   qdd1_zv=rec[:, REC_QDD1_ZV])

    def __reduce__(self) -> tuple[object, tuple[RowBlock]]:
        # a copy or a pickle keeps the arrays views of the records
        return _HoldPoints.of, (self.block,)

    def take(self, sl: slice) -> _HoldPoints:
        """Points ``sl`` (views)."""
        return _HoldPoints.of(self.block.part(sl))

    def gather(self, index: np.ndarray) -> _HoldPoints:
        """Points ``index`` (copies), in that order."""
        return _HoldPoints.of(RowBlock.of_record(self.block.record[index]))


@dataclass
class _StepPlan:
    """What the controller keeps during one step."""

    stance: int
    reference: StepReference
    xc_ref: np.ndarray  # (N+1, 4) reference positions at the samples
    v_ref: np.ndarray  # (N, 4) mean reference accelerations over each sample
    target: np.ndarray  # (N, 10) Z̄ of the cost at Z_1 … Z_N: (0, Xc_ref, 0), and Zf at Z_N
    instants: _Instants
    residual: np.ndarray  # (N,) torso residual per hold [rad/s²]
    V: np.ndarray | None = None  # the last plan: the input of every hold from its sample on
    v_before: np.ndarray | None = None  # the input applied in the hold before
    lift: np.ndarray | None = None  # z̈ of a resting swing foot as (a, b): a + b·v_0 ≥ 0
    replanned: bool = False  # the step's one re-plan by SLP is spent
    # the collocation points of the next hold, linearised along the plan: (hold, points)
    ahead: tuple[int, _HoldPoints] | None = None


@dataclass(frozen=True, eq=False)
class _Layout:
    """The parts of the rows at one sample index that do not depend on the walk (cached).

    ``S_v3`` (n, 10, 4s) and ``of_hold`` (n,) of the index's segments; the static masks of
    :meth:`ChemoriController._masks`, and stacked as the rows are (``mask_all``, every row
    of the next hold's points included); ``held`` (n,), the hold whose input is held from
    each later instant on (the last instant: the last hold's); the times of the applied
    hold's points (C,), of the later instants (n,) and of the next hold's interior points
    (A,) [s], and the clearance profile at the first and the last
    (:meth:`ChemoriController._clearance_profile`); and the next hold's interior states
    ``ahead_phi Z_{k+1} + ahead_gamma v_{k+1} + ahead_drift + ahead_residual r_{k+1}``,
    and ``ahead_S`` (A, 14, 4s) the sensitivity of their states and input to the segment
    inputs ``x``.
    """

    S_v3: np.ndarray
    of_hold: np.ndarray
    hold_mask: np.ndarray
    start_mask: np.ndarray
    end_mask: np.ndarray
    mask_all: np.ndarray
    held: np.ndarray
    hold_times: np.ndarray
    later_times: np.ndarray
    ahead_phi: np.ndarray
    ahead_drift: np.ndarray
    ahead_residual: np.ndarray
    ahead_gamma: np.ndarray
    ahead_S: np.ndarray
    ahead_times: np.ndarray
    hold_profile: np.ndarray
    ahead_profile: np.ndarray


@dataclass(eq=False)  # not frozen: built at every sample, and a frozen one costs twice as much
class _Rows:
    """Every row the QP at one sample may hold (module docstring), in four sets.

    ``hold``: the applied hold's collocation points, ``Z = hold_z0 + Γ v_k``;
    ``start``/``end``: the sample instants ``Z_{k+j} = free_j + Ψ_j ṽ``, ``j = 1 … n``, with
    the input of hold ``j`` (start, ``j ≤ n−1``) or of hold ``j−1`` (end, ``j ≥ 2``);
    ``ahead``: the interior collocation points of the next hold ``k+1``, at states affine
    in ``ṽ`` (:meth:`ChemoriController._ahead_states`), with its input.

    The hold's and the next hold's rows are also kept as affine forms of the unknowns
    (``hold_c + hold_G v_k``, ``ahead_c + ahead_G ṽ``): what :meth:`values_all` and
    :meth:`forms` evaluate.
    """

    hold: RowBlock
    hold_z0: np.ndarray  # (C, 10)
    hold_gamma: np.ndarray  # (C, 10, 4)
    hold_mask: np.ndarray  # (C, R)
    later: RowBlock  # (n, R), state j = 1 … n at index j − 1
    start_mask: np.ndarray  # (n, R): rows of the start set (index j − 1 ↔ state j)
    end_mask: np.ndarray  # (n, R)
    free3: np.ndarray  # (n, 10)
    S_v3: np.ndarray  # (n, 10, 4s): ∂Z_{k+j}/∂x
    S_v: np.ndarray  # (10n, 4s): the same, 2-D
    of_hold: np.ndarray  # (n,) the segment of each hold k … N−1
    hold_times: np.ndarray  # (C,) step time of the hold's points [s]
    later_times: np.ndarray  # (n,) step time of Z_{k+1} … Z_N [s]
    ahead: RowBlock  # (A, R) interior points of hold k + 1 (A = 0 in the last hold)
    ahead_mask: np.ndarray  # (A, R)
    ahead_times: np.ndarray  # (A,) [s]
    hold_c: np.ndarray  # (C, R)
    hold_G: np.ndarray  # (C, R, 4)
    ahead_c: np.ndarray  # (A, R)
    ahead_G: np.ndarray  # (A, R, 4s)
    # the four sets stacked (C + 2n + A, R), in the order of values(): bounds and masks
    lo_all: np.ndarray
    hi_all: np.ndarray
    mask_all: np.ndarray
    # scratch of values_all: each later instant's state and its two inputs, (n, 14, 2)
    later_zv: np.ndarray
    single: bool  # every hold its own segment: of_hold is the identity

    def values_all(self, x: np.ndarray) -> np.ndarray:
        """Row values of the four sets at ``x``, stacked (C + 2n + A, R) as :meth:`values`."""
        V = x.reshape(-1, _NU)  # the input of every hold
        if not self.single:
            V = V[self.of_hold]
        C, n, A = self.hold_c.shape[0], V.shape[0], self.ahead_c.shape[0]
        out = np.empty((C + 2 * n + A, N_ROWS))
        out[:C] = self.hold_c + self.hold_G @ V[0]
        # row i is state Z_{k+i+1}: the start of hold i + 1 (input V[i + 1]; the last
        # instant starts none) and the end of hold i (input V[i]), as in forms
        zv = self.later_zv  # zv[-1, _NX:, 0] stays 0
        zv[:, :_NX] = (self.free3 + (self.S_v @ x).reshape(n, _NX))[:, :, None]
        zv[:-1, _NX:, 0] = V[1:]
        zv[:, _NX:, 1] = V
        lt = self.later
        np.add(lt.a, (lt.G @ zv).transpose(2, 0, 1),
               out=out[C : C + 2 * n].reshape(2, n, N_ROWS))
        if A:
            out[C + 2 * n :] = self.ahead_c + self.ahead_G @ x
        return out

    def split(self, stacked: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The four sets' parts (views) of a stacked (C + 2n + A, R) array."""
        C, n = self.hold.a.shape[0], self.later.a.shape[0]
        return (stacked[:C], stacked[C : C + n], stacked[C + n : C + 2 * n],
                stacked[C + 2 * n :])

    def values(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Row values of the four sets at ``x``: (C, R), (n, R) start, (n, R) end, (A, R).

        Rows outside a set's mask hold meaningless values (ignored by the masks).
        """
        return self.split(self.values_all(x))

    def masks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self.hold_mask, self.start_mask, self.end_mask, self.ahead_mask

    def linear_forms(
        self, chosen: tuple[np.ndarray, ...], m: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The chosen rows as ``value = const + G x``, with their layout index and time.

        ``chosen``: a mask of each of the four sets. Returns ``G`` (q, m), ``const``,
        ``lo``, ``hi`` (q,), the row's index in :data:`~rabbit_pin.rows.ROW_NAMES` (q,) and
        its time in the step [s] (q,).
        """
        stacked = np.concatenate(chosen)
        G, const, lo, hi = self.forms(stacked, m)
        p, r = np.nonzero(stacked)
        times = np.concatenate((self.hold_times, self.later_times, self.later_times,
                                self.ahead_times))
        return G, const, lo, hi, r, times[p]

    def forms(
        self, chosen: np.ndarray, m: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``G`` (q, m), ``const``, ``lo``, ``hi`` (q,) of the rows ``chosen`` (stacked mask).

        The rows in the order of the stacked sets (:meth:`values_all`), each point's rows in
        layout order.
        """
        p, r = np.nonzero(chosen)
        q = p.size
        G = np.zeros((q, m))
        const = np.empty(q)
        if not q:
            return G, const, const, const
        lt = self.later
        C, n = self.hold_c.shape[0], lt.a.shape[0]
        pl = p.tolist()
        cut = [bisect_left(pl, C), bisect_left(pl, C + n), bisect_left(pl, C + 2 * n)]
        if cut[0]:  # the applied hold: affine in v_k
            pp, rr = p[: cut[0]], r[: cut[0]]
            G[: cut[0], :_NU] = self.hold_G[pp, rr]
            const[: cut[0]] = self.hold_c[pp, rr]
        if cut[2] > cut[0]:  # the later instants, as the start or the end of a hold
            sl = slice(cut[0], cut[2])
            j, rr = p[sl] - C, r[sl]
            end = j >= n
            j -= n * end  # j: index of state j + 1, the start of hold j + 1, the end of hold j
            g = lt.G[j, rr]
            Gz = g[:, :_NX]
            part = G[sl]
            part[:] = np.matmul(Gz[:, None, :], self.S_v3[j])[:, 0]
            seg = j + 1 - end  # the hold whose input the row takes
            if not self.single:
                seg = self.of_hold[seg]
            part.reshape(j.size, -1, _NU)[np.arange(j.size), seg] += g[:, _NX:]
            const[sl] = lt.a[j, rr] + np.matmul(Gz[:, None, :], self.free3[j][:, :, None])[:, 0, 0]
        if cut[2] < q:  # the next hold's interior points: affine in x
            pp, rr = p[cut[2] :] - (C + 2 * n), r[cut[2] :]
            G[cut[2] :] = self.ahead_G[pp, rr]
            const[cut[2] :] = self.ahead_c[pp, rr]
        return G, const, self.lo_all[p, r], self.hi_all[p, r]

    def matrix(self, chosen: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``G``, ``h_l``, ``h_u`` of the rows ``chosen`` (stacked mask)."""
        G, const, lo, hi = self.forms(chosen, m)
        return G, lo - const, hi - const


class ChemoriController:
    """The discrete-time controller of Chemori's paper, for any planar biped.

    Parameters
    ----------
    biped
        The robot.
    gait
        Gait parameters (the paper's section V by default).

    Attributes
    ----------
    linear_model
        ``a``, ``L0``, ``L2`` of eq. (20) derived from the model.
    final_state
        ``Zf`` of eq. (51).
    sample_time
        ``τ`` [s] (the simulator's sampling period for :meth:`update`).
    workspace
        The PIQP solvers of the QP (54), one per size.
    exact_start_rounds
        Rounds of the exact active-set start before PIQP (:data:`EXACT_START_ROUNDS`,
        read when the controller is built; 0: PIQP solves every QP with rows). A walk
        through :func:`rabbit_pin.app.walk` builds its controller: set the module's
        :data:`EXACT_START_ROUNDS` before it.
    events
        Softened or fallback solves, coasts and torque clips.
    stats
        Counters of the solves.
    """

    def __init__(self, biped: Biped, gait: GaitParameters | None = None) -> None:
        self.biped = require_biped(biped)
        self.gait = require_gait(gait) if gait is not None else GaitParameters()
        g = self.gait
        need = HorizonCost.estimated_bytes(g)
        if need > MEMORY_BUDGET:
            raise ParameterError(
                "step_time/sample_time", g.samples_per_step,
                f"the controller's matrices would take {need / 2**30:.2f} GiB, more than its "
                f"budget of {MEMORY_BUDGET / 2**30:.2f} GiB; use fewer samples per step",
            )
        self.dyn = BipedDynamics(biped)
        self.chains = (PinnedChain(biped, 0), PinnedChain(biped, 1))
        self.linear_model: TorsoLinearModel = linearize_torso(self.dyn)
        self.final_state: FinalState = solve_final_state(self.dyn, g, self.linear_model)
        self.sample_time = g.sample_time
        self.N = g.samples_per_step
        self.prediction = Prediction.build(self.linear_model, g)
        # q̈1 of (20) without c0, as a row on (Z, v) side by side: a·q1 − L0·Xc + L2·v
        lm = self.linear_model
        self._torso_row = np.zeros(_NX + _NU)
        self._torso_row[0] = lm.a
        self._torso_row[1:NZ1] = -lm.L0
        self._torso_row[_NX:] = lm.L2
        self.transitions = self.prediction.transitions
        # where the swing foot stops needing clearance: half a step ahead [m] (_points)
        self._half_step = 0.5 * self.gait.step_length
        self._Phi_rows = self.transitions.Phi.reshape(-1, _NX)  # Φ_0, Φ_1, … stacked (a view)
        self.fractions = self.prediction.fractions
        # where the next hold's points are among those one sample linearises (after the H
        # applied-hold points redone, add H): its interior ones come first, its ends (the
        # instants k+1 and k+2) follow them (:meth:`_hold_known`)
        A = self.fractions.size - 2
        self._next_hold_order = np.concatenate(([A], np.arange(A), [A + 1]))
        # the trapezoidal rule on the hold's points (fractions of the hold, 0 … 1)
        w = np.zeros(self.fractions.size)
        dw = 0.5 * np.diff(self.fractions)
        w[:-1] += dw
        w[1:] += dw
        self._hold_mean = w
        #: the clearance profile at the sample instants 0 … N
        self._instant_profile = self._clearance_profile(np.arange(self.N + 1) * g.sample_time)
        self.cost = HorizonCost.build(self.prediction, g)
        weight = biped.total_mass * biped.gravity
        self.limits = {s: xc_limits(biped, s) for s in (0, 1)}
        self._labels = {s: labeling(biped, s) for s in (0, 1)}
        self.rows = {s: ConstraintRows(g, self.limits[s], weight) for s in (0, 1)}
        self.workspace = QPWorkspace(eps_abs=1e-7, eps_rel=1e-7, max_iter=200)
        #: :data:`EXACT_START_ROUNDS` for this controller (0: PIQP solves every QP with rows)
        self.exact_start_rounds = EXACT_START_ROUNDS
        # softened QPs are large (a slack per row) and rare: keep few of their solvers
        self.soft_workspace = QPWorkspace(eps_abs=1e-9, eps_rel=1e-10, max_iter=400,
                                          max_solvers=4)
        self.events: list[ControllerEvent] = []
        self.stats = ControllerStats()
        self._step = 0
        self._sample = 0
        self._clipped = False
        self._plan: _StepPlan | None = None
        self._layouts: dict[tuple[int, int], _Layout] = {}
        self._bounds: dict[tuple[int, int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._scratch: dict[int, np.ndarray] = {}

    # --- helpers ---------------------------------------------------------------------------
    def _clearance_profile(self, t: np.ndarray) -> np.ndarray:
        """The swing-foot clearance ``c·sin²(πt/t_f)`` [m] at step times ``t``, inside the step.

        ``-inf`` at the step's ends and when the gait asks for none. :meth:`_points`
        applies it where the swing foot is less than half a step ahead.
        """
        g = self.gait
        tf = g.step_time
        c = g.swing_clearance * np.sin(np.pi * t / tf) ** 2
        inside = (t > 1e-9) & (t < tf - 1e-9) & (g.swing_clearance > 0.0)
        return np.where(inside, c, -np.inf)

    def _points(self, chain: PinnedChain, zv: np.ndarray, profile: np.ndarray) -> PointData:
        """Linearise at states and inputs ``zv`` (P, 14) (:func:`_stack`).

        ``profile``: :meth:`_clearance_profile` at the points' step times. The required
        swing-foot height is that profile while the swing foot is less than half a step
        ahead of the stance foot: a ground contact there is a scuff (the simulator's
        touchdown rule); farther ahead the foot is landing (``-inf``: no clearance row).
        """
        y, y_zv, foot, hz = chain.linearize_points(zv)
        need = np.where(foot[:, 0] < self._half_step, profile, -np.inf)
        return PointData(zv=zv, y=y, y_zv=y_zv, height=foot[:, 1], height_z1=hz,
                         clearance=need)

    def _z(self, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """``Z`` (eq. 41) of a Pinocchio state, as :func:`~rabbit_pin.conventions.z_from_state`.

        With the labeling of ``stance`` built once (the update's and torque law's hot path).
        """
        lab = self._labels[stance]
        return np.concatenate([lab.sign * q[lab.q_index], lab.sign * v[lab.v_index]])

    def _torso_residual(self, zv: np.ndarray, qdd1: np.ndarray) -> np.ndarray:
        """``q̈1`` of the nonlinear model minus that of (20), at states and inputs ``zv`` (P, 14)."""
        return qdd1 - (zv @ self._torso_row + self.linear_model.c0)

    @staticmethod
    def _to_refresh(plan: _StepPlan, k: int, zv: np.ndarray) -> np.ndarray:
        """The sample instants ``k+1 …`` to re-linearise: the next two, and the stale ones.

        ``zv`` (n, 14) holds the plan's states and inputs there (:func:`_stack`); an
        instant is stale when one of them is farther from its linearisation point than
        :data:`REFRESH_TOLERANCE` (positions, velocities, inputs). Increasing.
        """
        sl = slice(k + 1, k + 1 + zv.shape[0])
        # each difference against its own tolerance, in one comparison
        far = np.logical_or.reduce(np.abs(zv - plan.instants.zv[sl]) > _REFRESH_ZV, axis=1)
        far[:2] = True
        return k + 1 + far.nonzero()[0]

    @staticmethod
    def _ahead_states(lay: _Layout, k: int, z_next: np.ndarray, v_next: np.ndarray,
                      plan: _StepPlan) -> np.ndarray:
        """The states at the interior collocation points of hold ``k+1`` along the plan (A, 10).

        ``z_next = Z_{k+1}`` and ``v_next = v_{k+1}`` of the plan. The next hold is
        constrained inside as the applied one is, so that the plan does not leave to the
        next sample a dip below a bound between two instants (a clearance or a friction
        row), which only a jump of the next input could undo. None in the last hold
        (``lay.ahead_S`` is then empty).
        """
        return (lay.ahead_phi @ z_next + lay.ahead_gamma @ v_next + lay.ahead_drift
                + lay.ahead_residual * plan.residual[k + 1])

    def _refresh(
        self, plan: _StepPlan, index: np.ndarray, z: np.ndarray, v: np.ndarray
    ) -> None:
        """Re-linearise the sample instants ``index`` at states ``z`` and inputs ``v``."""
        if not index.size:
            return
        pts = self._points(self.chains[plan.stance], _stack(z, v), self._instant_profile[index])
        self._store(plan, index, self.rows[plan.stance].block(pts), pts)

    def _store(self, plan: _StepPlan, index: np.ndarray, block: RowBlock, pts: PointData,
               first: int = 0) -> None:
        """Keep the rows of the instants ``index`` (increasing) and their torso residuals.

        The instants are the points ``first, first + 1, …`` of ``block`` and ``pts``.
        """
        plan.instants.store(index, block, first)
        if self.gait.correct_prediction:
            # the instants that start a hold: all but N (``index`` is increasing)
            holds = index.size - int(index[-1] >= self.N) if index.size else 0
            inner = slice(first, first + holds)
            plan.residual[index[:holds]] = self._torso_residual(pts.zv[inner], pts.y[inner, QDD1])

    # --- Controller protocol -------------------------------------------------------------------
    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Plan the step: the reference (21) from the post-impact state to ``Zf``.

        The rows are first linearised along the trajectory of the QP (54) without its rows.
        """
        self._step = step
        z = self._z(q, v, stance)
        g, N = self.gait, self.N
        ref = StepReference.between(z, self.final_state.z, g.step_time, g.swing_knee_bump)
        ts = np.arange(N + 1) * g.sample_time
        v_ref = np.diff(ref.velocity(ts), axis=0) / g.sample_time
        xc_ref = ref.position(ts)
        target = np.zeros((N, _NX))
        target[:, 1:NZ1] = xc_ref[1:]
        target[-1] = self.final_state.z
        plan = _StepPlan(stance=stance, reference=ref, xc_ref=xc_ref, v_ref=v_ref, target=target,
                         instants=_Instants.empty(N), residual=np.zeros(N))
        if step == 0:
            plan.v_before = np.zeros(_NU)  # the walk starts from a robot held still
        index = 0 if plan.v_before is not None else N
        free = self.transitions.free(0, z).reshape(-1)
        x = self.cost.solve(index, -self._linear_cost(0, index, free, plan))
        z_pred = (free + self.cost.sensitivity[index] @ x).reshape(N, _NX)
        V = self.cost.segments[index].expand(x)
        self._refresh(plan, np.arange(1, N + 1), z_pred, np.vstack([V[1:], V[-1:]]))
        plan.V = V  # the first plan: the input of every hold
        # a swing foot resting on the ground must not be pushed into it in the first hold
        height, rate, lift = self.chains[stance].swing_foot_lift(z, x[:_NU])
        if height < LIFT_HEIGHT and rate < LIFT_RATE:
            plan.lift = lift
        self._plan = plan

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """Solve the QP (54) at sample ``k`` and return ``v_k`` (held until the next sample)."""
        if self._plan is None or self._plan.stance != stance:
            self.start_step(self._step, t, q, v, stance)
        plan = self._plan
        assert plan is not None
        self._clipped = False
        self._sample = k
        self.stats.updates += 1
        if k >= self.N:
            self.stats.coasts += 1
            self.events.append(ControllerEvent(self._step, k, "coast", f"t={t:.4f} s"))
            plan.v_before = np.zeros(_NU)
            return np.zeros(_NU)
        z = self._z(q, v, stance)
        can_replan = not plan.replanned
        x = self._solve_sample(k, z, plan, soften=not can_replan)
        if x is None and can_replan:
            # the rows, linearised along the plan, admit no input: find inputs that meet
            # them on the nonlinear model (SLP), re-linearise along those and solve again
            plan.replanned = True
            self._replan(k, z, plan)
            x = self._solve_sample(k, z, plan)
        if x is None:
            self.stats.fallbacks += 1
            self.events.append(ControllerEvent(self._step, k, "fallback", "softened QP failed"))
            plan.V = None
            v_k = plan.v_ref[k].copy()
        else:
            plan.V = self.cost.segments[self._cost_index(k, plan)].expand(x)
            v_k = x[:_NU].copy()
        plan.v_before = v_k
        return v_k

    def torque(
        self, t: float, q: np.ndarray, v: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """Input–output linearisation: ``u`` with ``Ẍc = command`` exactly, within the limits."""
        z = self._z(q, v, stance)
        return self.torque_z(t, z, stance, command)

    def torque_z(
        self, t: float, z: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """:meth:`torque` at the controller state ``Z`` (eq. 41) of the stance leg ``stance``."""
        u = self.chains[stance].torques(z, command)
        lim = self.limits[stance].effort
        if np.count_nonzero(np.abs(u) > lim):
            if not self._clipped:  # one record per sample, however often the law is called
                self._clipped = True
                self.stats.saturations += 1
                self.events.append(
                    ControllerEvent(
                        self._step, self._sample, "saturated", f"t={t:.4f} s, u={u.round(1)}"
                    )
                )
            u = np.clip(u, -lim, lim)
        return u

    # --- one sample -----------------------------------------------------------------------------
    def _planned_inputs(self, k: int, plan: _StepPlan) -> np.ndarray:
        """The plan's input of every hold ``k … N−1``, (N − k, 4).

        The last solve's, shifted by one sample; the step's first plan at its first
        sample; the reference's after a fallback.
        """
        n = self.N - k
        if plan.V is not None and plan.V.shape[0] == n + 1:
            return plan.V[1:]
        if plan.V is not None and plan.V.shape[0] == n:  # the first plan of the step
            return plan.V
        return plan.v_ref[k:]

    def _cost_index(self, k: int, plan: _StepPlan) -> int:
        """The :class:`~rabbit_pin.horizon.HorizonCost` index of sample ``k``."""
        return k if (k > 0 or plan.v_before is not None) else self.N

    def _linear_cost(self, k: int, index: int, free: np.ndarray, plan: _StepPlan) -> np.ndarray:
        return self.cost.linear_term(
            index, free, plan.target[k:].reshape(-1), plan.v_ref[k:].reshape(-1), plan.v_before
        )

    def _solve_sample(
        self, k: int, z: np.ndarray, plan: _StepPlan, soften: bool = True
    ) -> np.ndarray | None:
        """The QP (54) at sample ``k``; ``soften=False``: ``None`` if the hard QP is infeasible."""
        N, n = self.N, self.N - k
        pr = self.prediction
        index = self._cost_index(k, plan)
        seg = self.cost.segments[index]
        x_guess = seg.gather(self._planned_inputs(k, plan))
        V = seg.expand(x_guess)
        base = self.transitions.free_flat(n, z)
        z_pred = (base + pr.residual.forced_flat(n, plan.residual[k:])
                  + self.cost.sensitivity[index] @ x_guess).reshape(n, _NX)
        lay = self._layout(k, index)
        # the plan's state at each later instant, with the input held from it on
        later = _stack(z_pred, V[lay.held])
        # the later instants to refresh: the next two, and every one whose
        # linearisation point the plan has left (all near the end)
        if n <= FULL_REFRESH:
            fresh = np.arange(k + 1, N + 1)
        else:
            fresh = self._to_refresh(plan, k, later)
        v_lin = V[0].copy()
        C, A = self.fractions.size, lay.ahead_S.shape[0]
        hold_zv = np.empty((C, _NX + _NU))
        hold_zv[:, :_NX] = pr.hold_states(z, v_lin, plan.residual[k])
        hold_zv[:, _NX:] = v_lin
        # the applied hold's points linearised before (as instants and as the next hold's
        # interior points), and those the measurement or the plan has moved from theirs
        known = self._hold_known(plan, k)
        redo = (np.logical_or.reduce(np.abs(hold_zv - known.zv) > _REFRESH_ZV, axis=1).nonzero()[0]
                if known is not None else np.arange(C))
        # one linearisation for those of the applied hold's points, the next hold's interior
        # points (_ahead_states) and the refreshed instants, in that order
        H = redo.size
        HA = H + A
        zvs = np.empty((HA + fresh.size, _NX + _NU))
        if H:
            zvs[:H] = hold_zv[redo]
            profile = np.concatenate((lay.hold_profile[redo], lay.ahead_profile,
                                      self._instant_profile[fresh]))
        else:  # the common case: every point of the applied hold kept
            profile = np.concatenate((lay.ahead_profile, self._instant_profile[fresh]))
        if A:
            zvs[H:HA, :_NX] = self._ahead_states(lay, k, z_pred[0], V[1], plan)
            zvs[H:HA, _NX:] = V[1]
        zvs[HA:] = later[fresh - k - 1]
        pts = self._points(self.chains[plan.stance], zvs, profile)
        block = self.rows[plan.stance].block(pts)
        self._store(plan, fresh, block, pts, HA)
        new = _HoldPoints.of(block)
        hold = new.take(slice(0, H)) if known is None else _replaced(known, redo, new, H)
        # the next hold's points: its interior ones, and the instants k+1 and k+2 (the first
        # two refreshed, stored above)
        plan.ahead = (k + 1, new.gather(self._next_hold_order + H)) if A else None
        ahead = block.part(slice(H, HA))
        self.stats.hold_points += H
        best: tuple[float, np.ndarray] | None = None
        radius: np.ndarray | None = None
        for attempt in range(MAX_PASSES):
            self.stats.passes += 1
            if attempt:  # re-linearise the applied hold at the input found
                hold_zv = _stack(pr.hold_states(z, v_lin, plan.residual[k]), v_lin)
                hold_pts = self._points(self.chains[plan.stance], hold_zv, lay.hold_profile)
                hold = _HoldPoints.of(self.rows[plan.stance].block(hold_pts))
                self.stats.hold_points += C
            rows = self._rows(k, index, z, base, v_lin, hold_zv, hold, plan, ahead)
            c = self._linear_cost(k, index, rows.free3.reshape(-1), plan)
            trust = None if radius is None else (v_lin - radius, v_lin + radius)
            solved = self._solve_rows(k, index, c, rows, x_guess, plan, trust, soften)
            if solved is None:
                return None if best is None else best[1]
            x, values = solved
            miss = self._hold_miss(rows, x, values[0], plan)
            if best is None or miss < best[0]:
                best = (miss, x)
            if miss <= NONLINEAR_TOLERANCE:
                break
            # the next pass stays within half the step just taken (a trust region), so the
            # re-linearisation converges instead of alternating between two inputs
            radius = np.maximum(0.5 * np.abs(x[:_NU] - v_lin), TRUST_FLOOR)
            v_lin = x[:_NU].copy()
            x_guess = x
        assert best is not None
        return best[1]

    def _lift_row(self, plan: _StepPlan, m: int) -> tuple[np.ndarray, float]:
        """``z̈_sw(v_0)/g ≥ bound`` for a swing foot resting on the ground, as (row, bound)."""
        assert plan.lift is not None
        row = np.zeros((1, m))
        row[0, :_NU] = plan.lift[1:] / self.biped.gravity
        return row, -float(plan.lift[0]) / self.biped.gravity

    def _rows_along(self, k: int, z: np.ndarray, x: np.ndarray, plan: _StepPlan,
                    ahead: bool = True) -> _Rows:
        """The rows of sample ``k`` with every instant re-linearised along the plan ``x``.

        ``x`` holds the segment inputs of sample ``k`` (its :class:`~rabbit_pin.horizon.
        Segments`); the plan's instants and torso residuals are left along ``x``.
        ``ahead=False``: without the next hold's interior points (an empty ``ahead`` set).
        """
        N, pr = self.N, self.prediction
        n = N - k
        index = self._cost_index(k, plan)
        seg = self.cost.segments[index]
        base = self.transitions.free_flat(n, z)
        z_pred = (base + pr.residual.forced_flat(n, plan.residual[k:])
                  + self.cost.sensitivity[index] @ x)
        V = seg.expand(x)
        self._refresh(plan, np.arange(k + 1, N + 1), z_pred.reshape(n, _NX),
                      np.vstack([V[1:], V[-1:]]))
        plan.ahead = None  # the instants have moved: the next hold's ends are not these
        v0 = V[0]
        z_hold = pr.hold_states(z, v0, plan.residual[k])
        lay = self._layout(k, index)
        hold_pts = self._points(self.chains[plan.stance], _stack(z_hold, v0), lay.hold_profile)
        hold = _HoldPoints.of(self.rows[plan.stance].block(hold_pts))
        A = lay.ahead_S.shape[0] if ahead else 0  # without the next hold: none of its points
        z_ahead = self._ahead_states(lay, k, z_pred[:_NX], V[1], plan) if A else np.zeros((0, _NX))
        ahead_pts = self._points(self.chains[plan.stance],
                                 _stack(z_ahead, V[1] if A else np.zeros(_NU)),
                                 lay.ahead_profile[:A])
        return self._rows(k, index, z, base, v0, hold_pts.zv, hold, plan,
                          self.rows[plan.stance].block(ahead_pts))

    def row_linearisation(
        self, k: int, z: np.ndarray, plan: _StepPlan
    ) -> Callable[[np.ndarray], Linearised]:
        """``x ↦`` the rows of sample ``k`` and the ten terminal conditions, exact at ``x``.

        For :mod:`rabbit_pin.slp`: no peak forms; the rows of the applied hold's collocation
        points and of the later sample instants (:meth:`_rows_along`; not the next hold's
        interior points, which would single hold ``k+1`` out among the later holds of an
        open-loop plan: the class :mod:`rabbit_pin.effort` minimises over), the swing-foot
        lift row at a standing start (layout index :data:`LIFT_ROW`), and ``Z_N(x) = Zf``
        with the prediction's torso residuals of the first linearisation, so that the
        conditions are linear in ``x`` (the QP that follows corrects them as every sample
        does).
        """
        terminal: list[np.ndarray] = []

        def linearise(x: np.ndarray) -> Linearised:
            rows = self._rows_along(k, z, x, plan, ahead=False)
            if not terminal:
                terminal.append(self.final_state.z - rows.free3[-1])
            G, const, lo, hi, kind, time = rows.linear_forms(rows.masks(), x.size)
            if k == 0 and plan.lift is not None:
                row, bound = self._lift_row(plan, x.size)
                G = np.vstack([G, row])
                const, lo = np.append(const, 0.0), np.append(lo, bound)
                hi, kind = np.append(hi, np.inf), np.append(kind, LIFT_ROW)
                time = np.append(time, k * self.gait.sample_time)
            A = rows.S_v3[-1]
            empty = np.zeros(0)
            return Linearised(f=empty, J=np.zeros((0, x.size)), f_time=empty,
                              g=const + G @ x, G=G, lo=lo, hi=hi, kind=kind, time=time,
                              A=A, b=terminal[0], x=x)

        return linearise

    def _replan(self, k: int, z: np.ndarray, plan: _StepPlan) -> None:
        """Inputs from sample ``k`` on that meet every row, by SLP; the plan moves to them."""
        index = self._cost_index(k, plan)
        seg = self.cost.segments[index]
        x0 = seg.gather(self._planned_inputs(k, plan))
        radius = REPLAN_RADIUS * (1.0 + float(np.abs(x0).max(initial=0.0)))
        result = minimise_peak(self.row_linearisation(k, z, plan), x0, radius,
                               max_iterations=REPLAN_LPS, stop_when_feasible=True)
        at = result.at
        self._rows_along(k, z, at.x, plan)  # the instants along the inputs kept
        plan.V = seg.expand(at.x)
        self.stats.replans += 1
        worst = float(at.violation().max(initial=0.0))
        self.events.append(ControllerEvent(
            self._step, k, "replanned",
            f"{result.linear_programs} LPs; rows {'met' if at.feasible() else 'missed'}"
            f" (worst {worst:.2g}, terminal {at.condition_miss():.2g})"))

    def _rows(
        self,
        k: int,
        index: int,
        z: np.ndarray,
        base: np.ndarray,
        v_lin: np.ndarray,
        hold_zv: np.ndarray,
        points: _HoldPoints,
        plan: _StepPlan,
        ahead: RowBlock,
    ) -> _Rows:
        """The row sets at sample ``k``, the applied hold linearised at ``v_lin``.

        ``hold_zv`` (C, 14): the applied hold's states and input; ``points``: its rows,
        linearised there or within :data:`REFRESH_TOLERANCE` of there (the torso residual
        is carried to ``hold_zv`` to first order).
        ``ahead``: the rows at the interior collocation points of hold ``k+1``
        (:meth:`_ahead_states`), linearised along the plan.
        """
        g, N, n = self.gait, self.N, self.N - k
        pr = self.prediction
        hold_z0 = (pr.hold_phi_rows @ z).reshape(-1, _NX) + pr.hold_drift
        hold_gamma = pr.hold_gamma
        if g.correct_prediction:
            # the residual at the hold's points, linear in between and in v_k (its slope
            # y_v[q̈1] − L2 at each point): the applied hold's states to first order in v_k.
            # Its mean over the hold drives the later prediction; the difference at the
            # hold's end is carried on.
            grad = points.qdd1_zv - self._torso_row  # (C, 14)
            r = (self._torso_residual(points.zv, points.qdd1)
                 + np.matmul(grad[:, None, :], (hold_zv - points.zv)[:, :, None])[:, 0, 0])
            slope = grad[:, _NX:]  # (C, 4): y_v[q̈1] − L2
            plan.residual[k] = float(self._hold_mean @ r)  # trapezoidal mean over the hold
            R = pr.hold_profile_rows  # (C·10, C): the profile (C, 10, C), one row per state
            C = hold_z0.shape[0]
            hold_gamma = hold_gamma + (R @ slope).reshape(C, _NX, _NU)
            hold_z0 = hold_z0 + (R @ (r - slope @ v_lin)).reshape(C, _NX)
            delta = pr.hold_profile[-1] @ r - pr.hold_residual[-1] * plan.residual[k]
            carry = (self._Phi_rows[: n * _NX] @ delta).reshape(n, _NX)
        else:
            carry = np.zeros((n, _NX))
        free3 = (base + pr.residual.forced_flat(n, plan.residual[k:])).reshape(n, _NX) + carry
        hold = points.block
        inst = plan.instants
        sl = slice(k + 1, N + 1)
        later = inst.rows.part(sl)
        lay = self._layout(k, index)
        A = ahead.a.shape[0]
        assert A in (0, lay.ahead_S.shape[0]), "the next hold's points are the layout's"
        if A:  # the interior collocation points of hold k + 1
            ahead_z0 = (lay.ahead_phi @ free3[0] + lay.ahead_drift
                        + lay.ahead_residual * plan.residual[k + 1])
            ahead_S, ahead_times = lay.ahead_S, lay.ahead_times
        else:
            ahead_z0 = np.zeros((0, _NX))
            ahead_S, ahead_times = lay.ahead_S[:0], lay.ahead_times[:0]
        # the hold's rows affine in v_k, the next hold's in x
        Gz = hold.Gz
        hold_c = hold.a + (Gz @ hold_z0[:, :, None])[:, :, 0]
        hold_G = Gz @ hold_gamma + hold.Gv
        ahead_c = ahead.a + (ahead.Gz @ ahead_z0[:, :, None])[:, :, 0]
        ahead_G = ahead.G @ ahead_S
        # the rows the layout has, where a bound is finite: every row's bounds are those of
        # ConstraintRows but the clearance's lower one, -inf where none applies
        lo_all = np.concatenate((hold.lo, later.lo, later.lo, ahead.lo))
        P = lo_all.shape[0]
        hi_all, finite = self._bounds_of(k, index, plan.stance)
        mask_all = finite[:P].copy()
        mask_all[:, CLEARANCE] &= np.isfinite(lo_all[:, CLEARANCE])
        C = hold.a.shape[0]
        hold_mask, start_mask = mask_all[:C], mask_all[C : C + n]
        end_mask, ahead_mask = mask_all[C + n : C + 2 * n], mask_all[C + 2 * n :]
        return _Rows(
            hold=hold, hold_z0=hold_z0, hold_gamma=hold_gamma, hold_mask=hold_mask,
            later=later, start_mask=start_mask, end_mask=end_mask,
            free3=free3, S_v3=lay.S_v3, S_v=self.cost.sensitivity[index], of_hold=lay.of_hold,
            hold_times=lay.hold_times, later_times=lay.later_times,
            ahead=ahead, ahead_mask=ahead_mask,
            ahead_times=ahead_times, hold_c=hold_c, hold_G=hold_G, ahead_c=ahead_c,
            ahead_G=ahead_G,
            lo_all=lo_all, hi_all=hi_all[:P],
            mask_all=mask_all, later_zv=self._later_zv(n),
            single=self.cost.segments[index].single,
        )

    def _later_zv(self, n: int) -> np.ndarray:
        """The scratch of :meth:`_Rows.values_all` for ``n`` later instants (n, 14, 2).

        One per ``n``, shared: ``values_all`` writes all of it before it reads it but
        ``[-1, 10:, 0]`` (the last instant starts no hold), which stays 0.
        """
        zv = self._scratch.get(n)
        if zv is None:
            zv = self._scratch[n] = np.zeros((n, _NX + _NU, 2))
        return zv

    def _bounds_of(self, k: int, index: int, stance: int) -> tuple[np.ndarray, np.ndarray]:
        """The upper bounds of every row of sample ``k`` and which rows it has (cached).

        Stacked as :meth:`_Rows.values_all` (the next hold's points included): the upper
        bounds are :class:`~rabbit_pin.rows.ConstraintRows`' at every point; a row is had
        where the layout has it and a bound is finite, the clearance where the layout has
        it (its lower bound, -inf where none applies, is the point's).
        """
        key = (k, index, stance)
        got = self._bounds.get(key)
        if got is None:
            mask = self._layout(k, index).mask_all
            rows = self.rows[stance]
            finite = mask & rows.finite
            finite[:, CLEARANCE] = mask[:, CLEARANCE]
            hi = np.broadcast_to(rows.hi, finite.shape).copy()
            for arr in (hi, finite):
                arr.flags.writeable = False
            got = self._bounds[key] = (hi, finite)
        return got

    def _layout(self, k: int, index: int) -> _Layout:
        """What the rows of sample ``k`` (cost index ``index``) share with every walk."""
        key = (k, index)
        lay = self._layouts.get(key)
        if lay is not None:
            return lay
        g, pr, N, n = self.gait, self.prediction, self.N, self.N - k
        S_v3 = self.cost.sensitivity[index].reshape(n, _NX, -1)
        of_hold = self.cost.segments[index].of_hold
        A = self.fractions.size - 2 if n >= 2 else 0
        inner = slice(1, 1 + A)  # the interior collocation points of a hold
        # ∂(Z, v)/∂x at those points: their states through Z_{k+1} and v_{k+1}, their input
        # v_{k+1} itself
        ahead_S = np.zeros((A, _NX + _NU, S_v3.shape[2]))
        ahead_S[:, :_NX] = pr.hold_phi[inner] @ S_v3[0]
        if A:
            cols = _NU * of_hold[1] + np.arange(_NU)
            ahead_S[:, :_NX, cols] += pr.hold_gamma[inner]
            ahead_S[:, _NX + np.arange(_NU), cols] = 1.0
        hold_mask, start_mask, end_mask = self._masks(n)
        ahead_times = (k + 1 + self.fractions[inner]) * g.sample_time
        lay = _Layout(
            S_v3=S_v3, of_hold=of_hold, hold_mask=hold_mask, start_mask=start_mask,
            end_mask=end_mask,
            mask_all=np.concatenate((hold_mask, start_mask, end_mask,
                                     np.ones((A, N_ROWS), dtype=bool))),
            held=np.minimum(np.arange(1, n + 1), n - 1),
            hold_times=np.minimum((k + self.fractions) * g.sample_time, g.step_time),
            later_times=np.minimum(np.arange(k + 1, N + 1) * g.sample_time, g.step_time),
            ahead_phi=pr.hold_phi[inner], ahead_drift=pr.hold_drift[inner],
            ahead_residual=pr.hold_residual[inner], ahead_gamma=pr.hold_gamma[inner],
            ahead_S=ahead_S,
            ahead_times=ahead_times,
            hold_profile=self._clearance_profile((k + self.fractions) * g.sample_time),
            ahead_profile=self._clearance_profile(ahead_times),
        )
        for value in vars(lay).values():
            value.flags.writeable = False
        self._layouts[key] = lay
        return lay

    def _masks(self, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Which rows each point set has with ``n`` samples left (module docstring)."""
        C = self.fractions.size
        hold_mask = np.ones((C, N_ROWS), dtype=bool)
        hold_mask[0] = _DYNAMIC  # the measured state is fixed
        start_mask = np.ones((n, N_ROWS), dtype=bool)
        start_mask[0, ~_DYNAMIC] = False  # Z_{k+1}: the hold's last point has them
        start_mask[-1] = False  # Z_N starts no hold
        end_mask = np.tile(_DYNAMIC, (n, 1))
        end_mask[0] = False  # Z_{k+1} with v_k: the hold's last point
        end_mask[-1, ~_DYNAMIC] = True  # Z_N has no later hold
        # with holds shorter than the collocation spacing, the later instants are thinned to
        # that spacing (the step's last one kept): rows 5 ms apart add nothing but size
        stride = max(1, int(self.gait.collocation_spacing / self.gait.sample_time + 1e-9))
        if stride > 1:
            instants = self.N - n + 1 + np.arange(n)  # absolute index of Z_{k+j}, j = 1 … n
            thin = (instants % stride != 0) & (instants != self.N)
            thin[0] = False
            start_mask[thin] = False
            end_mask[thin] = False
        return hold_mask, start_mask, end_mask

    def _solve_rows(
        self,
        k: int,
        index: int,
        c: np.ndarray,
        rows: _Rows,
        x_guess: np.ndarray,
        plan: _StepPlan,
        trust: tuple[np.ndarray, np.ndarray] | None = None,
        soften: bool = True,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...]] | None:
        """Solve with the rows that can bind, adding any the solution breaks.

        ``trust``: bounds ``(lo, hi)`` on ``v_k`` (a trust region), or ``None``;
        ``soften``: whether an infeasible QP is softened (else ``None``). Returns the
        solution and the row values there (:meth:`_Rows.values`), or ``None``.
        """
        m = rows.S_v3.shape[2]
        mask, lo, hi = rows.mask_all, rows.lo_all, rows.hi_all
        values = rows.values_all(x_guess)
        chosen = mask & (np.minimum(values - lo, hi - values) < SCREEN_MARGIN)
        x: np.ndarray | None = None
        for _ in range(MAX_ROW_ROUNDS):
            G, h_l, h_u = rows.matrix(chosen, m)
            if k == 0 and plan.lift is not None:
                row, bound = self._lift_row(plan, m)
                G = np.vstack([G, row])
                h_l = np.append(h_l, bound)
                h_u = np.append(h_u, np.inf)
            if trust is not None:
                box = np.zeros((_NU, m))
                box[:, :_NU] = np.eye(_NU)
                G = np.vstack([G, box])
                h_l = np.concatenate([h_l, trust[0]])
                h_u = np.concatenate([h_u, trust[1]])
            problem = QuadraticProgram.unchecked(self.cost.hessian[index], c, G, h_l, h_u)
            x = self._solve_problem(k, problem, index, soften)
            if x is None:
                return None
            values = rows.values_all(x)
            broken = (mask > chosen) & ((values < lo - ROW_TOLERANCE)  # mask and not chosen
                                        | (values > hi + ROW_TOLERANCE))
            if not np.count_nonzero(broken):
                break
            self.stats.row_rounds += 1
            chosen = chosen | broken
        else:
            # every round broke more rows: the answer has left the region where the rows,
            # linearised along the plan, describe the robot; without softening, say so
            # (the caller re-plans), else keep the last answer
            if not soften:
                return None
        self.stats.rows += int(np.count_nonzero(chosen))
        assert x is not None
        return x, rows.split(values)

    def _solve_problem(
        self, k: int, problem: QuadraticProgram, index: int, soften: bool = True
    ) -> np.ndarray | None:
        """Solve (PIQP on the dual, then polished); else the softened problem, or ``None``.

        Softening is recorded; with ``soften=False`` an infeasible QP gives ``None``.
        """
        assert problem.G is not None and problem.h_l is not None and problem.h_u is not None
        def solve_P(rhs: np.ndarray) -> np.ndarray:
            return self.cost.solve(index, rhs)

        rows, sol, exact = problem.G.shape[0], None, None
        # the dual has one unknown per finite bound: the smaller problem (nearly always)
        if 2 * rows <= problem.n or (np.count_nonzero(np.isfinite(problem.h_l))
                                     + np.count_nonzero(np.isfinite(problem.h_u))) <= problem.n:
            sol, exact = solve_through_dual(self.workspace, solve_P, problem.c, problem.G,
                                            problem.h_l, problem.h_u,
                                            start_rounds=self.exact_start_rounds)
        if sol is None or not sol.found:  # the primal, also before calling it infeasible
            sol = self.workspace.solve(problem)
            exact = polish(problem, sol, solve_P) if sol.found else None
        self.stats.solves += 1
        self.stats.unconstrained += int(rows == 0)
        self.stats.exact_starts += int(sol.status == "EXACT_ACTIVE_SET")
        self.stats.iterations += sol.iterations
        self.stats.solve_time += sol.solve_time
        if sol.found:
            if exact is not None:
                self.stats.polished += 1
                return exact
            return np.asarray(sol.x, dtype=float)
        if not soften:
            return None
        self.stats.softened += 1
        self.events.append(ControllerEvent(self._step, k, "softened", sol.status))
        soft = self.soft_workspace.solve(self._softened(problem))
        if not soft.found:
            return None
        return np.asarray(soft.x[: problem.n], dtype=float)

    def _softened(self, hard: QuadraticProgram) -> QuadraticProgram:
        """The QP with every inequality row given a non-negative slack.

        ``G x − s ≤ h_u`` and ``G x + s ≥ h_l`` (one slack per row, ``s ≥ 0``), with an
        exact penalty ``ρ·Σs + ½ ε‖s‖²``: always feasible, and with ``ρ`` above the
        rows' multipliers its solution is the hard problem's whenever that is feasible.
        """
        assert hard.G is not None and hard.h_l is not None and hard.h_u is not None
        n, r = hard.n, hard.G.shape[0]
        P = np.zeros((n + r, n + r))
        P[:n, :n] = hard.P
        P[n:, n:] = _SLACK_QUADRATIC * np.eye(r)
        G = np.vstack([
            np.hstack([hard.G, -np.eye(r)]),  # G x − s ≤ h_u
            np.hstack([hard.G, np.eye(r)]),  # G x + s ≥ h_l
        ])
        h_l = np.concatenate([np.full(r, -np.inf), hard.h_l])
        h_u = np.concatenate([hard.h_u, np.full(r, np.inf)])
        x_l = np.concatenate([np.full(n, -np.inf), np.zeros(r)])
        x_u = np.full(n + r, np.inf)
        return QuadraticProgram(
            P=P,
            c=np.concatenate([hard.c, np.full(r, _SLACK_LINEAR)]),
            G=G,
            h_l=h_l,
            h_u=h_u,
            x_l=x_l,
            x_u=x_u,
        )

    def _hold_known(self, plan: _StepPlan, k: int) -> _HoldPoints | None:
        """The applied hold's points as linearised at sample ``k−1``, or ``None``.

        Its interior points as the next hold's, its ends as the sample instants ``k`` and
        ``k+1`` (the two instants every sample refreshes: those of :attr:`_StepPlan.
        instants` still); copies, as the caller replaces those that have moved.
        ``None`` where sample ``k−1`` left no points of this hold: at a step's first sample,
        after a re-plan at ``k`` and with two points a hold.
        """
        if plan.ahead is None or plan.ahead[0] != k:
            return None
        return plan.ahead[1]

    def _hold_miss(self, rows: _Rows, x: np.ndarray, vh: np.ndarray, plan: _StepPlan) -> float:
        """How far the applied hold's rows miss their bounds on the nonlinear model at ``v_k``.

        ``vh``: the linearised values of the hold's rows at ``x``. Only the dynamics rows
        within :data:`CHECK_MARGIN` of a bound are evaluated (the others have room to
        spare). Scaled units; 0 when every row holds.
        """
        h = rows.hold
        near = rows.hold_mask & _DYNAMIC & (np.minimum(vh - h.lo, h.hi - vh) < CHECK_MARGIN)
        if not np.count_nonzero(near):
            return 0.0
        points = np.logical_or.reduce(near, axis=1).nonzero()[0]
        v_k = x[:_NU]
        z_hold = rows.hold_z0 + rows.hold_gamma @ v_k
        chain = self.chains[plan.stance]
        C = self.rows[plan.stance].C
        lo, hi = h.lo[:, OUTPUT_ROWS], h.hi[:, OUTPUT_ROWS]
        miss = 0.0
        for p in points:
            val = C @ chain.outputs(z_hold[p], v_k)
            miss = max(miss, float(np.max(lo[p] - val)), float(np.max(val - hi[p])))
        return miss

    # --- diagnostics -----------------------------------------------------------------------------
    def predicted_final_state(self, k: int, z: np.ndarray, v_seq: np.ndarray) -> np.ndarray:
        """``Φ_{N−k} Z(k) + Ψ_{N−k} ṽ`` of eq. (54), for diagnostics and tests."""
        Phi, Psi, gamma = self.transitions.final(k)
        return Phi @ z + Psi @ v_seq + gamma

    @staticmethod
    def row_names() -> tuple[str, ...]:
        """Names of the rows at every point (:data:`rabbit_pin.rows.ROW_NAMES`)."""
        return ROW_NAMES


def _replaced(known: _HoldPoints, redo: np.ndarray, new: _HoldPoints, H: int) -> _HoldPoints:
    """``known``, its points ``redo`` replaced by the first ``H`` of ``new``.

    Modifies ``known``'s records in place (a copy: :meth:`_HoldPoints.gather`) and
    returns it.
    """
    if H:
        known.block.record[redo] = new.block.record[:H]
    return known


def _stack(z: np.ndarray, v: np.ndarray) -> np.ndarray:
    """States ``z`` (P, 10) and inputs ``v`` (P, 4), or one input for all, side by side (P, 14)."""
    out = np.empty((z.shape[0], _NX + _NU))
    out[:, :_NX] = z
    out[:, _NX:] = v
    return out


__all__ = ["ChemoriController", "ControllerEvent", "ControllerStats"]
