"""The per-sample QP (54) solved three ways, on the instances of a recorded default walk.

The instances are captured by wrapping ``controller.workspace.solve`` during a walk (each
is a :class:`rabbit_pin.qp.QuadraticProgram`). They are solved

* ``project``: in order through one :class:`rabbit_pin.qp.QPWorkspace`, set up once and
  updated, as the controller does;
* ``naive``: a new ``piqp.DenseSolver`` set up from scratch for every instance, with the
  same settings;
* ``slsqp``: ``scipy.optimize.minimize(method="SLSQP")`` with exact gradients, from zero.

The three must reach the same solution, ``max|x − x_project| ≤ 1e-6·max(1, max|x_project|)``.
This is asserted for ``naive``. SLSQP is flagged instead: a run that fails, or that reports
success farther than 1e-6 from the project's solution, is counted; the SLSQP time is that
of the runs that reported success. (On these QPs, whose Hessians have condition numbers
near 1e8, SLSQP stops at a distance of about 1e-3.)
"""

from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np
import piqp
from scipy.optimize import minimize

from rabbit_pin import load_biped
from rabbit_pin.app import walk
from rabbit_pin.controller import ChemoriController
from rabbit_pin.gait import GaitParameters
from rabbit_pin.qp import QPWorkspace, QuadraticProgram

#: Scale-aware agreement of two solutions.
AGREEMENT = 1e-6


def capture(steps: int) -> list[QuadraticProgram]:
    """The QP instances the controller solves during a walk of ``steps`` steps."""
    problems: list[QuadraticProgram] = []
    original_init = ChemoriController.__init__

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        solve = self.workspace.solve

        def recording(problem: QuadraticProgram) -> Any:
            problems.append(problem)
            return solve(problem)

        self.workspace.solve = recording

    ChemoriController.__init__ = init  # type: ignore[method-assign]
    try:
        walk(load_biped(), GaitParameters(), steps=steps)
    finally:
        ChemoriController.__init__ = original_init  # type: ignore[method-assign]
    return problems


def _settings(workspace: QPWorkspace) -> dict[str, Any]:
    """The PIQP settings of the controller's workspace."""
    return dict(getattr(workspace, "_settings", {}))


def solve_naive(problem: QuadraticProgram, settings: dict[str, Any]) -> np.ndarray:
    """A fresh PIQP dense solver, set up for this instance alone."""
    solver = piqp.DenseSolver()
    for key, value in settings.items():
        setattr(solver.settings, key, value)
    solver.setup(
        np.asfortranarray(problem.P),
        problem.c,
        None if problem.A is None else np.asfortranarray(problem.A),
        problem.b,
        None if problem.G is None else np.asfortranarray(problem.G),
        problem.h_l,
        problem.h_u,
        problem.x_l,
        problem.x_u,
    )
    status = solver.solve()
    if status != piqp.PIQP_SOLVED:
        raise AssertionError(f"naive PIQP: {status}")
    return np.array(solver.result.x, dtype=float)


def solve_slsqp(problem: QuadraticProgram) -> tuple[np.ndarray, bool, str]:
    """SLSQP with exact gradients from ``x = 0``: ``(x, success, message)``.

    The objective is divided by ``max|P|`` (the terminal weights make it ~1e7): SLSQP's
    stopping test is on the objective's value, and unscaled it stops far from the optimum.
    """
    scale = 1.0 / max(1.0, float(np.max(np.abs(problem.P))))
    P, c = problem.P * scale, problem.c * scale
    constraints = []
    if problem.A is not None and problem.b is not None:
        A, b = problem.A, problem.b
        constraints.append({"type": "eq", "fun": lambda x: A @ x - b, "jac": lambda x: A})
    if problem.G is not None and problem.h_l is not None and problem.h_u is not None:
        lo, hi = np.isfinite(problem.h_l), np.isfinite(problem.h_u)
        G_lo, h_lo = problem.G[lo], problem.h_l[lo]
        G_hi, h_hi = problem.G[hi], problem.h_u[hi]
        constraints += [
            {"type": "ineq", "fun": lambda x: G_lo @ x - h_lo, "jac": lambda x: G_lo},
            {"type": "ineq", "fun": lambda x: h_hi - G_hi @ x, "jac": lambda x: -G_hi},
        ]
    bounds = None
    if problem.x_l is not None and problem.x_u is not None:
        bounds = [
            (None if not np.isfinite(lo_) else lo_, None if not np.isfinite(hi_) else hi_)
            for lo_, hi_ in zip(problem.x_l, problem.x_u, strict=True)
        ]
    res = minimize(
        lambda x: 0.5 * x @ P @ x + c @ x,
        np.zeros(problem.n),
        jac=lambda x: P @ x + c,
        method="SLSQP",
        bounds=bounds,
        constraints=constraints,
        options={"ftol": 1e-15, "maxiter": 2000},
    )
    return np.asarray(res.x, dtype=float), bool(res.success), str(res.message)


def distance(x: np.ndarray, reference: np.ndarray) -> float:
    """``max|x − ref| / max(1, max|ref|)``."""
    return float(np.max(np.abs(x - reference)) / max(1.0, float(np.max(np.abs(reference)))))


def compare(problems: list[QuadraticProgram], passes: int, slsqp_every: int) -> dict[str, Any]:
    """Time the three formulations; check that they agree."""
    workspace = ChemoriController(load_biped(), GaitParameters()).workspace
    settings = _settings(workspace)
    project_t: list[list[float]] = []
    naive_t: list[list[float]] = []
    solutions: list[np.ndarray] = []
    worst_naive = 0.0
    for p in range(passes):
        workspace.reset()
        pt, nt = [], []
        for i, problem in enumerate(problems):
            t0 = time.perf_counter()
            sol = workspace.solve(problem)
            pt.append(time.perf_counter() - t0)
            if not sol.found:
                raise AssertionError(f"instance {i}: the project's solve failed ({sol.status})")
            t0 = time.perf_counter()
            x_naive = solve_naive(problem, settings)
            nt.append(time.perf_counter() - t0)
            if p == 0:
                solutions.append(np.asarray(sol.x, dtype=float))
            worst_naive = max(worst_naive, distance(x_naive, solutions[i]))
        project_t.append(pt)
        naive_t.append(nt)
    if worst_naive > AGREEMENT:
        raise AssertionError(f"naive PIQP and the project's solve differ by {worst_naive:.2e}")
    slsqp_t, distances, failed, agree = [], [], 0, 0
    chosen = list(range(0, len(problems), slsqp_every))
    for i in chosen:
        t0 = time.perf_counter()
        x, ok, _ = solve_slsqp(problems[i])
        dt = time.perf_counter() - t0
        if not ok:
            failed += 1
            continue
        slsqp_t.append(dt)
        distances.append(distance(x, solutions[i]))
        agree += distances[-1] <= AGREEMENT

    def per_instance(rows: list[list[float]]) -> list[float]:
        return [statistics.mean(r) for r in rows]  # mean time per instance, per pass

    return {
        "instances": len(problems),
        "n": problems[0].n if problems else None,
        "rows": problems[0].n_ineq if problems else None,
        "project_per_instance": per_instance(project_t),
        "naive_per_instance": per_instance(naive_t),
        "slsqp_per_instance": slsqp_t,
        "naive_max_distance": worst_naive,
        "slsqp_median_distance": statistics.median(distances) if distances else None,
        "slsqp_tried": len(chosen),
        "slsqp_failed": failed,
        "slsqp_agree": agree,
        "slsqp_farther": len(distances) - agree,
    }
