"""The planar convention, written once in rabbit_pin.conventions, tested here.

Relabeling, K(Z1) and K'(Z1), the angle signs, torques in Xc order and the paper's
coordinates, on every shipped robot (one of them has a leg with joint axes about −y).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.conventions import (
    NZ1,
    Z_RELABEL,
    labeling,
    leg_swap_matrix,
    paper_coordinates,
    pinned_configuration,
    pinned_state,
    state_from_z,
    xc_limits,
    z_from_state,
)
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import RabbitPinError, StateError
from rabbit_pin.model import Biped

N_STATES = 20


def _zs(seed: int, tools, n: int = N_STATES):
    rng = np.random.default_rng(seed)
    for i in range(n):
        yield i, tools["random_z"](rng), rng


# --- relabeling ---------------------------------------------------------------------------


def test_relabel_matrices_are_involutions(any_biped: Biped) -> None:
    np.testing.assert_array_equal(Z_RELABEL @ Z_RELABEL, np.eye(10))
    np.testing.assert_array_equal(np.sort(Z_RELABEL, axis=1)[:, -1], np.ones(10))  # permutation
    P = leg_swap_matrix(any_biped)
    np.testing.assert_array_equal(P @ P, np.eye(any_biped.nq), err_msg=any_biped.name)
    np.testing.assert_array_equal(P.T @ P, np.eye(any_biped.nq), err_msg=any_biped.name)
    np.testing.assert_array_equal(P[:3, :3], np.eye(3), err_msg="base and pitch are not legs")


def test_relabel_matrix_is_the_documented_swap() -> None:
    """docs/conventions.md: Z = (q1, hip_st, hip_sw, knee_st, knee_sw) and its rates;
    relabeling swaps the stance and swing entries and keeps q1 and q̇1."""
    swapped = {0: 0, 1: 2, 2: 1, 3: 4, 4: 3}  # written out, entry by entry
    expected = np.zeros((10, 10))
    for new, old in swapped.items():
        expected[new, old] = expected[5 + new, 5 + old] = 1.0
    np.testing.assert_array_equal(Z_RELABEL, expected)


@pytest.mark.parametrize("stance", [0, 1])
def test_z_from_state_is_the_documented_layout(any_biped: Biped, state_tools, stance) -> None:
    """docs/conventions.md: q = (x_b, z_b, θ, hip₀, knee₀, hip₁, knee₁), v = q̇, and
    Z = (θ, hip_st, hip_sw, knee_st, knee_sw, rates), angles about +y (a joint about −y
    has its sign flipped, Leg.hip_sign / knee_sign, checked in test_model.py)."""
    legs = any_biped.legs
    hip_q, knee_q = (3, 5), (4, 6)  # the layout of q, written out
    assert [(leg.hip_q, leg.knee_q) for leg in legs] == list(zip(hip_q, knee_q, strict=True))
    st, sw = stance, 1 - stance
    rng = np.random.default_rng(80 + stance)
    for i in range(N_STATES):
        q, v = state_tools["random_state"](any_biped, rng)

        def angles(x: np.ndarray) -> list[float]:
            return [
                x[2],
                legs[st].hip_sign * x[hip_q[st]],
                legs[sw].hip_sign * x[hip_q[sw]],
                legs[st].knee_sign * x[knee_q[st]],
                legs[sw].knee_sign * x[knee_q[sw]],
            ]

        np.testing.assert_array_equal(
            z_from_state(any_biped, q, v, stance), angles(q) + angles(v),
            err_msg=f"{any_biped.name} stance {stance} state {i}",
        )


def test_relabeling_consistency(any_biped: Biped, state_tools) -> None:
    """z_from_state(q, v, stance=1) == Z_RELABEL @ z_from_state(q, v, stance=0)."""
    rng = np.random.default_rng(7)
    for i in range(N_STATES):
        q, v = state_tools["random_state"](any_biped, rng)
        np.testing.assert_array_equal(
            z_from_state(any_biped, q, v, 1),
            Z_RELABEL @ z_from_state(any_biped, q, v, 0),
            err_msg=f"{any_biped.name} state {i}",
        )


def test_leg_swap_is_a_symmetry_of_the_robot(any_dyn: BipedDynamics, state_tools) -> None:
    """Swapping the true legs' coordinates: same Z with the other stance label, same M, E."""
    biped = any_dyn.biped
    P = leg_swap_matrix(biped)
    rng = np.random.default_rng(8)
    for i in range(N_STATES):
        q, v = state_tools["random_state"](biped, rng)
        tag = f"{biped.name} state {i}"
        for stance in (0, 1):
            np.testing.assert_allclose(
                z_from_state(biped, P @ q, P @ v, 1 - stance),
                z_from_state(biped, q, v, stance),
                atol=1e-15,
                err_msg=f"{tag} stance {stance}",
            )
        np.testing.assert_allclose(
            any_dyn.mass_matrix(P @ q), P @ any_dyn.mass_matrix(q) @ P, atol=1e-12, err_msg=tag
        )
        np.testing.assert_allclose(
            any_dyn.total_energy(P @ q, P @ v), any_dyn.total_energy(q, v), rtol=1e-12, err_msg=tag
        )
        for leg in (0, 1):
            np.testing.assert_allclose(
                any_dyn.foot_position(P @ q, leg), any_dyn.foot_position(q, 1 - leg), atol=1e-12
            )


# --- K(Z1), K'(Z1) ------------------------------------------------------------------------


@pytest.mark.parametrize("stance", [0, 1])
def test_pinned_configuration_round_trip(any_dyn: BipedDynamics, state_tools, stance) -> None:
    """K(Z1) then z_from_state returns Z1; v = K'(Z1) Z2 returns Z2; the foot is pinned."""
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    for i, z, rng in _zs(50 + stance, state_tools):
        foot_x = rng.uniform(-2.0, 2.0)
        q, v = state_from_z(biped, data, z, stance, foot_x=foot_x)
        tag = f"{biped.name} stance {stance} state {i}"
        np.testing.assert_allclose(z_from_state(biped, q, v, stance), z, atol=1e-14, err_msg=tag)
        np.testing.assert_allclose(
            any_dyn.foot_position(q, stance), [foot_x, 0.0], atol=1e-14, err_msg=f"{tag}: foot"
        )
        np.testing.assert_allclose(
            any_dyn.foot_velocity(q, v, stance), 0.0, atol=1e-13, err_msg=f"{tag}: foot velocity"
        )


@pytest.mark.parametrize("stance", [0, 1])
def test_pinned_state_keeps_the_stance_foot_still(any_dyn: BipedDynamics, state_tools, stance):
    """pinned_state (the simulator's K and K'): the foot at (foot_x, 0) and still, measured by
    Pinocchio, the state's Z is the one given, and q, v agree with pinned_configuration."""
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    lab = labeling(biped, stance)
    for i, z, rng in _zs(90 + stance, state_tools):
        foot_x = rng.uniform(-2.0, 2.0)
        q, v, _ = pinned_state(biped, data, z, lab, foot_x)
        tag = f"{biped.name} stance {stance} state {i}"
        np.testing.assert_allclose(any_dyn.foot_position(q, stance), [foot_x, 0.0], atol=1e-14,
                                   err_msg=tag)
        np.testing.assert_allclose(any_dyn.foot_velocity(q, v, stance), 0.0, atol=1e-13,
                                   err_msg=tag)
        np.testing.assert_allclose(z_from_state(biped, q, v, stance), z, atol=1e-14, err_msg=tag)
        q_ref, K_prime = pinned_configuration(biped, data, z[:NZ1], stance, foot_x)
        np.testing.assert_allclose(q, q_ref, atol=1e-15, err_msg=tag)
        np.testing.assert_allclose(v, K_prime @ z[NZ1:], atol=1e-13, err_msg=tag)


def test_xc_limits_are_the_urdf_stops_about_plus_y(any_biped: Biped, tmp_path) -> None:
    """Effort limits and joint stops in Xc order (hip_st, hip_sw, knee_st, knee_sw), as
    angles about +y: RABBIT's hips ±1.2 rad and knees [0, 1.5] rad (rabbit.urdf); a joint
    about −y has its range mirrored, [lo, hi] -> [−hi, −lo]."""
    from rabbit_pin.model import load_biped

    if any_biped.name == "rabbit":
        cases = [(any_biped, (-1.2, -1.2, 0.0, 0.0), (1.2, 1.2, 1.5, 1.5))] * 2
    else:  # Westervelt: ±3.14 everywhere; give the knee about −y (kneeB) the stops [0, 1.5]
        text = any_biped.urdf.read_text(encoding="utf-8")
        knee_b = text.index('<joint name="kneeB"')
        old = '<limit lower="-3.14" upper="3.14"'
        at = text.index(old, knee_b)
        path = tmp_path / "westervelt_kneeB.urdf"
        path.write_text(text[:at] + '<limit lower="0.0" upper="1.5"' + text[at + len(old):],
                        encoding="utf-8")
        biped = load_biped(path)
        b = next(i for i, leg in enumerate(biped.legs) if biped.model.names[leg.knee_joint]
                 == "kneeB")
        assert biped.legs[b].knee_sign == -1.0
        full = (-3.14, 3.14)
        cases = []
        for stance in (0, 1):
            knee = 2 if stance == b else 3  # kneeB is the stance knee, or the swing knee
            lower, upper = [full[0]] * 4, [full[1]] * 4
            lower[knee], upper[knee] = -1.5, 0.0
            cases.append((biped, tuple(lower), tuple(upper)))
    for stance, (biped, lower, upper) in enumerate(cases):
        limits = xc_limits(biped, stance)
        np.testing.assert_array_equal(limits.effort, [150.0] * 4)
        np.testing.assert_allclose(limits.lower, lower, rtol=0, atol=1e-15, err_msg=f"{stance}")
        np.testing.assert_allclose(limits.upper, upper, rtol=0, atol=1e-15, err_msg=f"{stance}")


@pytest.mark.parametrize("stance", [0, 1])
def test_K_prime_matches_finite_differences(any_biped: Biped, state_tools, stance) -> None:
    data = any_biped.create_data()
    eps = 1e-6
    for i, z, _ in _zs(60 + stance, state_tools):
        z1 = z[:NZ1]
        _, K_prime = pinned_configuration(any_biped, data, z1, stance, foot_x=0.4)
        fd = np.column_stack(
            [
                (
                    pinned_configuration(any_biped, data, z1 + eps * e, stance, foot_x=0.4)[0]
                    - pinned_configuration(any_biped, data, z1 - eps * e, stance, foot_x=0.4)[0]
                )
                / (2 * eps)
                for e in np.eye(NZ1)
            ]
        )
        np.testing.assert_allclose(
            K_prime, fd, rtol=0, atol=1e-8, err_msg=f"{any_biped.name} stance {stance} state {i}"
        )


def test_torque_selection_is_power_consistent(any_biped: Biped, state_tools) -> None:
    """tau = S u with u in Xc order: the power tauᵀ v equals uᵀ Ẋc for every state."""
    rng = np.random.default_rng(9)
    for stance in (0, 1):
        S = labeling(any_biped, stance).selection(any_biped.nv)
        for i in range(N_STATES):
            q, v = state_tools["random_state"](any_biped, rng)
            u = rng.normal(0.0, 10.0, 4)
            xc_dot = z_from_state(any_biped, q, v, stance)[NZ1 + 1 :]
            np.testing.assert_allclose(
                (S @ u) @ v, u @ xc_dot, rtol=1e-12, err_msg=f"{any_biped.name} {stance} {i}"
            )


# --- angle signs ----------------------------------------------------------------------------


def _q_with_angles(biped: Biped, leg: int, hip: float, knee: float, pitch: float = 0.0):
    """Pinocchio q from convention angles (about +y) of one leg; the other leg straight."""
    q = pin.neutral(biped.model)
    q[1] = 1.0
    q[2] = pitch
    lg = biped.legs[leg]
    q[lg.hip_q] = lg.hip_sign * hip
    q[lg.knee_q] = lg.knee_sign * knee
    return q


@pytest.mark.parametrize("leg", [0, 1])
def test_angle_signs(any_biped: Biped, leg: int) -> None:
    """Positive pitch leans forward (+x); positive hip puts the foot behind the hip; positive
    knee flexes like a human knee (shank turned back, knee ahead of the hip–foot line)."""
    model, data = any_biped.model, any_biped.create_data()
    lg = any_biped.legs[leg]
    tag = f"{any_biped.name} leg {leg} ({lg.name})"

    def points(q):
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        return (
            data.oMi[lg.hip_joint].translation[[0, 2]],
            data.oMi[lg.knee_joint].translation[[0, 2]],
            data.oMf[lg.foot_frame].translation[[0, 2]],
        )

    pin.centerOfMass(model, data, _q_with_angles(any_biped, leg, 0.0, 0.0, pitch=0.2))
    torso_com = data.oMi[1].act(model.inertias[1].lever)
    assert torso_com[0] > 0.0, f"{tag}: positive pitch should lean the torso forward"

    hip, _, foot = points(_q_with_angles(any_biped, leg, 0.3, 0.0))
    assert foot[0] < hip[0] - 0.1, f"{tag}: positive hip angle should put the foot behind"
    np.testing.assert_allclose(
        foot - hip, 0.8 * np.array([-np.sin(0.3), -np.cos(0.3)]), atol=1e-12, err_msg=tag
    )

    hip, knee, foot = points(_q_with_angles(any_biped, leg, 0.0, 0.4))
    assert foot[0] < knee[0] - 0.1, f"{tag}: positive knee angle should turn the shank back"
    assert knee[0] > hip[0] + (foot[0] - hip[0]) * (knee[1] - hip[1]) / (foot[1] - hip[1]), (
        f"{tag}: a flexed knee should be ahead of the hip–foot line"
    )


# --- paper coordinates ------------------------------------------------------------------------


@pytest.mark.parametrize("stance", [0, 1])
def test_paper_coordinates_upright(any_biped: Biped, stance: int) -> None:
    """Straight legs hanging under an upright torso: q31 = q32 = π, q41 = q42 = 0, y = 0.8."""
    data = any_biped.create_data()
    q, v = state_from_z(any_biped, data, np.zeros(10), stance, foot_x=0.25)
    qp, vp = paper_coordinates(any_biped, data, q, v, stance)
    np.testing.assert_allclose(
        qp, [np.pi, 0.0, np.pi, 0.0, 0.0, 0.25, 0.8], atol=1e-12, err_msg=any_biped.name
    )
    np.testing.assert_allclose(vp, 0.0, atol=1e-14)


@pytest.mark.parametrize("stance", [0, 1])
def test_paper_coordinates_general(any_biped: Biped, state_tools, stance: int) -> None:
    """q3i = π − hip_i, q4i = knee_i, q1 = pitch; the paper's rates are time derivatives."""
    data = any_biped.create_data()
    for i, z, rng in _zs(70 + stance, state_tools):
        q, v = state_from_z(any_biped, data, z, stance, foot_x=rng.uniform(-1, 1))
        qp, vp = paper_coordinates(any_biped, data, q, v, stance)
        tag = f"{any_biped.name} stance {stance} state {i}"
        _, hip_st, hip_sw, knee_st, knee_sw = z[:NZ1]
        np.testing.assert_allclose(
            qp[:5],
            [np.pi - hip_st, knee_st, np.pi - hip_sw, knee_sw, z[0]],
            atol=1e-14,
            err_msg=tag,
        )
        eps = 1e-6
        fd = (
            paper_coordinates(any_biped, data, q + eps * v, v, stance)[0]
            - paper_coordinates(any_biped, data, q - eps * v, v, stance)[0]
        ) / (2 * eps)
        np.testing.assert_allclose(vp, fd, atol=1e-8, err_msg=f"{tag}: rates")


def test_invalid_labels_and_shapes(biped: Biped) -> None:
    data = biped.create_data()
    for bad in (2, -1, 0.5):
        with pytest.raises(StateError):
            labeling(biped, bad)  # type: ignore[arg-type]
    with pytest.raises(StateError) as info:
        state_from_z(biped, data, np.zeros(9), 0)
    assert isinstance(info.value, RabbitPinError)
