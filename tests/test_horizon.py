"""The QP (54) as built once per controller: its cost against an explicit sum, the states
inside a hold, and the residual's response."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import solve_ivp

from rabbit_pin.gait import GaitParameters
from rabbit_pin.horizon import HorizonCost, Prediction
from rabbit_pin.linear_model import linearize_torso


@pytest.fixture(scope="module")
def lm(dyn):
    return linearize_torso(dyn)


def _continuous(lm):
    """(39)-(40) written out here, not taken from the library."""
    A = np.zeros((10, 10))
    A[0, 5] = 1.0
    A[1:5, 6:10] = np.eye(4)
    A[5, 0] = lm.a
    A[5, 1:5] = -lm.L0
    B = np.zeros((10, 4))
    B[5] = lm.L2
    B[6:10] = np.eye(4)
    d = np.zeros(10)
    d[5] = lm.c0
    return A, B, d


def _step(A, B, d, tau):
    M = np.zeros((15, 15))
    M[:10, :10], M[:10, 10:14], M[:10, 14] = A, B, d
    E = scipy.linalg.expm(M * tau)
    return E[:10, :10], E[:10, 10:14], E[:10, 14]


@pytest.mark.parametrize(("tau", "k"), [(0.05, 0), (0.05, 7), (0.05, 13), (0.05, 23),
                                         (0.025, 0), (0.025, 5), (0.025, 30)])
@pytest.mark.parametrize("has_before", [True, False])
def test_cost_is_the_explicit_sum_of_54(lm, tau, k, has_before):
    """½xᵀPx + cᵀx equals half the cost (54) summed term by term against the reference,
    up to a constant: compared as differences between random input sequences. With
    τ = 25 ms (N = 48) later holds share inputs (move blocking): the explicit sum runs over
    the holds, each with its segment's input."""
    gait = GaitParameters(sample_time=tau)
    if not has_before and k != 0:
        pytest.skip("only the first sample of a step can have no input before it")
    pred = Prediction.build(lm, gait)
    cost = HorizonCost.build(pred, gait)
    N = gait.samples_per_step
    n = N - k
    rng = np.random.default_rng(k)
    z = 0.1 * rng.standard_normal(10)
    target = 0.2 * rng.standard_normal((n, 10))
    target[:, 5:] = 0.0
    target[:-1, 0] = 0.0
    v_ref = rng.standard_normal((n, 4))
    v_before = rng.standard_normal(4) if has_before else None
    index = k if has_before else N
    Ad, Bd, dd = _step(*_continuous(lm), tau)
    w = np.zeros(10)
    w[0] = gait.torso_weight * tau
    w[1:5] = gait.tracking_weight * tau
    w_f = np.r_[np.full(5, gait.terminal_position_weight),
                np.full(5, gait.terminal_velocity_weight)]

    seg = cost.segments[index]
    assert (seg.count == n) == (N <= 24)

    def explicit(x: np.ndarray) -> float:
        V = x.reshape(-1, 4)[seg.of_hold]  # the input of every hold
        Z, total = z.copy(), 0.0
        for j in range(n):
            Z = Ad @ Z + Bd @ V[j] + dd
            W = w + (w_f if j == n - 1 else 0.0)
            total += (Z - target[j]) @ (W * (Z - target[j]))
        total += gait.input_weight * tau * np.sum((V - v_ref) ** 2)
        prev = v_before
        for j in range(n):
            if prev is not None:
                total += gait.smoothing_weight / tau * np.sum((V[j] - prev) ** 2)
            prev = V[j]
        return float(total)

    S_z, S_v, s_d = pred.transitions.stacked(k)
    free = S_z @ z + s_d
    c = cost.linear_term(index, free, target.reshape(-1), v_ref.reshape(-1), v_before)
    P = cost.hessian[index]

    def qp(x: np.ndarray) -> float:
        return float(0.5 * x @ P @ x + c @ x)

    m = 4 * seg.count
    x0 = rng.standard_normal(m)
    for _ in range(3):
        x1 = rng.standard_normal(m)
        lhs = qp(x1) - qp(x0)
        rhs = 0.5 * (explicit(x1) - explicit(x0))
        # measured: at most 2.7e-13 relative (the cost differences are of order 1e3 … 1e7)
        assert abs(lhs - rhs) <= 1e-9 * abs(rhs), (lhs, rhs)
    rhs = rng.standard_normal(m)
    np.testing.assert_allclose(cost.solve(index, rhs), np.linalg.solve(P, rhs), rtol=1e-6,
                               atol=1e-9 * np.abs(np.linalg.solve(P, rhs)).max())


def test_hold_states_follow_the_linear_model(lm):
    gait = GaitParameters()
    pred = Prediction.build(lm, gait)
    A, B, d = _continuous(lm)
    rng = np.random.default_rng(1)
    z, v, r = 0.1 * rng.standard_normal(10), rng.standard_normal(4), 0.7
    states = pred.hold_states(z, v, r)

    def f(t, y):
        dz = A @ y + B @ v + d
        dz[5] += r
        return dz

    ts = pred.fractions * gait.sample_time
    sol = solve_ivp(f, (0.0, ts[-1]), z, t_eval=ts, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(states, sol.y.T, atol=1e-11)


def test_residual_profile_response(lm):
    """A residual linear between the collocation points: the hat-function responses."""
    gait = GaitParameters()
    pred = Prediction.build(lm, gait)
    A, B, d = _continuous(lm)
    rng = np.random.default_rng(2)
    z, v = 0.1 * rng.standard_normal(10), rng.standard_normal(4)
    r_nodes = rng.standard_normal(pred.fractions.size)
    ts = pred.fractions * gait.sample_time
    states = pred.hold_states(z, v, r_nodes)

    def f(t, y):
        dz = A @ y + B @ v + d
        dz[5] += np.interp(t, ts, r_nodes)
        return dz

    sol = solve_ivp(f, (0.0, ts[-1]), z, t_eval=ts, rtol=1e-12, atol=1e-14, max_step=1e-4)
    np.testing.assert_allclose(states, sol.y.T, atol=1e-11)


def test_residual_transitions_predict_a_held_residual(lm):
    gait = GaitParameters()
    pred = Prediction.build(lm, gait)
    A, B, d = _continuous(lm)
    N, tau = gait.samples_per_step, gait.sample_time
    rng = np.random.default_rng(3)
    z, V, r = 0.1 * rng.standard_normal(10), rng.standard_normal((N, 4)), rng.standard_normal(N)
    S_z, S_v, s_d = pred.transitions.stacked(0)
    S_r = pred.residual.stacked(0).S_v
    pred_states = (S_z @ z + s_d + S_v @ V.reshape(-1) + S_r @ r).reshape(N, 10)
    Z = z.copy()
    for j in range(N):
        drive = B @ V[j] + d + np.eye(10)[5] * r[j]
        sol = solve_ivp(lambda t, y, drive=drive: A @ y + drive, (0.0, tau), Z,
                        rtol=1e-12, atol=1e-14)
        Z = sol.y[:, -1]
        np.testing.assert_allclose(pred_states[j], Z, atol=1e-9 * (1 + np.abs(Z).max()))


@pytest.mark.parametrize(("N", "k"), [(24, 0), (24, 9), (48, 0), (48, 3), (240, 0), (240, 117),
                                      (240, 239)])
def test_segments_cover_the_remaining_holds_once(N, k):
    from rabbit_pin.horizon import MAX_SEGMENTS, Segments

    seg = Segments.at(k, N)
    assert seg.start[0] == k and seg.stop[0] == k + 1  # the applied hold alone
    np.testing.assert_array_equal(seg.start[1:], seg.stop[:-1])
    assert seg.stop[-1] == N
    assert seg.count <= MAX_SEGMENTS + 1
    if N <= MAX_SEGMENTS:
        assert seg.count == N - k
    assert seg.of_hold.size == N - k
    x = np.arange(4 * seg.count, dtype=float)
    np.testing.assert_array_equal(seg.gather(seg.expand(x)), x)


@pytest.mark.parametrize("tau", [0.05, 0.025, 0.005])
def test_blocked_sensitivity_is_the_prediction_of_the_expanded_inputs(lm, tau):
    from rabbit_pin.horizon import Segments, blocked_sensitivity

    gait = GaitParameters(sample_time=tau)
    N = gait.samples_per_step
    pred = Prediction.build(lm, gait)
    rng = np.random.default_rng(4)
    for k in (0, 1, N // 2, N - 1):
        seg = Segments.at(k, N)
        x = rng.standard_normal(4 * seg.count)
        S_v = pred.transitions.stacked(k).S_v
        np.testing.assert_allclose(blocked_sensitivity(pred, seg, k, N) @ x,
                                   S_v @ seg.expand(x).reshape(-1), atol=1e-12)


@pytest.mark.parametrize("tau", [0.05, 0.1])
def test_one_hold_segments_share_index_0s_sensitivity_exactly(lm, tau):
    """With one hold per segment (N ≤ 24) the system's time invariance makes index k's
    ``∂(Z_{k+1} … Z_N)/∂x`` the trailing block of index 0's: the cost keeps views of that
    one matrix, and they equal the blocked sensitivity computed for k, to the last bit."""
    from rabbit_pin.horizon import blocked_sensitivity

    gait = GaitParameters(sample_time=tau)
    pred = Prediction.build(lm, gait)
    cost = HorizonCost.build(pred, gait)
    N = gait.samples_per_step
    for k in range(1, N):
        S = cost.sensitivity[k]
        assert S.base is not None and np.shares_memory(S, cost.sensitivity[0])
        assert np.array_equal(S, blocked_sensitivity(pred, cost.segments[k], k, N))
        assert not S.flags.writeable
