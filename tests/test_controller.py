"""The per-sample QP (54): its rows against direct computations, the plant inside the
applied hold, softening and fallback, and a target already reached."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.controller import ChemoriController
from rabbit_pin.conventions import NZ1, pinned_configuration, state_from_z, z_from_state
from rabbit_pin.gait import GaitParameters
from rabbit_pin.pinned import LAM_N, LAM_T, TORQUES
from rabbit_pin.qp import QuadraticProgram
from rabbit_pin.rows import CLEARANCE_SCALE, RANGE_SCALE, ROW_NAMES
from rabbit_pin.scenario import standing_start
from rabbit_pin.slp import FEASIBILITY


@pytest.fixture()
def started(biped):
    gait = GaitParameters()
    ctl = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    ctl.start_step(0, 0.0, q0, v0, stance)
    return ctl, q0, v0, stance


def _capture(ctl):
    """Record the QPs (54) the controller solves (PIQP sees their duals)."""
    seen: list[QuadraticProgram] = []
    solve = ctl._solve_problem

    def spy(k, problem, index, soften=True):
        seen.append(problem)
        return solve(k, problem, index, soften)

    ctl._solve_problem = spy
    return seen


def test_rows_are_the_physical_quantities_at_their_linearisation_point(started, dyn):
    """Every row of the layout, at the point where it was linearised, is the quantity it
    names, computed here from the floating-base model (not from the chain)."""
    ctl, q0, v0, stance = started
    rows = ctl.rows[stance]
    rng = np.random.default_rng(4)
    z = np.concatenate([0.1 * rng.standard_normal(NZ1), 0.3 * rng.standard_normal(NZ1)])
    v = rng.standard_normal(4)
    pts = ctl._points(ctl.chains[stance], np.concatenate([z, v])[None],
                      ctl._clearance_profile(np.array([0.3])))
    block = rows.block(pts)
    values = block.values(z[None], v[None])[0]
    q, K_prime = pinned_configuration(ctl.biped, dyn.data, z[:NZ1], stance, 0.0)
    sol = dyn.pinned_inverse_dynamics(q, K_prime @ z[NZ1:], v, stance)
    lam_n, lam_t = sol.lam
    mg = ctl.biped.total_mass * ctl.biped.gravity
    am = ctl.gait.alpha * ctl.gait.mu0
    height = dyn.foot_position(q, 1 - stance)[1]
    expected = np.concatenate([
        [(lam_t - am * lam_n) / mg, (-lam_t - am * lam_n) / mg, lam_n / mg],
        sol.u / ctl.limits[stance].effort,
        [height / CLEARANCE_SCALE],
        z[1:NZ1] / RANGE_SCALE,
    ])
    assert len(ROW_NAMES) == expected.size
    np.testing.assert_allclose(values, expected, atol=1e-9)


def test_rows_are_first_order_in_the_state(started):
    """Away from the linearisation point the rows err by O(|δ|²): halving δ quarters it."""
    ctl, _, _, stance = started
    rows, chain = ctl.rows[stance], ctl.chains[stance]
    rng = np.random.default_rng(8)
    z = np.concatenate([0.1 * rng.standard_normal(NZ1), 0.3 * rng.standard_normal(NZ1)])
    v = rng.standard_normal(4)
    direction = rng.standard_normal(2 * NZ1)
    pts = ctl._points(chain, np.concatenate([z, v])[None], ctl._clearance_profile(np.array([0.3])))
    block = rows.block(pts)
    errors = []
    for eps in (1e-2, 5e-3):
        zz = z + eps * direction
        exact = ctl._points(chain, np.concatenate([zz, v])[None],
                           ctl._clearance_profile(np.array([0.3])))
        exact_values = rows.block(exact).values(zz[None], v[None])[0]
        errors.append(np.abs(block.values(zz[None], v[None])[0] - exact_values)[:8].max())
    assert errors[1] / errors[0] < 0.3, errors


def test_the_plant_keeps_the_rows_all_through_the_applied_hold(started):
    """Integrate the model's own pinned dynamics over the first hold with the input the QP
    returns (RK4, 200 steps) and check the constraints at every one of its 201 points."""
    ctl, q0, v0, stance = started
    v_k = ctl.update(0, 0.0, q0, v0, stance)
    chain, g = ctl.chains[stance], ctl.gait
    z = z_from_state(ctl.biped, q0, v0, stance)

    def f(zz):
        y = chain.outputs(zz, v_k)
        return np.concatenate([zz[NZ1:], [y[0]], v_k])

    h = g.sample_time / 200
    am, mg = g.alpha * g.mu0, ctl.biped.total_mass * ctl.biped.gravity
    limits = ctl.limits[stance]
    for i in range(201):
        y = chain.outputs(z, v_k)
        lam_n, lam_t = y[LAM_N], y[LAM_T]
        assert abs(lam_t) <= am * lam_n + 1e-3 * lam_n, (i, lam_t / lam_n)
        assert lam_n >= g.min_normal_force_ratio * mg - 1e-6 * mg
        assert np.all(np.abs(y[TORQUES]) <= limits.effort)
        assert np.all(z[1:NZ1] >= limits.lower) and np.all(z[1:NZ1] <= limits.upper)
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_a_resting_swing_foot_is_lifted_not_pushed_into_the_ground(started):
    ctl, q0, v0, stance = started
    assert ctl._plan.lift is not None  # both feet start on the ground
    v_k = ctl.update(0, 0.0, q0, v0, stance)
    z = z_from_state(ctl.biped, q0, v0, stance)
    height, rate, ab = ctl.chains[stance].swing_foot_lift(z, v_k)
    assert abs(height) < 1e-9 and abs(rate) < 1e-9
    assert ab[0] + ab[1:] @ v_k >= -1e-9  # its vertical acceleration


@pytest.mark.parametrize("required", [0.0, 1.0], ids=["none", "1 m/s2"])
def test_the_lift_row_is_held_by_the_first_input(biped, required):
    """The lift row enters the first QP and binds when it must. On the default start the
    answer lifts the foot anyway (0.27 m/s²); asking for z̈ ≥ 1 m/s² (the row's constant
    shifted) makes it bind: z̈ = 1 m/s² to the QP's precision, where without it z̈ < 1."""
    def first_input(lift_shift: float | None):
        gait = GaitParameters()
        ctl = ChemoriController(biped, gait)
        _, q0, v0, stance = standing_start(ctl.dyn, gait)
        ctl.start_step(0, 0.0, q0, v0, stance)
        plan = ctl._plan
        assert plan.lift is not None
        plan.lift = None if lift_shift is None else plan.lift - np.r_[lift_shift, np.zeros(4)]
        v_k = ctl.update(0, 0.0, q0, v0, stance)
        z = z_from_state(biped, q0, v0, stance)
        _, _, ab = ctl.chains[stance].swing_foot_lift(z, v_k)
        return float(ab[0] + ab[1:] @ v_k)

    free = first_input(None)
    held = first_input(required)
    assert held >= required - 1e-9
    if free < required:  # the row binds
        assert held == pytest.approx(required, abs=1e-6)
    else:
        assert held == pytest.approx(free, abs=1e-9)
    assert required == 0.0 or free < required  # the 1 m/s² case does bind


def test_softened_problem_equals_hard_one_when_feasible(started):
    """The exact penalty leaves a feasible problem unchanged: same optimal cost, every hard
    row satisfied, slacks zero."""
    ctl, q0, v0, stance = started
    seen = _capture(ctl)
    ctl.update(0, 0.0, q0, v0, stance)
    hard = seen[-1]
    assert hard.G is not None and hard.G.shape[0] > 0
    x_hard = ctl._solve_problem(0, hard, ctl.cost.hessian.index(hard.P))
    soft = ctl.soft_workspace.solve(ctl._softened(hard))
    assert soft.found
    x_soft = soft.x[: hard.n]
    f_hard, f_soft = hard.objective(x_hard), hard.objective(x_soft)
    assert abs(f_soft - f_hard) <= 1e-8 * abs(f_hard), (f_hard, f_soft)
    assert np.all(hard.G @ x_soft <= hard.h_u + 1e-6)
    assert np.all(hard.G @ x_soft >= hard.h_l - 1e-6)
    assert np.max(soft.x[hard.n :]) < 1e-6  # slacks unused


def test_infeasible_qp_is_softened_and_recorded(started):
    """Contradictory rows (v0 >= 1 and v0 <= -1): the hard QP fails, the softened one
    answers, and the event is recorded; never silent."""
    ctl, q0, v0, stance = started
    seen = _capture(ctl)
    ctl.update(0, 0.0, q0, v0, stance)
    hard = seen[-1]
    extra = np.zeros((2, hard.n))
    extra[0, 0] = extra[1, 0] = 1.0
    bad = QuadraticProgram(
        P=hard.P,
        c=hard.c,
        G=np.vstack([hard.G, extra]),
        h_l=np.concatenate([hard.h_l, [1.0, -np.inf]]),
        h_u=np.concatenate([hard.h_u, [np.inf, -1.0]]),
    )
    n_events, n_soft = len(ctl.events), ctl.stats.softened
    x = ctl._solve_problem(0, bad, 0)
    assert x is not None and np.all(np.isfinite(x))
    assert ctl.stats.softened == n_soft + 1
    assert ctl.events[n_events].kind == "softened"
    assert abs(x[0]) < 1.0 + 1e-6  # the compromise between the two contradictory rows


def test_target_already_reached_needs_no_correction(biped):
    """At the last sample, a state that the reference input carries exactly onto ``Zf``
    (in the linear model, uncorrected) gets that reference input back: the terminal,
    tracking, torso, input and smoothness terms are all at their minimum there."""
    gait = GaitParameters(correct_prediction=False)
    ctl = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    ctl.start_step(0, 0.0, q0, v0, stance)
    k = ctl.N - 1
    tr = ctl.transitions
    plan = ctl._plan
    v_ref = plan.v_ref[k]
    z_k = np.linalg.solve(tr.Phi[1], ctl.final_state.z - tr.Psi[1, :, :4] @ v_ref - tr.gamma[1])
    plan.xc_ref[k + 1] = ctl.final_state.z[1:5]  # the reference ends at Zf
    plan.v_before = v_ref.copy()
    plan.lift = None
    q, v = state_from_z(biped, ctl.dyn.data, z_k, stance)
    v_k = ctl.update(k, k * gait.sample_time, q, v, stance)
    np.testing.assert_allclose(v_k, v_ref, atol=1e-7)
    np.testing.assert_allclose(ctl.predicted_final_state(k, z_k, v_k), ctl.final_state.z,
                               atol=1e-8)



def test_rows_infeasible_along_the_plan_are_replanned_not_softened(biped):
    """At 0.25 m/s the rows linearised along the first plan (the QP without rows) admit
    no input at sample 0; the SLP finds inputs that meet every row on the nonlinear
    model, the QP solved along them is feasible, and nothing is softened."""
    gait = GaitParameters(speed=0.25)
    ctl = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    ctl.start_step(0, 0.0, q0, v0, stance)
    ctl.update(0, 0.0, q0, v0, stance)
    kinds = [e.kind for e in ctl.events]
    assert kinds == ["replanned"] and "rows met" in ctl.events[0].detail
    assert ctl.stats.softened == 0 and ctl.stats.fallbacks == 0 and ctl.stats.replans == 1
    # the QP's answer meets every row, re-linearised at it (the terminal state is a cost)
    plan = ctl._plan
    z = z_from_state(biped, q0, v0, stance)
    x = ctl.cost.segments[ctl._cost_index(0, plan)].gather(plan.V)
    assert ctl.row_linearisation(0, z, plan)(x).violation().max() <= FEASIBILITY


def _rows_at_sample(ctl, q0, v0, stance):
    """The controller's row sets at sample 0 and the QP's answer there."""
    seen = []
    rows_of = ctl._rows

    def spy(*args, **kwargs):
        seen.append(rows_of(*args, **kwargs))
        return seen[-1]

    ctl._rows = spy
    v_k = ctl.update(0, 0.0, q0, v0, stance)
    ctl._rows = rows_of
    plan = ctl._plan
    x = ctl.cost.segments[ctl._cost_index(0, plan)].gather(plan.V)
    return seen[-1], x, v_k


def test_row_values_and_linear_forms_are_the_same_rows(started):
    """The values the screening and the broken-row check read (``values``) are the linear
    forms PIQP holds (``linear_forms``) evaluated at the same inputs, row for row."""
    ctl, q0, v0, stance = started
    rows, x, _ = _rows_at_sample(ctl, q0, v0, stance)
    rng = np.random.default_rng(2)
    for trial in (x, x + 0.1 * rng.standard_normal(x.size)):
        values = rows.values(trial)
        G, const, _, _, _, _ = rows.linear_forms(rows.masks(), trial.size)
        expected = np.concatenate([v[m] for v, m in zip(values, rows.masks(), strict=True)])
        np.testing.assert_allclose(const + G @ trial, expected, rtol=0, atol=1e-12)


def test_the_applied_hold_is_predicted_to_second_order(started):
    """Integrated on the model's pinned dynamics with the QP's input (RK4, 400 steps), the
    hold's collocation states agree with the prediction the rows are written on
    (``hold_z0 + Γ v_k``, the linear model (20) corrected by the torso residual, linear
    between the points): within 1e-5 (measured 4.9e-6 at the hold's end; without the
    residual's slope in v counted once, 3.2e-5)."""
    ctl, q0, v0, stance = started
    rows, _, v_k = _rows_at_sample(ctl, q0, v0, stance)
    chain, tau = ctl.chains[stance], ctl.gait.sample_time
    z = z_from_state(ctl.biped, q0, v0, stance)

    def f(zz):
        return np.concatenate([zz[NZ1:], [chain.outputs(zz, v_k)[0]], v_k])

    steps = 400
    h = tau / steps
    path = [z]
    for _ in range(steps):
        k1 = f(z)
        k2 = f(z + 0.5 * h * k1)
        k3 = f(z + 0.5 * h * k2)
        k4 = f(z + h * k3)
        z = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        path.append(z)
    at_points = np.array(path)[np.round(ctl.fractions * steps).astype(int)]
    predicted = rows.hold_z0 + rows.hold_gamma @ v_k
    assert np.abs(predicted - at_points).max() <= 1e-5


def test_the_next_qp_penalises_the_change_from_the_input_applied(started):
    """The smoothing term of (54) at sample k + 1 is written against v_k, the input the
    controller returned at sample k (and against rest at sample 0 of the walk)."""
    ctl, q0, v0, stance = started
    seen = []
    linear_cost = ctl._linear_cost

    def spy(k, index, free, plan):
        seen.append(None if plan.v_before is None else plan.v_before.copy())
        return linear_cost(k, index, free, plan)

    ctl._linear_cost = spy
    v_k = ctl.update(0, 0.0, q0, v0, stance)
    assert seen and all(np.array_equal(v, np.zeros(4)) for v in seen)
    seen.clear()
    ctl.update(1, ctl.gait.sample_time, q0, v0, stance)  # the state only enters the prediction
    assert seen and all(np.array_equal(v, v_k) for v in seen)


def test_the_qp_tracks_the_reference_at_the_instants_it_predicts(biped):
    """At a mid-step sample k, the linear term of the QP is (54)'s against the reference
    at the instants Z_{k+1} … Z_N it predicts: positions of the cubic (21) at
    t_{k+1} … t_N and, for every hold, the mean reference acceleration over it, evaluated
    here from the reference itself (not from the controller's tables)."""
    gait = GaitParameters()
    ctl = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    ctl.start_step(0, 0.0, q0, v0, stance)
    plan = ctl._plan
    tau, N, k = gait.sample_time, ctl.N, 9
    n = N - k
    plan.v_before = np.array([0.1, -0.2, 0.3, -0.4])  # an input applied before sample k
    index = ctl._cost_index(k, plan)
    rng = np.random.default_rng(1)
    free = rng.standard_normal(10 * n)
    got = ctl._linear_cost(k, index, free, plan)
    t = np.arange(k, N + 1) * tau
    target = np.zeros((n, 10))
    target[:, 1:NZ1] = plan.reference.position(t[1:])
    target[-1] = ctl.final_state.z
    v_ref = np.diff(plan.reference.velocity(t), axis=0) / tau  # mean over each hold
    expected = ctl.cost.linear_term(index, free, target.reshape(-1), v_ref.reshape(-1),
                                    plan.v_before)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_later_rows_are_linearised_at_the_predicted_state_of_their_instant(started):
    """The rows of instant i (start or end of a hold) are linearised at the predicted Z_i
    (the linear model (20) with the torso residual, along the plan): after the step's first
    plan for every instant, and after sample 0 for the instants it refreshes."""
    ctl, q0, v0, stance = started
    plan = ctl._plan
    z = z_from_state(ctl.biped, q0, v0, stance)
    N = ctl.N

    def predicted(k, V, residual):
        index = ctl._cost_index(k, plan)
        x = ctl.cost.segments[index].gather(V)
        Z = (ctl.transitions.free(k, z) + ctl.prediction.residual.forced(k, residual[k:])
             + (ctl.cost.sensitivity[index] @ x).reshape(N - k, 10))
        return Z  # row i − k − 1 is Z_i

    # the first plan has no torso residual yet: the linear model (20) alone
    np.testing.assert_allclose(plan.instants.z[1:], predicted(0, plan.V, np.zeros(N)),
                               rtol=0, atol=1e-12)
    V_before, residual = plan.V.copy(), plan.residual.copy()
    ctl.update(0, 0.0, q0, v0, stance)
    Z = predicted(0, V_before, residual)  # what sample 0 linearised along
    refreshed = [1, 2]  # the next two instants, re-linearised at every sample
    np.testing.assert_allclose(plan.instants.z[refreshed], Z[[i - 1 for i in refreshed]],
                               rtol=0, atol=1e-12)
