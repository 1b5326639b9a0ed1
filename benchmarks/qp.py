"""The per-sample QP (54) solved four ways, on the instances of a recorded default walk.

The instances are captured by wrapping the controller's ``_solve_problem`` during a walk
(each a :class:`rabbit_pin.qp.QuadraticProgram` with its Hessian index, whose Cholesky
factor the horizon keeps). Only instances with rows are kept (the others are one
Cholesky solve). They are solved

* ``project``: as the controller does (:func:`rabbit_pin.qp.solve_through_dual` with
  :data:`rabbit_pin.controller.EXACT_START_ROUNDS`): the exact active-set search from the
  unconstrained minimiser, and where it does not settle PIQP on the dual through one
  reused :class:`rabbit_pin.qp.QPWorkspace`, then the exact active-set step;
* ``dual``: PIQP on the dual for every instance, then the exact step (the controller
  before the exact start);
* ``primal``: PIQP on the primal (``4(N−k)`` unknowns) through a reused workspace, then
  polished on its active set (:func:`rabbit_pin.qp.polish`), as the controller did
  before;
* ``naive``: a new ``piqp.DenseSolver`` on the primal, set up from scratch for every
  instance, not polished, at the settings that make PIQP itself reach the minimiser
  (:data:`NAIVE_SETTINGS`); it is also run once at the controller's settings, where it
  stops far from the minimiser, and that distance is reported;
* ``slsqp``: ``scipy.optimize.minimize(method="SLSQP")`` with exact gradients, in the
  variables ``y = Lᵀx`` (``P = L Lᵀ``), where the Hessian is the identity: unscaled, the
  Hessians' condition numbers near 1e8 stop SLSQP about 1e-3 away.

Distances are ``max|x − x_project| / max(1, max|x_project|)``. Asserted: ≤ 1e-9 for
``primal`` where its polish settles (both exact on the same active set), ≤ 1e-6 for
``naive`` and for ``slsqp`` (its runs that report success; the others are counted).
Reported, not asserted: the unpolished PIQP answers at the controller's settings
(``naive`` at those settings, and ``primal`` where the search does not settle from its
answer), which stop up to about 1e-2 away: along the small curvatures of Hessians with
condition numbers near 1e8, small residuals do not make a small error in ``x``. What
brings PIQP's own answer to the minimiser is its duality-gap test with iterative
refinement of every KKT solve (:data:`NAIVE_SETTINGS`); tighter residual tolerances alone
do not (at 1e-12, five instances stay up to 4.6e-4 away).
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np
import piqp
import scipy.linalg
from scipy.optimize import minimize

from rabbit_pin import load_biped
from rabbit_pin.app import walk
from rabbit_pin.controller import EXACT_START_ROUNDS, ChemoriController
from rabbit_pin.gait import GaitParameters
from rabbit_pin.horizon import HorizonCost
from rabbit_pin.qp import QPWorkspace, QuadraticProgram, polish, solve_through_dual

#: Scale-aware agreement of two exact solutions, and of an approximate one.
EXACT, AGREEMENT = 1e-9, 1e-6
#: PIQP settings of the naive route: residuals to 1e-12, the duality gap to 1e-14 and
#: iterative refinement of every KKT solve. The controller's (1e-7 residuals) leave its
#: answers up to about 1e-2 from the minimiser on these instances (module docstring).
NAIVE_SETTINGS: dict[str, Any] = {
    "eps_abs": 1e-12, "eps_rel": 1e-13, "check_duality_gap": True,
    "eps_duality_gap_abs": 1e-14, "eps_duality_gap_rel": 1e-15,
    "iterative_refinement_always_enabled": True,
}


def capture(steps: int) -> tuple[list[tuple[QuadraticProgram, int]], HorizonCost]:
    """The QP instances with rows of a walk of ``steps`` steps, and the controller's cost."""
    problems: list[tuple[QuadraticProgram, int]] = []
    costs: list[HorizonCost] = []
    original_init = ChemoriController.__init__

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        costs.append(self.cost)
        solve = self._solve_problem

        def recording(k: int, problem: QuadraticProgram, index: int, soften: bool = True) -> Any:
            if problem.G is not None and problem.G.shape[0]:
                problems.append((problem, index))
            return solve(k, problem, index, soften)

        self._solve_problem = recording

    ChemoriController.__init__ = init  # type: ignore[method-assign]
    try:
        walk(load_biped(), GaitParameters(), steps=steps)
    finally:
        ChemoriController.__init__ = original_init  # type: ignore[method-assign]
    return problems, costs[-1]


def solve_naive(problem: QuadraticProgram, settings: dict[str, Any]) -> np.ndarray:
    """A fresh PIQP dense solver on the primal, set up for this instance alone."""
    solver = piqp.DenseSolver()
    for key, value in settings.items():
        setattr(solver.settings, key, value)
    solver.setup(np.asfortranarray(problem.P), problem.c, None, None,
                 np.asfortranarray(problem.G), problem.h_l, problem.h_u, None, None)
    status = solver.solve()
    if status != piqp.PIQP_SOLVED:
        raise AssertionError(f"naive PIQP: {status}")
    return np.array(solver.result.x, dtype=float)


def solve_slsqp(problem: QuadraticProgram, L: np.ndarray) -> tuple[np.ndarray, bool, str]:
    """SLSQP with exact gradients in ``y = Lᵀx`` from ``y = 0``: ``(x, success, message)``.

    With ``x = L⁻ᵀ y`` the objective is ``½|y|² + (L⁻¹c)ᵀy`` and the rows ``G L⁻ᵀ y``.
    """
    assert problem.G is not None and problem.h_l is not None and problem.h_u is not None
    c = scipy.linalg.solve_triangular(L, problem.c, lower=True)
    G = scipy.linalg.solve_triangular(L, problem.G.T, lower=True).T  # G L⁻ᵀ
    lo, hi = np.isfinite(problem.h_l), np.isfinite(problem.h_u)
    G_lo, h_lo, G_hi, h_hi = G[lo], problem.h_l[lo], G[hi], problem.h_u[hi]
    constraints = [
        {"type": "ineq", "fun": lambda y: G_lo @ y - h_lo, "jac": lambda y: G_lo},
        {"type": "ineq", "fun": lambda y: h_hi - G_hi @ y, "jac": lambda y: -G_hi},
    ]
    res = minimize(lambda y: 0.5 * y @ y + c @ y, np.zeros(problem.n), jac=lambda y: y + c,
                   method="SLSQP", constraints=constraints,
                   options={"ftol": 1e-15, "maxiter": 2000})
    x = scipy.linalg.solve_triangular(L.T, res.x, lower=False)
    return np.asarray(x, dtype=float), bool(res.success), str(res.message)


def distance(x: np.ndarray, reference: np.ndarray) -> float:
    """``max|x − ref| / max(1, max|ref|)``."""
    return float(np.max(np.abs(x - reference)) / max(1.0, float(np.max(np.abs(reference)))))


def compare(
    captured: tuple[list[tuple[QuadraticProgram, int]], HorizonCost], passes: int,
    slsqp_every: int,
) -> dict[str, Any]:
    """Time the four routes; check that they agree."""
    problems, cost = captured
    settings = dict(ChemoriController(load_biped(), GaitParameters()).workspace._settings)
    dual_ws, primal_ws = QPWorkspace(**settings), QPWorkspace(**settings)
    dual_only_ws = QPWorkspace(**settings)
    times: dict[str, list[list[float]]] = {"project": [], "dual": [], "primal": [],
                                           "naive": []}
    settled = 0
    solutions: list[np.ndarray] = []
    worst = {"primal": 0.0, "primal_raw": 0.0, "naive": 0.0, "naive_loose": 0.0}
    unpolished = 0
    for p in range(passes):
        dual_ws.reset()
        dual_only_ws.reset()
        primal_ws.reset()
        row: dict[str, list[float]] = {key: [] for key in times}
        for i, (problem, index) in enumerate(problems):
            assert problem.G is not None and problem.h_l is not None and problem.h_u is not None

            def solve_P(rhs: np.ndarray, index: int = index) -> np.ndarray:
                return cost.solve(index, rhs)

            t0 = time.perf_counter()
            sol, x = solve_through_dual(dual_ws, solve_P, problem.c, problem.G, problem.h_l,
                                        problem.h_u, start_rounds=EXACT_START_ROUNDS)
            row["project"].append(time.perf_counter() - t0)
            if x is None:
                raise AssertionError(f"instance {i}: the project's solve failed ({sol.status})")
            settled += p == 0 and sol.status == "EXACT_ACTIVE_SET"
            t0 = time.perf_counter()
            _, x_dual = solve_through_dual(dual_only_ws, solve_P, problem.c, problem.G,
                                           problem.h_l, problem.h_u)
            row["dual"].append(time.perf_counter() - t0)
            if x_dual is None or distance(x_dual, x) > EXACT:
                raise AssertionError(f"instance {i}: the exact start and PIQP on the dual "
                                     "reach different points")
            t0 = time.perf_counter()
            primal = primal_ws.solve(problem)
            x_primal = polish(problem, primal, solve_P) if primal.found else None
            row["primal"].append(time.perf_counter() - t0)
            if not primal.found:
                raise AssertionError(f"instance {i}: the primal route failed ({primal.status})")
            raw = x_primal is None
            if raw:  # the search did not settle from PIQP's answer: keep that answer
                unpolished += p == 0
                x_primal = np.asarray(primal.x, dtype=float)
            t0 = time.perf_counter()
            x_naive = solve_naive(problem, NAIVE_SETTINGS)
            row["naive"].append(time.perf_counter() - t0)
            if p == 0:
                solutions.append(x)
                loose = distance(solve_naive(problem, settings), x)
                worst["naive_loose"] = max(worst["naive_loose"], loose)
            assert x_primal is not None
            d = distance(x_primal, solutions[i])
            if not raw and d > EXACT:
                raise AssertionError(f"instance {i}: primal and dual routes differ by {d:.2e}")
            key = "primal_raw" if raw else "primal"
            worst[key] = max(worst[key], d)
            d = distance(x_naive, solutions[i])
            if d > AGREEMENT:
                raise AssertionError(f"instance {i}: naive PIQP stops {d:.2e} away")
            worst["naive"] = max(worst["naive"], d)
        for key in times:
            times[key].append(row[key])
    slsqp_t, distances, failed = [], [], 0
    chosen = list(range(0, len(problems), slsqp_every))
    for i in chosen:
        problem, index = problems[i]
        t0 = time.perf_counter()
        x, ok, _ = solve_slsqp(problem, cost.hessian_chol[index])
        dt = time.perf_counter() - t0
        if not ok:
            failed += 1
            continue
        slsqp_t.append(dt)
        distances.append(distance(x, solutions[i]))
    if distances and max(distances) > AGREEMENT:
        raise AssertionError(f"SLSQP (preconditioned) stops {max(distances):.2e} away")

    def per_instance(rows: list[list[float]]) -> list[float]:
        return [statistics.mean(r) for r in rows]  # mean time per instance, per pass

    first = problems[0][0] if problems else None
    return {
        "instances": len(problems),
        "n": first.n if first else None,
        "rows": first.n_ineq if first else None,
        "rows_median": statistics.median(p.n_ineq for p, _ in problems) if problems else None,
        "project_per_instance": per_instance(times["project"]),
        "project_exact_starts": settled,
        "dual_per_instance": per_instance(times["dual"]),
        "primal_per_instance": per_instance(times["primal"]),
        "naive_per_instance": per_instance(times["naive"]),
        "slsqp_per_instance": slsqp_t,
        "primal_max_distance": worst["primal"],
        "primal_unpolished": unpolished,
        "primal_raw_max_distance": worst["primal_raw"],
        "naive_max_distance": worst["naive"],
        "naive_controller_settings_max_distance": worst["naive_loose"],
        "slsqp_max_distance": max(distances) if distances else None,
        "slsqp_tried": len(chosen),
        "slsqp_failed": failed,
    }
