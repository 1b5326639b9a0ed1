"""Tests of the PIQP layer."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.exceptions import NoSolutionFound, ParameterError, ProblemError
from rabbit_pin.qp import QPWorkspace, QuadraticProgram, least_squares, solve_qp


def random_ls(seed: int, q: int = 8, n: int = 5) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.standard_normal((q, n)), rng.standard_normal(q)


def test_unconstrained_least_squares() -> None:
    R, r = random_ls(0)
    sol = solve_qp(least_squares(R, r))
    expected, *_ = np.linalg.lstsq(R, r, rcond=None)
    assert sol.found and sol.status == "PIQP_SOLVED"
    np.testing.assert_allclose(sol.x, expected, atol=1e-8)
    assert sol.iterations >= 1
    assert sol.solve_time > 0.0
    assert sol.primal_residual <= 1e-8 and sol.dual_residual <= 1e-8


def test_equality_constrained_least_squares_matches_kkt() -> None:
    R, r = random_ls(1)
    rng = np.random.default_rng(11)
    A = rng.standard_normal((2, 5))
    b = rng.standard_normal(2)
    w = rng.uniform(0.5, 2.0, 8)
    problem = least_squares(R, r, w, A=A, b=b)
    sol = solve_qp(problem)
    P = R.T @ np.diag(w) @ R
    c = -R.T @ (w * r)
    kkt = np.block([[P, A.T], [A, np.zeros((2, 2))]])
    expected = np.linalg.solve(kkt, np.concatenate([-c, b]))[:5]
    np.testing.assert_allclose(sol.x, expected, atol=1e-8)
    np.testing.assert_allclose(A @ sol.x, b, atol=1e-8)
    np.testing.assert_allclose(sol.objective, problem.objective(expected), atol=1e-10)


def test_active_box_bound() -> None:
    # min ½‖x − (2, −3)‖² s.t. −1 ≤ x ≤ 1: solution is the projection (1, −1).
    problem = least_squares(np.eye(2), np.array([2.0, -3.0]), x_l=-np.ones(2), x_u=np.ones(2))
    sol = solve_qp(problem)
    np.testing.assert_allclose(sol.x, [1.0, -1.0], atol=1e-8)
    # Box with one free side.
    problem = least_squares(
        np.eye(2), np.array([2.0, -3.0]), x_l=np.array([-np.inf, -1.0]), x_u=np.array([1.0, np.inf])
    )
    np.testing.assert_allclose(solve_qp(problem).x, [1.0, -1.0], atol=1e-8)


def test_inequalities_with_one_sided_infinities() -> None:
    # min ½‖x − r‖², rows: x0 + x1 ≥ 3 (upper +inf), x0 − x1 ≤ −4 (lower −inf), free row.
    r = np.array([0.0, 0.0])
    G = np.array([[1.0, 1.0], [1.0, -1.0], [1.0, 0.0]])
    h_l = np.array([3.0, -np.inf, -np.inf])
    h_u = np.array([np.inf, -4.0, np.inf])
    sol = solve_qp(least_squares(np.eye(2), r, G=G, h_l=h_l, h_u=h_u))
    # Both active: x0 + x1 = 3, x0 − x1 = −4.
    np.testing.assert_allclose(sol.x, [-0.5, 3.5], atol=1e-8)
    g = G @ sol.x
    assert g[0] >= 3.0 - 1e-8 and g[1] <= -4.0 + 1e-8
    # Only h_u given: the lower side defaults to −inf.
    sol = solve_qp(QuadraticProgram(np.eye(2), np.array([-5.0, 0.0]), G=G[:1], h_u=np.array([1.0])))
    np.testing.assert_allclose(sol.x, [3.0, -2.0], atol=1e-8)


def test_kkt_conditions_of_a_random_inequality_qp() -> None:
    rng = np.random.default_rng(3)
    n, m = 6, 4
    M = rng.standard_normal((n, n))
    P = M @ M.T + 0.1 * np.eye(n)
    c = rng.standard_normal(n)
    G = rng.standard_normal((m, n))
    h_u = 0.1 * rng.uniform(size=m)
    sol = solve_qp(QuadraticProgram(P, c, G=G, h_u=h_u))
    slack = h_u - G @ sol.x
    assert np.all(slack >= -1e-8)
    # Stationarity with non-negative multipliers on the active rows.
    active = slack < 1e-6
    z, *_ = np.linalg.lstsq(G[active].T, -(P @ sol.x + c), rcond=None)
    np.testing.assert_allclose(G[active].T @ z, -(P @ sol.x + c), atol=1e-7)
    assert np.all(z >= -1e-8)


def test_workspace_reuse_uses_update_and_matches_fresh_setup() -> None:
    ws = QPWorkspace()
    rng = np.random.default_rng(4)
    G = rng.standard_normal((3, 5))
    for i in range(4):
        R, r = random_ls(10 + i)
        # The active set changes between calls, and so do which bounds are finite.
        h_l = np.array([-0.2, -np.inf, -np.inf]) if i % 2 else np.array([-0.1, -np.inf, 0.0])
        h_u = np.array([np.inf, 0.1, 0.3])
        x_l = np.full(5, -0.5) if i % 2 else None
        problem = least_squares(R, r, G=G, h_l=h_l, h_u=h_u, x_l=x_l)
        reused = ws.solve(problem)
        fresh = solve_qp(problem)
        assert reused.found
        np.testing.assert_allclose(reused.x, fresh.x, atol=1e-9, err_msg=f"solve {i}")
        assert np.all(G @ reused.x <= h_u + 1e-8) and np.all(G @ reused.x >= h_l - 1e-8)
    assert ws.setup_count == 1
    assert ws.update_count == 3
    # A change of dimensions triggers a new setup.
    R, r = random_ls(20, n=3)
    ws.solve(least_squares(R, r))
    assert ws.setup_count == 2


def test_nonnegative_solves_reuse_one_solver_and_match_a_fresh_one() -> None:
    """The dual's hot path: the second problem of a size only updates P and c."""
    ws = QPWorkspace(eps_abs=1e-10, eps_rel=1e-10)
    rng = np.random.default_rng(11)
    for _ in range(3):
        B = rng.standard_normal((4, 4))
        P, c = B @ B.T + 0.1 * np.eye(4), rng.standard_normal(4)
        reused = ws.solve_nonnegative(P, c)
        fresh = QPWorkspace(eps_abs=1e-10, eps_rel=1e-10).solve_nonnegative(P, c)
        assert reused.found and fresh.found
        np.testing.assert_allclose(reused.x, fresh.x, atol=1e-8)
        assert np.all(reused.x >= -1e-9)
        # KKT: the gradient is zero on the free entries and non-negative on the bound ones
        grad = P @ reused.x + c
        free = reused.x > 1e-6
        np.testing.assert_allclose(grad[free], 0.0, atol=1e-7)
        assert np.all(grad[~free] >= -1e-7)
        assert reused.objective == pytest.approx(0.5 * reused.x @ P @ reused.x + c @ reused.x,
                                                 rel=1e-12)
    assert (ws.setup_count, ws.update_count) == (1, 2)


def test_infeasible_problem_raises_with_status() -> None:
    G = np.array([[1.0, 0.0], [-1.0, 0.0]])
    problem = QuadraticProgram(np.eye(2), np.zeros(2), G=G, h_l=np.array([1.0, 1.0]))
    with pytest.raises(NoSolutionFound) as info:
        solve_qp(problem, name="final-state (52)")
    assert info.value.status == "PIQP_PRIMAL_INFEASIBLE"
    assert info.value.problem == "final-state (52)"
    assert "primal infeasible" in info.value.detail
    sol = solve_qp(problem, raise_on_failure=False)
    assert not sol.found and sol.status == "PIQP_PRIMAL_INFEASIBLE"


def test_unbounded_problem_reports_dual_infeasible() -> None:
    sol = solve_qp(QuadraticProgram(np.zeros((2, 2)), np.ones(2)), raise_on_failure=False)
    assert not sol.found and sol.status == "PIQP_DUAL_INFEASIBLE"
    assert "unbounded" in sol.detail


def test_max_iter_reported() -> None:
    G = np.array([[1.0, 1.0]])
    problem = QuadraticProgram(np.eye(2), -np.ones(2) * 5, G=G, h_u=np.array([1.0]))
    with pytest.raises(NoSolutionFound) as info:
        solve_qp(problem, workspace=QPWorkspace(max_iter=1))
    assert info.value.status == "PIQP_MAX_ITER_REACHED"


def test_bad_shapes_raise() -> None:
    P, c = np.eye(3), np.zeros(3)
    with pytest.raises(ProblemError, match="P must be square"):
        QuadraticProgram(np.ones((3, 2)), c)
    with pytest.raises(ProblemError, match="c must have shape"):
        QuadraticProgram(P, np.zeros(2))
    with pytest.raises(ProblemError, match="symmetric"):
        QuadraticProgram(np.triu(np.ones((3, 3))), c)
    with pytest.raises(ProblemError, match="P must be finite"):
        QuadraticProgram(np.diag([1.0, np.nan, 1.0]), c)
    with pytest.raises(ProblemError, match="A must have 3 columns"):
        QuadraticProgram(P, c, A=np.ones((1, 2)), b=np.ones(1))
    with pytest.raises(ProblemError, match="b must have shape"):
        QuadraticProgram(P, c, A=np.ones((1, 3)), b=np.ones(2))
    with pytest.raises(ProblemError, match="together"):
        QuadraticProgram(P, c, A=np.ones((1, 3)))
    with pytest.raises(ProblemError, match="h_u must have shape"):
        QuadraticProgram(P, c, G=np.ones((2, 3)), h_u=np.ones(3))
    with pytest.raises(ProblemError, match="without h_l or h_u"):
        QuadraticProgram(P, c, G=np.ones((2, 3)))
    with pytest.raises(ProblemError, match="without G"):
        QuadraticProgram(P, c, h_l=np.ones(2))
    with pytest.raises(ProblemError, match="x_l must have shape"):
        QuadraticProgram(P, c, x_l=np.ones(2))
    with pytest.raises(ProblemError, match=r"x_l\[1\]"):
        QuadraticProgram(P, c, x_l=np.array([0.0, 2.0, 0.0]), x_u=np.ones(3))
    with pytest.raises(ProblemError, match="NaN"):
        QuadraticProgram(P, c, G=np.ones((1, 3)), h_u=np.array([np.nan]))
    with pytest.raises(ProblemError, match="r must have shape"):
        least_squares(np.ones((4, 3)), np.ones(3))
    with pytest.raises(ProblemError, match="weights"):
        least_squares(np.ones((4, 3)), np.ones(4), np.ones(3))
    with pytest.raises(ProblemError, match="non-negative"):
        least_squares(np.ones((4, 3)), np.ones(4), -np.ones(4))


def test_bad_settings_raise() -> None:
    with pytest.raises(ParameterError):
        QPWorkspace(eps_abs=0.0)
    with pytest.raises(ParameterError):
        QPWorkspace(max_iter=0)
    with pytest.raises(ParameterError):
        QPWorkspace(settings={"no_such_setting": 1})


def test_regularisation_makes_underdetermined_problem_unique() -> None:
    # Like (54): fewer residuals than unknowns; Tikhonov picks the minimum-norm solution.
    R, r = random_ls(5, q=3, n=6)
    eps = 1e-6
    problem = least_squares(R, r, regularization=eps)
    expected = np.linalg.solve(R.T @ R + eps * np.eye(6), R.T @ r)
    sol = solve_qp(problem, workspace=QPWorkspace(eps_abs=1e-12, eps_rel=1e-12))
    np.testing.assert_allclose(sol.x, expected, atol=1e-8)
    # With the default tolerances the error is bounded by dual residual / eps.
    loose = solve_qp(problem)
    assert np.abs(loose.x - expected).max() <= 10 * max(loose.dual_residual, 1e-9) / eps
    np.testing.assert_allclose(sol.x, np.linalg.pinv(R) @ r, atol=1e-5)
    np.testing.assert_allclose(R @ sol.x, r, atol=1e-5)


# --- the active-set polish ---------------------------------------------------------------


def _random_qp(rng, n=30, m=25):
    A = rng.standard_normal((n, n))
    P = A @ A.T + 1e-2 * np.eye(n)
    c = rng.standard_normal(n)
    G = rng.standard_normal((m, n))
    h_u = rng.uniform(0.1, 1.0, m)
    h_l = np.where(rng.random(m) < 0.5, -np.inf, -rng.uniform(0.1, 1.0, m))
    return QuadraticProgram(P=P, c=c, G=G, h_l=h_l, h_u=h_u)


@pytest.mark.parametrize("seed", range(5))
def test_polish_meets_the_kkt_conditions_to_rounding(seed):
    from rabbit_pin.qp import QPWorkspace, polish

    rng = np.random.default_rng(seed)
    qp = _random_qp(rng)
    sol = QPWorkspace(eps_abs=1e-6, eps_rel=1e-6).solve(qp)
    assert sol.found
    x = polish(qp, sol)
    assert x is not None
    g = qp.G @ x
    scale = 1.0 + np.abs(qp.h_u).max()
    assert np.all(g <= qp.h_u + 1e-10 * scale) and np.all(g >= qp.h_l - 1e-10 * scale)
    upper = np.isclose(g, qp.h_u, atol=1e-9)
    lower = np.isclose(g, qp.h_l, atol=1e-9)
    active = upper | lower
    assert active.any(), "a useful test has active rows"
    # stationarity on the active rows, with multipliers of the right sign
    mu, *_ = np.linalg.lstsq(qp.G[active].T, -(qp.P @ x + qp.c), rcond=None)
    residual = qp.P @ x + qp.c + qp.G[active].T @ mu
    assert np.abs(residual).max() <= 1e-9 * (1 + np.abs(qp.c).max())
    assert np.all(mu[upper[active]] >= -1e-9) and np.all(mu[lower[active]] <= 1e-9)
    # and the loose interior-point answer was near it
    assert np.abs(x - sol.x).max() < 1e-3


def test_polish_without_rows_is_the_unconstrained_minimiser():
    from rabbit_pin.qp import QPWorkspace, polish

    rng = np.random.default_rng(9)
    A = rng.standard_normal((6, 6))
    qp = QuadraticProgram(P=A @ A.T + np.eye(6), c=rng.standard_normal(6))
    x = polish(qp, QPWorkspace().solve(qp))
    np.testing.assert_allclose(x, np.linalg.solve(qp.P, -qp.c), atol=1e-12)


# --- the QP through its dual ---------------------------------------------------------------


def _kkt_residuals(qp, x):
    """Feasibility, stationarity and sign errors of ``x`` on ``qp`` (two-sided rows)."""
    g = qp.G @ x
    upper = np.isclose(g, qp.h_u, atol=1e-9)
    lower = np.isclose(g, qp.h_l, atol=1e-9)
    active = upper | lower
    mu, *_ = np.linalg.lstsq(qp.G[active].T, -(qp.P @ x + qp.c), rcond=None)
    stationarity = np.abs(qp.P @ x + qp.c + qp.G[active].T @ mu).max()
    feasibility = max(float(np.max(g - qp.h_u)), float(np.max(qp.h_l - g)), 0.0)
    sign = max(float(np.max(-mu[upper[active]], initial=0.0)),
               float(np.max(mu[lower[active]], initial=0.0)))
    return feasibility, stationarity, sign, int(active.sum())


@pytest.mark.parametrize("seed", range(5))
def test_solving_through_the_dual_gives_the_primal_minimiser(seed):
    """Strong duality: PIQP on the multipliers' QP, then the active-set step, is the QP's
    minimiser to rounding (KKT), and the same point as PIQP on the primal, polished."""
    import scipy.linalg

    from rabbit_pin.qp import polish, solve_through_dual

    rng = np.random.default_rng(seed)
    qp = _random_qp(rng)
    factor = scipy.linalg.cho_factor(qp.P)
    sol, x = solve_through_dual(QPWorkspace(eps_abs=1e-7, eps_rel=1e-7),
                                lambda r: scipy.linalg.cho_solve(factor, r), qp.c, qp.G,
                                qp.h_l, qp.h_u)
    assert sol.found and x is not None
    feasibility, stationarity, sign, n_active = _kkt_residuals(qp, x)
    assert n_active > 0, "a useful test has active rows"
    scale = 1.0 + np.abs(qp.c).max()
    assert feasibility <= 1e-10 and stationarity <= 1e-9 * scale and sign <= 1e-9
    primal = QPWorkspace(eps_abs=1e-7, eps_rel=1e-7).solve(qp)
    np.testing.assert_allclose(x, polish(qp, primal), atol=1e-9)
    # PIQP's own answer to the dual is the QP's solution to its tolerances (1e-7: measured
    # 1e-9 … 1.1e-7 here), with the rows' KKT multipliers: the exact step only finishes it
    assert np.abs(sol.x - x).max() <= 1e-6 * (1.0 + np.abs(x).max())
    y = sol.z_upper - sol.z_lower
    g = qp.G @ x
    active = np.isclose(g, qp.h_u, atol=1e-9) | np.isclose(g, qp.h_l, atol=1e-9)
    mu, *_ = np.linalg.lstsq(qp.G[active].T, -(qp.P @ x + qp.c), rcond=None)
    exact = np.zeros(qp.G.shape[0])
    exact[active] = mu
    assert np.abs(y - exact).max() <= 1e-6 * (1.0 + np.abs(exact).max())


def test_an_infeasible_qp_is_reported_through_its_unbounded_dual():
    import scipy.linalg

    from rabbit_pin.qp import solve_through_dual

    P = np.eye(3)
    G = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    factor = scipy.linalg.cho_factor(P)
    sol, x = solve_through_dual(QPWorkspace(), lambda r: scipy.linalg.cho_solve(factor, r),
                                np.zeros(3), G, np.array([1.0, -np.inf]),
                                np.array([np.inf, 0.0]))  # x0 >= 1 and x0 <= 0
    assert not sol.found and x is None
    assert sol.status == "PIQP_PRIMAL_INFEASIBLE"


def test_without_rows_the_dual_route_is_the_cholesky_solve():
    import scipy.linalg

    from rabbit_pin.qp import solve_through_dual

    rng = np.random.default_rng(3)
    A = rng.standard_normal((5, 5))
    P, c = A @ A.T + np.eye(5), rng.standard_normal(5)
    factor = scipy.linalg.cho_factor(P)
    ws = QPWorkspace()
    sol, x = solve_through_dual(ws, lambda r: scipy.linalg.cho_solve(factor, r), c,
                                np.zeros((0, 5)), np.zeros(0), np.zeros(0))
    assert sol.found and ws.setup_count == 0
    np.testing.assert_allclose(x, np.linalg.solve(P, -c), atol=1e-12)


@pytest.mark.parametrize("width", [0.0, 1e-9, 1e-7, 1e-5])
def test_rows_whose_bounds_meet_are_polished_to_the_minimiser(width):
    """An equality row (h_l = h_u) or a narrow band: the dual is flat along the row's two
    multipliers and PIQP returns both large; the exact step keeps one of them active (two
    would make its system singular) and lands on the minimiser, on both routes."""
    import scipy.linalg

    from rabbit_pin.qp import polish, solve_through_dual

    rng = np.random.default_rng(21)
    for _ in range(20):
        qp = _random_qp(rng, n=10, m=8)
        h_l, h_u = qp.h_l.copy(), qp.h_u.copy()
        h_l[:3] = -0.2
        h_u[:3] = -0.2 + width  # three rows squeezed to the band
        qp = QuadraticProgram(P=qp.P, c=qp.c, G=qp.G, h_l=h_l, h_u=h_u)
        factor = scipy.linalg.cho_factor(qp.P)
        sol, x = solve_through_dual(QPWorkspace(eps_abs=1e-7, eps_rel=1e-7),
                                    lambda r, f=factor: scipy.linalg.cho_solve(f, r), qp.c,
                                    qp.G, qp.h_l, qp.h_u)
        assert sol.found and x is not None
        polished = polish(qp, QPWorkspace(eps_abs=1e-7, eps_rel=1e-7).solve(qp))
        assert polished is not None
        np.testing.assert_allclose(polished, x, atol=1e-9)
        # KKT, each row at the nearer of its bounds (np.isclose's relative tolerance would
        # take a narrow band's row as at both)
        g = qp.G @ x
        to_u, to_l = qp.h_u - g, g - qp.h_l
        assert min(to_u.min(), to_l.min()) >= -1e-10
        at_u, at_l = to_u <= 1e-12, (to_l <= 1e-12) & (to_l < to_u)
        active = at_u | at_l
        assert active[:3].all()
        mu, *_ = np.linalg.lstsq(qp.G[active].T, -(qp.P @ x + qp.c), rcond=None)
        stationarity = np.abs(qp.P @ x + qp.c + qp.G[active].T @ mu).max()
        assert stationarity <= 1e-9 * (1.0 + np.abs(qp.c).max())
        if width > 0.0:  # an equality row's multiplier has either sign
            assert np.all(mu[at_u[active]] >= -1e-9) and np.all(mu[at_l[active]] <= 1e-9)


def test_the_exact_start_solves_without_piqp_where_it_settles():
    """The active-set search from the unconstrained minimiser: where it settles, the KKT
    conditions hold to rounding, PIQP is never set up, and the answer is the dual route's
    with PIQP; where it does not (within its rounds), PIQP solves as before."""
    import scipy.linalg

    from rabbit_pin.qp import solve_through_dual

    rng = np.random.default_rng(8)
    settled = fell_back = 0
    for _ in range(40):
        qp = _random_qp(rng, n=12, m=int(rng.integers(2, 10)))
        factor = scipy.linalg.cho_factor(qp.P)

        def solve_P(r, f=factor):
            return scipy.linalg.cho_solve(f, r)

        ws = QPWorkspace(eps_abs=1e-7, eps_rel=1e-7)
        sol, x = solve_through_dual(ws, solve_P, qp.c, qp.G, qp.h_l, qp.h_u, start_rounds=3)
        _, reference = solve_through_dual(QPWorkspace(eps_abs=1e-7, eps_rel=1e-7), solve_P,
                                          qp.c, qp.G, qp.h_l, qp.h_u)
        assert sol.found and x is not None and reference is not None
        if sol.status == "EXACT_ACTIVE_SET":
            settled += 1
            assert ws.setup_count == 0 and sol.iterations == 0
            feasibility, stationarity, sign, _ = _kkt_residuals(qp, x)
            scale = 1.0 + np.abs(qp.c).max()
            assert feasibility <= 1e-10 and stationarity <= 1e-9 * scale and sign <= 1e-9
            # the rows' multipliers are those of the KKT conditions
            y = sol.z_upper - sol.z_lower
            np.testing.assert_allclose(qp.P @ x + qp.c + qp.G.T @ y, 0.0,
                                       atol=1e-9 * scale)
        else:
            fell_back += 1
            assert sol.status == "PIQP_SOLVED" and ws.setup_count == 1
        np.testing.assert_allclose(x, reference, atol=1e-9 * (1.0 + np.abs(reference).max()))
    assert settled >= 10 and fell_back >= 3, (settled, fell_back)


def test_an_infeasible_qp_is_not_settled_by_the_exact_start():
    import scipy.linalg

    from rabbit_pin.qp import solve_through_dual

    G = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    factor = scipy.linalg.cho_factor(np.eye(3))
    sol, x = solve_through_dual(QPWorkspace(), lambda r: scipy.linalg.cho_solve(factor, r),
                                np.zeros(3), G, np.array([1.0, -np.inf]),
                                np.array([np.inf, 0.0]), start_rounds=8)
    assert not sol.found and x is None and sol.status == "PIQP_PRIMAL_INFEASIBLE"


def test_the_small_solves_pivot_as_gesv():
    """:func:`_solve_small` is Gaussian elimination with partial pivoting: a zero leading
    entry is pivoted away, an exactly singular matrix gives ``None``, and random systems
    agree with LAPACK to rounding."""
    from rabbit_pin.qp import _solve_small

    assert _solve_small([[0.0, 1.0], [1.0, 0.0]], [1.0, 2.0]) == [2.0, 1.0]
    assert _solve_small([[1.0, 2.0], [2.0, 4.0]], [1.0, 2.0]) is None
    rng = np.random.default_rng(5)
    for n in (1, 2, 3, 4):
        for _ in range(20):
            A, b = rng.standard_normal((n, n)), rng.standard_normal(n)
            x = _solve_small(A.tolist(), b.tolist())
            assert x is not None
            np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-10,
                                       atol=1e-10 * np.abs(np.linalg.solve(A, b)).max())


def test_the_exact_start_of_a_few_rows_is_the_general_one(monkeypatch):
    """:func:`_small_exact_start` (Python floats, up to ``SMALL_START_ROWS`` rows) is the
    search of ``_Bounds`` and ``_exact_multipliers`` and the check of ``_meets_rows``: on
    random QPs of 1–4 rows with an upper bound, a lower one, both, or an equality, it
    settles where that settles (else PIQP answers both), at the same minimiser and
    multipliers to rounding."""
    import scipy.linalg

    import rabbit_pin.qp as qp_module
    from rabbit_pin.qp import solve_through_dual

    rng = np.random.default_rng(21)
    counts = {"EXACT_ACTIVE_SET": 0, "other": 0, "both bounds": 0}
    for _ in range(300):
        n, m = 6, int(rng.integers(1, qp_module.SMALL_START_ROWS + 1))
        A = rng.standard_normal((n, n))
        P = A @ A.T + 0.1 * np.eye(n)
        c = 2.0 * rng.standard_normal(n)
        G = rng.standard_normal((m, n))
        kind = rng.integers(0, 4, m)  # upper, lower, both, equality
        h_u = np.where(kind == 1, np.inf, rng.uniform(-0.5, 1.0, m))
        h_l = np.where(kind == 0, -np.inf, np.minimum(h_u, 0.0) - rng.uniform(0.1, 1.0, m))
        h_l = np.where(kind == 1, rng.uniform(-1.0, 0.5, m), h_l)
        h_l = np.where(kind == 3, h_u, h_l)
        counts["both bounds"] += int(np.any(kind >= 2))
        factor = scipy.linalg.cho_factor(P)

        def solve_P(r, f=factor):
            return scipy.linalg.cho_solve(f, r)

        answers = []
        for rows in (qp_module.SMALL_START_ROWS, 0):  # the small start, then the general
            monkeypatch.setattr(qp_module, "SMALL_START_ROWS", rows)
            answers.append(solve_through_dual(QPWorkspace(eps_abs=1e-9, eps_rel=1e-9),
                                              solve_P, c, G, h_l, h_u, start_rounds=3))
        monkeypatch.undo()
        (small, x_s), (general, x_g) = answers
        assert small.status == general.status, (small.status, general.status)
        counts["EXACT_ACTIVE_SET" if small.status == "EXACT_ACTIVE_SET" else "other"] += 1
        assert (x_s is None) == (x_g is None)
        if x_s is not None:
            scale = 1.0 + np.abs(x_g).max()
            np.testing.assert_allclose(x_s, x_g, rtol=0, atol=1e-10 * scale)
        if small.status == "EXACT_ACTIVE_SET":
            for a, b in ((small.z_upper, general.z_upper), (small.z_lower, general.z_lower)):
                np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * (1.0 + np.abs(b).max()))
    assert counts["EXACT_ACTIVE_SET"] >= 150 and counts["other"] >= 10, counts
    assert counts["both bounds"] >= 100, counts


@pytest.mark.parametrize("small_rows", [None, 0])
def test_a_row_whose_value_overflows_is_not_met(small_rows, monkeypatch):
    """``G x`` overflows to NaN (``1e308·x0 − 1e308·x1``): neither start takes that for a
    met row (a NaN slack fails the check), so the QP is not answered by either."""
    import scipy.linalg

    import rabbit_pin.qp as qp_module
    from rabbit_pin.qp import solve_through_dual

    if small_rows is not None:
        monkeypatch.setattr(qp_module, "SMALL_START_ROWS", small_rows)
    factor = scipy.linalg.cho_factor(np.eye(2))
    with np.errstate(over="ignore", invalid="ignore"):  # the overflow is the point
        sol, x = solve_through_dual(QPWorkspace(), lambda r: scipy.linalg.cho_solve(factor, r),
                                    np.array([-2.0, -2.0]), np.array([[1e308, -1e308]]),
                                    np.array([-np.inf]), np.array([1.0]), start_rounds=3)
    assert sol.status != "EXACT_ACTIVE_SET" and x is None, sol.status


def _nearly_dependent_small_qp(seed):
    """A QP of 5–7 unknowns and 1–4 rows whose second row is nearly minus a multiple of
    its first (``1e-6`` apart): the degenerate cases of the exact start's rules."""
    rng = np.random.default_rng(seed)
    n, m = int(rng.integers(5, 8)), int(rng.integers(1, 5))
    A = rng.standard_normal((n, n))
    P = A @ A.T + 0.1 * np.eye(n)
    c = 2.0 * rng.standard_normal(n)
    G = rng.standard_normal((m, n))
    if m >= 2:
        G[1] = -G[0] * rng.uniform(0.5, 2) + 1e-6 * rng.standard_normal(n)
    kind = rng.integers(0, 4, m)  # upper, lower, both, equality
    h_u = np.where(kind == 1, np.inf, rng.uniform(-0.5, 1.0, m))
    h_l = np.where(kind == 0, -np.inf, h_u - rng.uniform(0.1, 1.0, m))
    h_l = np.where(kind == 1, rng.uniform(-1.0, 0.5, m), h_l)
    h_l = np.where(kind == 3, h_u, h_l)
    return P, c, G, h_l, h_u


@pytest.mark.parametrize("seed", [2147, 2487, 3016, 2001, 2011, 2013, 2984, 3493, 3494])
def test_the_small_start_keeps_the_general_verdict_on_nearly_dependent_rows(seed, monkeypatch):
    """Nearly dependent rows, where the exact start's rules for a row's two bounds, for
    bounds already active and for the active ones holding exactly decide the verdict
    (each of these QPs tells a start without one of them from the general one, also with
    ``c`` scaled by 1 ± 1e-9): the start of a few rows gives the general start's verdict
    (settled, PIQP, or infeasible) and answer."""
    import scipy.linalg

    import rabbit_pin.qp as qp_module
    from rabbit_pin.qp import solve_through_dual

    P, c, G, h_l, h_u = _nearly_dependent_small_qp(seed)
    factor = scipy.linalg.cho_factor(P)

    def solve_P(r):
        return scipy.linalg.cho_solve(factor, r)

    answers = []
    for rows in (qp_module.SMALL_START_ROWS, 0):
        monkeypatch.setattr(qp_module, "SMALL_START_ROWS", rows)
        answers.append(solve_through_dual(QPWorkspace(eps_abs=1e-9, eps_rel=1e-9), solve_P,
                                          c, G, h_l, h_u, start_rounds=3))
    (small, x_s), (general, x_g) = answers
    assert small.status == general.status
    assert (x_s is None) == (x_g is None)
    if x_s is not None:
        np.testing.assert_allclose(x_s, x_g, rtol=0, atol=1e-6 * (1.0 + np.abs(x_g).max()))


def test_nearly_parallel_rows_do_not_make_an_infeasible_qp_look_solved():
    """``g·x ≥ 1`` and ``s·g·x ≤ 0`` (s > 0) cannot both hold. Their dual system is
    singular, which LAPACK does not detect once ``P ≠ I`` rounds it: the search's own
    slacks (``q + H w``, with multipliers near 1e15) then pass. The answer is kept only
    when ``G x`` meets the rows (before that check: 697 of 2000 such QPs were answered)."""
    import scipy.linalg

    from rabbit_pin.qp import solve_through_dual

    rng = np.random.default_rng(12)
    for _ in range(200):
        A = rng.standard_normal((3, 3))
        P = A @ A.T + 0.1 * np.eye(3)
        g = rng.standard_normal(3)
        G = np.vstack([g, rng.uniform(0.5, 8.0) * g])
        factor = scipy.linalg.cho_factor(P)
        for rounds in (0, 3):
            sol, x = solve_through_dual(QPWorkspace(),
                                        lambda r, f=factor: scipy.linalg.cho_solve(f, r),
                                        np.zeros(3), G, np.array([1.0, -np.inf]),
                                        np.array([np.inf, 0.0]), start_rounds=rounds)
            assert not sol.found and x is None, (rounds, sol.status, x)


def test_the_exact_start_keeps_nearly_parallel_rows_to_the_minimiser():
    """Rows 1 and 2 differ by about 2e-9 (cond(H_aa) ~ 1e33 on the start's active set):
    the start once returned |x| = 4e5, a row broken by 1.78; the minimiser is
    objective −0.589186 (PIQP on the primal at 1e-10 agrees)."""
    import scipy.linalg

    from rabbit_pin.qp import polish, solve_through_dual

    P = np.array([[3.7184920541996833, 0.0569357254716162, 2.692375477294261,
                   -2.9118242297661205],
                  [0.0569357254716162, 8.885957384003333, 5.319525051890071,
                   -0.2989184527481129],
                  [2.692375477294261, 5.319525051890071, 5.4218689267458196,
                   -1.3550364580919674],
                  [-2.9118242297661205, -0.2989184527481129, -1.3550364580919674,
                   5.039675161248559]])
    c = np.array([-4.3210711416564305, -1.520392489201855, 0.5614092198381433,
                  2.0368199168883176])
    G = np.array([[1.0259622246729179, 0.365482655154326, -0.442423065171735,
                   -0.24125273750274215],
                  [0.44768296230823773, -0.9507619641414655, 0.22280542589194577,
                   -0.009390821415572409],
                  [0.4476829600718241, -0.9507619656246075, 0.22280543093188393,
                   -0.0093908226284091]])
    h_l = np.array([-0.7480368111550877, -1.0599602428814365, -0.40187261507616157])
    h_u = np.array([0.15147917509443992, -0.028807410253951476, -0.15977722998729124])
    factor = scipy.linalg.cho_factor(P)
    reference = QPWorkspace(eps_abs=1e-10, eps_rel=1e-10).solve(
        QuadraticProgram(P=P, c=c, G=G, h_l=h_l, h_u=h_u))
    assert reference.found
    best = 0.5 * reference.x @ P @ reference.x + c @ reference.x
    answers = [solve_through_dual(QPWorkspace(), lambda r: scipy.linalg.cho_solve(factor, r),
                                  c, G, h_l, h_u, start_rounds=rounds)[1] for rounds in (0, 3)]
    # and the primal route's polish, which shares the search and its check
    problem = QuadraticProgram(P=P, c=c, G=G, h_l=h_l, h_u=h_u)
    answers.append(polish(problem, QPWorkspace(eps_abs=1e-7, eps_rel=1e-7).solve(problem)))
    for x in answers:
        assert x is not None
        g = G @ x
        assert np.all(g <= h_u + 1e-12) and np.all(g >= h_l - 1e-12)
        assert 0.5 * x @ P @ x + c @ x == pytest.approx(best, abs=1e-9)


@pytest.mark.parametrize("small_rows", [None, 0])
def test_a_row_with_small_coefficients_is_held_as_tightly_as_a_large_one(small_rows, monkeypatch):
    """``−1e-8·x1 ≥ −0.45e-8`` (x1 ≤ 0.45) is broken by only 5e-10 at x = (0.5, 0.5), in
    its own units, within a tolerance of 1e-9·(1 + |h|): the start once stopped there.
    The rows are held to ``tol·(|h| + ‖G_i‖₁ max(1, ‖x‖∞))``: the answer is (0.45, 0.45).
    Both starts: that of a few rows (the default here) and the general one."""
    import rabbit_pin.qp as qp_module
    from rabbit_pin.qp import solve_through_dual

    if small_rows is not None:
        monkeypatch.setattr(qp_module, "SMALL_START_ROWS", small_rows)
    G = np.array([[1.0, -1.0], [0.0, -1e-8]])
    h_l, h_u = np.array([-np.inf, -0.45e-8]), np.array([0.0, np.inf])
    for rounds in (0, 3):
        sol, x = solve_through_dual(QPWorkspace(), lambda r: r.copy(), np.array([-1.0, 0.0]),
                                    G, h_l, h_u, start_rounds=rounds)
        assert sol.found and x is not None
        np.testing.assert_allclose(x, [0.45, 0.45], atol=1e-9)


def test_the_bounds_dual_hessian_is_exactly_symmetric_and_signed():
    """``H = S G P⁻¹ Gᵀ S`` on the finite bounds (uppers first, then lowers, ``S`` their
    signs), symmetrised exactly from a ``Q`` that is symmetric only to rounding."""
    from rabbit_pin.qp import _Bounds

    rng = np.random.default_rng(3)
    A = rng.standard_normal((4, 4))
    Q = A @ A.T
    Q[0, 1] += 1e-13  # rounding of G P⁻¹ Gᵀ
    h_l = np.array([-1.0, -np.inf, -2.0, -np.inf])
    h_u = np.array([1.0, 0.5, np.inf, np.inf])
    b = _Bounds.of(Q, np.zeros(4), h_l, h_u)
    assert b.rows.tolist() == [0, 1, 0, 2] and b.sign.tolist() == [1.0, 1.0, -1.0, -1.0]
    assert np.array_equal(b.H, b.H.T)
    S = np.diag(b.sign)
    np.testing.assert_allclose(b.H, S @ (0.5 * (Q + Q.T))[np.ix_(b.rows, b.rows)] @ S,
                               rtol=0, atol=1e-15)
    assert b.pair_u.tolist() == [0] and b.pair_l.tolist() == [2]
    np.testing.assert_array_equal(b.h_abs, np.abs(b.h))


def test_the_rows_check_wants_every_bound_met_and_the_active_ones_exactly():
    """``_meets_rows``: a bound broken by more than its tolerance fails; an active bound
    (multiplier > 0) must hold with equality to that tolerance, an inactive one need not;
    the tolerance grows with ``|h|`` whatever the bound's sign."""
    from rabbit_pin.qp import _Bounds, _meets_rows

    G = np.array([[1.0, 0.0], [0.0, 1.0]])
    h_l = np.array([-1e6, -np.inf])
    h_u = np.array([np.inf, 1.0])
    b = _Bounds.of(G @ G.T, np.zeros(2), h_l, h_u)  # bounds: row 1 upper, row 0 lower
    tol = 1e-9
    w_none, w_upper, w_lower = np.zeros(2), np.array([1.0, 0.0]), np.array([0.0, 1.0])
    assert _meets_rows(b, G, np.array([0.0, 0.5]), w_none, tol)
    assert not _meets_rows(b, G, np.array([0.0, 1.0 + 1e-6]), w_none, tol)  # broken
    assert _meets_rows(b, G, np.array([0.0, 1.0]), w_upper, tol)  # active and exact
    assert not _meets_rows(b, G, np.array([0.0, 0.5]), w_upper, tol)  # active, not tight
    # x0 = −1e6 − 1e-4 breaks x0 ≥ −1e6 by 1e-10 relative: within tol·|h|, met
    assert _meets_rows(b, G, np.array([-1e6 - 1e-4, 0.0]), w_lower, tol)
    assert not _meets_rows(b, G, np.array([np.nan, 0.0]), w_none, tol)


def test_the_active_set_search_from_the_unconstrained_minimiser():
    """From ``w = 0`` (the unconstrained minimiser) the bounds it breaks are the first
    active set: ``min ½‖x‖² − x₀ s.t. x₀ ≤ 0.25`` has the multiplier 0.75 on that bound;
    with no bound broken, none is active."""
    from rabbit_pin.qp import _Bounds, _exact_multipliers

    G = np.array([[1.0, 0.0]])
    x_u = np.array([1.0, 0.0])  # P = I, c = (−1, 0)
    b = _Bounds.of(G @ G.T, G @ x_u, np.array([-np.inf]), np.array([0.25]))
    w = _exact_multipliers(b, np.zeros(1), b.q, 1e-9, 3)
    assert w is not None
    np.testing.assert_allclose(w, [0.75], rtol=1e-15)
    # nothing broken: nothing active, no multiplier
    b = _Bounds.of(G @ G.T, G @ x_u, np.array([-np.inf]), np.array([2.0]))
    np.testing.assert_array_equal(_exact_multipliers(b, np.zeros(1), b.q, 1e-9, 3), [0.0])
