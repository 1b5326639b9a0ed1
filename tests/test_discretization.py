"""Tests of the linear torso model (39)-(40) and its transition matrices (53)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from rabbit_pin.discretization import (
    Transitions,
    linear_torso_system,
    transition_matrices,
    zero_order_hold,
)
from rabbit_pin.exceptions import ParameterError, ProblemError

TAU = 0.05
N = 8


def random_model(seed: int) -> tuple[float, np.ndarray, np.ndarray, float]:
    rng = np.random.default_rng(seed)
    a = float(rng.uniform(5.0, 15.0))
    L0 = rng.uniform(-2.0, 2.0, 4)
    L2 = rng.uniform(-2.0, 2.0, 4)
    c0 = float(rng.uniform(-1.0, 1.0))
    return a, L0, L2, c0


def integrate(
    A: np.ndarray, B: np.ndarray, d: np.ndarray, Z0: np.ndarray, v: np.ndarray, tau: float
) -> np.ndarray:
    """States at the sample instants under a piecewise-constant v (rows of ``v``)."""
    states = [Z0]
    Z = Z0
    for vj in v:
        sol = solve_ivp(
            lambda _t, z, vj=vj: A @ z + B @ vj + d,
            (0.0, tau),
            Z,
            method="DOP853",
            rtol=1e-12,
            atol=1e-14,
        )
        Z = sol.y[:, -1]
        states.append(Z)
    return np.array(states)


def test_structure_of_eq_40() -> None:
    a, L0, L2, c0 = random_model(0)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    rng = np.random.default_rng(1)
    Z = rng.standard_normal(10)
    v = rng.standard_normal(4)
    Zdot = A @ Z + B @ v + d
    q1, Xc, q1d, Xcd = Z[0], Z[1:5], Z[5], Z[6:10]
    np.testing.assert_allclose(Zdot[0], q1d, atol=1e-15)
    np.testing.assert_allclose(Zdot[1:5], Xcd, atol=1e-15)
    np.testing.assert_allclose(Zdot[5], a * q1 - L0 @ Xc + L2 @ v + c0, rtol=1e-14)
    np.testing.assert_allclose(Zdot[6:10], v, atol=1e-15)


def test_default_drift_is_zero() -> None:
    a, L0, L2, _ = random_model(2)
    _, _, d = linear_torso_system(a, L0, L2)
    np.testing.assert_array_equal(d, np.zeros(10))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_transitions_match_integration(seed: int) -> None:
    a, L0, L2, c0 = random_model(seed)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    tr = transition_matrices(Ad, Bd, N, dd)
    rng = np.random.default_rng(100 + seed)
    Z0 = 0.1 * rng.standard_normal(10)
    v = rng.standard_normal((N, 4))
    states = integrate(A, B, d, Z0, v, TAU)
    v_stacked = v.reshape(-1)
    for i in range(N + 1):
        pred = tr.Phi[i] @ Z0 + tr.Psi[i] @ v_stacked + tr.gamma[i]
        np.testing.assert_allclose(pred, states[i], rtol=0, atol=1e-9, err_msg=f"sample {i}")


@pytest.mark.parametrize("seed", [3, 4])
def test_each_input_column_matches_integration(seed: int) -> None:
    """Φ_i and Ψ_i column by column: unit initial states and unit input pulses."""
    a, L0, L2, _ = random_model(seed)
    A, B, d = linear_torso_system(a, L0, L2)
    n = 3
    tr = transition_matrices(*zero_order_hold(A, B, TAU)[:2], n)
    for col in range(10):
        Z0 = np.eye(10)[col]
        states = integrate(A, B, d, Z0, np.zeros((n, 4)), TAU)
        np.testing.assert_allclose(tr.Phi[n][:, col], states[n], atol=1e-9)
    for col in range(4 * n):
        v = np.eye(4 * n)[col].reshape(n, 4)
        states = integrate(A, B, d, np.zeros(10), v, TAU)
        np.testing.assert_allclose(tr.Psi[n][:, col], states[n], atol=1e-9)


def test_drift_term_matches_integration() -> None:
    a, L0, L2, c0 = random_model(5)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    tr = transition_matrices(Ad, Bd, N, dd)
    states = integrate(A, B, d, np.zeros(10), np.zeros((N, 4)), TAU)
    np.testing.assert_allclose(tr.gamma, states, rtol=0, atol=1e-9)
    assert np.abs(tr.gamma[N]).max() > 1e-3


def test_zero_order_hold_closed_forms() -> None:
    a, L0, L2, c0 = random_model(6)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    np.testing.assert_allclose(Ad, scipy.linalg.expm(A * TAU), rtol=1e-13, atol=1e-15)
    # Xc rows: double integrator under a ZOH.
    np.testing.assert_allclose(Bd[1:5], 0.5 * TAU**2 * np.eye(4), atol=1e-15)
    np.testing.assert_allclose(Bd[6:10], TAU * np.eye(4), atol=1e-15)
    _, _, dd0 = zero_order_hold(A, B, TAU)
    np.testing.assert_array_equal(dd0, np.zeros(10))


def test_semigroup_property() -> None:
    a, L0, L2, c0 = random_model(7)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    tr = transition_matrices(Ad, Bd, N, dd)
    for i in range(N + 1):
        for j in range(N + 1 - i):
            np.testing.assert_allclose(tr.Phi[i + j], tr.Phi[i] @ tr.Phi[j], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(tr.Phi[0], np.eye(10))


def test_psi_structure() -> None:
    a, L0, L2, _ = random_model(8)
    A, B, _ = linear_torso_system(a, L0, L2)
    Ad, Bd, _ = zero_order_hold(A, B, TAU)
    tr = transition_matrices(Ad, Bd, N)
    assert tr.Phi.shape == (N + 1, 10, 10)
    assert tr.Psi.shape == (N + 1, 10, 4 * N)
    assert tr.gamma.shape == (N + 1, 10)
    np.testing.assert_array_equal(tr.Psi[1][:, :4], Bd)
    for i in range(N + 1):
        np.testing.assert_array_equal(tr.Psi[i][:, 4 * i :], 0.0)
        for j in range(i):
            block = tr.Psi[i][:, 4 * j : 4 * j + 4]
            expected = np.linalg.matrix_power(Ad, i - 1 - j) @ Bd
            np.testing.assert_allclose(block, expected, rtol=1e-12, atol=1e-14)
    assert not tr.Phi.flags.writeable


@pytest.mark.parametrize("k", [0, 3, N - 1])
def test_stacked_prediction(k: int) -> None:
    a, L0, L2, c0 = random_model(9)
    A, B, d = linear_torso_system(a, L0, L2, c0)
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    tr = transition_matrices(Ad, Bd, N, dd)
    h = N - k
    S_z, S_v, s_d = tr.stacked(k)
    assert S_z.shape == (10 * h, 10)
    assert S_v.shape == (10 * h, 4 * h)
    assert s_d.shape == (10 * h,)
    rng = np.random.default_rng(k)
    Zk = rng.standard_normal(10)
    v = rng.standard_normal((h, 4))
    # Reference: the one-step recursion.
    Ad, Bd, dd = zero_order_hold(A, B, TAU, d)
    expected = []
    Z = Zk
    for vj in v:
        Z = Ad @ Z + Bd @ vj + dd
        expected.append(Z)
    pred = S_z @ Zk + S_v @ v.reshape(-1) + s_d
    np.testing.assert_allclose(pred, np.concatenate(expected), rtol=1e-12, atol=1e-12)
    # Terminal map of (54) equals the last block.
    Phi_h, Psi_h, gamma_h = tr.final(k)
    np.testing.assert_array_equal(Phi_h, S_z[-10:])
    np.testing.assert_array_equal(Psi_h, S_v[-10:])
    np.testing.assert_array_equal(gamma_h, s_d[-10:])


def test_stacked_with_shorter_step() -> None:
    a, L0, L2, _ = random_model(10)
    A, B, _ = linear_torso_system(a, L0, L2)
    tr = transition_matrices(*zero_order_hold(A, B, TAU)[:2], N)
    S_z, S_v, _ = tr.stacked(1, N=4)
    assert S_z.shape == (30, 10) and S_v.shape == (30, 12)
    with pytest.raises(ParameterError):
        tr.stacked(4, N=4)
    with pytest.raises(ParameterError):
        tr.stacked(0, N=N + 1)
    with pytest.raises(ParameterError):
        tr.final(-1)


def test_bad_inputs() -> None:
    a, L0, L2, _ = random_model(11)
    with pytest.raises(ProblemError):
        linear_torso_system(a, np.ones(3), L2)
    with pytest.raises(ProblemError):
        linear_torso_system(a, L0, np.ones((4, 1)))
    with pytest.raises(ProblemError):
        linear_torso_system(a, np.array([np.nan, 0, 0, 0]), L2)
    with pytest.raises(ParameterError):
        linear_torso_system(float("inf"), L0, L2)
    A, B, _ = linear_torso_system(a, L0, L2)
    with pytest.raises(ProblemError):
        zero_order_hold(A[:, :9], B, TAU)
    with pytest.raises(ProblemError):
        zero_order_hold(A, B[:9], TAU)
    with pytest.raises(ProblemError):
        zero_order_hold(A, B, TAU, np.zeros(9))
    Ad, Bd, _ = zero_order_hold(A, B, TAU)
    with pytest.raises(ProblemError):
        transition_matrices(Ad, Bd[:, :, None], 3)
    with pytest.raises(ProblemError):
        transition_matrices(Ad, Bd, 3, np.zeros(4))
    with pytest.raises(ParameterError):
        transition_matrices(Ad, Bd, 0)
    with pytest.raises(ParameterError):
        transition_matrices(Ad, Bd, 2.5)  # type: ignore[arg-type]


@pytest.mark.parametrize("tau", [0.0, -0.05, float("nan")])
def test_nonpositive_tau_raises(tau: float) -> None:
    A, B, _ = linear_torso_system(*random_model(12)[:3])
    with pytest.raises(ParameterError):
        zero_order_hold(A, B, tau)


def test_transitions_is_frozen() -> None:
    A, B, _ = linear_torso_system(*random_model(13)[:3])
    tr = transition_matrices(*zero_order_hold(A, B, TAU)[:2], 2)
    assert isinstance(tr, Transitions)
    assert tr.horizon == 2 and tr.state_dim == 10 and tr.input_dim == 4
    with pytest.raises(AttributeError):
        tr.Phi = tr.Phi  # type: ignore[misc]


def test_free_and_forced_responses_are_the_stacked_prediction():
    """``free`` + ``forced`` equal ``S_z Z + s_d + S_v ṽ`` of ``stacked``, at every k."""
    rng = np.random.default_rng(4)
    nx, m, n = 4, 2, 6
    A = np.eye(nx) + 0.1 * rng.standard_normal((nx, nx))
    B = rng.standard_normal((nx, m))
    d = rng.standard_normal(nx)
    tr = transition_matrices(A, B, n, d)
    for k in range(n):
        z = rng.standard_normal(nx)
        v = rng.standard_normal(m * (n - k))
        S_z, S_v, s_d = tr.stacked(k)
        np.testing.assert_allclose(tr.free(k, z).reshape(-1), S_z @ z + s_d, atol=1e-13)
        np.testing.assert_allclose(tr.forced(k, v).reshape(-1), S_v @ v, atol=1e-13)
