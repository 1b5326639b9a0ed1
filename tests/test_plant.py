"""The plant beyond the URDF: viscous joint friction and rotor inertia (armature)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import cumulative_simpson

from rabbit_pin.app import simulation_options
from rabbit_pin.conventions import labeling
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import ParameterError, ParameterTypeError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.impact import apply_impact
from rabbit_pin.sim import (
    CubicPosture,
    PDPosture,
    SimulationOptions,
    ZeroTorque,
    pinned_initial_state,
    simulate,
)
from rabbit_pin.sim.result import SAMPLED_ARRAYS
from rabbit_pin.sim.simulator import plant
from rabbit_pin.sim.swing import PinnedSwingModel

#: The passive collapse of tests/test_sim.py (torso leaning, swing shank folded up, the
#: knee at 2.8 rad: beyond RABBIT's range, so these runs of the bare dynamics ignore it).
PASSIVE_Z = np.array([0.05, -0.1, 0.0, 0.2, 2.8, 0.0, 0.0, 0.0, 0.0, 0.0])
#: Its scripted step: a cubic posture change under PD control, swing foot 3 cm up.
STEP_START = np.array([-0.1, -0.3, 0.2, 0.6])
STEP_END = np.array([-0.1 + 0.12, -0.1 - 0.12, 0.2, 0.2])
STEP_Z = np.r_[0.0, STEP_START, 0.0, 0.5, 0.0, 0.0, 0.0]
DAMPING = (1.0, 2.0, 0.5, 1.5)  # [N·m·s/rad], joint order
ARMATURE = (0.83, 0.5, 0.83, 0.25)  # [kg·m²], joint order


def joint_rates(biped, v):
    """``q̇`` of the joints in joint order ``(hip₀, knee₀, hip₁, knee₁)``, rows of ``v``."""
    return v[:, PinnedSwingModel(biped).joint_v_index]


def passive(biped, **options):
    q0, v0 = pinned_initial_state(biped, PASSIVE_Z, stance=0, foot_x=0.3)
    return simulate(biped, ZeroTorque(), q0, v0, 0, 5.0,
                    SimulationOptions(output_step=1e-3, range_policy="ignore", **options))


def scripted_step(biped, **options):
    q0, v0 = pinned_initial_state(biped, STEP_Z, stance=0)
    controller = PDPosture(biped, CubicPosture(STEP_START, STEP_END, 0.5), kp=300.0, kd=30.0)
    return simulate(biped, controller, q0, v0, 0, 2.0, SimulationOptions(**options), max_steps=1)


def work_along(t, power):
    """``∫ power dt`` from ``t[0]`` at every sample, by Simpson's rule on each smooth piece.

    A controller sample is recorded twice (the end of an interval with the old command,
    then the start of the next with the new one, at the same time or one ulp apart), and
    the torque may jump there: each piece runs from one such pair to the next.
    """
    cuts = np.flatnonzero(np.diff(t) <= 1e-12) + 1
    out, total = np.empty_like(t), 0.0
    for rows in np.split(np.arange(t.size), cuts):
        piece = cumulative_simpson(power[rows], x=t[rows], initial=0.0) if rows.size > 1 else [0]
        out[rows] = total + np.asarray(piece)
        total = out[rows[-1]]
    return out


def energies(dyn, result, rows=slice(None)):
    return np.array([dyn.total_energy(q, v) for q, v in zip(result.q[rows], result.v[rows],
                                                           strict=True)])


def same_run(a, b):
    for name in (*SAMPLED_ARRAYS, "touchdowns", "pushes"):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert a.steps == b.steps and a.failure == b.failure


# --- all zero: the simulator as it was --------------------------------------------------
def test_zero_damping_and_armature_are_the_plain_simulator(biped):
    zeros = {"joint_damping": (0.0,) * 4, "joint_armature": [0, 0, 0, 0]}
    assert plant(biped, SimulationOptions(**zeros)) is biped  # the URDF's model, not a copy
    assert PinnedSwingModel(biped, (0.0,) * 4)._damping_by_v is None
    # explicit zeros are the default options, so a walk takes the plain simulator's path
    gait = GaitParameters()
    assert simulation_options(gait, **zeros) == simulation_options(gait)


# --- rotor inertia ----------------------------------------------------------------------
def test_the_armature_option_is_pinocchios_model_armature(biped):
    """Two ways to the same plant, bit for bit: the option, and a model given the armature."""
    model = pin.Model(biped.model)
    armature = np.zeros(biped.nv)
    armature[PinnedSwingModel(biped).joint_v_index] = ARMATURE
    model.armature = armature
    heavy = dataclasses.replace(biped, model=model)
    by_option = scripted_step(biped, joint_armature=ARMATURE)
    by_model = scripted_step(heavy)
    assert by_option.n_steps == 1 and by_option.failure is None
    same_run(by_option, by_model)
    # the armature is in the joint-space mass matrix, so in the motion: not the URDF's
    nominal = scripted_step(biped)
    assert abs(nominal.touchdowns[0, 0] - by_option.touchdowns[0, 0]) > 1e-4  # 3.1e-4 s


def test_the_impact_map_uses_the_plants_mass_matrix(biped):
    result = scripted_step(biped, joint_armature=ARMATURE)
    (step,) = result.steps
    heavy = BipedDynamics(plant(biped, SimulationOptions(joint_armature=ARMATURE)))
    q, v_pre = step.q_pre, step.v_pre
    expected = apply_impact(heavy, q, v_pre, 0, 0.6)
    np.testing.assert_array_equal(step.v_post, expected.v_plus)
    np.testing.assert_allclose(heavy.foot_velocity(q, step.v_post, 1), 0.0, atol=1e-12)
    # the same pre-impact state with the URDF's inertia alone jumps elsewhere
    light = apply_impact(BipedDynamics(biped), q, v_pre, 0, 0.6)
    assert np.max(np.abs(light.v_plus - step.v_post)) > 1e-2
    # kinetic energy with the rotors does not increase through the impact
    assert heavy.kinetic_energy(q, step.v_post) < heavy.kinetic_energy(q, v_pre)


def test_a_passive_swing_with_armature_conserves_the_plants_energy(biped):
    result = passive(biped, joint_armature=ARMATURE)
    assert result.failure is not None and result.n_steps == 0  # it slips as it falls
    heavy = BipedDynamics(plant(biped, SimulationOptions(joint_armature=ARMATURE)))
    e = energies(heavy, result)
    drift = np.max(np.abs(e - e[0])) / abs(e[0])
    light = energies(BipedDynamics(biped), result)
    print(f"armature: relative energy drift {drift:.2e}; without the rotors' "
          f"{np.max(np.abs(light - light[0])) / abs(light[0]):.2e}")
    assert drift <= 1e-8  # as the passive swing without armature (tests/test_sim.py)
    assert np.max(np.abs(light - light[0])) / abs(light[0]) > 1e-4  # the rotors carry energy


# --- viscous joint friction ---------------------------------------------------------------
def test_damping_dissipates_what_the_power_balance_says(biped):
    """Passive swing: dE/dt = −Σ b q̇², integrated on the 1 ms record (Simpson's rule)."""
    result = passive(biped, joint_damping=DAMPING)
    dyn = BipedDynamics(biped)
    e = energies(dyn, result)
    power = -(np.array(DAMPING) * joint_rates(biped, result.v) ** 2).sum(axis=1)
    dissipated = work_along(result.time, power)
    error = np.max(np.abs(e - e[0] - dissipated))
    print(f"damping: |E − E0 − ∫P| ≤ {error:.2e} J of {-dissipated[-1]:.3f} J dissipated")
    assert -dissipated[-1] > 1.0  # friction took a measurable part of the energy
    assert error <= 1e-8 * -dissipated[-1]


def test_damping_with_motor_torques_follows_the_power_balance(biped):
    """dE/dt = uᵀq̇ − Σ b q̇² under PD torques, up to the touchdown.

    The PD transient at the start is fast (≈ 40 rad/s), so Simpson's rule on the record
    needs a fine grid; its error shrinks as h⁴ (measured: 2.0e-8 J at 0.2 ms, 1.3e-9 J at
    0.1 ms, a ratio of 15.5), which shows that what is left is the quadrature's.
    """
    errors = []
    for h in (2e-4, 1e-4):
        result = scripted_step(biped, joint_damping=DAMPING, output_step=h)
        assert result.n_steps == 1
        keep = result.time < result.touchdowns[0, 0]  # before the impact
        t, v, u = result.time[keep], result.v[keep], result.torque[keep]
        qd = joint_rates(biped, v)
        power = ((u - np.array(DAMPING) * qd) * qd).sum(axis=1)
        e = energies(BipedDynamics(biped), result, keep)
        work = work_along(t, power)
        scale = np.max(np.abs(work))
        errors.append(np.max(np.abs(e - e[0] - work)))
    print(f"damping and torques: |E − E0 − ∫P| ≤ {errors[0]:.2e}, {errors[1]:.2e} J at 0.2, "
          f"0.1 ms (|∫P| up to {scale:.2f} J)")
    assert scale > 0.5
    assert errors[1] <= 1e-8 * scale
    assert errors[0] / errors[1] >= 8.0  # Simpson's h⁴ (16), not a physics error (h⁰)


def test_damping_is_a_joint_torque_of_minus_b_qdot(biped):
    """The option against a controller that applies −b q̇ itself (Xc order, stance labels)."""

    class Friction(ZeroTorque):
        def torque(self, t, q, v, stance, command):
            lab = labeling(biped, stance)
            b = np.zeros(biped.nv)
            b[PinnedSwingModel(biped).joint_v_index] = DAMPING
            return -(b * v)[lab.v_index[1:]] * lab.sign[1:] * lab.sign[1:]

    q0, v0 = pinned_initial_state(biped, PASSIVE_Z, stance=0, foot_x=0.3)
    by_option = simulate(biped, ZeroTorque(), q0, v0, 0, 5.0,
                         SimulationOptions(joint_damping=DAMPING, range_policy="ignore"))
    by_torque = simulate(biped, Friction(), q0, v0, 0, 5.0,
                         SimulationOptions(range_policy="ignore"))
    assert by_option.failure.kind == by_torque.failure.kind == "fall"
    assert by_option.failure.time == pytest.approx(by_torque.failure.time, abs=1e-12)
    np.testing.assert_allclose(by_option.z, by_torque.z, rtol=0, atol=1e-12)
    assert np.all(by_option.torque == 0.0)  # the motors did nothing: friction is not recorded


@pytest.mark.parametrize(
    ("field", "value", "error", "words"),
    [("joint_damping", 1.0, ParameterTypeError, "must be 4 finite numbers ≥ 0 .*got float"),
     ("joint_damping", (1.0, 2.0), ParameterError, "got 2"),
     ("joint_damping", (1.0, -2.0, 0.0, 0.0), ParameterError,
      r"joint_damping\[1\]=-2.0: must be ≥ 0"),
     ("joint_armature", (0.0, 0.0, float("nan"), 0.0), ParameterError,
      r"joint_armature\[2\]=nan: must be a finite number \[kg·m²\]"),
     ("joint_armature", "0.83", ParameterTypeError, "got str"),
     # a stiffness beyond double precision (1e200 once ended in a ZeroDivisionError)
     ("joint_damping", (0.0, 1e200, 0.0, 0.0), ParameterError,
      r"must be at most 10000 \[N·m·s/rad\] for each joint"),
     ("joint_armature", (1e4 * (1 + 1e-12),) * 4, ParameterError,
      r"must be at most 10000 \[kg·m²\]")],
)
def test_bad_plant_values_are_refused(field, value, error, words):
    with pytest.raises(error, match=words) as info:
        SimulationOptions(**{field: value})
    assert f"SimulationOptions.{field}" in str(info.value) and "\n" not in str(info.value)
