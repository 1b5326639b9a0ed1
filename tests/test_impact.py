"""The rigid impact map (eq. 3, 29–36) and the relabeling Δ (eq. 4) on every shipped robot.

Pre-impact states are seeded double-support configurations (stance foot at the origin,
swing foot on the ground ahead, solved for the swing hip angle) with the swing foot moving
straight down plus a random motion that does not change the swing foot's velocity.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.conventions import Z_RELABEL, pinned_configuration, z_from_state
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.impact import apply_impact, friction_cone_matrix, impact_matrices, impact_z

MU0 = 0.6


def _impacts(states: dict, stance: int):
    for i, (q, v) in enumerate(states[stance]):
        yield i, q, v


@pytest.mark.parametrize("stance", [0, 1])
def test_pre_impact_states_are_double_support(
    any_dyn: BipedDynamics, pre_impact_states, stance
) -> None:
    for i, q, v in _impacts(pre_impact_states, stance):
        tag = f"{any_dyn.biped.name} stance {stance} state {i}"
        st, sw = any_dyn.foot_position(q, stance), any_dyn.foot_position(q, 1 - stance)
        np.testing.assert_allclose(st, 0.0, atol=1e-12, err_msg=f"{tag}: stance foot")
        np.testing.assert_allclose(sw[1], 0.0, atol=1e-12, err_msg=f"{tag}: swing foot height")
        assert sw[0] > 0.05, f"{tag}: swing foot not ahead ({sw[0]:.3f} m)"
        np.testing.assert_allclose(any_dyn.foot_velocity(q, v, stance), 0.0, atol=1e-12)
        assert any_dyn.foot_velocity(q, v, 1 - stance)[1] < -0.1, f"{tag}: not moving down"


@pytest.mark.parametrize("stance", [0, 1])
def test_impact_invariants(any_dyn: BipedDynamics, pre_impact_states, stance: int) -> None:
    """New stance foot still, L about the impact point conserved, no energy gained, λn > 0."""
    for i, q, v_minus in _impacts(pre_impact_states, stance):
        tag = f"{any_dyn.biped.name} stance {stance} impact {i}"
        res = apply_impact(any_dyn, q, v_minus, stance, MU0)
        new = 1 - stance
        assert res.new_stance == new
        np.testing.assert_allclose(
            any_dyn.contact_jacobian(q, new) @ res.v_plus, 0.0, atol=1e-12, err_msg=f"{tag}: foot"
        )
        point = any_dyn.foot_position(q, new)
        L_minus = any_dyn.angular_momentum_about(q, v_minus, point)
        L_plus = any_dyn.angular_momentum_about(q, res.v_plus, point)
        np.testing.assert_allclose(L_plus, L_minus, rtol=0, atol=1e-10, err_msg=f"{tag}: L")
        T_minus, T_plus = any_dyn.kinetic_energy(q, v_minus), any_dyn.kinetic_energy(q, res.v_plus)
        assert T_plus <= T_minus + 1e-12, f"{tag}: kinetic energy rose {T_minus} -> {T_plus}"
        assert T_plus < T_minus, f"{tag}: a plastic impact must dissipate energy"
        assert res.impulse[0] > 0.0, f"{tag}: λn = {res.impulse[0]} for a downward hit"
        # momentum jump: M (v⁺ − v⁻) = J2ᵀ λ2 (eq. 29)
        M, J2 = any_dyn.mass_matrix(q), any_dyn.contact_jacobian(q, new)
        np.testing.assert_allclose(
            M @ (res.v_plus - v_minus), J2.T @ res.impulse, atol=1e-10, err_msg=f"{tag}: eq. (29)"
        )
        # the old stance foot's recorded velocity is J1 v⁺
        np.testing.assert_allclose(
            res.old_stance_velocity, any_dyn.contact_jacobian(q, stance) @ res.v_plus, atol=1e-12
        )
        cone = friction_cone_matrix(MU0) @ res.impulse
        assert res.in_friction_cone == bool(np.all(cone >= -1e-12)), tag
        assert res.lifts_off == bool(res.old_stance_velocity[0] >= -1e-12), tag


@pytest.mark.parametrize("stance", [0, 1])
def test_impact_matches_pinocchio_impulse_dynamics(
    any_dyn: BipedDynamics, pre_impact_states, stance: int
) -> None:
    """v⁺ and λ2 equal pin.impulseDynamics(model, data, q, v⁻, J2, r=0)."""
    model, data = any_dyn.model, any_dyn.biped.create_data()
    for i, q, v_minus in _impacts(pre_impact_states, stance):
        tag = f"{any_dyn.biped.name} stance {stance} impact {i}"
        res = apply_impact(any_dyn, q, v_minus, stance, MU0)
        J2 = any_dyn.contact_jacobian(q, 1 - stance)
        v_pin = pin.impulseDynamics(model, data, q, v_minus, J2, 0.0)
        np.testing.assert_allclose(res.v_plus, v_pin, atol=1e-10, err_msg=f"{tag}: v⁺")
        np.testing.assert_allclose(res.impulse, data.impulse_c, atol=1e-10, err_msg=f"{tag}: λ2")


def test_impact_matrices_algebra(any_dyn: BipedDynamics, pre_impact_states) -> None:
    """Q1 is a projector that kills J2 and preserves the M-orthogonal complement; Q3 = J1 Q1."""
    for i, q, _ in _impacts(pre_impact_states, 0):
        tag = f"{any_dyn.biped.name} {i}"
        Q = impact_matrices(any_dyn, q, 0, MU0)
        M, J1, J2 = (any_dyn.mass_matrix(q), *(any_dyn.contact_jacobian(q, leg) for leg in (0, 1)))
        np.testing.assert_allclose(Q.Q1 @ Q.Q1, Q.Q1, atol=1e-10, err_msg=f"{tag}: Q1² = Q1")
        np.testing.assert_allclose(J2 @ Q.Q1, 0.0, atol=1e-11, err_msg=f"{tag}: J2 Q1 = 0")
        # M Q1 is symmetric: the impact is an M-orthogonal projection (energy never rises)
        np.testing.assert_allclose(M @ Q.Q1, (M @ Q.Q1).T, atol=1e-10, err_msg=f"{tag}: M Q1")
        np.testing.assert_allclose(Q.Q3, J1 @ Q.Q1, atol=1e-12)
        np.testing.assert_allclose(Q.Q4, friction_cone_matrix(MU0) @ Q.Q2, atol=1e-12)


@pytest.mark.parametrize("stance", [0, 1])
def test_impact_z_is_relabeled_post_impact_state(
    any_dyn: BipedDynamics, pre_impact_states, stance: int
) -> None:
    """Δ (eq. 4): Z⁺ in the new labels = Z_RELABEL @ Z(q, v⁺; old labels) = Z(q, v⁺; new)."""
    biped = any_dyn.biped
    for i, q, v_minus in _impacts(pre_impact_states, stance):
        z_plus, res = impact_z(any_dyn, q, v_minus, stance, MU0)
        np.testing.assert_allclose(
            z_plus,
            z_from_state(biped, q, res.v_plus, res.new_stance),
            atol=1e-14,
            err_msg=f"{biped.name} stance {stance} impact {i}",
        )
        np.testing.assert_allclose(
            Z_RELABEL @ z_plus, z_from_state(biped, q, res.v_plus, stance), atol=1e-14
        )


def test_friction_cone_rows() -> None:
    """Λ(μ0) λ = (λn, μ0 λn + λt, μ0 λn − λt) (eq. 33)."""
    lam = np.array([2.0, -0.5])
    np.testing.assert_allclose(friction_cone_matrix(0.6) @ lam, [2.0, 0.7, 1.7])
    inside = friction_cone_matrix(0.6) @ np.array([1.0, 0.59])
    outside = friction_cone_matrix(0.6) @ np.array([1.0, -0.61])
    assert np.all(inside >= 0) and not np.all(outside >= 0)


@pytest.mark.parametrize("stance", [0, 1])
def test_impact_that_does_not_lift_the_old_stance_foot(any_dyn, state_tools, stance: int) -> None:
    """A swing foot landing while sliding backwards: after the impact the old stance foot
    would move into the ground, so (35) fails; measured on the foot itself.

    With the stance foot pinned, the old stance foot's post-impact velocity depends only
    on the swing foot's pre-impact velocity (``Q3 K'`` lies in the row space of ``J2 K'``),
    so the case is built from that velocity.
    """
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    z1 = state_tools["double_support_z1"](
        biped, data, stance, q1=0.0, hip_st=0.2, knee_st=0.2, knee_sw=0.2
    )
    q, K_prime = pinned_configuration(biped, data, z1, stance)
    A = any_dyn.contact_jacobian(q, 1 - stance) @ K_prime
    z2 = np.linalg.lstsq(A, np.array([-0.02, -0.3]), rcond=None)[0]  # (ż, ẋ) of the swing foot
    res = apply_impact(any_dyn, q, K_prime @ z2, stance, mu0=0.6)
    old_foot_vz = any_dyn.foot_velocity(q, res.v_plus, stance)[1]
    assert old_foot_vz < -1e-3
    assert res.old_stance_velocity[0] == pytest.approx(old_foot_vz, abs=1e-12)
    assert not res.lifts_off
    assert not res.feasible


@pytest.mark.parametrize("side", [1.0, -1.0], ids=["lt>0", "lt<0"])
def test_impact_outside_the_friction_cone(any_dyn, state_tools, side: float) -> None:
    """A landing whose impulse is λ = (1, ±0.5) N·s, |λt| > μ0 λn with μ0 = 0.3: outside
    the cone on either side, (36) fails. The swing foot's velocity that gives it is built
    from (3), λ = −(J2 M⁻¹ J2ᵀ)⁻¹ J2 q̇⁻, so (ż, ẋ) = J2 q̇⁻ = −J2 M⁻¹ J2ᵀ λ."""
    stance = 0
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    z1 = state_tools["double_support_z1"](
        biped, data, stance, q1=0.0, hip_st=0.2, knee_st=0.2, knee_sw=0.2
    )
    q, K_prime = pinned_configuration(biped, data, z1, stance)
    J2 = any_dyn.contact_jacobian(q, 1 - stance)
    target = np.array([1.0, 0.5 * side])  # (λn, λt) [N·s]
    foot_velocity = -J2 @ np.linalg.solve(any_dyn.mass_matrix(q), J2.T) @ target
    assert foot_velocity[0] < 0.0  # the foot comes down
    z2 = np.linalg.lstsq(J2 @ K_prime, foot_velocity, rcond=None)[0]
    res = apply_impact(any_dyn, q, K_prime @ z2, stance, mu0=0.3)
    np.testing.assert_allclose(res.impulse, target, atol=1e-9)
    lam_n, lam_t = res.impulse
    assert not res.in_friction_cone
    # with enough friction the same impact is inside the cone
    res_sticky = apply_impact(any_dyn, q, K_prime @ z2, stance, mu0=2.0 * abs(lam_t) / lam_n)
    assert res_sticky.in_friction_cone


@pytest.mark.parametrize("mu0", [0.0, -0.5, float("nan")])
def test_bad_friction_coefficient(dyn, mu0) -> None:
    from rabbit_pin.exceptions import ParameterError

    with pytest.raises(ParameterError):
        friction_cone_matrix(mu0)
