"""The DOP853 tableau: every order condition, from the rooted trees up to order 9.

A Runge–Kutta method has order p when ``b · Φ(t) = 1/γ(t)`` for every rooted tree ``t`` with
at most p nodes (Butcher; HNW I, section II.2), where ``Φ(t)`` is the vector of elementary
weights of the stages and ``γ(t)`` the tree's density. A wrong digit in the typed-in
coefficients breaks some of these conditions by far more than roundoff.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from rabbit_pin.sim.dop853 import DOP853, N_STAGES

Tree = tuple  # a rooted tree: the sorted tuple of its children's subtrees; () is one node


@cache
def trees(n: int) -> tuple[Tree, ...]:
    """All rooted trees with ``n`` nodes."""
    return ((),) if n == 1 else forests(n - 1)


@cache
def forests(m: int) -> tuple[Tree, ...]:
    """All multisets of trees with ``m`` nodes in total, as sorted tuples."""
    if m == 0:
        return ((),)
    out = set()
    for k in range(1, m + 1):
        for t in trees(k):
            for f in forests(m - k):
                out.add(tuple(sorted((t, *f))))
    return tuple(sorted(out))


def nodes(t: Tree) -> int:
    return 1 + sum(nodes(c) for c in t)


def density(t: Tree) -> int:
    return nodes(t) * math.prod(density(c) for c in t)


def weights(t: Tree, A: np.ndarray) -> np.ndarray:
    """Φ(t): elementary weights of the stages."""
    phi = np.ones(A.shape[0])
    for child in t:
        phi = phi * (A @ weights(child, A))
    return phi


def worst_residual(b: np.ndarray, A: np.ndarray, n: int, theta: float = 1.0) -> float:
    """Largest ``|b·Φ(t) − θ^|t|/γ(t)|`` over the trees with exactly ``n`` nodes."""
    return max(abs(b @ weights(t, A) - theta ** nodes(t) / density(t)) for t in trees(n))


def test_tree_counts():
    assert [len(trees(n)) for n in range(1, 10)] == [1, 1, 2, 4, 9, 20, 48, 115, 286]


A12 = DOP853.A[:N_STAGES, :N_STAGES]


def test_nodes_are_row_sums():
    np.testing.assert_allclose(DOP853.A.sum(axis=1), DOP853.c, rtol=0, atol=1e-15)


@pytest.mark.parametrize("n", range(1, 9))
def test_solution_has_order_8(n):
    assert worst_residual(DOP853.b, A12, n) <= 1e-14


def test_solution_is_not_of_order_9():
    assert worst_residual(DOP853.b, A12, 9) > 1e-6


@pytest.mark.parametrize("name, order", [("e5", 5), ("e3", 3)])
def test_error_estimators(name, order):
    """``b − e`` are embedded solutions of orders 5 and 3 (and not one order more)."""
    b_hat = DOP853.b - getattr(DOP853, name)
    for n in range(1, order + 1):
        assert worst_residual(b_hat, A12, n) <= 1e-14, n
    assert worst_residual(b_hat, A12, order + 1) > 1e-5


def dense_weights(theta: float) -> np.ndarray:
    """``w(θ)`` with ``y(θ) = y₀ + h Σ w_j k_j``, from the r₀…r₇ form of the dense output."""
    n = DOP853.A.shape[0]
    unit = np.eye(n)
    r1 = np.zeros(n)
    r1[:N_STAGES] = DOP853.b
    r2 = unit[0] - r1
    r3 = r1 - unit[N_STAGES] - r2
    s = 1.0 - theta
    basis = [theta, theta * s, theta**2 * s, theta**2 * s**2, theta**3 * s**2,
             theta**3 * s**3, theta**4 * s**3]  # fmt: skip
    return sum(w * r for w, r in zip(basis, [r1, r2, r3, *DOP853.D], strict=True))


@pytest.mark.parametrize("theta", [0.1, 0.37, 0.5, 0.8, 1.0])
def test_dense_output_has_order_7(theta):
    w = dense_weights(theta)
    for n in range(1, 8):
        assert worst_residual(w, DOP853.A, n, theta) <= 1e-13, n
    if theta < 1.0:
        assert worst_residual(w, DOP853.A, 8, theta) > 1e-8


def test_dense_output_ends_at_the_solution():
    np.testing.assert_allclose(dense_weights(1.0)[:N_STAGES], DOP853.b, rtol=0, atol=1e-13)
    np.testing.assert_allclose(dense_weights(1.0)[N_STAGES:], 0.0, rtol=0, atol=1e-12)
