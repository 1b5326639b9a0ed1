"""Tests of the cubic references (21)-(22) and the torso response (23)-(27)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad_vec, solve_ivp

from rabbit_pin.exceptions import ParameterError, ProblemError
from rabbit_pin.reference import (
    CubicReference,
    StepReference,
    basis_matrix,
    boundary_inverse,
    boundary_matrix,
    cubic_basis,
    stack_boundary,
    torso_response,
)


def random_boundary(seed: int) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    return tuple(0.3 * rng.standard_normal(4) for _ in range(4))


def random_model(seed: int) -> tuple[float, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return float(rng.uniform(5.0, 15.0)), rng.uniform(-2, 2, 4), rng.uniform(-2, 2, 4)


@pytest.mark.parametrize("seed,t0,tf", [(0, 0.0, 1.2), (1, 3.6, 4.8), (2, -0.5, 0.1)])
def test_cubic_meets_boundary_conditions(seed: int, t0: float, tf: float) -> None:
    x0, xd0, xf, xdf = random_boundary(seed)
    ref = CubicReference.from_boundary(x0, xd0, xf, xdf, t0, tf)
    np.testing.assert_allclose(ref.position(t0), x0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.velocity(t0), xd0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.position(tf), xf, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref.velocity(tf), xdf, rtol=0, atol=1e-12)


def test_boundary_ordering_is_by_quantity() -> None:
    x0, xd0, xf, xdf = random_boundary(3)
    X = stack_boundary(x0, xd0, xf, xdf)
    np.testing.assert_array_equal(X[0:4], x0)
    np.testing.assert_array_equal(X[4:8], xd0)
    np.testing.assert_array_equal(X[8:12], xf)
    np.testing.assert_array_equal(X[12:16], xdf)
    ref = CubicReference.from_boundary(x0, xd0, xf, xdf, 1.0, 2.0)
    np.testing.assert_array_equal(ref.boundary, X)
    # Coefficients are by component: c[4 j + r] is the r-th derivative at t0.
    C = ref.coefficients.reshape(4, 4)
    np.testing.assert_allclose(C[:, 0], x0, atol=1e-15)
    np.testing.assert_allclose(C[:, 1], xd0, atol=1e-15)
    np.testing.assert_allclose(C[:, 2], ref.acceleration(1.0), atol=1e-13)


@pytest.mark.parametrize("t0,tf", [(0.0, 1.2), (10.0, 10.05), (2.0, 7.0)])
def test_psi_is_inverse_of_boundary_matrix(t0: float, tf: float) -> None:
    M = boundary_matrix(t0, tf)
    Psi = boundary_inverse(t0, tf)
    np.testing.assert_allclose(Psi @ M, np.eye(16), atol=1e-10)
    np.testing.assert_allclose(M @ Psi, np.eye(16), atol=1e-10)
    np.testing.assert_allclose(Psi, np.linalg.inv(M), rtol=1e-10, atol=1e-10)
    # Rows of M are (Phi(t0); Phidot(t0); Phi(tf); Phidot(tf)).
    T = tf - t0
    np.testing.assert_array_equal(M[0:4], basis_matrix(0.0))
    np.testing.assert_array_equal(M[4:8], basis_matrix(0.0, 1))
    np.testing.assert_array_equal(M[8:12], basis_matrix(T))
    np.testing.assert_array_equal(M[12:16], basis_matrix(T, 1))


def test_basis_matrix_is_block_diagonal() -> None:
    s = 0.7
    Phi = basis_matrix(s)
    phi = np.array([1.0, s, s**2 / 2, s**3 / 6])
    np.testing.assert_allclose(Phi, np.kron(np.eye(4), phi), atol=1e-15)
    np.testing.assert_allclose(cubic_basis(s, 1), [0.0, 1.0, s, s**2 / 2], atol=1e-15)
    np.testing.assert_allclose(cubic_basis(s, 2), [0.0, 0.0, 1.0, s], atol=1e-15)
    np.testing.assert_allclose(cubic_basis(s, 4), np.zeros(4), atol=0)


def test_position_equals_paper_formula() -> None:
    """X_c(t) = Phi(t) Psi X, eq. (21), at a few times."""
    x0, xd0, xf, xdf = random_boundary(4)
    t0, tf = 0.3, 1.5
    ref = CubicReference.from_boundary(x0, xd0, xf, xdf, t0, tf)
    Psi = boundary_inverse(t0, tf)
    X = stack_boundary(x0, xd0, xf, xdf)
    for t in np.linspace(t0, tf, 5):
        np.testing.assert_allclose(ref.position(t), basis_matrix(t - t0) @ Psi @ X, atol=1e-14)


def test_vectorised_and_derivatives_by_finite_differences() -> None:
    x0, xd0, xf, xdf = random_boundary(5)
    t0, tf = 0.0, 1.2
    ref = CubicReference.from_boundary(x0, xd0, xf, xdf, t0, tf)
    t = np.linspace(t0, tf, 11)
    assert ref.position(t).shape == (11, 4)
    assert ref.position(np.ones((2, 3))).shape == (2, 3, 4)
    h = 1e-5
    fd_vel = (ref.position(t + h) - ref.position(t - h)) / (2 * h)
    fd_acc = (ref.velocity(t + h) - ref.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(ref.velocity(t), fd_vel, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ref.acceleration(t), fd_acc, rtol=0, atol=1e-8)
    # Cubic: acceleration is affine in t.
    acc = ref.acceleration(t)
    np.testing.assert_allclose(np.diff(acc, 2, axis=0), 0.0, atol=1e-12)


def b_of_t(a: float, L0: np.ndarray, L2: np.ndarray, t0: float, tf: float, t: float) -> np.ndarray:
    """B(t) of eq. (24), with the corrected (23)."""
    Psi = boundary_inverse(t0, tf)
    s = t - t0
    row = (-L0 @ basis_matrix(s) + L2 @ basis_matrix(s, 2)) @ Psi
    return np.vstack([np.zeros(16), row])


@pytest.mark.parametrize("seed,t0,tf", [(0, 0.0, 1.2), (1, 2.0, 2.6)])
def test_bbar_matches_quadrature_of_eq_27(seed: int, t0: float, tf: float) -> None:
    a, L0, L2 = random_model(seed)
    Abar, Bbar = torso_response(a, L0, L2, t0, tf)
    A = np.array([[0.0, 1.0], [a, 0.0]])
    integral, err = quad_vec(
        lambda t: scipy.linalg.expm(A * (tf - t)) @ b_of_t(a, L0, L2, t0, tf, t),
        t0,
        tf,
        epsabs=1e-13,
        epsrel=1e-12,
    )
    scale = max(1.0, float(np.abs(integral).max()))
    np.testing.assert_allclose(Bbar, integral, rtol=0, atol=1e-10 * scale)
    np.testing.assert_allclose(Abar, scipy.linalg.expm(A * (tf - t0)), rtol=1e-13, atol=1e-14)


@pytest.mark.parametrize("seed", [2, 3])
def test_torso_response_matches_integration_of_eq_24(seed: int) -> None:
    """Integrate (20) with X_c following the cubic, and compare with (25)."""
    a, L0, L2 = random_model(seed)
    x0, xd0, xf, xdf = random_boundary(seed)
    t0, tf = 0.4, 1.6
    ref = CubicReference.from_boundary(x0, xd0, xf, xdf, t0, tf)
    rng = np.random.default_rng(seed)
    theta0 = 0.05 * rng.standard_normal(2)

    def rhs(t: float, th: np.ndarray) -> np.ndarray:
        q1dd = a * th[0] - L0 @ ref.position(t) + L2 @ ref.acceleration(t)
        return np.array([th[1], q1dd])

    sol = solve_ivp(rhs, (t0, tf), theta0, method="DOP853", rtol=1e-12, atol=1e-14)
    Abar, Bbar = torso_response(a, L0, L2, t0, tf)
    predicted = Abar @ theta0 + Bbar @ ref.boundary
    np.testing.assert_allclose(predicted, sol.y[:, -1], rtol=0, atol=1e-9)


def test_torso_response_depends_only_on_duration() -> None:
    a, L0, L2 = random_model(4)
    A1, B1 = torso_response(a, L0, L2, 0.0, 1.2)
    A2, B2 = torso_response(a, L0, L2, 5.0, 6.2)
    np.testing.assert_allclose(A1, A2, rtol=1e-12)
    np.testing.assert_allclose(B1, B2, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("t0,tf", [(1.0, 1.0), (1.0, 0.5), (0.0, float("nan"))])
def test_bad_interval_raises(t0: float, tf: float) -> None:
    x0, xd0, xf, xdf = random_boundary(6)
    with pytest.raises(ParameterError):
        CubicReference.from_boundary(x0, xd0, xf, xdf, t0, tf)
    with pytest.raises(ParameterError):
        boundary_inverse(t0, tf)
    with pytest.raises(ParameterError):
        torso_response(10.0, np.ones(4), np.ones(4), t0, tf)


def test_bad_shapes_raise() -> None:
    x0, xd0, xf, xdf = random_boundary(7)
    with pytest.raises(ProblemError):
        CubicReference.from_boundary(x0[:3], xd0, xf, xdf, 0.0, 1.0)
    with pytest.raises(ProblemError):
        stack_boundary(x0, xd0, xf, np.full(4, np.inf))
    with pytest.raises(ProblemError):
        torso_response(10.0, np.ones(5), np.ones(4), 0.0, 1.0)


def random_states(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Two controller states Z = (q1, Xc, q1dot, Xcdot), for the ends of a step."""
    rng = np.random.default_rng(seed)
    return 0.3 * rng.standard_normal(10), 0.3 * rng.standard_normal(10)


def test_step_reference_is_the_cubic_plus_the_swing_knee_bump() -> None:
    """Xc_ref(t) = cubic(t) + b sin²(πt/t_f) on the swing knee (Xc index 3); rate and
    acceleration are its time derivatives; the ends still meet (22)."""
    z0, zf = random_states(8)
    tf, b = 1.2, 0.25
    ref = StepReference.between(z0, zf, tf, b)
    cubic = CubicReference.from_boundary(z0[1:5], z0[6:10], zf[1:5], zf[6:10], 0.0, tf)
    t = np.linspace(0.0, tf, 13)
    bump = np.zeros((t.size, 4))
    bump[:, 3] = b * np.sin(np.pi * t / tf) ** 2
    np.testing.assert_allclose(ref.position(t), cubic.position(t) + bump, rtol=0, atol=1e-14)
    h = 1e-5
    fd_vel = (ref.position(t + h) - ref.position(t - h)) / (2 * h)
    fd_acc = (ref.velocity(t + h) - ref.velocity(t - h)) / (2 * h)
    np.testing.assert_allclose(ref.velocity(t), fd_vel, rtol=0, atol=1e-8)
    np.testing.assert_allclose(ref.acceleration(t), fd_acc, rtol=0, atol=1e-7)
    for got, want in [(ref.position(0.0), z0[1:5]), (ref.velocity(0.0), z0[6:10]),
                      (ref.position(tf), zf[1:5]), (ref.velocity(tf), zf[6:10])]:
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", [5, 6])
def test_torso_end_state_with_the_bump_matches_integration(seed: int) -> None:
    """Θ(t_f) of (20), q1'' = a q1 − L0·Xc + L2·Xc'' + c0, driven by the bumped reference:
    integrated with DOP853 and compared with StepReference.torso_end_state."""
    a, L0, L2 = random_model(seed)
    c0 = 0.3
    z0, zf = random_states(seed)
    ref = StepReference.between(z0, zf, 1.2, 0.25)
    theta0 = z0[[0, 5]]

    def rhs(t: float, th: np.ndarray) -> np.ndarray:
        return np.array([th[1], a * th[0] - L0 @ ref.position(t) + L2 @ ref.acceleration(t) + c0])

    sol = solve_ivp(rhs, (0.0, 1.2), theta0, method="DOP853", rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(ref.torso_end_state(a, L0, L2, c0, theta0), sol.y[:, -1],
                               rtol=0, atol=1e-9)
