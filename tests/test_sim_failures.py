"""Hybrid simulator: every failure kind from a constructed case, and input validation."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin import BipedDynamics, load_biped
from rabbit_pin.exceptions import (
    ControllerOutputError,
    ParameterError,
    ParameterTypeError,
    RabbitPinError,
    SimulationInputError,
    SimulationInputTypeError,
)
from rabbit_pin.resources import urdf_path
from rabbit_pin.sim import (
    FAILURE_KINDS,
    CubicPosture,
    Failure,
    IntegrationError,
    PDPosture,
    SimulationOptions,
    ZeroTorque,
    load_result,
    pinned_initial_state,
    simulate,
)
from rabbit_pin.sim.events import Thresholds

STANCE_POSTURE = np.array([-0.1, -0.3, 0.2, 0.6])  # stance foot under the hip, swing foot up
STAND_Z = np.r_[0.0, STANCE_POSTURE, np.zeros(5)]
STEP_START = STANCE_POSTURE
STEP_Z = np.r_[0.0, STEP_START, 0.0, 0.5, 0.0, 0.0, 0.0]


class Scripted:
    """Open-loop torques ``u(t) = u0 + rate · t`` (Xc order), for constructed failures.

    From sample ``jump_at`` on, the held command adds ``jump`` (a torque step at a sample).
    """

    def __init__(
        self, u0, rate=(0, 0, 0, 0), sample_time=0.05, nan_after=None, jump_at=None, jump=0.0
    ):
        self.u0 = np.asarray(u0, dtype=float)
        self.rate = np.asarray(rate, dtype=float)
        self.sample_time = sample_time
        self.nan_after = nan_after
        self.jump_at = jump_at
        self.jump = np.broadcast_to(np.asarray(jump, dtype=float), (4,))

    def start_step(self, step, t, q, v, stance):
        pass

    def update(self, k, t, q, v, stance):
        if self.jump_at is not None and k >= self.jump_at:
            return self.jump.copy()
        return np.zeros(4)

    def torque(self, t, q, v, stance, command):
        if self.nan_after is not None and t > self.nan_after:
            return np.full(4, np.nan)
        return self.u0 + self.rate * t + command


@pytest.fixture(scope="module")
def biped():
    return load_biped()


@pytest.fixture(scope="module")
def stand(biped):
    return pinned_initial_state(biped, STAND_Z, 0)


def check(result, kind, t_min=0.0, t_max=np.inf):
    f = result.failure
    assert isinstance(f, Failure), f"expected a {kind!r} failure, the walk succeeded"
    assert f.kind == kind, f
    assert t_min <= f.time <= t_max, f
    assert result.time[-1] == f.time
    assert not result.succeeded
    assert f.step == len(result.steps) - 1
    assert "\n" not in f.message
    print(f"{kind}: t = {f.time:.4f} s, {f.message}")
    return f


# --- failure kinds --------------------------------------------------------------------------
def test_fall_passive(biped):
    # The swing shank folded up so that it cannot scuff first (see PASSIVE_Z in test_sim.py).
    # The knee folded beyond RABBIT's 1.5 rad: the bare dynamics, its range not checked.
    z = np.array([0.05, -0.1, 0.0, 0.2, 2.8, 0, 0, 0, 0, 0])
    q0, v0 = pinned_initial_state(biped, z, 0)
    opts = SimulationOptions(range_policy="ignore")
    check(simulate(biped, ZeroTorque(), q0, v0, 0, 5.0, options=opts), "fall", 0.3, 3.0)


def test_a_joint_beyond_its_range_at_the_start_fails_at_once(biped):
    z = np.array([0.05, -0.1, 0.0, 0.2, 2.8, 0, 0, 0, 0, 0])
    q0, v0 = pinned_initial_state(biped, z, 0)
    f = check(simulate(biped, ZeroTorque(), q0, v0, 0, 5.0), "joint-range", 0.0, 0.0)
    # stance leg 0 (the left): the swing knee is RABBIT's right knee
    assert f.message.startswith("joint right_knee (knee_sw) at 2.800000000 rad is beyond the "
                                "upper end of its URDF range, 1.5 rad")


KNEE_UPPER = 1.5  # [rad], RABBIT's knees (urdf/rabbit.urdf)


def test_joint_range_fails_where_the_joint_leaves_it(biped, stand):
    # A PD law drives the swing knee from 0.6 towards 2.0 rad: it fails where the knee
    # crosses 1.5 rad (+1e-9, located on the dense output), and not a sample later.
    target = STANCE_POSTURE + [0.0, 0.0, 0.0, 1.4]
    opts = SimulationOptions(mu0=10.0)
    law = PDPosture(biped, target, kp=60.0, kd=6.0)
    res = simulate(biped, law, *stand, 0, 2.0, options=opts)
    f = check(res, "joint-range", 0.01, 2.0)
    assert abs(res.z[-1, 4] - (KNEE_UPPER + 1e-9)) <= 1e-12
    assert f.message.startswith("joint right_knee (knee_sw) at 1.500000001 rad went beyond the "
                                "upper end of its URDF range")
    assert np.all(res.z[:-1, 4] < KNEE_UPPER + 1e-9)  # inside up to the failure
    assert f.time - res.time[-2] <= SimulationOptions().output_step  # no sample skipped
    # with the ranges ignored the same motion runs on past them
    loose = SimulationOptions(mu0=10.0, range_policy="ignore")
    law = PDPosture(biped, target, kp=60.0, kd=6.0)
    free = simulate(biped, law, *stand, 0, f.time + 0.05, options=loose)
    assert free.failure is None or free.failure.kind != "joint-range"
    assert np.max(free.z[:, 4]) > KNEE_UPPER + 1e-3
    # up to the failure the two runs are the same run
    n = res.time.size - 1
    np.testing.assert_array_equal(free.z[:n], res.z[:n])


def test_a_stance_knee_bent_backwards_fails_at_the_lower_end(biped, stand):
    # Driving the stance knee from 0.2 towards -0.4 rad: RABBIT's knee stops straight (0),
    # so the run ends where it straightens, not where it hyperextends further.
    law = PDPosture(biped, STANCE_POSTURE + [0.0, 0.0, -0.6, 0.0], kp=60.0, kd=6.0)
    res = simulate(biped, law, *stand, 0, 2.0, options=SimulationOptions(mu0=10.0))
    f = check(res, "joint-range", 0.01, 2.0)
    assert abs(res.z[-1, 3] - (0.0 - 1e-9)) <= 1e-12
    assert np.all(res.z[:-1, 3] > -1e-9)
    assert f.message.startswith("joint left_knee (knee_st) at -0.000000001 rad went beyond the "
                                "lower end of its URDF range, 0 rad")


def test_fall_by_torso_angle(biped):
    # Holding the legs (swing foot well up), a torso leaning 40° falls forward past 45°.
    z = np.r_[np.radians(40.0), -0.1, -0.3, 0.2, 1.5, 0.5, 0, 0, 0, 0]
    q0, v0 = pinned_initial_state(biped, z, 0)
    opts = SimulationOptions(mu0=10.0)
    res = simulate(biped, PDPosture(biped, z[1:5]), q0, v0, 0, 2.0, options=opts)
    f = check(res, "fall", 0.0, 2.0)
    assert f.message.startswith("torso angle 45.000000 deg reached the limit")
    assert abs(res.z[-1, 0]) == pytest.approx(np.radians(45.0), abs=1e-9)


def test_stance_lift_off_at_a_sample(biped, stand):
    # The held command steps to a strong stance-knee flexion at sample 2 (t = 0.1 s): the
    # foot is pulled off the ground at once. The check at the interval start catches it.
    ctrl = Scripted([0, 0, 0, 0], jump_at=2, jump=[0, 0, 100, 0])
    res = simulate(biped, ctrl, *stand, 0, 1.0)
    f = check(res, "stance-lift-off", 0.1, 0.1)
    assert f.time == 0.1
    assert res.contact_force[-1, 0] < 0
    assert res.contact_force[-2, 0] > 0


def test_unloading_stance_foot_slips_before_it_lifts(biped, stand):
    # A ramp of stance-knee flexion unloads the foot. As λn → 0 the friction cone shrinks to
    # a point while λt stays finite, so the foot slips (just) before it lifts, even with a
    # cone this wide.
    opts = SimulationOptions(mu0=1e9)
    res = simulate(biped, Scripted([0, 0, 0, 0], rate=[0, 0, 400, 0]), *stand, 0, 1.0, options=opts)
    check(res, "slip", 0.01, 1.0)
    assert 0 < res.contact_force[-1, 0] < 1e-6


def test_slip(biped, stand):
    res = simulate(biped, Scripted([-40, 0, 0, 0]), *stand, 0, 1.0)
    check(res, "slip", 0.01, 1.0)
    lam_n, lam_t = res.contact_force[-1]
    assert abs(lam_t) == pytest.approx(0.6 * lam_n, rel=1e-8)


def test_slip_with_tiny_friction_at_start(biped, stand):
    res = simulate(
        biped, PDPosture(biped, STANCE_POSTURE), *stand, 0, 1.0, options=SimulationOptions(mu0=1e-3)
    )
    check(res, "slip", 0.0, 0.0)


def test_scuff(biped):
    # A passive swing leg hanging low hits the ground next to the stance foot.
    z = np.array([0.05, 0.0, -0.3, 0.0, 0.6, 0, 0, 0, 0, 0])
    q0, v0 = pinned_initial_state(biped, z, 0)
    f = check(simulate(biped, ZeroTorque(), q0, v0, 0, 5.0), "scuff", 0.05, 1.0)
    assert "min_step_length" in f.message


def test_trailing_foot_at_ground_level_is_not_a_touchdown(biped):
    # Both feet start on the ground; lifting the swing knee at once is not an event.
    z = np.r_[0.0, -0.1, -0.1, 0.2, 0.2, 0.0, 0.0, 0.0, 0.0, 2.0]
    q0, v0 = pinned_initial_state(biped, z, 0)
    dyn = BipedDynamics(biped)
    assert abs(dyn.foot_position(q0, 1)[1]) < 1e-15
    ctrl = PDPosture(biped, CubicPosture(z[1:5], [-0.1, -0.3, 0.2, 0.8], 0.3))
    res = simulate(biped, ctrl, q0, v0, 0, 0.2)
    assert res.failure is None, res.failure
    assert res.swing_height[-1] > 0.01
    # The swing foot was armed when it rose through +ground_tolerance, and the step goes on.
    assert res.swing_height.min() >= -1e-15
    # ... while one pushed down at once, without having lifted off, is a scuff at t ≈ 0, at
    # −ground_tolerance.
    z_down = z.copy()
    z_down[9] = -2.0
    q0, v0 = pinned_initial_state(biped, z_down, 0)
    res = simulate(biped, ZeroTorque(), q0, v0, 0, 0.2)
    f = check(res, "scuff", 0.0, 1e-3)
    assert "without having lifted off" in f.message
    assert res.swing_height[-1] == pytest.approx(-SimulationOptions().ground_tolerance, abs=1e-15)


def test_infeasible_impact_outside_friction_cone(biped):
    end = np.array([-0.1 + 0.15, -0.1 - 0.15, 0.2, 0.2])
    q0, v0 = pinned_initial_state(biped, STEP_Z, 0)
    ctrl = PDPosture(biped, CubicPosture(STEP_START, end, 0.5), kp=300.0, kd=30.0)
    res = simulate(biped, ctrl, q0, v0, 0, 2.0)
    f = check(res, "infeasible-impact", 0.1, 1.0)
    assert f.message.startswith("impact infeasible: friction-cone condition (eq. 36) fails")
    assert "lift-off condition" not in f.message
    assert res.n_steps == 0 and not res.steps[0].ended_by_impact


def test_infeasible_impact_with_tiny_friction(biped):
    end = np.array([-0.1 + 0.12, -0.1 - 0.12, 0.2, 0.2])
    q0, v0 = pinned_initial_state(biped, STEP_Z, 0)
    ctrl = PDPosture(biped, CubicPosture(STEP_START, end, 0.5), kp=300.0, kd=30.0)
    # μ0 just above the swing phase's own friction need but far below the impulse's.
    res = simulate(biped, ctrl, q0, v0, 0, 2.0, options=SimulationOptions(mu0=0.5))
    f = check(res, "infeasible-impact", 0.1, 1.0)
    assert f.message.startswith("impact infeasible: friction-cone condition (eq. 36) fails")
    assert "lift-off condition" not in f.message


# The swing foot 2.7 mm above the ground, 0.14 m ahead of the stance foot, moving forward
# at 0.99 m/s and down at 1.10 m/s; the stance knee flexed 0.55 rad. It touches down 2.4 ms
# later. The no-slip impact stops the foot's forward motion, which turns the robot backwards
# about it and pushes the old stance foot into the ground (ż⁺ ≈ −4.4 mm/s).
NO_LIFT_OFF_Z = np.array([0.232, 0.137, -0.274, 0.55, 1.050, 0.087, 0.998, 0.147, 0.905, -1.143])


def test_infeasible_impact_old_stance_foot_does_not_lift_off(biped):
    dyn = BipedDynamics(biped)
    q0, v0 = pinned_initial_state(biped, NO_LIFT_OFF_Z, 0)
    foot = dyn.foot_position(q0, 1)
    assert 2e-3 < foot[1] < 3e-3 and foot[0] > SimulationOptions().min_step_length
    # A cone wide enough for the swing phase and for the impulse (|λt|/λn ≈ 1.6): only the
    # lift-off condition fails.
    res = simulate(biped, ZeroTorque(), q0, v0, 0, 0.2, options=SimulationOptions(mu0=2.0))
    f = check(res, "infeasible-impact", 2e-3, 3e-3)
    assert f.message.startswith(
        "impact infeasible: lift-off condition (eq. 35) fails: the old stance foot (leg 0) "
        "does not lift off, ż⁺ = -4.4"
    )
    assert "friction-cone condition" not in f.message
    assert res.n_steps == 0 and not res.steps[0].ended_by_impact
    assert abs(res.swing_height[-1]) <= 1e-12  # at the touchdown
    # the -4.4 measured by Pinocchio alone: the impulse on leg 1's foot (its (z, x) rows,
    # no restitution) and the old stance foot's vertical velocity after it
    model, data = biped.model, biped.model.createData()
    q, v_minus = res.q[-1], res.v[-1]
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    J = pin.computeFrameJacobian(model, data, q, biped.legs[1].foot_frame, lwa)[[2, 0]]
    v_plus = pin.impulseDynamics(model, data, q, v_minus, J, 0.0).copy()
    pin.forwardKinematics(model, data, q, v_plus)
    z_dot = pin.getFrameVelocity(model, data, biped.legs[0].foot_frame, lwa).linear[2]
    assert f"ż⁺ = {z_dot:.3e} m/s < 0" in f.message, (z_dot, f.message)


class KneeTorque(Scripted):
    """Swing-knee torque ``law(t)`` alone (Xc order), the other joints unactuated."""

    def __init__(self, law):
        super().__init__([0, 0, 0, 0])
        self.law = law

    def torque(self, t, q, v, stance, command):
        return np.array([0.0, 0.0, 0.0, self.law(t)])


LIMIT = 150.0  # [N·m], every joint of RABBIT
#: The knee torques below whip the swing knee beyond RABBIT's range within 0.1 s: these
#: tests are of the torque events on the bare dynamics, so the ranges are not checked.
RANGES_OFF = "ignore"
RATE = 1400.0  # [N·m/s]


def test_torque_limit_fail(biped, stand):
    # A ramp through the limit fails where it crosses it (1.1e-10 s later: the crossing of
    # limit·(1 + 1e-9)), not at a sample and not later.
    opts = SimulationOptions(range_policy=RANGES_OFF, mu0=2.0)
    res = simulate(biped, KneeTorque(lambda t: RATE * t), *stand, 0, 1.0, options=opts)
    f = check(res, "torque-limit", 0.1, 0.11)
    assert abs(f.time - LIMIT / RATE) <= 1e-9
    assert f.message.startswith("torque knee_sw = 150.0000002 N·m went beyond the effort limit")
    # at the limit for the 2·1e-9·150 N·m it took to go through the band
    assert res.steps[0].time_at_torque_limit == pytest.approx(2e-9 * LIMIT / RATE, rel=1e-3)


def test_clipped_torque_at_the_limit_is_allowed_and_timed(biped, stand, tmp_path):
    # u = min(1400 t, 150): the controller clips to exactly the limit from t = 0.1071 s on.
    # At the limit is not beyond it: the run reaches its end, and the time at the limit is
    # measured from the located start of the clipped stretch.
    law = KneeTorque(lambda t: min(RATE * t, LIMIT))
    opts = SimulationOptions(range_policy=RANGES_OFF, mu0=2.0)
    res = simulate(biped, law, *stand, 0, 0.12, options=opts)
    assert res.failure is None and res.time[-1] == 0.12
    step = res.steps[0]
    assert abs(step.time_at_torque_limit - (0.12 - LIMIT / RATE)) <= 1e-9
    assert not step.torque_saturated  # nothing was clipped by the simulator
    assert step.max_abs_torque == LIMIT
    assert res.summary()["time_at_torque_limit"] == step.time_at_torque_limit
    knee_sw = xc_torques(biped, res)[:, 3]
    np.testing.assert_array_equal(knee_sw, np.minimum(RATE * res.time, LIMIT))
    res.save(tmp_path / "walk.npz")
    assert load_result(tmp_path / "walk.npz").steps[0].time_at_torque_limit == (
        step.time_at_torque_limit
    )


def test_constant_torque_at_the_limit_runs(biped, stand):
    # 150 N·m from t = 0, over two controller intervals: at the limit all the time.
    opts = SimulationOptions(range_policy=RANGES_OFF, mu0=20.0)
    res = simulate(biped, KneeTorque(lambda t: LIMIT), *stand, 0, 0.07, opts)
    assert res.failure is None and res.time[-1] == 0.07
    assert res.steps[0].time_at_torque_limit == pytest.approx(0.07, rel=0, abs=1e-15)


def test_torque_just_beyond_the_limit_fails_at_once(biped, stand):
    opts = SimulationOptions(mu0=20.0)
    res = simulate(biped, KneeTorque(lambda t: 150.001), *stand, 0, 0.07, options=opts)
    f = check(res, "torque-limit", 0.0, 0.0)
    assert f.message.startswith("torque knee_sw = 150.001 N·m is beyond the effort limit 150 N·m")


def test_clipped_then_beyond_fails_where_it_leaves_the_limit(biped, stand):
    # At the limit from t = 0, beyond it from t = 0.07 s on (+1000 N·m/s): the failure is at
    # 0.07 s (+1.5e-10 s), not anywhere in the clipped stretch before it.
    law = KneeTorque(lambda t: LIMIT if t < 0.07 else LIMIT + 1000.0 * (t - 0.07))
    res = simulate(biped, law, *stand, 0, 0.2, SimulationOptions(range_policy=RANGES_OFF, mu0=20.0))
    f = check(res, "torque-limit", 0.0, 0.2)
    assert abs(f.time - 0.07) <= 1e-9
    assert res.steps[0].time_at_torque_limit == pytest.approx(f.time, rel=0, abs=1e-15)


def test_torque_limit_huge_gain_pd(biped, stand):
    ctrl = PDPosture(biped, STANCE_POSTURE + [0, 0.1, 0, 0], kp=1e5, kd=0.0)
    check(simulate(biped, ctrl, *stand, 0, 1.0), "torque-limit", 0.0, 0.0)


def test_torque_limit_saturate(biped, stand):
    # The swing-knee torque ramps at 1400 N·m/s and is clipped at its 150 N·m limit from
    # t = 0.107 s on; the run reaches its 0.12 s end.
    opts = SimulationOptions(range_policy=RANGES_OFF, torque_policy="saturate", mu0=2.0)
    ctrl = Scripted([0, 0, 0, 0], rate=[0, 0, 0, 1400])
    res = simulate(biped, ctrl, *stand, 0, 0.12, options=opts)
    assert res.failure is None and res.metadata["stop_reason"] == "duration"
    assert res.time[-1] == 0.12
    assert res.steps[0].torque_saturated
    knee_sw = xc_torques(biped, res)[:, 3]
    np.testing.assert_allclose(knee_sw, np.minimum(1400.0 * res.time, 150.0), rtol=0, atol=1e-9)
    assert np.count_nonzero(knee_sw == 150.0) > 0
    assert res.steps[0].max_abs_torque == 150.0
    # at the limit from the (located) crossing on
    assert abs(res.steps[0].time_at_torque_limit - (0.12 - 150.0 / 1400.0)) <= 1e-9
    # Held on, the whipping shank makes the stance foot slip at t = 0.1263 s (μ0 = 2).
    res = simulate(biped, ctrl, *stand, 0, 0.15, options=opts)
    check(res, "slip", 0.126, 0.127)
    assert res.steps[0].torque_saturated
    assert abs(res.contact_force[-1, 1]) == pytest.approx(2.0 * res.contact_force[-1, 0], rel=1e-9)


def xc_torques(biped, res):
    """Recorded torques in Xc order, stance leg 0 throughout: joint order (hip₀, knee₀,
    hip₁, knee₁) to (hip_st, hip_sw, knee_st, knee_sw), RABBIT's axes all +y
    (docs/conventions.md, written out rather than converted by the code under test)."""
    assert all(leg.hip_sign == leg.knee_sign == 1 for leg in biped.legs)
    return np.asarray(res.torque)[:, [0, 2, 1, 3]]


def test_non_finite_state(biped):
    z = np.r_[STAND_Z[:5], 0, 0, 0, 0, 1e160]
    q0, v0 = pinned_initial_state(biped, z, 0)
    f = check(simulate(biped, ZeroTorque(), q0, v0, 0, 1.0), "non-finite", 0.0, 0.0)
    assert f.message.startswith("the accelerations not finite at t = 0.0 s")


def unlimited(biped):
    """The robot with infinite effort limits, so that huge torques reach the dynamics."""
    legs = tuple(
        dataclasses.replace(leg, hip_effort_limit=np.inf, knee_effort_limit=np.inf)
        for leg in biped.legs
    )
    return dataclasses.replace(biped, legs=legs)


class Blowup(Scripted):
    """Swing-knee torque ``1e300 · (t − t0)`` from ``t0`` on: the state overflows at once."""

    def __init__(self, t0):
        super().__init__([0, 0, 0, 0])
        self.t0 = t0

    def torque(self, t, q, v, stance, command):
        return np.array([0.0, 0.0, 0.0, 1e300 * max(t - self.t0, 0.0)])


def test_non_finite_state_inside_an_interval(biped):
    robot = unlimited(biped)
    q0, v0 = pinned_initial_state(robot, STAND_Z, 0)
    res = simulate(robot, Blowup(0.0123), q0, v0, 0, 1.0, options=SimulationOptions(mu0=1e3))
    # No integration step past t0 has a finite right-hand side: the failure is at t0 (to
    # the integrator's smallest step), in the middle of the first interval [0, 0.05] s.
    f = check(res, "non-finite", 0.0123, 0.0123 + 1e-12)
    assert "not finite at t = 0.0123" in f.message and "cannot take any step past" in f.message
    # the samples up to it are kept, and the last one is the non-finite point
    assert res.time[:-1].tolist() == [0.0, 0.005, 0.01]
    assert np.all(np.isfinite(res.z[:-1])) and np.isnan(res.contact_force[-1]).all()


def _with_tail(biped, tmp_path, height):
    """RABBIT with a massless link ``tail`` fixed to the torso, 0.1 m ahead of the hip and
    ``height`` [m] above the ground in the stand ``STAND_Z`` (torso upright)."""
    q0, _ = pinned_initial_state(biped, STAND_Z, 0)
    data = biped.model.createData()
    pin.forwardKinematics(biped.model, data, q0)
    hip = data.oMi[biped.legs[0].hip_joint].translation  # the torso's frame is at the hip
    xyz = f"0.1 0 {float(height - hip[2])!r}"
    tail = (f'<joint name="tail_joint" type="fixed"><parent link="torso"/>'
            f'<child link="tail"/><origin xyz="{xyz}"/></joint><link name="tail"/>')
    path = tmp_path / "rabbit_tail.urdf"
    path.write_text(urdf_path().read_text().replace("</robot>", tail + "\n</robot>"))
    return load_biped(path)


def test_a_frame_on_the_torso_reaching_the_ground_is_a_fall(biped, tmp_path):
    # a locked leg or a tail under the torso must not go through the ground: only the feet
    # may touch it. Zero torque from the stand: the robot sinks, and the tail, 5 mm above
    # the ground, reaches it long before the hip reaches the fall threshold.
    robot = _with_tail(biped, tmp_path, 5e-3)
    opts = SimulationOptions()
    assert Thresholds.from_options(robot, opts).torso_ground
    assert not Thresholds.from_options(biped, opts).torso_ground  # RABBIT: no such event
    res = simulate(robot, ZeroTorque(), *pinned_initial_state(robot, STAND_Z, 0), 0, 1.0)
    f = check(res, "fall", 0.05, 0.09)
    assert "frame 'tail', rigidly attached to the torso" in f.message
    # Pinocchio's own frame kinematics on the recorded configurations: above the ground
    # until the failure, located at -ground_tolerance
    model, data = robot.model, robot.model.createData()
    fid = model.getFrameId("tail")
    heights = []
    for q in res.q:
        pin.framesForwardKinematics(model, data, q)
        heights.append(data.oMf[fid].translation[2])
    assert min(heights[:-1]) > 0.0
    assert heights[-1] == pytest.approx(-opts.ground_tolerance, abs=1e-12)
    # the tail is massless: without it, RABBIT moves the same and fails later (a scuff)
    plain = simulate(biped, ZeroTorque(), *pinned_initial_state(biped, STAND_Z, 0), 0, 1.0)
    assert plain.failure is not None and plain.failure.time > f.time + 0.03
    n = res.time.size - 1
    np.testing.assert_array_equal(plain.time[:n], res.time[:n])
    np.testing.assert_allclose(plain.z[:n], res.z[:n], rtol=0, atol=1e-12)


def test_an_initial_state_with_a_torso_frame_in_the_ground_is_refused(biped, tmp_path):
    robot = _with_tail(biped, tmp_path, -1e-3)
    with pytest.raises(SimulationInputError,
                       match=r"'tail', rigidly attached to the torso, 1\.000e-03 m below"):
        simulate(robot, ZeroTorque(), *pinned_initial_state(robot, STAND_Z, 0), 0, 1.0)


def test_a_standing_start_with_a_torso_frame_in_the_ground_is_refused(biped, tmp_path):
    # what rabbit-pin walk and check start from: refused before any walk, as infeasible
    from rabbit_pin.check import check_robot
    from rabbit_pin.exceptions import InfeasibleGaitError
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.scenario import standing_start

    robot = _with_tail(biped, tmp_path, -0.1)  # 0.1 m below the ground in STAND_Z
    with pytest.raises(InfeasibleGaitError, match=r"the standing start clear of the ground "
                       r"\(frame 'tail', rigidly attached to the torso, would be .* m below"):
        standing_start(robot, GaitParameters())
    report = check_robot(robot.urdf, reach=False)
    assert not report.usable and "the standing start clear of the ground" in report.problem
    standing_start(_with_tail(biped, tmp_path, 0.1), GaitParameters())  # clear: no error


def test_a_record_of_a_non_finite_state_reads_back(biped, tmp_path):
    # its last row is not finite, and is the only one a record may have so (load_result)
    robot = unlimited(biped)
    q0, v0 = pinned_initial_state(robot, STAND_Z, 0)
    res = simulate(robot, Blowup(0.0123), q0, v0, 0, 1.0, options=SimulationOptions(mu0=1e3))
    assert not np.isfinite(res.q[-1]).all() and res.failure.kind == "non-finite"
    res.save(tmp_path / "blowup.npz")
    assert load_result(tmp_path / "blowup.npz") == res
    # one sample, not finite from the start: its step's statistics are NaN
    z = np.r_[STAND_Z[:5], 0, 0, 0, 0, 1e160]
    res = simulate(biped, ZeroTorque(), *pinned_initial_state(biped, z, 0), 0, 1.0)
    assert res.time.size == 1 and np.isnan(res.steps[0].max_abs_torque)
    res.save(tmp_path / "at_once.npz")
    assert load_result(tmp_path / "at_once.npz") == res


@pytest.mark.parametrize(
    "integrator, says",
    [
        ("dop853", "the step size fell below the spacing of floating-point numbers"),
        ("scipy-dop853", "Required step size is less than spacing between numbers"),
    ],
)
def test_integrator_breakdown_with_a_finite_state_is_raised(biped, integrator, says):
    # A torque law that jumps by 1e12 N·m inside a sample interval (against the protocol)
    # on a robot without effort limits: DOP853 cannot step across the jump. The state is
    # finite, so this is not a "non-finite" failure but an IntegrationError.
    robot = unlimited(biped)
    q0, v0 = pinned_initial_state(robot, STAND_Z, 0)

    class Jump(Scripted):
        def torque(self, t, q, v, stance, command):
            return np.array([0.0, 0.0, 0.0, 1e12 if t > 0.0123 else 0.0])

    opts = SimulationOptions(mu0=1e3, integrator=integrator)
    with pytest.raises(IntegrationError, match=r"t ≈ 0\.0123 s in step 0") as info:
        simulate(robot, Jump([0] * 4), q0, v0, 0, 1.0, options=opts)
    err = info.value
    assert isinstance(err, RabbitPinError) and err.step == 0
    assert err.t == pytest.approx(0.0123, abs=1e-12)
    assert f"the {integrator} integrator stopped" in str(err) and says in str(err)
    assert "the state is finite there" in str(err) and "\n" not in str(err)


def test_every_kind_is_known():
    assert set(FAILURE_KINDS) == {
        "fall",
        "stance-lift-off",
        "slip",
        "scuff",
        "infeasible-impact",
        "torque-limit",
        "joint-range",
        "non-finite",
        "lift-off-at-push",
        "slip-at-push",
    }
    with pytest.raises(SimulationInputError, match="unknown failure kind 'explosion'"):
        Failure("explosion", 0.0, 0, "")


# --- controller output errors ------------------------------------------------------------
def test_nan_torque_is_a_controller_error(biped, stand):
    with pytest.raises(ControllerOutputError, match=r"Scripted\.torque\(\).*non-finite"):
        simulate(biped, Scripted([0, 0, 0, 0], nan_after=0.1), *stand, 0, 1.0)


def test_wrong_torque_shape_is_a_controller_error(biped, stand):
    class ThreeTorques(Scripted):
        def torque(self, t, q, v, stance, command):
            return np.zeros(3)

    with pytest.raises(ControllerOutputError, match=r"ThreeTorques.*shape \(3,\)"):
        simulate(biped, ThreeTorques([0, 0, 0, 0]), *stand, 0, 1.0)


def test_a_torque_law_returning_none_is_named(biped, stand):
    class Nothing(Scripted):
        def torque(self, t, q, v, stance, command):
            return None

    with pytest.raises(ControllerOutputError, match=r"Nothing.*shape \(\) \(NoneType\)"):
        simulate(biped, Nothing([0, 0, 0, 0]), *stand, 0, 1.0)


def test_a_numpy_duration_is_a_duration(biped, stand):
    a = simulate(biped, ZeroTorque(), *stand, 0, np.float64(0.1))
    b = simulate(biped, ZeroTorque(), *stand, 0, 0.1)
    assert np.array_equal(a.time, b.time) and np.array_equal(a.q, b.q)
    assert simulate(biped, ZeroTorque(), *stand, 0, np.float32(0.1)).time[-1] == pytest.approx(
        0.1, abs=1e-8)


@pytest.mark.parametrize("output", [np.zeros(4) + 1j, [1j, 0, 0, 0], "abc"])
def test_complex_or_text_torques_are_a_controller_error(biped, stand, output):
    """NumPy would drop an imaginary part with a warning, or raise its own error."""
    class Odd(Scripted):
        def torque(self, t, q, v, stance, command):
            return output

    with pytest.raises(ControllerOutputError, match=r"Odd\.torque\(\) at t = 0 s returned .*"
                                                    r"expected 4 real numbers"):
        simulate(biped, Odd([0, 0, 0, 0]), *stand, 0, 1.0)


def test_a_complex_state_or_a_nan_foot_x_is_refused(biped, stand):
    q0, v0 = stand
    with pytest.raises(SimulationInputTypeError, match="q0 must be real: got complex values"):
        simulate(biped, ZeroTorque(), q0.astype(complex), v0, 0, 1.0)
    z = np.r_[0.0, 0.3, -0.3, 0.2, 0.5, np.zeros(5)]
    for foot_x in (float("nan"), float("inf"), True, "0"):
        with pytest.raises(SimulationInputError, match="foot_x must be a finite number"):
            pinned_initial_state(biped, z, 0, foot_x)
    assert pinned_initial_state(biped, z, 0, np.int64(1))[0][0] == pytest.approx(
        pinned_initial_state(biped, z, 0, 0.0)[0][0] + 1.0, abs=1e-15)


@pytest.mark.parametrize("reference", [[0, 0, 0], [1j, 0, 0, 0], "abc"])
def test_a_posture_reference_of_the_wrong_shape_or_kind_is_named(biped, reference):
    with pytest.raises(ParameterError, match="reference=.*must be one real number or four"):
        PDPosture(biped, reference)


# --- bad inputs ---------------------------------------------------------------------------
def _bad_cases(biped, q0, v0):
    q_nan = q0.copy()
    q_nan[3] = np.nan
    v_nan = v0.copy()
    v_nan[0] = np.nan
    q_up = q0.copy()
    q_up[1] += 0.01
    v_move = v0.copy()
    v_move[0] += 0.1
    q_sunk = pinned_initial_state(biped, np.r_[0.0, -0.1, 0.0, 0.2, 0.0, np.zeros(5)], 0)[0]
    no_update = type("NoUpdate", (), {"sample_time": 0.05, "start_step": print, "torque": print})
    ok = ZeroTorque()
    return {
        "q0 NaN": (dict(q0=q_nan), "q0 contains NaN"),
        "v0 NaN": (dict(v0=v_nan), "v0 contains NaN"),
        "q0 shape": (dict(q0=q0[:5]), r"q0 must have shape \(7,\)"),
        "stance 2": (dict(stance=2), "stance must be 0 or 1"),
        "stance float": (dict(stance=0.5), "stance must be 0 or 1"),
        "foot in the air": (dict(q0=q_up), "stance foot .* at height"),
        "foot moving": (dict(v0=v_move), "moves the stance foot"),
        "swing foot below ground": (dict(q0=q_sunk), "swing foot .* below the ground"),
        "zero duration": (dict(duration=0.0), "duration=0.0"),
        "negative duration": (dict(duration=-1.0), "duration=-1.0"),
        "NaN duration": (dict(duration=float("nan")), "duration=nan"),
        "duration beyond the bound": (dict(duration=600.5), "more than the 600 s a run may last"),
        "record beyond its bound": (
            dict(duration=300.0, controller=ZeroTorque(sample_time=1e-3)),
            r"would record about 6.6e\+05 samples .*more than the 500000",
        ),
        "missing update": (dict(controller=no_update()), "lacks update"),
        "not a controller": (dict(controller=object()), "lacks sample_time, start_step"),
        "zero sample time": (dict(controller=Scripted([0] * 4, sample_time=0.0)), "sample_time"),
        "max_steps 0": (dict(max_steps=0, controller=ok), "max_steps=0"),
        "options type": (dict(options={"tolerance": 1e-10}), "options must be a SimulationOptions"),
        "q0 strings": (dict(q0=["a"] * 7), r"q0 must be a numeric array of shape \(7,\)"),
        "q0 None": (dict(q0=None), r"q0 must be a numeric array of shape \(7,\), got NoneType"),
        "stance str": (dict(stance="0"), "stance must be 0 or 1"),
        "duration str": (dict(duration="1"), "duration='1' must be a positive finite time"),
        "max_steps float": (dict(max_steps=1.5, controller=ok), "max_steps=1.5"),
        "controller None": (dict(controller=None), "controller NoneType lacks sample_time"),
        "sample time str": (dict(controller=Scripted([0] * 4, sample_time="0.05")),
                            "sample_time='0.05'"),
    }


#: The cases of a wrong type: SimulationInputTypeError, also a TypeError.
TYPE_CASES = {"stance float", "missing update", "not a controller", "options type",
              "q0 strings", "q0 None", "stance str", "duration str", "max_steps float",
              "controller None", "sample time str"}


CASES = [
    "q0 NaN",
    "v0 NaN",
    "q0 shape",
    "stance 2",
    "stance float",
    "foot in the air",
    "foot moving",
    "swing foot below ground",
    "zero duration",
    "negative duration",
    "NaN duration",
    "duration beyond the bound",
    "record beyond its bound",
    "missing update",
    "not a controller",
    "zero sample time",
    "max_steps 0",
    "options type",
    "q0 strings",
    "q0 None",
    "stance str",
    "duration str",
    "max_steps float",
    "controller None",
    "sample time str",
]


@pytest.mark.parametrize("case", CASES)
def test_bad_input(biped, stand, case):
    q0, v0 = stand
    changes, pattern = _bad_cases(biped, q0, v0)[case]
    kwargs = dict(controller=ZeroTorque(), q0=q0, v0=v0, stance=0, duration=1.0)
    kwargs.update(changes)
    with pytest.raises(SimulationInputError, match=pattern) as info:
        simulate(biped, **kwargs)
    assert isinstance(info.value, RabbitPinError)
    assert "\n" not in str(info.value)
    assert isinstance(info.value, TypeError) == (case in TYPE_CASES)
    assert isinstance(info.value, SimulationInputTypeError) == (case in TYPE_CASES)


def test_a_biped_of_the_wrong_type_is_a_type_error(stand):
    with pytest.raises(SimulationInputTypeError, match="biped must be a rabbit_pin Biped, got str"):
        simulate("rabbit", ZeroTorque(), *stand, 0, 1.0)


@pytest.mark.parametrize(
    "field, value, error, pattern",
    [
        ("tolerance", 0.0, ParameterError, r"tolerance=0.0: must be a finite number > 0 \[-\]"),
        ("tolerance", -1e-10, ParameterError, "tolerance=-1e-10: must be a finite number > 0"),
        ("tolerance", float("nan"), ParameterError, "tolerance=nan: must be a finite number"),
        ("tolerance", 1e-15, ParameterError, "tolerance=1e-15: below 1e-14"),
        ("tolerance", "1e-10", ParameterTypeError, "tolerance='1e-10': .*got str"),
        ("output_step", 0.0, ParameterError, r"output_step=0.0: .* > 0 \[s\]"),
        ("mu0", -0.1, ParameterError, "mu0=-0.1"),
        ("mu0", True, ParameterTypeError, "mu0=True: .*got bool"),
        ("torque_policy", "clip", ParameterError, "torque_policy='clip': must be one of"),
        ("range_policy", "stop", ParameterError, "range_policy='stop': must be one of"),
        ("integrator", None, ParameterError, "integrator=None: must be one of"),
        ("max_torso_angle", 2.0, ParameterError, "max_torso_angle=2.0: must be below"),
        ("min_step_length", -0.01, ParameterError, "min_step_length=-0.01: must be non-negative"),
        ("min_step_length", float("inf"), ParameterError, "min_step_length=inf: must be a finite"),
    ],
)
def test_bad_options(field, value, error, pattern):
    with pytest.raises(error, match=pattern) as info:
        SimulationOptions(**{field: value})
    assert info.value.name == f"SimulationOptions.{field}" and "\n" not in str(info.value)


def test_options_store_plain_floats():
    opts = SimulationOptions(tolerance=np.float32(1e-9), output_step=1, mu0=np.float64(0.5))
    assert all(type(getattr(opts, f)) is float for f in ("tolerance", "output_step", "mu0"))
    assert SimulationOptions.from_dict(json.loads(json.dumps(opts.to_dict()))) == opts


def test_pinned_initial_state_rejects_bad_z(biped):
    with pytest.raises(SimulationInputError, match=r"shape \(10,\)"):
        pinned_initial_state(biped, np.zeros(9), 0)
    with pytest.raises(SimulationInputError, match="stance"):
        pinned_initial_state(biped, np.zeros(10), 3)


def test_time_at_the_limit_counts_up_to_a_failure_inside_an_interval(biped):
    # The swing hip at its 150 N·m limit from t = 0 (clipped), the swing knee (no limit)
    # blowing up from 0.0123 s on: the stretch at the limit ends with the run.
    legs = tuple(dataclasses.replace(leg, hip_effort_limit=150.0) for leg in unlimited(biped).legs)
    robot = dataclasses.replace(biped, legs=legs)
    q0, v0 = pinned_initial_state(robot, STAND_Z, 0)

    class HipAtLimitThenBlowup(Blowup):
        def torque(self, t, q, v, stance, command):
            return super().torque(t, q, v, stance, command) + np.array([0.0, 150.0, 0.0, 0.0])

    opts = SimulationOptions(mu0=1e3)
    res = simulate(robot, HipAtLimitThenBlowup(0.0123), q0, v0, 0, 1.0, options=opts)
    f = check(res, "non-finite", 0.0123, 0.0123 + 1e-12)
    assert res.steps[0].time_at_torque_limit == pytest.approx(f.time, rel=0, abs=1e-15)


def _rabbit_with(tmp_path, name, edit):
    """RABBIT's URDF with one edit of its text, loaded."""
    from rabbit_pin.resources import urdf_path

    text = urdf_path().read_text()
    edited = edit(text)
    assert edited != text
    path = tmp_path / name
    path.write_text(edited)
    return load_biped(path)


@pytest.mark.parametrize("stance", [0, 1])
def test_each_stance_checks_its_own_legs_ranges(tmp_path, stance):
    # The right knee stops at 1.2 rad, the left at 1.5: the swing knee driven to 1.34 rad
    # fails on the right leg's range only (the ranges follow the relabeling).
    import re

    robot = _rabbit_with(tmp_path, "short_right_knee.urdf", lambda t: re.sub(
        r'(<joint name="right_knee".*?<limit lower="0.0" upper=")1.5"', r'\g<1>1.2"', t,
        flags=re.S))
    q0, v0 = pinned_initial_state(robot, STAND_Z, stance)
    law = PDPosture(robot, STANCE_POSTURE + [0.0, 0.0, 0.0, 0.74], kp=60.0, kd=6.0)
    res = simulate(robot, law, q0, v0, stance, 0.4, options=SimulationOptions(mu0=10.0))
    swing = ("right_knee", "left_knee")[stance]
    if swing == "right_knee":
        f = check(res, "joint-range", 0.01, 1.0)
        assert abs(res.z[-1, 4] - (1.2 + 1e-9)) <= 1e-12
        assert f.message.startswith("joint right_knee (knee_sw) at 1.200000001 rad went beyond "
                                    "the upper end of its URDF range, 1.2 rad")
    else:
        assert res.failure is None, res.failure
        assert 1.25 < np.max(res.z[:, 4]) < 1.5  # past the right knee's stop, inside its own


def test_a_joint_about_minus_y_has_its_range_mirrored(tmp_path):
    # RABBIT's knees about -y with the URDF's range [0, 1.5] kept: about +y it is
    # [-1.5, 0], so straightening the stance knee from -0.2 towards +0.4 fails at 0
    import re

    robot = _rabbit_with(tmp_path, "minus_y_knees.urdf", lambda t: re.sub(
        r'(<joint name="(left|right)_knee".*?)<axis xyz="0 1 0"/>', r'\1<axis xyz="0 -1 0"/>',
        t, flags=re.S))
    posture = np.array([-0.1, -0.3, -0.2, -0.6])  # knees bent the way they now bend
    q0, v0 = pinned_initial_state(robot, np.r_[0.0, posture, np.zeros(5)], 0)
    law = PDPosture(robot, posture + [0.0, 0.0, 0.6, 0.0], kp=60.0, kd=6.0)
    res = simulate(robot, law, q0, v0, 0, 1.0, options=SimulationOptions(mu0=10.0))
    f = check(res, "joint-range", 0.01, 1.0)
    assert abs(res.z[-1, 3] - 1e-9) <= 1e-12
    assert f.message.startswith("joint left_knee (knee_st) at 0.000000001 rad went beyond the "
                                "upper end of its URDF range, 0 rad (angles about +y; it turns "
                                "about -y in the URDF, whose range is this one mirrored")
