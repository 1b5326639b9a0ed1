"""Swing-phase dynamics (eq. 1–2): cross-checks between algorithms, finite differences and
physics invariants, on every shipped robot (``any_biped`` / ``any_dyn``)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from rabbit_pin.conventions import labeling, state_from_z
from rabbit_pin.dynamics import BipedDynamics

N_STATES = 100
FD_EPS = 1e-6


def _states(dyn: BipedDynamics, tools, seed: int, n: int):
    rng = np.random.default_rng(seed)
    for i in range(n):
        yield i, *tools["random_state"](dyn.biped, rng), rng


# --- eq. (1): M, h, G -----------------------------------------------------------------------


def test_mass_matrix_spd_and_rnea_is_M_a_plus_h(any_dyn: BipedDynamics, state_tools) -> None:
    name = any_dyn.biped.name
    for i, q, v, rng in _states(any_dyn, state_tools, seed=1, n=N_STATES):
        a = rng.normal(0.0, 3.0, any_dyn.biped.nv)
        M = any_dyn.mass_matrix(q)
        np.testing.assert_array_equal(M, M.T, err_msg=f"{name} state {i}: M not symmetric")
        assert np.linalg.eigvalsh(M).min() > 1e-6, f"{name} state {i}: M not positive definite"
        h = any_dyn.bias(q, v)
        np.testing.assert_allclose(
            any_dyn.rnea(q, v, a), M @ a + h, rtol=0, atol=1e-10, err_msg=f"{name} state {i}"
        )


def test_gravity_is_bias_at_rest_and_gradient_of_potential(
    any_dyn: BipedDynamics, state_tools
) -> None:
    name = any_dyn.biped.name
    zero = np.zeros(any_dyn.biped.nv)
    for i, q, _, _ in _states(any_dyn, state_tools, seed=2, n=20):
        G = any_dyn.gravity(q)
        np.testing.assert_allclose(
            any_dyn.bias(q, zero), G, rtol=0, atol=1e-12, err_msg=f"{name} state {i}: h(q,0)"
        )
        grad = np.array(
            [
                (
                    any_dyn.potential_energy(q + FD_EPS * e)
                    - any_dyn.potential_energy(q - FD_EPS * e)
                )
                / (2 * FD_EPS)
                for e in np.eye(any_dyn.biped.nq)
            ]
        )
        np.testing.assert_allclose(G, grad, rtol=0, atol=1e-6, err_msg=f"{name} state {i}: ∇V")
        # the vertical base force is the robot's weight
        np.testing.assert_allclose(G[1], any_dyn.biped.total_mass * 9.81, rtol=1e-14)


def test_kinetic_energy_and_angular_momentum_from_bodies(
    any_dyn: BipedDynamics, state_tools
) -> None:
    """½vᵀMv and L about a point equal the sums over the bodies' own spatial momenta."""
    model, data = any_dyn.model, any_dyn.biped.create_data()
    for i, q, v, rng in _states(any_dyn, state_tools, seed=3, n=20):
        pin.forwardKinematics(model, data, q, v)
        energy, momentum = 0.0, np.zeros(6)
        for j in range(1, model.njoints):
            h_local = model.inertias[j] * data.v[j]
            energy += 0.5 * float(data.v[j].np @ h_local.np)
            momentum += data.oMi[j].act(h_local).np  # about the world origin
        point = rng.normal(0.0, 1.0, 2)
        p3 = np.array([point[0], 0.0, point[1]])
        L_point = momentum[3:] - np.cross(p3, momentum[:3])
        np.testing.assert_allclose(any_dyn.kinetic_energy(q, v), energy, rtol=1e-12, err_msg=f"{i}")
        np.testing.assert_allclose(
            any_dyn.angular_momentum_about(q, v, point),
            L_point[1],
            rtol=0,
            atol=1e-10,
            err_msg=f"{i}",
        )


# --- contact Jacobians (eq. 28) ---------------------------------------------------------------


@pytest.mark.parametrize("leg", [0, 1])
def test_contact_jacobian_matches_finite_differences(
    any_dyn: BipedDynamics, state_tools, leg: int
) -> None:
    name = any_dyn.biped.name
    for i, q, v, _ in _states(any_dyn, state_tools, seed=10 + leg, n=20):
        J = any_dyn.contact_jacobian(q, leg)
        assert J.shape == (2, 7)
        fd = np.column_stack(
            [
                (
                    any_dyn.foot_position(q + FD_EPS * e, leg)
                    - any_dyn.foot_position(q - FD_EPS * e, leg)
                )
                / (2 * FD_EPS)
                for e in np.eye(any_dyn.biped.nq)
            ]
        )[::-1]  # foot_position is (x, z); J rows are (z, x)
        np.testing.assert_allclose(J, fd, rtol=0, atol=1e-8, err_msg=f"{name} leg {leg} state {i}")
        np.testing.assert_allclose(
            any_dyn.foot_velocity(q, v, leg), (J @ v)[::-1], atol=1e-12, err_msg=f"{name} {i}"
        )
        # the base translation enters with the identity: rows (z, x) of columns (x_b, z_b)
        np.testing.assert_allclose(J[:, :2], [[0.0, 1.0], [1.0, 0.0]], atol=1e-14)


@pytest.mark.parametrize("leg", [0, 1])
def test_contact_drift_matches_finite_differences(
    any_dyn: BipedDynamics, state_tools, leg: int
) -> None:
    """J̇q̇ = d/dt[J(q(t)) q̇] at fixed q̇ = (J(q+εq̇) − J(q−εq̇)) q̇ / 2ε."""
    name = any_dyn.biped.name
    for i, q, v, _ in _states(any_dyn, state_tools, seed=20 + leg, n=20):
        eps = 1e-6
        fd = (
            any_dyn.contact_jacobian(q + eps * v, leg) - any_dyn.contact_jacobian(q - eps * v, leg)
        ) @ v
        fd /= 2 * eps
        np.testing.assert_allclose(
            any_dyn.contact_drift(q, v, leg), fd, rtol=0, atol=1e-7, err_msg=f"{name} leg {leg} {i}"
        )


@pytest.mark.parametrize("point", ["hip", "com"])
def test_hip_and_com_jacobians_match_finite_differences(
    any_dyn: BipedDynamics, state_tools, point: str
) -> None:
    """hip_jacobian and com_jacobian are ∂(x, z)/∂q of the hip joint's origin and of the
    centre of mass: central differences of Pinocchio's placements (rows x, z)."""
    model, data = any_dyn.model, any_dyn.biped.create_data()
    hip = any_dyn.biped.legs[0].hip_joint

    def position(q: np.ndarray) -> np.ndarray:
        if point == "com":
            return pin.centerOfMass(model, data, q)[[0, 2]].copy()
        pin.forwardKinematics(model, data, q)
        return data.oMi[hip].translation[[0, 2]].copy()

    jacobian = any_dyn.hip_jacobian if point == "hip" else any_dyn.com_jacobian
    for i, q, _, _ in _states(any_dyn, state_tools, seed=25, n=20):
        fd = np.column_stack([
            (position(q + FD_EPS * e) - position(q - FD_EPS * e)) / (2 * FD_EPS)
            for e in np.eye(any_dyn.biped.nq)
        ])
        np.testing.assert_allclose(jacobian(q), fd, rtol=0, atol=1e-8,
                                   err_msg=f"{any_dyn.biped.name} {point} state {i}")


# --- eq. (2): swing phase -----------------------------------------------------------------------


@pytest.mark.parametrize("stance", [0, 1])
def test_swing_dynamics_against_pinocchio_and_schur(
    any_dyn: BipedDynamics, state_tools, stance: int
) -> None:
    """KKT solution: foot pinned, eq. (2) satisfied, and equal to two independent solves."""
    name, nv = any_dyn.biped.name, any_dyn.biped.nv
    model, data = any_dyn.model, any_dyn.biped.create_data()
    S = labeling(any_dyn.biped, stance).selection(nv)
    rng = np.random.default_rng(30 + stance)
    for i in range(30):
        q, v = state_from_z(any_dyn.biped, data, state_tools["random_z"](rng), stance)
        u = rng.normal(0.0, 50.0, 4)
        sol = any_dyn.swing_dynamics(q, v, u, stance)
        J = any_dyn.contact_jacobian(q, stance)
        drift = any_dyn.contact_drift(q, v, stance)
        M, h = any_dyn.mass_matrix(q), any_dyn.bias(q, v)
        tag = f"{name} stance {stance} state {i}"
        np.testing.assert_allclose(J @ sol.a + drift, 0.0, atol=1e-10, err_msg=f"{tag}: foot acc")
        np.testing.assert_allclose(
            M @ sol.a + h, S @ u + J.T @ sol.lam, atol=1e-9, err_msg=f"{tag}: eq. (2)"
        )
        # Pinocchio's own constrained forward dynamics (M a + h = tau + Jᵀλ, J a = −γ)
        a_pin = pin.forwardDynamics(model, data, q, v, S @ u, J, drift)
        np.testing.assert_allclose(sol.a, a_pin, atol=1e-9, err_msg=f"{tag}: vs pinocchio a")
        np.testing.assert_allclose(sol.lam, data.lambda_c, atol=1e-8, err_msg=f"{tag}: vs λ")
        # Schur complement by hand
        Minv = np.linalg.inv(M)
        free = Minv @ (S @ u - h)
        lam = np.linalg.solve(J @ Minv @ J.T, -drift - J @ free)
        np.testing.assert_allclose(sol.lam, lam, atol=1e-8, err_msg=f"{tag}: Schur λ")
        np.testing.assert_allclose(
            sol.a, free + Minv @ J.T @ lam, atol=1e-9, err_msg=f"{tag}: Schur a"
        )


def test_upright_rest_is_an_equilibrium_carrying_the_weight(any_dyn: BipedDynamics) -> None:
    """Straight legs under an upright torso, no torque: nothing moves; λ = (m g, 0)."""
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    for stance in (0, 1):
        q, v = state_from_z(biped, data, np.zeros(10), stance)
        sol = any_dyn.swing_dynamics(q, v, np.zeros(4), stance)
        np.testing.assert_allclose(sol.a, 0.0, atol=1e-12, err_msg=f"{biped.name} {stance}")
        np.testing.assert_allclose(
            sol.lam, [biped.total_mass * 9.81, 0.0], atol=1e-10, err_msg=f"{biped.name} {stance}"
        )


@pytest.mark.parametrize("stance", [0, 1])
def test_input_output_linearisation_reproduces_xc_ddot(
    any_dyn: BipedDynamics, state_tools, stance: int
) -> None:
    """u = pinned_inverse_dynamics(Ẍc) fed to swing_dynamics gives back Ẍc (eq. 20 exactly)."""
    biped, data = any_dyn.biped, any_dyn.biped.create_data()
    E = labeling(biped, stance).embedding(biped.nv)
    rng = np.random.default_rng(40 + stance)
    for i in range(30):
        q, v = state_from_z(biped, data, state_tools["random_z"](rng), stance)
        xc_ddot = rng.normal(0.0, 5.0, 4)
        inv = any_dyn.pinned_inverse_dynamics(q, v, xc_ddot, stance)
        fwd = any_dyn.swing_dynamics(q, v, inv.u, stance)
        tag = f"{biped.name} stance {stance} state {i}"
        np.testing.assert_allclose((E.T @ fwd.a)[1:], xc_ddot, atol=1e-10, err_msg=f"{tag}: Ẍc")
        np.testing.assert_allclose(fwd.a, inv.a, atol=1e-10, err_msg=f"{tag}: q̈")
        np.testing.assert_allclose(fwd.lam, inv.lam, atol=1e-8, err_msg=f"{tag}: λ")


def _passive_swing(biped, dyn: BipedDynamics, z0: np.ndarray, stance: int):
    data = biped.create_data()
    E = labeling(biped, stance).embedding(biped.nv)
    u0 = np.zeros(4)

    def rhs(_t: float, z: np.ndarray) -> np.ndarray:
        q, v = state_from_z(biped, data, z, stance)
        return np.concatenate([z[5:], E.T @ dyn.swing_dynamics(q, v, u0, stance).a])

    sol = solve_ivp(
        rhs, (0.0, 1.0), z0, method="DOP853", rtol=1e-12, atol=1e-12, t_eval=np.linspace(0, 1, 21)
    )
    assert sol.success, sol.message
    energy = np.array([dyn.total_energy(*state_from_z(biped, data, z, stance)) for z in sol.y.T])
    return sol.y, energy


def test_passive_swing_conserves_energy_and_is_leg_symmetric(any_dyn: BipedDynamics) -> None:
    """u = 0, foot pinned, 1 s from a small perturbation of upright: energy drift ≤ 1e-8.

    The integration is in the minimal coordinates Z (Z1 → K(Z1), Z2 → K'(Z1) Z2). With two
    identical legs, the Z trajectory does not depend on which true leg is the stance leg.
    """
    biped = any_dyn.biped
    z0 = np.array([0.02, 0.01, -0.01, 0.02, 0.03, 0.05, 0.0, 0.0, 0.0, 0.0])
    runs = [_passive_swing(biped, any_dyn, z0, stance) for stance in (0, 1)]
    for stance, (z, energy) in enumerate(runs):
        drift = np.max(np.abs(energy - energy[0])) / abs(energy[0])
        assert drift <= 1e-8, f"{biped.name} stance {stance}: relative energy drift {drift:.2e}"
        assert np.ptp(z[0]) > 0.1, f"{biped.name}: the passive robot should fall, not stand"
    np.testing.assert_allclose(
        runs[0][0], runs[1][0], atol=1e-8, err_msg=f"{biped.name}: stance-label dependence"
    )
