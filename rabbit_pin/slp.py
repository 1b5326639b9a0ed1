r"""Sequential linear programming with a trust region, on the controller's rows.

Used where the controller's quadratic program cannot answer: to find input sequences that
meet every row when the rows linearised along the current plan admit none
(:meth:`rabbit_pin.controller.ChemoriController.update`), and to find the least peak
torque or friction ratio of a step (:mod:`rabbit_pin.effort`).

At inputs ``x`` a caller linearises exactly (:class:`Linearised`): *peak forms* ``f(x)``,
whose largest ``|f|`` is to be made small, *rows* ``lo ≤ g(x) ≤ hi`` and *conditions*
``A x = b(x)``. The LP

.. math:: \min_{d,\,t,\,s \ge 0}\; t + W \textstyle\sum s \quad\text{s.t.}\quad
          |f + J d| \le t,\quad lo - s \le g + G d \le hi + s,\quad
          A (x + d) = b,\quad \|d\|_\infty \le \Delta

is solved to a vertex by HiGHS (through SciPy); the step is kept when the exact merit
``max|f| + W (Σ violation + ‖A x − b‖₁)`` falls by at least a tenth of what the LP
predicted, and the radius ``Δ`` doubles after a good full step and quarters after a
rejected one. ``W`` (:data:`PENALTY`) is an exact penalty: at a point that meets every
row the slacks vanish and ``t`` is the peak. The search stops when the LP predicts a
decrease below the tolerance within the current radius: at a first-order stationary point
of the merit reached from the starting inputs when that radius is not small, near one
when rejected steps have shrunk it (a local answer, not a global one).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.optimize
import scipy.sparse

#: Exact-penalty weight of a violated row or condition (rows are scaled to order one) [-].
PENALTY = 100.0
#: A row or condition counts as met within this violation, in the rows' scaled units
#: (``m g`` for forces: 1e-4 is 0.03 N for RABBIT; the controller's friction guarantee is
#: ``|λt|/λn ≤ αμ0 + 1e-3``, ten times wider at the smallest normal force) [-].
FEASIBILITY = 1e-4
#: Accept a step when the merit falls by this fraction of the LP's prediction [-].
_ACCEPT = 0.1
#: Converged, by default, when the LP predicts less than this decrease of the merit
#: (relative to ``1 + merit``) [-].
TOLERANCE = 1e-7
#: Give up when the trust radius falls below this [input units].
_SMALLEST_RADIUS = 1e-9


@dataclass(frozen=True)
class Linearised:
    """Everything the LP needs at inputs ``x`` (value and Jacobian of each part).

    Attributes
    ----------
    f, J, f_time
        Peak forms (p,), their Jacobian (p, m) and the time of each (p,) [s].
    g, G, lo, hi, kind, time
        Rows (q,), Jacobian (q, m), bounds (q,), layout index (q,) and time (q,) [s].
    A, b
        Conditions ``A x = b`` (e, m), (e,): linear in ``x``, ``b`` may move with ``x``.
    x
        The inputs this linearisation is at (m,).
    f_kind
        A layout index of each peak form (p,), or ``None`` (the caller's; the LP reads
        none).
    """

    f: np.ndarray
    J: np.ndarray
    f_time: np.ndarray
    g: np.ndarray
    G: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    kind: np.ndarray
    time: np.ndarray
    A: np.ndarray
    b: np.ndarray
    x: np.ndarray
    f_kind: np.ndarray | None = None

    def violation(self) -> np.ndarray:
        """How far each row is outside its bounds (0 inside) (q,)."""
        with np.errstate(invalid="ignore"):
            return np.maximum(0.0, np.maximum(self.lo - self.g, self.g - self.hi))

    def condition_miss(self) -> float:
        """``‖A x − b‖∞``."""
        return float(np.abs(self.A @ self.x - self.b).max(initial=0.0))

    def peak(self) -> tuple[float, float]:
        """``max |f|`` and when it occurs (0 and NaN without peak forms)."""
        if not self.f.size:
            return 0.0, float("nan")
        i = int(np.argmax(np.abs(self.f)))
        return float(abs(self.f[i])), float(self.f_time[i])

    def peak_kind(self) -> int | None:
        """:attr:`f_kind` of the peak form with the largest ``|f|`` (``None`` without)."""
        if not self.f.size or self.f_kind is None:
            return None
        return int(self.f_kind[int(np.argmax(np.abs(self.f)))])

    def merit(self) -> float:
        """``max|f| + W (Σ violation + ‖A x − b‖₁)``."""
        miss = np.abs(self.A @ self.x - self.b).sum()
        return self.peak()[0] + PENALTY * float(self.violation().sum() + miss)

    def feasible(self) -> bool:
        """Whether every row and condition is met within :data:`FEASIBILITY`."""
        worst = float(self.violation().max(initial=0.0))
        return worst <= FEASIBILITY and self.condition_miss() <= FEASIBILITY


@dataclass(frozen=True)
class SLPResult:
    """The last accepted point and how the search went.

    Attributes
    ----------
    at
        The linearisation at the last accepted inputs (``at.x``).
    linear_programs
        LPs solved.
    converged
        Whether the LP predicted no further decrease (rather than running out).
    """

    at: Linearised
    linear_programs: int
    converged: bool


def minimise_peak(
    linearise: Callable[[np.ndarray], Linearised],
    x: np.ndarray,
    radius: float,
    max_iterations: int = 40,
    stop_when_feasible: bool = False,
    tolerance: float = TOLERANCE,
) -> SLPResult:
    """The trust-region SLP of the module docstring, from inputs ``x``.

    Parameters
    ----------
    linearise
        ``x ↦`` :class:`Linearised` at ``x`` (exact values and Jacobians).
    x
        Starting inputs (m,).
    radius
        First trust radius on ``|d|∞`` [input units].
    max_iterations
        LPs allowed.
    stop_when_feasible
        Stop at the first point that meets every row (a feasibility search).
    tolerance
        Stop when the LP predicts a decrease below ``tolerance·(1 + merit)``.

    Returns
    -------
    SLPResult
        The last accepted point.
    """
    cur = linearise(np.asarray(x, dtype=float))
    phi = cur.merit()
    lps = 0
    converged = False
    while lps < max_iterations:
        if stop_when_feasible and cur.feasible():
            converged = True
            break
        step = _lp_step(cur, radius)
        lps += 1
        if step is None:  # the LP itself failed (numerically): keep the last point
            break
        d, predicted = step
        if phi - predicted <= tolerance * (1.0 + abs(phi)):
            converged = True
            break
        new = linearise(cur.x + d)
        phi_new = new.merit()
        ratio = (phi - phi_new) / (phi - predicted)
        if ratio >= _ACCEPT:
            cur, phi = new, phi_new
            if ratio > 0.75 and np.abs(d).max() > 0.99 * radius:
                radius *= 2.0
        else:
            radius *= 0.25
        if radius < _SMALLEST_RADIUS:
            break
    return SLPResult(at=cur, linear_programs=lps, converged=converged)


def _lp_step(cur: Linearised, radius: float, reduce: bool = True,
             ) -> tuple[np.ndarray, float] | None:
    """The LP's step ``d`` and its predicted merit (``None`` if HiGHS fails).

    The LP is first reduced, exactly: over the trust box ``|d|∞ ≤ Δ`` a row moves by at
    most ``|G_i|·Δ·1``, so a bound it cannot reach is dropped (with the row's slack when
    neither bound can be reached), and a peak form whose largest ``|f_j + J_j d|`` over the
    box is below the smallest possible peak, ``max_k (|f_k| − |J_k|·Δ·1)``, never sets
    ``t`` and is dropped. The reduced LP has the same solutions (``reduce=False``: the
    whole LP, for the test that says so).
    """
    m = cur.x.size
    box = np.full(m, radius)
    f, J = cur.f, cur.J
    if f.size and reduce:
        spread = np.abs(J) @ box
        keep = np.abs(f) + spread >= np.max(np.abs(f) - spread)  # keeps the one that sets it
        f, J = f[keep], J[keep]
    p = f.size
    reach = np.abs(cur.G) @ box
    with np.errstate(invalid="ignore"):
        up_ok = np.isfinite(cur.hi) & ((cur.g + reach > cur.hi) | (not reduce))
        down_ok = np.isfinite(cur.lo) & ((cur.g - reach < cur.lo) | (not reduce))
    rows = np.flatnonzero(up_ok | down_ok)  # the rows that keep a slack
    slot = np.zeros(cur.g.size, dtype=int)
    slot[rows] = np.arange(rows.size)
    up, down = np.flatnonzero(up_ok), np.flatnonzero(down_ok)
    q, e = rows.size, cur.b.size
    # variables y = (d (m), t, s (q), r⁺ (e), r⁻ (e)): a slack per row, used by either
    # side, and the conditions A (x + d) − b = r⁺ − r⁻ (exact when they can be met); the
    # slack blocks are sparse, so is the matrix HiGHS gets (assembled dense, then
    # compressed once: its exact zeros are left out)
    nu, nd = up.size, down.size
    dense = np.zeros((2 * p + nu + nd, m + 1 + q + 2 * e))
    dense[:p, :m] = J
    dense[p : 2 * p, :m] = -J
    dense[: 2 * p, m] = -1.0
    dense[2 * p : 2 * p + nu, :m] = cur.G[up]
    dense[2 * p + nu :, :m] = -cur.G[down]
    dense[np.arange(2 * p, 2 * p + nu + nd), m + 1 + np.concatenate((slot[up], slot[down]))] = -1.0
    A_ub = scipy.sparse.csr_matrix(dense)
    b_ub = np.concatenate([-f, f, (cur.hi - cur.g)[up], (cur.g - cur.lo)[down]])
    dense_eq = np.zeros((e, m + 1 + q + 2 * e))
    dense_eq[:, :m] = cur.A
    dense_eq[:, m + 1 + q : m + 1 + q + e] = -np.eye(e)
    dense_eq[:, m + 1 + q + e :] = np.eye(e)
    A_eq = scipy.sparse.csr_matrix(dense_eq)
    b_eq = cur.b - cur.A @ cur.x
    cost = np.concatenate([np.zeros(m), [1.0 if p else 0.0], np.full(q + 2 * e, PENALTY)])
    bounds = [(-radius, radius)] * m + [(0.0, None)] * (1 + q + 2 * e)
    result = scipy.optimize.linprog(cost, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq,
                                    bounds=bounds, method="highs")
    if result.status != 0:
        return None
    # the slacks of the rows dropped are 0 at every point of the box: the merit is the LP's
    return np.asarray(result.x[:m]), float(result.fun)


__all__ = ["FEASIBILITY", "PENALTY", "TOLERANCE", "Linearised", "SLPResult", "minimise_peak"]
