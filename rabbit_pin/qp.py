r"""A thin layer over PIQP's dense solver for the quadratic programs of eqs. (52) and (54).

A :class:`QuadraticProgram` is a checked description of

.. math::

    \min_x \tfrac12 x^T P x + c^T x \quad \text{s.t.} \quad
    A x = b, \quad h_l \le G x \le h_u, \quad x_l \le x \le x_u,

where every constraint block is optional and any bound may be infinite. A
:class:`QPWorkspace` owns one ``piqp.DenseSolver``: it calls ``setup`` the first time
or when the dimensions change, and ``update`` otherwise, so that a controller that
solves a problem of the same size at every sample reuses the solver's allocations.
The solver status is wrapped in :class:`QPSolution` and, on failure, in
:class:`~rabbit_pin.exceptions.NoSolutionFound`, so PIQP's types do not leak out.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import piqp
import scipy.linalg
from scipy.linalg import lapack

from .exceptions import NoSolutionFound, ParameterError, ProblemError

_SYMMETRY_RTOL = 1e-10
#: LAPACK's general solve, without numpy.linalg's per-call overhead (small systems).
_GESV = lapack.dgesv
#: Smallest positive normal float (a floor for diagonals before a square root).
_TINY = float(np.finfo(float).tiny)
_NO_PAIRS = np.zeros(0, dtype=np.intp)

#: What each PIQP status means for the caller.
_STATUS_DETAIL: dict[str, str] = {
    "PIQP_SOLVED": "",
    # not PIQP's: solve_through_dual's exact active-set start met the KKT conditions
    "EXACT_ACTIVE_SET": "",
    "PIQP_MAX_ITER_REACHED": (
        "the iteration limit was reached before convergence: raise max_iter or loosen "
        "eps_abs/eps_rel"
    ),
    "PIQP_PRIMAL_INFEASIBLE": "primal infeasible: the constraints cannot all hold",
    "PIQP_DUAL_INFEASIBLE": (
        "dual infeasible: the objective is unbounded below on the feasible set"
    ),
    "PIQP_NUMERICS": (
        "numerical failure in the solver: check the scaling and conditioning of P and of "
        "the constraints"
    ),
    "PIQP_UNSOLVED": "the solver did not run to completion",
    "PIQP_INVALID_SETTINGS": "the solver settings are invalid",
}


def status_detail(status: str) -> str:
    """Explain a PIQP status name (for example ``"PIQP_PRIMAL_INFEASIBLE"``) in words.

    Parameters
    ----------
    status
        Name of the status.

    Returns
    -------
    str
        What the status means for the caller; empty for ``"PIQP_SOLVED"`` and for
        ``"EXACT_ACTIVE_SET"`` (:func:`solve_through_dual` solved it without PIQP).
    """
    return _STATUS_DETAIL.get(status, f"unknown solver status {status}")


def _array(name: str, value: Any, ndim: int) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ProblemError(f"{name} must be a real array: {exc}") from exc
    if arr.ndim != ndim:
        raise ProblemError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    return arr


def _check_finite(name: str, arr: np.ndarray) -> None:
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite (shape {arr.shape})")


def _check_bounds(lname: str, lower: np.ndarray, uname: str, upper: np.ndarray) -> None:
    if np.any(np.isnan(lower)) or np.any(np.isnan(upper)):
        raise ProblemError(f"{lname} and {uname} must not contain NaN")
    if np.any(lower == np.inf):
        raise ProblemError(f"{lname} must not contain +inf")
    if np.any(upper == -np.inf):
        raise ProblemError(f"{uname} must not contain -inf")
    bad = np.flatnonzero(lower > upper)
    if bad.size:
        i = int(bad[0])
        raise ProblemError(
            f"{lname}[{i}] = {lower[i]!r} > {uname}[{i}] = {upper[i]!r} ({bad.size} such entries)"
        )


@dataclass(frozen=True, eq=False)
class QuadraticProgram:
    r"""Checked description of a convex quadratic program.

    .. math::

        \min_x \tfrac12 x^T P x + c^T x \quad \text{s.t.} \quad
        A x = b, \quad h_l \le G x \le h_u, \quad x_l \le x \le x_u .

    Inputs are copied to float arrays on construction. ``P``, ``c``, ``A``, ``b``
    and ``G`` must be finite; the bounds may hold infinities (``-inf`` in lower
    bounds, ``+inf`` in upper bounds). When ``G`` is given with only one of ``h_l``,
    ``h_u``, the other side is unbounded; likewise for ``x_l``, ``x_u``.

    Attributes
    ----------
    P
        Symmetric positive semi-definite Hessian, shape (n, n).
    c
        Linear cost, shape (n,).
    A, b
        Equality constraints, shapes (p, n) and (p,), or both ``None``.
    G
        Inequality matrix, shape (m, n), or ``None``.
    h_l, h_u
        Inequality bounds, shape (m,) each (filled with ``∓inf`` if omitted).
    x_l, x_u
        Box bounds, shape (n,) each, or both ``None``.

    Raises
    ------
    ProblemError
        On inconsistent shapes, non-finite values, an asymmetric ``P``, or a lower bound
        above its upper bound. The message names the offending field.
    """

    P: np.ndarray
    c: np.ndarray
    A: np.ndarray | None = None
    b: np.ndarray | None = None
    G: np.ndarray | None = None
    h_l: np.ndarray | None = None
    h_u: np.ndarray | None = None
    x_l: np.ndarray | None = None
    x_u: np.ndarray | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        P = _array("P", self.P, 2)
        if P.shape[0] != P.shape[1]:
            raise ProblemError(f"P must be square, got shape {P.shape}")
        n = P.shape[0]
        if n == 0:
            raise ProblemError("P must have at least one row (n >= 1)")
        _check_finite("P", P)
        scale = max(1.0, float(np.max(np.abs(P))))
        if not np.allclose(P, P.T, rtol=0.0, atol=_SYMMETRY_RTOL * scale):
            asym = float(np.max(np.abs(P - P.T)))
            raise ProblemError(
                f"P must be symmetric (PIQP reads only its upper triangle); "
                f"max |P - P^T| = {asym:.3e}"
            )
        c = _array("c", self.c, 1)
        if c.shape != (n,):
            raise ProblemError(f"c must have shape ({n},) to match P {P.shape}, got {c.shape}")
        _check_finite("c", c)
        set_(self, "P", P)
        set_(self, "c", c)

        if (self.A is None) != (self.b is None):
            raise ProblemError("A and b must be given together")
        if self.A is not None:
            A = _array("A", self.A, 2)
            b = _array("b", self.b, 1)
            if A.shape[1] != n:
                raise ProblemError(f"A must have {n} columns to match P {P.shape}, got {A.shape}")
            if b.shape != (A.shape[0],):
                raise ProblemError(
                    f"b must have shape ({A.shape[0]},) to match A {A.shape}, got {b.shape}"
                )
            _check_finite("A", A)
            _check_finite("b", b)
            set_(self, "A", A)
            set_(self, "b", b)

        if self.G is None:
            if self.h_l is not None or self.h_u is not None:
                raise ProblemError("h_l/h_u given without G")
        else:
            G = _array("G", self.G, 2)
            if G.shape[1] != n:
                raise ProblemError(f"G must have {n} columns to match P {P.shape}, got {G.shape}")
            _check_finite("G", G)
            m = G.shape[0]
            if self.h_l is None and self.h_u is None:
                raise ProblemError("G given without h_l or h_u")
            h_l = np.full(m, -np.inf) if self.h_l is None else _array("h_l", self.h_l, 1)
            h_u = np.full(m, np.inf) if self.h_u is None else _array("h_u", self.h_u, 1)
            for name, h in (("h_l", h_l), ("h_u", h_u)):
                if h.shape != (m,):
                    raise ProblemError(
                        f"{name} must have shape ({m},) to match G {G.shape}, got {h.shape}"
                    )
            _check_bounds("h_l", h_l, "h_u", h_u)
            set_(self, "G", G)
            set_(self, "h_l", h_l)
            set_(self, "h_u", h_u)

        if self.x_l is not None or self.x_u is not None:
            x_l = np.full(n, -np.inf) if self.x_l is None else _array("x_l", self.x_l, 1)
            x_u = np.full(n, np.inf) if self.x_u is None else _array("x_u", self.x_u, 1)
            for name, bound in (("x_l", x_l), ("x_u", x_u)):
                if bound.shape != (n,):
                    raise ProblemError(
                        f"{name} must have shape ({n},) to match P {P.shape}, got {bound.shape}"
                    )
            _check_bounds("x_l", x_l, "x_u", x_u)
            set_(self, "x_l", x_l)
            set_(self, "x_u", x_u)

    @classmethod
    def unchecked(
        cls,
        P: np.ndarray,
        c: np.ndarray,
        G: np.ndarray | None = None,
        h_l: np.ndarray | None = None,
        h_u: np.ndarray | None = None,
    ) -> QuadraticProgram:
        """Build without the checks of the constructor, for the controller's hot loop.

        Only for arrays that are consistent by construction (the controller's ``P`` is
        checked once, when it is built); a wrong shape here surfaces in PIQP.
        """
        problem = object.__new__(cls)
        vars(problem).update(P=P, c=c, A=None, b=None, G=G, h_l=h_l, h_u=h_u, x_l=None,
                             x_u=None)
        return problem

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.P.shape[0])

    @property
    def n_eq(self) -> int:
        """Number of equality constraints."""
        return 0 if self.A is None else int(self.A.shape[0])

    @property
    def n_ineq(self) -> int:
        """Number of rows of ``G``."""
        return 0 if self.G is None else int(self.G.shape[0])

    def objective(self, x: np.ndarray) -> float:
        r"""Evaluate :math:`\tfrac12 x^T P x + c^T x`.

        Parameters
        ----------
        x
            Point, shape (n,).

        Returns
        -------
        float
            The cost.
        """
        x = np.asarray(x, dtype=float)
        return float(0.5 * x @ self.P @ x + self.c @ x)


def least_squares(
    R: np.ndarray,
    r: np.ndarray,
    weights: np.ndarray | None = None,
    *,
    regularization: float = 0.0,
    A: np.ndarray | None = None,
    b: np.ndarray | None = None,
    G: np.ndarray | None = None,
    h_l: np.ndarray | None = None,
    h_u: np.ndarray | None = None,
    x_l: np.ndarray | None = None,
    x_u: np.ndarray | None = None,
) -> QuadraticProgram:
    r"""Build the QP of a weighted, optionally regularised, least-squares problem.

    .. math::

        \min_x \tfrac12 \|R x - r\|_W^2 + \tfrac12 \epsilon \|x\|^2
        \;\Longleftrightarrow\;
        P = R^T W R + \epsilon I, \quad c = -R^T W r,

    up to the constant :math:`\tfrac12 r^T W r`, under the given constraints. Eq. (52) is
    of this form with :math:`R = A_{eq}`, and eq. (54) with :math:`R = \Psi_{N-k}`.

    Parameters
    ----------
    R
        Residual matrix, shape (q, n).
    r
        Target, shape (q,).
    weights
        :math:`W`: ``None`` for the identity, a vector of shape (q,) of non-negative
        diagonal weights, or a symmetric positive semi-definite matrix of shape (q, q).
    regularization
        :math:`\epsilon \ge 0`, a Tikhonov weight that makes an under-determined problem
        strictly convex.
        The solver stops on an absolute dual residual of about ``eps_abs``, so along
        directions whose only curvature is :math:`\epsilon` the solution is accurate to
        about ``eps_abs / epsilon``: tighten the tolerances when :math:`\epsilon` is tiny.
    A, b, G, h_l, h_u, x_l, x_u
        Constraints, as in :class:`QuadraticProgram`.

    Returns
    -------
    QuadraticProgram
        The problem.

    Raises
    ------
    ProblemError
        On inconsistent shapes, non-finite values or negative weights.
    ParameterError
        If ``regularization`` is negative or not finite.
    """
    R = _array("R", R, 2)
    r = _array("r", r, 1)
    q, n = R.shape
    if r.shape != (q,):
        raise ProblemError(f"r must have shape ({q},) to match R {R.shape}, got {r.shape}")
    _check_finite("R", R)
    _check_finite("r", r)
    eps = float(regularization)
    if not np.isfinite(eps) or eps < 0.0:
        raise ParameterError("regularization", regularization, "must be finite and >= 0")
    if weights is None:
        WR = R
        Wr = r
    else:
        W = np.asarray(weights, dtype=float)
        _check_finite("weights", W)
        if W.shape == (q,):
            if np.any(W < 0.0):
                raise ProblemError("weights must be non-negative")
            WR = W[:, None] * R
            Wr = W * r
        elif W.shape == (q, q):
            if not np.allclose(W, W.T, rtol=0.0, atol=_SYMMETRY_RTOL * max(1.0, np.abs(W).max())):
                raise ProblemError(f"weights matrix must be symmetric, shape {W.shape}")
            WR = W @ R
            Wr = W @ r
        else:
            raise ProblemError(
                f"weights must have shape ({q},) or ({q}, {q}) to match R {R.shape}, got {W.shape}"
            )
    P = R.T @ WR
    P = 0.5 * (P + P.T) + eps * np.eye(n)
    c = -(R.T @ Wr)
    return QuadraticProgram(P, c, A=A, b=b, G=G, h_l=h_l, h_u=h_u, x_l=x_l, x_u=x_u)


@dataclass(frozen=True, eq=False)
class QPSolution:
    """Result of a QP solve.

    Attributes
    ----------
    x
        Primal solution, shape (n,). Meaningless when ``found`` is false.
    found
        Whether the solver reported ``PIQP_SOLVED``, or :func:`solve_through_dual` solved
        the problem without PIQP (status ``"EXACT_ACTIVE_SET"``).
    status
        Solver status name, for example ``"PIQP_SOLVED"``.
    iterations
        Number of interior-point iterations (0 where PIQP was not called).
    primal_residual, dual_residual
        Final absolute residuals reported by the solver (0 where PIQP was not called:
        the exact answer meets its rows to rounding).
    objective
        :math:`½ x^T P x + c^T x` at ``x``.
    solve_time
        Wall-clock time of PIQP's ``setup``/``update`` and ``solve`` calls [s] (0 where
        PIQP was not called).
    z_lower, z_upper
        Multipliers of the rows of ``G`` at their lower and upper bounds (≥ 0), shape
        (m,); zero for rows that were dropped (both bounds infinite).
    """

    x: np.ndarray
    found: bool
    status: str
    iterations: int
    primal_residual: float
    dual_residual: float
    objective: float
    solve_time: float
    z_lower: np.ndarray | None = None
    z_upper: np.ndarray | None = None

    @property
    def detail(self) -> str:
        """What :attr:`status` means, in words (empty on success)."""
        return status_detail(self.status)


def _status_name(status: Any) -> str:
    name = getattr(status, "name", None)
    return str(name) if name is not None else str(status).split(".")[-1]


#: PIQP's status names, looked up once (:meth:`QPWorkspace.solve_nonnegative`'s hot path).
_STATUS_NAMES: dict[Any, str] = {
    s: _status_name(s) for s in (getattr(piqp, n) for n in dir(piqp) if n.startswith("PIQP_"))
    if isinstance(s, piqp.Status)
}


class QPWorkspace:
    """PIQP dense solvers, each set up once and then updated for problems of its size.

    A problem of a size (variables, equalities, inequality rows) seen before reuses the
    solver of that size: ``update`` instead of ``setup``. The shrinking-horizon QP (54)
    has one size per sample of the step, so a walk sets up each size once and updates it
    at every later step. At most ``max_solvers`` sizes are kept (least recently used
    first out).

    Parameters
    ----------
    eps_abs, eps_rel
        Absolute and relative convergence tolerances (> 0).
    max_iter
        Iteration limit (>= 1).
    verbose
        Whether PIQP prints its iterations.
    settings
        Further PIQP settings by name (for example ``{"rho_init": 1e-6}``).
    max_solvers
        How many sizes to keep set up (>= 1).

    Attributes
    ----------
    setup_count, update_count
        How many times a solver was set up from scratch and updated in place.

    Raises
    ------
    ParameterError
        If a tolerance, the iteration limit or a setting name is invalid.
    """

    def __init__(
        self,
        eps_abs: float = 1e-9,
        eps_rel: float = 1e-9,
        max_iter: int = 250,
        verbose: bool = False,
        settings: Mapping[str, Any] | None = None,
        max_solvers: int = 64,
    ) -> None:
        for name, value in (("eps_abs", eps_abs), ("eps_rel", eps_rel)):
            if not np.isfinite(value) or value <= 0.0:
                raise ParameterError(name, value, "must be finite and > 0")
        for name, value in (("max_iter", max_iter), ("max_solvers", max_solvers)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ParameterError(name, value, "must be an integer >= 1")
        self._settings: dict[str, Any] = {
            "eps_abs": float(eps_abs),
            "eps_rel": float(eps_rel),
            "max_iter": int(max_iter),
            "verbose": bool(verbose),
        }
        probe = piqp.DenseSolver().settings
        for key, value in (settings or {}).items():
            if not hasattr(probe, key):
                raise ParameterError("settings", key, "not a PIQP setting")
            self._settings[key] = value
        self._solvers: dict[tuple[int, int, int], Any] = {}
        self._max_solvers = int(max_solvers)
        self.setup_count = 0
        self.update_count = 0

    def _new_solver(self) -> Any:
        solver = piqp.DenseSolver()
        for key, value in self._settings.items():
            setattr(solver.settings, key, value)
        return solver

    def reset(self) -> None:
        """Forget every solver, so that the next :meth:`solve` sets up afresh."""
        self._solvers.clear()

    def solve(self, problem: QuadraticProgram) -> QPSolution:
        """Solve a problem, reusing the solver of its size when there is one.

        Rows of ``G`` with both bounds infinite are dropped before the solver sees them.

        Parameters
        ----------
        problem
            The problem.

        Returns
        -------
        QPSolution
            The solution and solver report; check :attr:`QPSolution.found`.
        """
        n = problem.n
        P = problem.P
        c = problem.c
        A = np.zeros((0, n)) if problem.A is None else problem.A
        b = np.zeros(0) if problem.b is None else problem.b
        keep: np.ndarray | None = None
        if problem.G is None or problem.h_l is None or problem.h_u is None:
            G = np.zeros((0, n))
            h_l = np.zeros(0)
            h_u = np.zeros(0)
            m_all = 0
        else:
            m_all = problem.G.shape[0]
            finite = np.isfinite(problem.h_l) | np.isfinite(problem.h_u)
            if finite.all():
                G, h_l, h_u = problem.G, problem.h_l, problem.h_u
            else:
                keep = finite
                G, h_l, h_u = problem.G[keep], problem.h_l[keep], problem.h_u[keep]
        x_l = np.full(n, -np.inf) if problem.x_l is None else problem.x_l
        x_u = np.full(n, np.inf) if problem.x_u is None else problem.x_u
        signature = (n, A.shape[0], G.shape[0])

        start = time.perf_counter()
        solver = self._solver_for(
            signature,
            lambda s: s.setup(P, c, A, b, G, h_l, h_u, x_l, x_u),
            lambda s: s.update(P=P, c=c, A=A, b=b, G=G, h_l=h_l, h_u=h_u, x_l=x_l, x_u=x_u),
        )
        status = solver.solve()
        elapsed = time.perf_counter() - start

        result = solver.result
        info = result.info
        name = _status_name(status)
        x = np.array(result.x, dtype=float)
        z_l = np.zeros(m_all)
        z_u = np.zeros(m_all)
        if m_all:
            if keep is None:
                z_l[:], z_u[:] = result.z_l, result.z_u
            else:
                z_l[keep], z_u[keep] = result.z_l, result.z_u
        found = status == piqp.PIQP_SOLVED
        objective = problem.objective(x) if np.all(np.isfinite(x)) else float("nan")
        return QPSolution(
            x=x,
            found=bool(found),
            status=name,
            iterations=int(info.iter),
            primal_residual=float(info.primal_res),
            dual_residual=float(info.dual_res),
            objective=objective,
            solve_time=elapsed,
            z_lower=z_l,
            z_upper=z_u,
        )


    def _solver_for(
        self, signature: tuple[int, int, int], setup: Callable[[Any], None],
        update: Callable[[Any], None],
    ) -> Any:
        """The solver of this size: set up the first time, updated after.

        It is kept as the most recently used; the least recently used one is dropped
        beyond ``max_solvers``.
        """
        solver = self._solvers.pop(signature, None)
        if solver is None:
            solver = self._new_solver()
            setup(solver)
            self.setup_count += 1
            while len(self._solvers) >= self._max_solvers:
                self._solvers.pop(next(iter(self._solvers)))
        else:
            update(solver)
            self.update_count += 1
        self._solvers[signature] = solver
        return solver

    def solve_nonnegative(self, P: np.ndarray, c: np.ndarray) -> QPSolution:
        """``min ½xᵀPx + cᵀx`` subject to ``x ≥ 0``: the hot path of a dual QP.

        Reuses the solver of its size, updating only ``P`` and ``c`` (the bounds are the
        same for every problem of the size). ``P`` symmetric positive semidefinite
        (upper triangle read), not checked.
        """
        n = int(c.size)
        signature = (-1, n, 0)  # distinct from every (n, equalities, rows) of solve()
        start = time.perf_counter()
        empty = np.zeros((0, n))
        solver = self._solver_for(
            signature,
            lambda s: s.setup(P, c, empty, np.zeros(0), empty, np.zeros(0), np.zeros(0),
                              np.zeros(n), np.full(n, np.inf)),
            lambda s: s.update(P=P, c=c),
        )
        status = solver.solve()
        elapsed = time.perf_counter() - start
        result = solver.result
        info = result.info
        x = np.array(result.x, dtype=float)
        return QPSolution(
            x=x, found=status == piqp.PIQP_SOLVED,
            status=_STATUS_NAMES.get(status) or _status_name(status),
            iterations=info.iter, primal_residual=info.primal_res, dual_residual=info.dual_res,
            objective=float(info.primal_obj), solve_time=elapsed,
        )


def polish(
    problem: QuadraticProgram,
    solution: QPSolution,
    solve_P: Callable[[np.ndarray], np.ndarray] | None = None,
    tol: float = 1e-9,
    max_rounds: int = 8,
) -> np.ndarray | None:
    r"""The exact minimiser, found from the interior-point answer by an active-set search.

    An interior-point solver stops a little inside its bounds, and along directions of
    small curvature its answer can be far from the minimiser while its residuals already
    meet the tolerances. Starting from the rows the answer makes active (a bound whose
    multiplier exceeds its slack, at most one of a row's two), this solves the
    equality-constrained problem

    .. math:: \min_x \tfrac12 x^T P x + c^T x \quad\text{s.t.}\quad G_a x = h_a

    exactly through the Schur complement of ``P`` (``x = x_u − P^{-1}G_a^Tμ``,
    ``G_a P^{-1} G_a^T μ = G_a x_u − h_a``, ``x_u = −P^{-1}c``), then adds the rows it
    breaks and drops the rows whose multipliers have the wrong sign, until neither
    happens (the KKT conditions hold to rounding) or ``max_rounds`` is reached; the search
    runs on one multiplier per finite bound (:func:`_exact_multipliers`), and its answer
    is kept only when ``G x`` meets the rows (:func:`_meets_rows`). The answer is a
    piecewise-smooth function of the data, accurate to machine precision.

    Parameters
    ----------
    problem
        A problem without equalities or box bounds (the controller's QP (54)).
    solution
        The solver's answer, with its multipliers.
    solve_P
        ``rhs ↦ P⁻¹ rhs`` if a factorisation is known (the controller's is built once per
        sample index); a Cholesky factorisation of ``P`` otherwise.
    tol
        Feasibility and sign tolerance, relative to the scale of the rows.
    max_rounds
        Changes of the active set allowed.

    Returns
    -------
    numpy.ndarray or None
        The minimiser, or ``None`` when the search does not settle (keep the solver's).
    """
    if problem.A is not None or problem.x_l is not None or problem.x_u is not None:
        return None
    if solve_P is None:
        solve_P = _cholesky_solver(problem.P)
        if solve_P is None:
            return None
    x_u = -solve_P(problem.c)
    G, h_l, h_u = problem.G, problem.h_l, problem.h_u
    if G is None or h_l is None or h_u is None or not len(G):
        return x_u
    assert solution.z_lower is not None and solution.z_upper is not None
    Y = solve_P(G.T)
    b = _Bounds.of(G @ Y, G @ x_u, h_l, h_u)
    nu = b.upper
    w = np.concatenate((solution.z_upper[b.rows[:nu]], solution.z_lower[b.rows[nu:]]))
    slack = b.sign * (b.h - (G @ solution.x)[b.rows])  # the solver's own, at its x
    exact = _exact_multipliers(b, w, slack, tol, max_rounds)
    if exact is None:
        return None
    x = x_u - (Y[:, b.rows] * b.sign) @ exact
    return x if _meets_rows(b, G, x, exact, tol) else None


def _cholesky_solver(P: np.ndarray) -> Callable[[np.ndarray], np.ndarray] | None:
    """``rhs ↦ P⁻¹ rhs`` by Cholesky, or ``None`` if ``P`` is not positive definite."""
    try:
        factor = scipy.linalg.cho_factor(P, lower=True)
    except np.linalg.LinAlgError:
        return None

    def solve_P(rhs: np.ndarray) -> np.ndarray:
        return scipy.linalg.cho_solve(factor, rhs, check_finite=False)

    return solve_P


class _Bounds(NamedTuple):
    r"""The finite bounds of the rows of ``h_l ≤ G x ≤ h_u`` as one-sided rows, uppers first.

    Bound ``i`` of row ``rows[i]`` reads ``sign_i G_{rows_i} x ≤ sign_i h_i``. With
    ``x = x_u − P^{-1} G_b^T w`` (``G_b`` the signed rows, ``w ≥ 0`` one multiplier per
    bound) its slack is ``q + H w``: ``H = G_b P^{-1} G_b^T`` and ``q`` the slacks at
    ``x_u``; ``½ wᵀHw + qᵀw`` over ``w ≥ 0`` is the QP's Lagrange dual.
    """

    rows: np.ndarray
    sign: np.ndarray  # +1 for an upper bound, −1 for a lower one
    upper: int  # the first ``upper`` bounds are upper bounds
    h: np.ndarray  # each bound's value
    h_abs: np.ndarray  # |h|
    H: np.ndarray
    q: np.ndarray
    scale: np.ndarray  # 1 + max(|h_l|, |h_u|) of its row: the tolerances' scale
    # the rows with both bounds finite: their upper bound's index and their lower one's
    pair_u: np.ndarray
    pair_l: np.ndarray

    @classmethod
    def of(cls, Q: np.ndarray, g0: np.ndarray, h_l: np.ndarray, h_u: np.ndarray) -> _Bounds:
        """From ``Q = G P⁻¹ Gᵀ``, the rows' values ``g0 = G x_u`` and the bounds.

        ``Q`` is symmetric up to rounding; ``H`` is made symmetric exactly.
        """
        fin_u, fin_l = np.isfinite(h_u), np.isfinite(h_l)
        up, down = fin_u.nonzero()[0], fin_l.nonzero()[0]
        rows = np.concatenate((up, down))
        sign = np.empty(rows.size)  # np.repeat or np.ones would cost several times as much
        sign[: up.size] = 1.0
        sign[up.size :] = -1.0
        h = np.concatenate((h_u[up], h_l[down]))
        Qb = Q[rows[:, None], rows]
        H = (Qb + Qb.T) * (0.5 * sign[:, None] * sign)
        h_abs = np.abs(h)
        scale = 1.0 + h_abs
        if np.count_nonzero(fin_l[up]):  # rows with both bounds finite
            both = (fin_u & fin_l).nonzero()[0]
            pair_u = np.searchsorted(up, both)  # where each such row is among the uppers
            pair_l = up.size + np.searchsorted(down, both)
            # the row's scale for both of its bounds
            scale[pair_u] = scale[pair_l] = np.maximum(scale[pair_u], scale[pair_l])
        else:
            pair_u = pair_l = _NO_PAIRS
        return cls(rows=rows, sign=sign, upper=up.size, h=h, h_abs=h_abs, H=H,
                   q=sign * (h - g0[rows]), scale=scale, pair_u=pair_u, pair_l=pair_l)


def _exact_multipliers(
    b: _Bounds, w: np.ndarray, slack: np.ndarray, tol: float, max_rounds: int
) -> np.ndarray | None:
    """The dual's exact minimiser near an answer ``w`` with slacks ``slack``, by active sets.

    A bound is taken as active where its multiplier exceeds its slack; of a row's two
    bounds at most one is (the upper, as an equality row's interior-point multipliers can
    both be large: the two would make ``H_aa`` singular). Then: solve ``H_aa w_a = −q_a``
    (the active bounds met exactly), add the bounds the answer breaks (slack below
    ``−tol·scale``; a row's broken bound replaces its other one) and drop those whose
    multiplier is negative (below ``−tol·(1 + max|w_a|)``), until neither happens: the
    KKT conditions hold to rounding. Returns ``w`` (zero off the active set), or ``None``
    when the search does not settle within ``max_rounds`` or LAPACK finds ``H_aa``
    singular (dependent rows active together; a nearly singular one is not detected
    here, so every caller checks the answer against ``G x``: :func:`_meets_rows`).
    """
    H, q = b.H, b.q
    active = w > slack
    pair_u, pair_l = b.pair_u, b.pair_l
    paired = pair_u.size > 0
    if paired:
        active[pair_l] &= ~active[pair_u]
    floor = -tol * b.scale  # a slack below this is a broken bound
    for _ in range(max_rounds):
        idx = active.nonzero()[0]
        if idx.size:
            Ha = H[:, idx]
            _, _, wa, info = _GESV(Ha[idx], -q[idx])
            if info != 0:
                return None
            slack = q + Ha @ wa
            bad = wa < -tol * (1.0 + float(np.maximum.reduce(np.abs(wa))))
            broken = slack < floor
            broken &= ~active
        else:
            wa, bad = q[:0], np.zeros(0, dtype=bool)
            broken = q < floor  # nothing active: every bound is inactive
        if not (np.count_nonzero(bad) or np.count_nonzero(broken)):
            out = np.zeros(q.size)
            out[idx] = wa
            return out
        active[idx[bad]] = False
        active |= broken
        if paired:
            active[pair_l] &= ~broken[pair_u]
            active[pair_u] &= ~broken[pair_l]
    return None


def _meets_rows(b: _Bounds, G: np.ndarray, x: np.ndarray, w: np.ndarray, tol: float) -> bool:
    """Whether ``x`` meets every bound ``b`` of the rows ``G``, and the active ones exactly.

    Each bound's slack is recomputed from ``G x``: the slacks ``q + H w`` that the
    active-set search tracks lose their accuracy when ``w`` is huge (nearly dependent
    rows active together, which LAPACK does not detect), and an infeasible QP can then
    look solved. The tolerance follows the row's size, ``tol·(|h| + ‖G_i‖₁·max(1,
    ‖x‖∞))``, so that a row with small coefficients is held as tightly as a large one.
    Stationarity holds by construction (``x = x_u − P⁻¹G_bᵀw``), and the multipliers'
    signs were checked by the search.
    """
    x_max = float(np.maximum.reduce(np.abs(x), initial=0.0))
    if not math.isfinite(x_max):
        return False
    size = np.add.reduce(np.abs(G), axis=1)[b.rows]
    allow = tol * (b.h_abs + size * max(1.0, x_max))
    slack = b.sign * (b.h - (G @ x)[b.rows])
    # every bound met, and the active ones (w > 0) exactly: -allow ≤ slack ≤ allow there
    top = np.where(w > 0.0, allow, np.inf)
    return bool(np.count_nonzero((slack >= -allow) & (slack <= top)) == slack.size)


def _row_multipliers(b: _Bounds, w: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The multipliers ``w`` of the bounds ``b`` as those of the ``m`` rows' upper and lower."""
    nu = b.upper
    z_u = np.zeros(m)
    z_l = np.zeros(m)
    z_u[b.rows[:nu]] = w[:nu]
    z_l[b.rows[nu:]] = w[nu:]
    return z_u, z_l


#: Rows up to which :func:`solve_through_dual`'s exact start runs on Python floats
#: (:func:`_small_exact_start`): with so few, NumPy's cost per call exceeds the arithmetic.
#: The controller's QPs (54) nearly always have at most this many.
SMALL_START_ROWS = 4


def _solve_small(A: list[list[float]], b: list[float]) -> list[float] | None:
    """``A x = b`` by Gaussian elimination with partial pivoting, as LAPACK's ``gesv``.

    ``None`` on an exactly zero pivot (``gesv``'s ``info > 0``). The rounding is not
    LAPACK's everywhere, so an exactly singular ``A`` (dependent rows active together) can
    be found singular by one and not by the other; the exact start checks every answer
    against ``G x``, so either way an answer given is the minimiser. ``A`` and ``b`` are
    overwritten.
    """
    n = len(b)
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(A[r][c]))
        if A[p][c] == 0.0:
            return None
        if p != c:
            A[c], A[p], b[c], b[p] = A[p], A[c], b[p], b[c]
        inverse = 1.0 / A[c][c]  # getf2 scales the column by the pivot's inverse
        for r in range(c + 1, n):
            f = A[r][c] * inverse
            if f != 0.0:
                row, top = A[r], A[c]
                for j in range(c + 1, n):
                    row[j] -= f * top[j]
                b[r] -= f * b[c]
    x = [0.0] * n
    for c in range(n - 1, -1, -1):
        acc = b[c]
        row = A[c]
        for j in range(c + 1, n):
            acc -= row[j] * x[j]
        x[c] = acc / row[c]
    return x


def _exact_start_solution(x: np.ndarray, z_u: np.ndarray, z_l: np.ndarray) -> QPSolution:
    """The report of an exact start that settled: no PIQP call, KKT to rounding."""
    return QPSolution(x=x, found=True, status="EXACT_ACTIVE_SET", iterations=0,
                      primal_residual=0.0, dual_residual=0.0, objective=float("nan"),
                      solve_time=0.0, z_lower=z_l, z_upper=z_u)


def _small_exact_start(
    G: np.ndarray, Y: np.ndarray, x_u: np.ndarray, GY: np.ndarray, Gx_u: np.ndarray,
    h_l: np.ndarray, h_u: np.ndarray, tol: float, max_rounds: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The exact start of :func:`solve_through_dual` for a few rows, on Python floats.

    The same search as :class:`_Bounds` and :func:`_exact_multipliers` from ``w = 0``,
    then the check of :func:`_meets_rows`, term by term on lists (``Y = P⁻¹Gᵀ``, ``GY =
    G Y``, ``Gx_u = G x_u``): the
    bounds (uppers first, then lowers), ``H``, ``q`` and the scales as there,
    the active set started at the bounds broken at ``x_u``, the same rules to add and
    drop bounds. The two agree to rounding (``test_qp.py``), and on the path they take
    but where ``H_aa`` is exactly singular (:func:`_solve_small`). Returns ``x`` and the
    rows' multipliers at their upper and lower bounds, or ``None`` where it does not
    settle within ``max_rounds``, a pivot is zero or ``G x`` fails the check (the caller
    then solves by PIQP).
    """
    hu, hl = h_u.tolist(), h_l.tolist()
    rows = [r for r, v in enumerate(hu) if math.isfinite(v)]
    nu = len(rows)
    rows += [r for r, v in enumerate(hl) if math.isfinite(v)]
    sign = [1.0] * nu + [-1.0] * (len(rows) - nu)
    h = [hu[r] for r in rows[:nu]] + [hl[r] for r in rows[nu:]]
    nb = len(rows)
    Q = GY.tolist()
    g0 = Gx_u.tolist()
    row_sign = list(zip(rows, sign, strict=True))
    H = [[(Q[ri][rj] + Q[rj][ri]) * (0.5 * si * sj) for rj, sj in row_sign]
         for ri, si in row_sign]
    q = [s * (v - g0[r]) for r, s, v in zip(rows, sign, h, strict=True)]
    scale = [1.0 + abs(v) for v in h]
    partner = [-1] * nb  # the other bound of the same row
    for i in range(nu, nb):
        if rows[i] in rows[:nu]:
            j = rows.index(rows[i])
            partner[i], partner[j] = j, i
            scale[i] = scale[j] = max(scale[i], scale[j])
    floor = [-tol * v for v in scale]
    # w = 0 above a negative slack (a row's two bounds are never both broken at x_u)
    active = [v < 0.0 for v in q]
    w: list[float] | None = None
    for _ in range(max_rounds):
        idx = [i for i in range(nb) if active[i]]
        if idx:
            wa = _solve_small([[H[i][j] for j in idx] for i in idx], [-q[i] for i in idx])
            if wa is None:
                return None
            found = list(zip(idx, wa, strict=True))  # (bound, multiplier)
            slack = [qi + sum(Hi[j] * v for j, v in found) for qi, Hi in zip(q, H, strict=True)]
            limit = -tol * (1.0 + max(abs(v) for v in wa))
            bad = [v < limit for v in wa]
            broken = [s < f and not a for s, f, a in zip(slack, floor, active, strict=True)]
        else:
            found, bad = [], []
            broken = [v < f for v, f in zip(q, floor, strict=True)]
        if not (any(bad) or any(broken)):
            w = [0.0] * nb
            for i, v in found:
                w[i] = v
            break
        for i, drop in zip(idx, bad, strict=True):
            if drop:
                active[i] = False
        for i in range(nb):
            if broken[i]:
                active[i] = True
        for i in range(nb):
            if partner[i] >= 0 and broken[partner[i]]:
                active[i] = False
    if w is None:
        return None
    m = G.shape[0]
    z_u, z_l = [0.0] * m, [0.0] * m
    for i in range(nb):
        (z_u if i < nu else z_l)[rows[i]] = w[i]
    z_u_a, z_l_a = np.array(z_u), np.array(z_l)
    x = x_u - Y @ (z_u_a - z_l_a)
    # the check of _meets_rows, on G x itself
    x_max = float(np.maximum.reduce(np.abs(x), initial=0.0))
    if not math.isfinite(x_max):
        return None
    gx = (G @ x).tolist()
    size = np.add.reduce(np.abs(G), axis=1).tolist()
    reach = max(1.0, x_max)
    for r, s, v, wi in zip(rows, sign, h, w, strict=True):
        allow = tol * (abs(v) + size[r] * reach)
        slack_i = s * (v - gx[r])
        if not slack_i >= -allow or (wi > 0.0 and not slack_i <= allow):  # NaN fails
            return None
    return x, z_u_a, z_l_a


def solve_through_dual(
    workspace: QPWorkspace,
    solve_P: Callable[[np.ndarray], np.ndarray],
    c: np.ndarray,
    G: np.ndarray,
    h_l: np.ndarray,
    h_u: np.ndarray,
    tol: float = 1e-9,
    max_rounds: int = 8,
    start_rounds: int = 0,
) -> tuple[QPSolution, np.ndarray | None]:
    r"""Solve ``min ½xᵀPx + cᵀx s.t. h_l ≤ Gx ≤ h_u`` (``P ≻ 0``) through its dual, by PIQP.

    With ``x = x_u − P^{-1}G^Ty`` (``x_u = −P^{-1}c``, ``y = y_u − y_l`` the multipliers
    of the upper and lower bounds) the Lagrange dual is the QP in the multipliers

    .. math:: \min_{y_u, y_l \ge 0}\; \tfrac12 y^T Q y - y^T G x_u
              + h_u^T y_u - h_l^T y_l, \qquad Q = G P^{-1} G^T,

    with one variable per finite bound: as many as the rows, where the primal has the
    horizon's ``4(N−k)`` unknowns. PIQP solves it (a dual unbounded below is a primal
    infeasible), ``x`` follows, and the exact active-set search of :func:`polish`, done
    on the dual's own variables (:class:`_Bounds`), makes it the minimiser to rounding.
    Strong duality holds (a strictly convex QP with linear rows), so this is the QP's
    solution, not an approximation of it.

    With ``start_rounds > 0`` that active-set search is first run from the unconstrained
    minimiser ``x_u`` (the bounds it breaks as the active set) for at most
    ``start_rounds`` rounds. Where it settles, the KKT conditions hold to rounding and
    ``x`` is the minimiser: PIQP is not called (status ``"EXACT_ACTIVE_SET"``, no
    iterations). Where it does not, PIQP solves the dual as above. Either answer is
    kept only when ``G x`` itself meets every bound, and the active ones exactly
    (:func:`_meets_rows`): an infeasible problem is not answered by the start. With at
    most :data:`SMALL_START_ROWS` rows the start runs on Python floats
    (:func:`_small_exact_start`, the same search and check), and where it does not
    settle PIQP is called without the NumPy start.

    Parameters
    ----------
    workspace
        Where PIQP's solvers are kept (one per size).
    solve_P
        ``rhs ↦ P⁻¹ rhs`` (a factorisation of ``P``).
    c, G, h_l, h_u
        The problem; rows with both bounds infinite are not allowed.
    tol, max_rounds
        As in :func:`polish`.
    start_rounds
        Rounds of the exact start before PIQP; 0: PIQP always.

    Returns
    -------
    solution : QPSolution
        PIQP's report, with ``x`` and the multipliers mapped to the primal problem.
    exact : numpy.ndarray or None
        The polished minimiser, or ``None`` when the active-set search did not settle
        (then ``solution.x``, PIQP's answer, is the best there is) or PIQP failed.
    """
    x_u = -solve_P(c)
    m = G.shape[0]
    if m == 0:
        done = QPSolution(x=x_u, found=True, status="PIQP_SOLVED", iterations=0,
                          primal_residual=0.0, dual_residual=0.0, objective=float("nan"),
                          solve_time=0.0, z_lower=np.zeros(0), z_upper=np.zeros(0))
        return done, x_u
    Y = solve_P(G.T)
    GY, Gx_u = G @ Y, G @ x_u  # the small start's and _Bounds' (when the former fails)
    small = start_rounds > 0 and m <= SMALL_START_ROWS
    if small:
        start = _small_exact_start(G, Y, x_u, GY, Gx_u, h_l, h_u, tol, start_rounds)
        if start is not None:
            x, z_u, z_l = start
            return _exact_start_solution(x, z_u, z_l), x
    b = _Bounds.of(GY, Gx_u, h_l, h_u)
    Yb = Y[:, b.rows] * b.sign  # x = x_u − Yb w
    if start_rounds > 0 and not small:  # (the small start has run the same search)
        w0 = _exact_multipliers(b, np.zeros(b.q.size), b.q, tol, start_rounds)
        if w0 is not None:
            x = x_u - Yb @ w0
            if _meets_rows(b, G, x, w0, tol):
                z_u, z_l = _row_multipliers(b, w0, m)
                return _exact_start_solution(x, z_u, z_l), x
    # Jacobi scaling w = D ŵ (unit diagonal): a row that barely moves x (a tiny Q_ii, e.g.
    # against the terminal weights) needs a huge multiplier, which PIQP's tolerances
    # would not resolve unscaled; ŵ ≥ 0 ⇔ w ≥ 0
    d = 1.0 / np.sqrt(np.maximum(b.H.diagonal(), _TINY))
    dual = workspace.solve_nonnegative(b.H * (d[:, None] * d), b.q * d)
    w = d * dual.x
    z_u, z_l = _row_multipliers(b, w, m)
    x = x_u - Yb @ w
    status = dual.status
    if status == "PIQP_DUAL_INFEASIBLE":  # the dual is unbounded: no x meets the rows
        status = "PIQP_PRIMAL_INFEASIBLE"
    solution = QPSolution(
        x=x, found=dual.found, status=status, iterations=dual.iterations,
        primal_residual=dual.dual_residual, dual_residual=dual.primal_residual,
        objective=float("nan"), solve_time=dual.solve_time, z_lower=z_l, z_upper=z_u,
    )
    if not dual.found:
        return solution, None
    exact = _exact_multipliers(b, w, b.q + b.H @ w, tol, max_rounds)
    if exact is None:
        return solution, None
    x = x_u - Yb @ exact
    return solution, (x if _meets_rows(b, G, x, exact, tol) else None)


def solve_qp(
    problem: QuadraticProgram,
    raise_on_failure: bool = True,
    name: str = "QP",
    workspace: QPWorkspace | None = None,
) -> QPSolution:
    """Solve a quadratic program once.

    Parameters
    ----------
    problem
        The problem.
    raise_on_failure
        Raise :class:`~rabbit_pin.exceptions.NoSolutionFound` when the solver does not
        report success; otherwise return the unsuccessful :class:`QPSolution`.
    name
        Short name of the problem, for the error message (for example ``"(54)"``).
    workspace
        Workspace to reuse; a fresh one with default settings if omitted.

    Returns
    -------
    QPSolution
        The solution.

    Raises
    ------
    NoSolutionFound
        If ``raise_on_failure`` and the problem was not solved; carries the status name
        and what it means.
    """
    ws = QPWorkspace() if workspace is None else workspace
    solution = ws.solve(problem)
    if raise_on_failure and not solution.found:
        raise NoSolutionFound(name, solution.status, solution.detail)
    return solution
