"""The simulator's DOP853 stepper on problems with known solutions, against scipy's DOP853."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rabbit_pin.sim.integrator import DOP853Stepper, ScipyDOP853Stepper

OMEGA = 3.0


def oscillator(t, y, out):
    """``x'' = −ω² x``: ``x = cos ωt``, ``v = −ω sin ωt`` from ``(1, 0)``."""
    out[0] = y[1]
    out[1] = -(OMEGA**2) * y[0]


def exact(t):
    return np.array([math.cos(OMEGA * t), -OMEGA * math.sin(OMEGA * t)])


def interval_ends(t_end, interval):
    if interval is None:
        return [t_end]
    return [interval * k for k in range(1, round(t_end / interval) + 1)]


def run(stepper, t_end, interval=None):
    """Integrate to ``t_end``, restarting at every ``interval``; the accepted steps per interval."""
    stepper.restart(0.0, exact(0.0))
    spans = []
    for i, t1 in enumerate(interval_ends(t_end, interval)):
        if i:
            stepper.restart(stepper.t, stepper.y)
        spans.append([])
        while stepper.t < t1:
            assert stepper.advance(t1), stepper.message
            spans[-1].append((stepper.t_old, stepper.t))
    return spans


@pytest.mark.parametrize("tol", [1e-6, 1e-9, 1e-12])
def test_global_error_follows_the_tolerance(tol):
    st = DOP853Stepper(oscillator, 2, tol, tol)
    run(st, 10.0)
    err = np.max(np.abs(st.y - exact(10.0)))
    print(f"tol {tol:g}: error at t = 10 s {err:.2e}, {st.counters}")
    assert err <= 100 * tol
    assert st.t == 10.0


def test_dense_output_is_as_accurate_as_the_steps():
    tol = 1e-10
    st = DOP853Stepper(oscillator, 2, tol, tol)
    st.restart(0.0, exact(0.0))
    worst = 0.0
    while st.t < 5.0:
        assert st.advance(5.0)
        for theta in (0.0, 0.2, 0.5, 0.9, 1.0):
            t = st.t_old + theta * (st.t - st.t_old)
            worst = max(worst, float(np.max(np.abs(st.dense(t) - exact(t)))))
        np.testing.assert_array_equal(st.dense(st.t_old), st._dense[0])  # y at the start
    print(f"dense output: worst error {worst:.2e}")
    assert worst <= 100 * tol
    assert st.counters.dense_outputs == st.counters.steps


def test_a_restart_costs_one_evaluation_and_keeps_the_step_size():
    st = DOP853Stepper(oscillator, 2, 1e-10, 1e-10)
    run(st, 1.0)
    h = st.h_next
    before = st.counters.evaluations
    st.restart(st.t, st.y)
    assert st.counters.evaluations == before + 1
    assert st.h_next == h  # no new first-step estimate
    assert st.advance(2.0)
    # one accepted step: 11 stages and the end point (no rejection at this tolerance)
    assert st.counters.rejected == 0
    assert st.counters.evaluations == before + 1 + 12


def test_an_interval_is_cut_into_equal_steps():
    st = DOP853Stepper(oscillator, 2, 1e-10, 1e-10)
    spans = run(st, 1.0, interval=0.05)
    for t1, steps in zip(interval_ends(1.0, 0.05), spans, strict=True):
        sizes = [b - a for a, b in steps]
        assert max(sizes) - min(sizes) <= 1e-15, (t1, sizes)
        assert steps[-1][1] == t1  # exactly on the interval's end
    assert sum(len(steps) for steps in spans) < 2 * len(spans)  # no sliver steps


def test_restarts_cost_far_fewer_evaluations_than_scipys():
    """The same 20 intervals: scipy's solver starts afresh (first-step estimate) each time."""
    ours = DOP853Stepper(oscillator, 2, 1e-10, 1e-10)
    run(ours, 1.0, interval=0.05)

    def f(t, y):
        out = np.empty(2)
        oscillator(t, y, out)
        return out

    ref = ScipyDOP853Stepper(f, 2, 1e-10, 1e-10)
    run(ref, 1.0, interval=0.05)
    print(f"ours {ours.counters}, scipy {ref.counters}")
    np.testing.assert_allclose(ours.y, exact(1.0), rtol=0, atol=1e-9)
    np.testing.assert_allclose(ref.y, exact(1.0), rtol=0, atol=1e-9)
    assert ours.counters.evaluations < 0.8 * ref.counters.evaluations


def test_a_region_of_nan_stops_the_integration_at_its_edge():
    """``f`` is NaN for ``t > 0.3``: the steps are rejected and shrink until none can be
    taken, at the edge (to the spacing of numbers there)."""

    def f(t, y, out):
        oscillator(t, y, out)
        if t > 0.3:
            out[:] = np.nan

    st = DOP853Stepper(f, 2, 1e-10, 1e-10)
    st.restart(0.0, exact(0.0))
    while st.advance(1.0):
        assert st.t <= 0.3
    assert 0.3 - 1e-12 <= st.t <= 0.3
    assert "step size fell below the spacing of floating-point numbers" in st.message
    np.testing.assert_allclose(st.y, exact(st.t), rtol=0, atol=1e-9)


def test_a_non_finite_start_is_refused():
    def f(t, y, out):
        out[:] = np.nan

    st = DOP853Stepper(f, 2, 1e-10, 1e-10)
    st.restart(0.0, exact(0.0))
    assert not st.advance(1.0)
    assert "not finite at the start" in st.message
