"""The final state through the impact map (eq. 42–52) and the gait parameters."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rabbit_pin.conventions import NZ1, Z_RELABEL, pinned_configuration, z_from_state
from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError, RabbitPinError
from rabbit_pin.final_state import final_pose, pendulum_post_impact_speed, solve_final_state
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
    assert "velocity box" in str(info.value)
    # a wider box makes the same gait feasible, with the equalities met exactly
    fs = solve_final_state(dyn, GaitParameters(speed=0.3, velocity_bound=5.0))
    np.testing.assert_allclose(fs.A_eq @ fs.z[NZ1:], fs.b_eq, atol=1e-10)
    assert np.max(np.abs(fs.z[NZ1:])) > 3.0
