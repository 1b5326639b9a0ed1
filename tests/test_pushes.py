"""Pushes in the simulator: the impulse balance, no effect before the push, failures, input."""

from __future__ import annotations

import re

import numpy as np
import pytest

from rabbit_pin.app import simulation_options, walk
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import ParameterError, ParameterTypeError, SimulationInputError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.sim import (
    PDPosture,
    SimulationOptions,
    load_result,
    pinned_initial_state,
    simulate,
)
from rabbit_pin.sim.pushes import MAX_PUSHES, push_response, torso_point
from rabbit_pin.sim.result import SAMPLED_ARRAYS

#: Standing on leg 0, the stance foot under the hip, the swing foot up; held by a PD law.
POSTURE = np.array([-0.1, -0.3, 0.2, 0.6])
STAND_Z = np.r_[0.0, POSTURE, np.zeros(5)]
#: Push times inside a controller interval (not a multiple of the 50 ms sample), in the
#: first and the second step of the default walk.
INSIDE = (0.4321, 1.7123)


def stand(biped, pushes=(), duration=0.6, **options):
    q0, v0 = pinned_initial_state(biped, STAND_Z, 0)
    opts = SimulationOptions(pushes=pushes, **options)
    return simulate(biped, PDPosture(biped, POSTURE), q0, v0, 0, duration, opts)


def default_walk(biped, pushes=(), steps=3):
    gait = GaitParameters()
    return walk(biped, gait, steps=steps, options=simulation_options(gait, pushes=pushes))


def sides(result, t):
    """The samples just before and just after a push at ``t`` (two samples at one time)."""
    (rows,) = np.nonzero(result.time == t)
    assert rows.size == 2, rows
    return rows[0], rows[1]


def without_rows(result, rows):
    keep = np.setdiff1d(np.arange(result.time.size), rows)
    return {name: getattr(result, name)[keep] for name in SAMPLED_ARRAYS}


# --- the impulse balance ------------------------------------------------------------------
@pytest.mark.parametrize(
    ("source", "t", "impulse"),
    [("stand", 0.2345, (1.0, -3.0)), ("stand", 0.2345, (0.0, -20.0)),
     ("walk", INSIDE[0], (2.0, -1.0)), ("walk", INSIDE[1], (3.0, -1.0))],
)
def test_a_push_changes_the_momenta_and_the_energy_as_the_impulse_balance_says(
    biped, dyn, source, t, impulse
):
    if source == "stand":
        result = stand(biped, pushes=((t, *impulse),))
    else:
        result = default_walk(biped, pushes=((t, *impulse),), steps=2).result
    assert result.failure is None
    i, j = sides(result, t)
    q, v_minus, v_plus = result.q[i], result.v[i], result.v[j]
    stance = int(result.stance_leg[i])
    assert result.q[j].tobytes() == q.tobytes()  # the configuration does not jump
    (row,) = result.pushes
    np.testing.assert_array_equal(row[:3], [t, *impulse])
    lam_n, lam_t = row[3:]
    P = np.array(impulse)
    dv = v_plus - v_minus
    # linear momentum: m Δv_com = P + Λ, the contact impulse in (x, z) = (Λt, Λn)
    _, vcom_minus = dyn.com(q, v_minus)
    _, vcom_plus = dyn.com(q, v_plus)
    np.testing.assert_allclose(biped.total_mass * (vcom_plus - vcom_minus),
                               P + [lam_t, lam_n], rtol=0, atol=1e-12 * (1 + abs(P).max()))
    # angular momentum about the stance foot: only the push has a moment there
    foot = dyn.foot_position(q, stance)
    point, Jp = torso_point(biped, biped.create_data(), q)
    r = point - foot
    moment = r[1] * P[0] - r[0] * P[1]  # about +y: z·Px − x·Pz
    dL = dyn.angular_momentum_about(q, v_plus, foot) - dyn.angular_momentum_about(q, v_minus, foot)
    assert dL == pytest.approx(moment, rel=0, abs=1e-12 * (1 + abs(P).max()))
    # kinetic energy: ½ΔvᵀMΔv + vᵀMΔv, and the work of the push P·(ṗ⁻ + ṗ⁺)/2
    M = dyn.mass_matrix(q)
    dT = dyn.kinetic_energy(q, v_plus) - dyn.kinetic_energy(q, v_minus)
    scale = 1e-12 * (1 + dyn.kinetic_energy(q, v_plus))
    assert dT == pytest.approx(0.5 * dv @ M @ dv + v_minus @ M @ dv, rel=0, abs=scale)
    assert dT == pytest.approx(P @ (Jp @ (v_minus + v_plus)) / 2, rel=0, abs=scale)
    # the stance foot stays still, and the impulse recorded is the solve's
    np.testing.assert_allclose(dyn.foot_velocity(q, v_plus, stance), 0.0, atol=1e-12)
    expected = push_response(dyn, q, stance, impulse)
    np.testing.assert_allclose(dv, expected.dv, rtol=0, atol=1e-12 * (1 + abs(P).max()))
    np.testing.assert_allclose(row[3:], expected.contact_impulse, rtol=0, atol=1e-13)
    assert np.max(np.abs(dv)) > 1e-3 * abs(P).max()  # the push did something


def test_the_contact_impulse_has_no_moment_about_the_foot(biped, dyn):
    """The balance without the simulator: Λ from the solve closes both momentum balances."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        z = np.r_[rng.normal(scale=[0.1, 0.3, 0.3, 0.3, 0.3]), np.zeros(5)]
        stance = int(rng.integers(2))
        q, _ = pinned_initial_state(biped, z, stance)
        P = rng.normal(scale=5.0, size=2)
        res = push_response(dyn, q, stance, P)
        M, Jc = dyn.mass_matrix(q), dyn.contact_jacobian(q, stance)
        generalized = res.point_jacobian.T @ P + Jc.T @ res.contact_impulse
        np.testing.assert_allclose(M @ res.dv, generalized, atol=1e-11)
        np.testing.assert_allclose(Jc @ res.dv, 0.0, atol=1e-13)


# --- what a push does not change ----------------------------------------------------------
@pytest.mark.parametrize("t", [INSIDE[0], INSIDE[1], 0.25])  # 0.25 s: a sample of step 0
def test_a_zero_push_is_a_no_op_bit_for_bit(biped, t):
    plain = default_walk(biped).result
    pushed = default_walk(biped, pushes=((t, 0.0, 0.0),)).result
    np.testing.assert_array_equal(pushed.pushes, [[t, 0.0, 0.0, 0.0, 0.0]])
    rows = np.nonzero(pushed.time == t)[0]
    if t == 0.25:  # at a sample: the interval's end and the next start are its two sides
        extra = np.array([], dtype=int)
        assert rows.size == 2 and np.nonzero(plain.time == t)[0].size == 2
    else:
        extra = rows
        assert rows.size == 2 and pushed.z[rows[0]].tobytes() == pushed.z[rows[1]].tobytes()
    kept = without_rows(pushed, extra)
    for name in SAMPLED_ARRAYS:
        assert kept[name].tobytes() == getattr(plain, name).tobytes(), name
    assert pushed.touchdowns.tobytes() == plain.touchdowns.tobytes()
    assert pushed.steps == plain.steps  # bit for bit, the statistics of each step too


@pytest.mark.parametrize("t", INSIDE)
def test_a_push_does_not_change_the_motion_before_it(biped, t):
    plain = default_walk(biped).result
    pushed = default_walk(biped, pushes=((t, 2.0, -1.0),)).result
    assert pushed.failure is None
    before = plain.time < t
    assert before.sum() > 50
    for name in SAMPLED_ARRAYS:
        a, b = getattr(plain, name)[before], getattr(pushed, name)[pushed.time < t]
        assert a.tobytes() == b.tobytes(), name
    # ... and it does change what follows: the next touchdown moves
    assert abs(pushed.touchdowns[-1, 0] - plain.touchdowns[-1, 0]) > 1e-3


def test_pushes_at_one_instant_add_up(biped):
    one = stand(biped, pushes=((0.2345, 3.0, -4.0),))
    two = stand(biped, pushes=((0.2345, 1.0, -1.5), (0.2345, 2.0, -2.5)))
    assert two.failure is None and two.pushes.shape == (2, 5)
    np.testing.assert_allclose(two.pushes[:, 3:].sum(axis=0), one.pushes[0, 3:], atol=1e-14)
    # the same state after them (the solve is linear, the configuration the same)
    i, j = sides(one, 0.2345)
    rows = np.nonzero(two.time == 0.2345)[0]
    np.testing.assert_allclose(two.v[rows[-1]], one.v[j], atol=1e-13)
    np.testing.assert_allclose(two.z[-1], one.z[-1], atol=1e-9)


def test_a_push_at_a_sample_instant_is_seen_by_the_update(biped):
    """At a sample the controller's update gets the pushed state: the new command's sample."""
    t = 0.25
    seen: list[tuple[float, np.ndarray]] = []
    controller = PDPosture(biped, POSTURE)
    update = controller.update

    def spy(k, time, q, v, stance):
        seen.append((time, np.array(v)))
        return update(k, time, q, v, stance)

    controller.update = spy  # type: ignore[method-assign]
    q0, v0 = pinned_initial_state(biped, STAND_Z, 0)
    result = simulate(biped, controller, q0, v0, 0, 0.6,
                      SimulationOptions(pushes=((t, 1.0, -3.0),)))
    i, j = np.nonzero(result.time == t)[0]
    # the update at t was handed the velocity after the push, not the one before it
    (v_update,) = [v for time, v in seen if time == t]
    np.testing.assert_allclose(v_update, result.v[j], rtol=0, atol=1e-12)
    assert np.max(np.abs(v_update - result.v[i])) > 1e-3
    dyn = BipedDynamics(biped)
    q, v = result.q[i], result.v[i]
    np.testing.assert_allclose(result.v[j] - v, push_response(dyn, q, 0, (1.0, -3.0)).dv,
                               atol=1e-12)
    # the PD torque of the new command is the one of the pushed velocity
    assert np.max(np.abs(result.torque[j] - result.torque[i])) > 1.0


def test_records_with_pushes_round_trip(biped, tmp_path):
    result = stand(biped, pushes=((0.2345, 1.0, -3.0), (0.4, -0.5)))
    assert result.failure is None and result.pushes.shape == (2, 5)
    result.save(tmp_path / "p.npz")
    again = load_result(tmp_path / "p.npz")
    assert again == result
    assert again.options.pushes == ((0.2345, 1.0, -3.0), (0.4, -0.5, 0.0))
    summary = result.summary()["pushes"]
    assert [p["time"] for p in summary] == [0.2345, 0.4]
    assert summary[1]["impulse_x"] == -0.5 and summary[1]["contact_normal"] > 0


# --- pushes the stance foot cannot hold -----------------------------------------------------
@pytest.mark.parametrize(
    ("impulse", "kind", "words"),
    [((0.0, 2.0), "lift-off-at-push", r"lift the stance foot off: .*Λn = -1\.\d+ N·s < 0"),
     ((-5.0, 0.0), "lift-off-at-push", r"Λn = -0\.0\d+ N·s < 0"),
     ((5.0, 0.0), "slip-at-push", r"slip: .*\|Λt\|/Λn = 1\.\d+ > μ0 = 0\.6")],
)
def test_a_push_the_foot_cannot_hold_is_a_failure(biped, dyn, impulse, kind, words):
    t = 0.2345
    result = stand(biped, pushes=((t, *impulse),))
    f = result.failure
    assert f is not None and f.kind == kind and f.time == t, f
    assert f"the push ({impulse[0]:g}, {impulse[1]:g}) N·s at t = 0.2345 s" in f.message
    assert re.search(words, f.message), f.message
    (row,) = result.pushes
    assert row[0] == t and result.time[-1] == t  # recorded; the last sample is before it
    lam_n, lam_t = row[3:]
    assert (lam_n < 0) if kind == "lift-off-at-push" else (abs(lam_t) > 0.6 * lam_n > 0)


def test_a_push_beyond_what_the_contact_force_allows_fails_right_after(biped):
    """Held as an impulse, but the new velocity asks too much of the contact force."""
    result = stand(biped, pushes=((0.2345, 0.0, -200.0),))
    f = result.failure
    assert f is not None and f.time == 0.2345 and "right after the push" in f.message, f


# --- input --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("pushes", "error", "words"),
    [(5.0, ParameterTypeError, "must be a sequence of .*got float"),
     ("0.1,2", ParameterTypeError, "got str"),
     ([0.1, 2.0], ParameterTypeError, r"pushes\[0\]=0.1: must be \(t, Px\)"),
     ([(0.1,)], ParameterError, "got 1 numbers"),
     ([(0.1, 1.0, 2.0, 3.0)], ParameterError, "got 4 numbers"),
     ([(float("nan"), 1.0)], ParameterError, r"pushes\[0\]\[0\]=nan: must be a finite number"),
     ([(0.0, 1.0)], ParameterError, r"pushes\[0\]\[0\]=0.0: must be a finite number > 0 \[s\]"),
     ([(0.1, 1.0), (0.2, np.inf)], ParameterError, r"pushes\[1\]\[1\]=inf"),
     ([(0.1, True)], ParameterTypeError, "got bool"),
     ([(0.1, 1.0)] * (MAX_PUSHES + 1), ParameterError, "at most 1000 pushes")],
)
def test_bad_pushes_are_refused_with_one_line(pushes, error, words):
    with pytest.raises(error, match=words) as info:
        SimulationOptions(pushes=pushes)
    assert "\n" not in str(info.value) and "SimulationOptions.pushes" in str(info.value)


def test_pushes_are_sorted_and_must_lie_within_the_run(biped):
    opts = SimulationOptions(pushes=np.array([[0.3, 1.0, 0.0], [0.1, -1.0, 0.5]]))
    assert opts.pushes == ((0.1, -1.0, 0.5), (0.3, 1.0, 0.0))
    assert all(type(x) is float for p in opts.pushes for x in p)
    with pytest.raises(SimulationInputError, match=r"push at t = 0.6 s is not within the run"):
        stand(biped, pushes=((0.6, 1.0),), duration=0.6)


# --- against a walk split at the push ---------------------------------------------------
def test_a_push_at_a_sample_is_the_walk_split_there_with_the_velocity_jump(biped):
    """The simulator's push at a sample against two runs and push_response in between.

    The second run goes on with the same controller (``ResumedController``), so the two
    differ only by the integrator's restart (a fresh first step in the second run) and
    the controller's QP tolerance (1e-9) acting on that: closed-loop agreement.
    """
    from rabbit_pin.app.analysis import ResumedController
    from rabbit_pin.controller import ChemoriController
    from rabbit_pin.scenario import standing_start

    gait = GaitParameters()
    options = simulation_options(gait)
    t, p = 0.25, (2.0, -1.0)  # sample 5 of step 0; a horizontal push alone slips here
    _, q0, v0, stance = standing_start(biped, gait)
    pushed = simulate(biped, ChemoriController(biped, gait), q0, v0, stance, 4.0,
                      simulation_options(gait, pushes=((t, *p),)), max_steps=2)
    controller = ChemoriController(biped, gait)
    before = simulate(biped, controller, q0, v0, stance, t, options)
    q = before.q[-1]
    v = before.v[-1] + push_response(BipedDynamics(biped), q, stance, p).dv
    after = simulate(biped, ResumedController(controller, 5, first_step=0), q, v, stance,
                     4.0 - t, options, max_steps=2)
    assert pushed.failure is None and after.failure is None
    dt = np.max(np.abs(pushed.touchdowns[:, 0] - (after.touchdowns[:, 0] + t)))
    dz = max(np.max(np.abs(a.z_post_impact - b.z_post_impact))
             for a, b in zip(pushed.steps[:2], after.steps[:2], strict=True))
    print(f"split walk against the simulator's push: touchdowns {dt:.2e} s, Z+ {dz:.2e}")
    # measured 1.6e-13 s and 2e-12; two closed-loop runs that differ only in the
    # integrator's steps agree to 5e-11 s and 3e-10 (docs/simulator.md, tolerance study)
    assert dt <= 1e-10 and dz <= 1e-9
    # and the push mattered: the unpushed walk touches down 0.6 ms later
    plain = simulate(biped, ChemoriController(biped, gait), q0, v0, stance, 4.0, options,
                     max_steps=2)
    assert np.max(np.abs(plain.touchdowns[:, 0] - pushed.touchdowns[:, 0])) > 1e-4
