"""The final state through the impact map (eq. 42–52) and the gait parameters."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.conventions import NZ1, Z_RELABEL, pinned_configuration, z_from_state
from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError, RabbitPinError
from rabbit_pin.final_state import (
    final_pose,
    impact_constraints,
    pendulum_post_impact_speed,
    solve_final_state,
)
from rabbit_pin.gait import GaitParameters
from rabbit_pin.impact import apply_impact

GAITS = [
    GaitParameters(),
    GaitParameters(speed=0.10, step_time=1.0),
    GaitParameters(speed=0.20, step_time=0.8),
]


@pytest.mark.parametrize("gait", GAITS, ids=lambda g: f"{g.speed}-{g.step_time}")
def test_final_pose_geometry(dyn, gait):
    z1f = final_pose(dyn, gait)
    q, _ = pinned_configuration(dyn.biped, dyn.data, z1f, 0, 0.0)
    np.testing.assert_allclose(dyn.foot_position(q, 0), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(dyn.foot_position(q, 1), [gait.step_length, 0.0], atol=1e-10)
    assert z1f[0] == 0.0
    np.testing.assert_allclose(z1f[3:], gait.knee_flexion)


@pytest.mark.parametrize("gait", GAITS, ids=lambda g: f"{g.speed}-{g.step_time}")
def test_z2f_satisfies_equalities_and_inequalities(dyn, gait):
    fs = solve_final_state(dyn, gait)
    z2f = fs.z[NZ1:]
    np.testing.assert_allclose(fs.A_eq @ z2f, fs.b_eq, atol=1e-8)
    assert np.all(fs.A_ineq @ z2f >= -1e-10)
    # the same facts measured on the impact map itself
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, fs.z[:NZ1], 0, 0.0)
    v_minus = K_prime @ z2f
    foot_v = dyn.foot_velocity(q, v_minus, 1)
    np.testing.assert_allclose(foot_v, [0.0, gait.impact_velocity], atol=1e-8)
    res = apply_impact(dyn, q, v_minus, 0, gait.mu0)
    assert res.feasible
    assert abs(res.v_plus[2]) < 1e-8  # torso rate after impact
    # (43) on the centre of mass, (44) on the hip, measured by Pinocchio's own COM velocity
    _, com_velocity = dyn.com(q, res.v_plus)
    assert com_velocity[0] == pytest.approx(fs.post_impact_speed, abs=1e-8)
    assert abs((dyn.hip_jacobian(q) @ res.v_plus)[1]) < 1e-8
    np.testing.assert_allclose(fs.z_post, Z_RELABEL @ z_from_state(dyn.biped, q, res.v_plus, 0),
                               atol=1e-12)


def impact_rows_by_pinocchio(dyn, q: np.ndarray, v_minus: np.ndarray, mu0: float) -> dict:
    """What each row of (50) measures, from Pinocchio alone (docs/conventions.md).

    Stance leg 0, swing leg 1 touching down. The impact is ``pin.impulseDynamics`` with the
    swing foot's rows ``(z, x)`` of its ``LOCAL_WORLD_ALIGNED`` Jacobian (``r = 0``); the
    velocities are Pinocchio's frame, joint and centre-of-mass velocities.
    """
    model, data = dyn.model, dyn.biped.create_data()
    old_foot, new_foot = (leg.foot_frame for leg in dyn.biped.legs)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    J2 = pin.computeFrameJacobian(model, data, q, new_foot, lwa)[[2, 0]]  # (normal, tangential)
    v_plus = pin.impulseDynamics(model, data, q, v_minus, J2, 0.0).copy()
    lam_n, lam_t = data.impulse_c.copy()

    def frame_velocity(v: np.ndarray, frame: int) -> np.ndarray:
        pin.forwardKinematics(model, data, q, v)
        return pin.getFrameVelocity(model, data, frame, lwa).linear.copy()

    pin.forwardKinematics(model, data, q, v_plus)
    hip = pin.getVelocity(model, data, dyn.biped.legs[0].hip_joint, lwa).linear.copy()
    pin.centerOfMass(model, data, q, v_plus)
    swing_before = frame_velocity(v_minus, new_foot)
    return {
        "eq": np.array([
            v_plus[2],  # torso pitch rate after (q = (x_b, z_b, θ, ...), v = q̇)
            data.vcom[0][0],  # centre-of-mass ẋ after
            hip[2],  # hip ż after
            swing_before[2],  # swing foot ż before
            swing_before[0],  # swing foot ẋ before
        ]),
        "ineq": np.array([
            frame_velocity(v_plus, old_foot)[2],  # old stance foot ż after: lift-off (46)
            lam_n,  # (47): λn ≥ 0, μ0 λn + λt ≥ 0, μ0 λn − λt ≥ 0
            mu0 * lam_n + lam_t,
            mu0 * lam_n - lam_t,
        ]),
    }


@pytest.mark.parametrize("gait", GAITS, ids=lambda g: f"{g.speed}-{g.step_time}")
def test_impact_rows_measure_what_they_name(dyn, gait):
    """Each row of A_eq and A_ineq, applied to any Z2, is the quantity it names, measured
    by Pinocchio on the impact of v⁻ = K'(Z1f) Z2: in particular the lift-off row is the
    *vertical* velocity of the old stance foot after the impact (not its horizontal one,
    nor a component of the impulse)."""
    z1f = final_pose(dyn, gait)
    A_eq, b_eq, A_ineq = impact_constraints(dyn, z1f, gait, post_impact_speed=0.25)
    np.testing.assert_array_equal(b_eq, [0.0, 0.25, 0.0, gait.impact_velocity, 0.0])
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, z1f, 0, 0.0)
    rng = np.random.default_rng(13)
    for i, z2 in enumerate(rng.normal(0.0, 1.0, (8, NZ1))):
        measured = impact_rows_by_pinocchio(dyn, q, K_prime @ z2, gait.mu0)
        np.testing.assert_allclose(A_eq @ z2, measured["eq"], rtol=0, atol=1e-9,
                                   err_msg=f"A_eq, Z2 number {i}")
        np.testing.assert_allclose(A_ineq @ z2, measured["ineq"], rtol=0, atol=1e-9,
                                   err_msg=f"A_ineq, Z2 number {i}")
    # and the solved final state meets (42)-(47) as Pinocchio measures them
    fs = solve_final_state(dyn, gait)
    at_z2f = impact_rows_by_pinocchio(dyn, q, K_prime @ fs.z[NZ1:], gait.mu0)
    np.testing.assert_allclose(at_z2f["eq"], fs.b_eq, atol=1e-8)
    assert np.all(at_z2f["ineq"] >= -1e-10)


def test_pendulum_target_close_to_symmetric_formula(dyn):
    gait = GaitParameters()
    z1f = final_pose(dyn, gait)
    v = pendulum_post_impact_speed(dyn, z1f, gait.step_time)
    h = 0.78
    w = math.sqrt(9.81 / h)
    s = gait.step_length
    v_sym = (s / 2) * w / math.tanh(w * gait.step_time / 2)
    assert v == pytest.approx(v_sym, rel=0.06), (v, v_sym)
    assert 0.26 < v < 0.35


def test_pendulum_target_reaches_the_final_centre_of_mass(dyn):
    """(43), the module's rule: the pendulum x'' = w^2 x, w = sqrt(g/h), started at the
    centre of mass x0 of the step's first pose with the speed it returns, is at the centre of
    mass x1 of the final pose after t_f: x0 cosh(w t_f) + (v/w) sinh(w t_f) = x1. Positions
    relative to the stance foot, h the mean height, all from Pinocchio."""
    gait = GaitParameters()
    z1f = final_pose(dyn, gait)
    first = z1f[[0, 2, 1, 4, 3]]  # the final pose relabeled: stance and swing entries swapped
    data = dyn.biped.create_data()
    com = []
    for z1 in (first, z1f):
        q, _ = pinned_configuration(dyn.biped, data, z1, 0, 0.0)  # stance foot at x = 0
        com.append(pin.centerOfMass(dyn.model, data, q)[[0, 2]].copy())
    (x0, h0), (x1, h1) = com
    assert x0 < 0.0 < x1
    w = math.sqrt(9.81 / (0.5 * (h0 + h1)))
    T = gait.step_time
    v = pendulum_post_impact_speed(dyn, z1f, T)
    assert x0 * math.cosh(w * T) + v / w * math.sinh(w * T) == pytest.approx(x1, abs=1e-12)


def test_override_of_post_impact_speed(dyn):
    fs = solve_final_state(dyn, GaitParameters(post_impact_speed=0.3))
    assert fs.post_impact_speed == 0.3
    assert fs.b_eq[1] == 0.3


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"step_time": 1.2, "sample_time": 0.07}, "step_time/sample_time"),
        ({"step_time": -1.0}, "step_time"),
        ({"sample_time": 0.0}, "sample_time"),
        ({"impact_velocity": 0.0}, "impact_velocity"),
        ({"impact_velocity": 0.05}, "impact_velocity"),
        ({"alpha": 1.0}, "alpha"),
        ({"alpha": 0.0}, "alpha"),
        ({"speed": float("nan")}, "speed"),
        ({"knee_flexion": 0.0}, "knee_flexion"),
    ],
)
def test_bad_gait_parameters(kwargs, name):
    with pytest.raises(ParameterError) as info:
        GaitParameters(**kwargs)
    assert info.value.name == name
    assert isinstance(info.value, RabbitPinError)


@pytest.mark.parametrize("speed", [1.5, 3.0])
def test_too_fast_is_infeasible_and_named(dyn, speed):
    with pytest.raises(InfeasibleGaitError) as info:
        solve_final_state(dyn, dataclasses.replace(GaitParameters(), speed=speed))
    assert info.value.condition
    assert "infeasible gait" in str(info.value)


def test_too_fast_for_the_velocity_box_names_it(dyn):
    """At 0.3 m/s with 1.2 s steps the exact Z2f needs a joint rate of 4.35 rad/s > 3."""
    with pytest.raises(InfeasibleGaitError) as info:
        solve_final_state(dyn, GaitParameters(speed=0.3))
    assert "velocity box |Z2f| <= 3 rad/s; try a lower speed" in str(info.value)
    assert str(info.value).endswith("(the box is GaitParameters.velocity_bound, in the "
                                    "Python API))")
    # a wider box makes the same gait feasible, with the equalities met exactly
    fs = solve_final_state(dyn, GaitParameters(speed=0.3, velocity_bound=5.0))
    np.testing.assert_allclose(fs.A_eq @ fs.z[NZ1:], fs.b_eq, atol=1e-10)
    assert np.max(np.abs(fs.z[NZ1:])) > 3.0
