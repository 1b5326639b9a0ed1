"""The trust-region SLP (:mod:`rabbit_pin.slp`) on problems whose answers are known."""

from __future__ import annotations

import numpy as np

from rabbit_pin.slp import FEASIBILITY, Linearised, minimise_peak


def _problem(x: np.ndarray, a: np.ndarray, G: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             A: np.ndarray, b: np.ndarray, g_of=None, G_of=None) -> Linearised:
    g = G @ x if g_of is None else g_of(x)
    Gx = G if G_of is None else G_of(x)
    return Linearised(f=x - a, J=np.eye(x.size), f_time=np.arange(x.size, dtype=float),
                      g=g, G=Gx, lo=lo, hi=hi, kind=np.zeros(lo.size, dtype=int),
                      time=np.zeros(lo.size), A=A, b=b, x=x)


def test_linear_minimax_reaches_the_exact_vertex():
    """min max|x_i| s.t. x0 + x1 >= 1, x2 = 0.5: the answer is (0.5, 0.5, 0.5), peak 0.5."""
    G = np.array([[1.0, 1.0, 0.0]])
    A, b = np.array([[0.0, 0.0, 1.0]]), np.array([0.5])

    def lin(x):
        return _problem(x, np.zeros(3), G, np.array([1.0]), np.array([np.inf]), A, b)

    result = minimise_peak(lin, np.array([3.0, -2.0, 1.0]), radius=1.0)
    assert result.converged and result.at.feasible()
    assert abs(result.at.peak()[0] - 0.5) < 1e-9
    np.testing.assert_allclose(result.at.x[:2].sum(), 1.0, atol=1e-9)
    assert abs(result.at.x[2] - 0.5) < 1e-12


def test_nonlinear_minimax_outside_a_circle():
    """min max(|x0|, |x1|) s.t. x0² + x1² >= 1: the peak is 1/√2 (on a diagonal).

    The row is nonlinear, so every LP step is a linearisation; the trust region must bring
    the iterates to the stationary point, to the stopping tolerance.
    """
    A, b = np.zeros((0, 2)), np.zeros(0)

    def lin(x):
        return _problem(x, np.zeros(2), np.zeros((1, 2)), np.array([1.0]),
                        np.array([np.inf]), A, b, g_of=lambda y: np.array([y @ y]),
                        G_of=lambda y: 2.0 * y[None, :])

    result = minimise_peak(lin, np.array([2.0, 1.5]), radius=0.5, max_iterations=200,
                           tolerance=1e-12)
    assert result.at.violation().max() <= FEASIBILITY
    assert abs(result.at.peak()[0] - 1.0 / np.sqrt(2.0)) < 1e-6


def test_contradictory_rows_are_reported_not_met():
    """x0 >= 1 and x0 <= 0 cannot both hold: the search ends infeasible, never claims a
    peak, and the violation left is the least possible (1, split between the rows)."""
    G = np.array([[1.0, 0.0], [1.0, 0.0]])
    A, b = np.zeros((0, 2)), np.zeros(0)

    def lin(x):
        return _problem(x, np.zeros(2), G, np.array([1.0, -np.inf]),
                        np.array([np.inf, 0.0]), A, b)

    result = minimise_peak(lin, np.array([0.3, 0.0]), radius=1.0)
    assert not result.at.feasible()
    assert abs(result.at.violation().sum() - 1.0) < 1e-9


def test_feasibility_search_stops_at_the_first_feasible_point():
    """With no peak forms and ``stop_when_feasible``, a point already feasible costs no LP."""
    G = np.eye(2)
    A, b = np.zeros((0, 2)), np.zeros(0)

    def lin(x):
        return Linearised(f=np.zeros(0), J=np.zeros((0, 2)), f_time=np.zeros(0), g=G @ x,
                          G=G, lo=np.zeros(2), hi=np.ones(2), kind=np.zeros(2, dtype=int),
                          time=np.zeros(2), A=A, b=b, x=x)

    assert minimise_peak(lin, np.array([0.5, 0.5]), 1.0,
                         stop_when_feasible=True).linear_programs == 0
    out = minimise_peak(lin, np.array([3.0, -2.0]), 1.0, stop_when_feasible=True)
    # |d| <= 1 first (to x0 = 2, x1 = -1, the LP's full step), then the radius doubles to
    # 2 and the second LP reaches the box
    assert out.at.feasible() and out.linear_programs == 2


def test_the_trust_region_shrinks_where_the_linearisation_overpromises():
    """min max|x − (2, 2)| inside the unit disc: the peak is 2 − 1/√2 at (1, 1)/√2.

    The disc is convex, so its linearisation promises points outside it: from the origin
    with a radius of 5, the first steps are rejected and the trust region must shrink for
    the search to reach the answer."""
    A, b = np.zeros((0, 2)), np.zeros(0)
    a = np.array([2.0, 2.0])

    def lin(x):
        return _problem(x, a, np.zeros((1, 2)), np.array([-np.inf]), np.array([1.0]), A, b,
                        g_of=lambda y: np.array([y @ y]), G_of=lambda y: 2.0 * y[None, :])

    result = minimise_peak(lin, np.array([0.0, 0.1]), radius=5.0, max_iterations=200,
                           tolerance=1e-12)
    assert result.at.violation().max() <= FEASIBILITY
    assert abs(result.at.peak()[0] - (2.0 - 1.0 / np.sqrt(2.0))) < 1e-6


def test_the_reduced_lp_has_the_whole_lps_optimum():
    """Rows that cannot reach a bound within the trust box, and peak forms that cannot set
    the peak there, are dropped from each LP: the optimum must be the whole LP's, on seeded
    random problems with radii from small (most rows dropped) to large (none)."""
    from rabbit_pin.slp import _lp_step

    rng = np.random.default_rng(11)
    dropped = 0
    for trial in range(40):
        m, p, q = 6, 8, 12
        x = rng.standard_normal(m)
        G = rng.standard_normal((q, m))
        g = G @ x + rng.standard_normal(q)
        width = rng.uniform(0.1, 3.0, q)
        lo, hi = g - rng.uniform(-0.2, 1.0, q) * width, g + rng.uniform(-0.2, 1.0, q) * width
        lo[rng.random(q) < 0.3] = -np.inf
        hi[rng.random(q) < 0.3] = np.inf
        J = rng.standard_normal((p, m))
        if trial % 4 == 0:  # the largest peak form does not move with x (a zero row of J)
            J[0] = 0.0
        f = rng.standard_normal(p) * rng.uniform(0.1, 3.0, p)
        if trial % 4 == 0:
            f[0] = 1.0 + np.abs(f).max()
        cur = Linearised(f=f, J=J, f_time=np.zeros(p), g=g, G=G,
                         lo=lo, hi=hi, kind=np.zeros(q, dtype=int), time=np.zeros(q),
                         A=rng.standard_normal((1, m)), b=rng.standard_normal(1), x=x)
        radius = 10.0 ** rng.uniform(-3, 0.5)
        whole, reduced = _lp_step(cur, radius, reduce=False), _lp_step(cur, radius)
        assert whole is not None and reduced is not None
        assert abs(whole[1] - reduced[1]) <= 1e-9 * (1.0 + abs(whole[1])), trial
        assert np.abs(reduced[0]).max() <= radius * (1 + 1e-12)
        reach = np.abs(G) @ np.full(m, radius)
        dropped += int(((g + reach <= hi) & (g - reach >= lo)).sum())
    assert dropped > 0  # the reduction did drop rows
