"""The re-rooted pinned chain against the floating-base KKT solve, and its exact derivatives
against central differences."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.conventions import NZ1, pinned_configuration
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.pinned import LAM_N, LAM_T, QDD1, TORQUES, PinnedChain

STANCES = (0, 1)


def _random(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    z = np.concatenate([0.4 * rng.standard_normal(NZ1), 1.0 * rng.standard_normal(NZ1)])
    return z, 3.0 * rng.standard_normal(4)


@pytest.mark.parametrize("stance", STANCES)
def test_outputs_match_the_floating_base_kkt_solve(every_biped, every_dyn, stance):
    """Same robot, two models: the fixed-base chain rooted at the foot and the planar
    floating base with the stance contact (eq. 2). q̈1, λ and u agree to rounding, on
    every robot the loader makes (merged, locked, re-rooted, scaled from 1 kg to 100 kg;
    for the small ones the tolerances shrink with the robot's weight m g and torque m g l)."""
    chain = PinnedChain(every_biped, stance)
    weight = every_biped.total_mass * every_biped.gravity
    torque = weight * every_biped.leg_length
    rng = np.random.default_rng(10 + stance)
    for _ in range(20):
        z, v = _random(rng)
        q, K_prime = pinned_configuration(every_biped, every_dyn.data, z[:NZ1], stance, 0.0)
        ref = every_dyn.pinned_inverse_dynamics(q, K_prime @ z[NZ1:], v, stance)
        y = chain.outputs(z, v)
        assert abs(y[QDD1] - ref.a[2]) < 1e-10 * max(1.0, abs(ref.a[2]))
        np.testing.assert_allclose(y[[LAM_N, LAM_T]], ref.lam, atol=min(1e-9, 3e-12 * weight))
        np.testing.assert_allclose(y[TORQUES], ref.u, atol=min(1e-9, 3e-12 * torque))


@pytest.mark.parametrize("stance", STANCES)
def test_ground_force_is_the_total_external_force(biped, dyn, stance):
    """λ = m c̈ + m g e_z: the chain's λ and the floating model's COM acceleration."""
    chain = PinnedChain(biped, stance)
    rng = np.random.default_rng(3)
    z, v = _random(rng)
    q, K_prime = pinned_configuration(biped, dyn.data, z[:NZ1], stance, 0.0)
    qd = K_prime @ z[NZ1:]
    sol = dyn.pinned_inverse_dynamics(q, qd, v, stance)
    import pinocchio as pin

    data = biped.create_data()
    pin.centerOfMass(biped.model, data, q, qd, sol.a)
    m, g = biped.total_mass, biped.gravity
    y = chain.outputs(z, v)
    assert y[LAM_N] == pytest.approx(m * (data.acom[0][2] + g), abs=1e-9)
    assert y[LAM_T] == pytest.approx(m * data.acom[0][0], abs=1e-9)


@pytest.mark.parametrize("stance", STANCES)
def test_jacobians_match_central_differences(any_biped, stance):
    chain = PinnedChain(any_biped, stance)
    rng = np.random.default_rng(20 + stance)
    h = 1e-6
    for _ in range(5):
        z, v = _random(rng)
        lin = chain.linearize(z, v)
        np.testing.assert_allclose(lin.y, chain.outputs(z, v), atol=1e-10)
        fd_z = np.column_stack([
            (chain.outputs(z + h * e, v) - chain.outputs(z - h * e, v)) / (2 * h)
            for e in np.eye(2 * NZ1)
        ])
        fd_v = np.column_stack([
            (chain.outputs(z, v + h * e) - chain.outputs(z, v - h * e)) / (2 * h)
            for e in np.eye(4)
        ])
        scale = np.abs(fd_z).max()
        assert np.abs(lin.y_z - fd_z).max() <= 1e-7 * scale, np.abs(lin.y_z - fd_z).max()
        # y is affine in v: the central difference is exact up to rounding of |y|/h
        assert np.abs(lin.y_v - fd_v).max() <= 1e-6


def test_outputs_are_exactly_affine_in_v(biped):
    chain = PinnedChain(biped, 0)
    rng = np.random.default_rng(5)
    z, v1 = _random(rng)
    v2 = rng.standard_normal(4)
    y0 = chain.outputs(z, np.zeros(4))
    lin = chain.linearize(z, v1)
    np.testing.assert_allclose(chain.outputs(z, v2), y0 + lin.y_v @ v2, atol=1e-9)


@pytest.mark.parametrize("stance", STANCES)
def test_batched_linearisation_equals_the_single_one(every_biped, stance):
    # the batch takes λ from a second model (the chain on two sliders), the single one
    # from the centroidal dynamics of the chain: two computations, every robot
    chain = PinnedChain(every_biped, stance)
    rng = np.random.default_rng(7)
    zs = 0.3 * rng.standard_normal((6, 2 * NZ1))
    vs = rng.standard_normal((6, 4))
    y, y_zv, foot, foot_z1 = chain.linearize_points(np.hstack([zs, vs]))
    y_z, y_v = y_zv[:, :, :10], y_zv[:, :, 10:]
    for i in range(6):
        lin = chain.linearize(zs[i], vs[i])
        np.testing.assert_allclose(y[i], lin.y, atol=1e-10)
        np.testing.assert_allclose(y_z[i], lin.y_z, atol=1e-9)
        np.testing.assert_allclose(y_v[i], lin.y_v, atol=1e-10)
        p, J = chain.swing_foot(zs[i, :NZ1])
        np.testing.assert_allclose(foot[i], p, atol=1e-14)
        np.testing.assert_allclose(foot_z1[i], J[1], atol=1e-14)


@pytest.mark.parametrize("stance", STANCES)
def test_swing_foot_matches_the_floating_model(every_biped, every_dyn, stance):
    chain = PinnedChain(every_biped, stance)
    rng = np.random.default_rng(9)
    h = 1e-6
    for _ in range(5):
        z1 = 0.4 * rng.standard_normal(NZ1)
        q, _ = pinned_configuration(every_biped, every_dyn.data, z1, stance, 0.0)
        p, J = chain.swing_foot(z1)
        np.testing.assert_allclose(p, every_dyn.foot_position(q, 1 - stance), atol=1e-12)
        fd = np.column_stack([
            (chain.swing_foot(z1 + h * e)[0] - chain.swing_foot(z1 - h * e)[0]) / (2 * h)
            for e in np.eye(NZ1)
        ])
        np.testing.assert_allclose(J, fd, atol=1e-8)


def test_swing_foot_lift_is_its_vertical_acceleration(biped):
    """``a + b·v`` of :meth:`PinnedChain.swing_foot_lift` against the second difference
    of the foot height along the motion with ``Ẍc = v`` and the model's own q̈1."""
    chain = PinnedChain(biped, 0)
    rng = np.random.default_rng(11)
    z, v = _random(rng)
    height, rate, ab = chain.swing_foot_lift(z, v)
    qdd1 = chain.outputs(z, v)[QDD1]
    zdd = np.concatenate([[qdd1], v])
    h = 1e-4

    def foot_z(t: float) -> float:
        z1 = z[:NZ1] + t * z[NZ1:] + 0.5 * t * t * zdd
        return float(chain.swing_foot(z1)[0][1])

    assert height == pytest.approx(foot_z(0.0), abs=1e-14)
    assert rate == pytest.approx((foot_z(h) - foot_z(-h)) / (2 * h), abs=1e-7)
    second = (foot_z(h) - 2 * foot_z(0.0) + foot_z(-h)) / h**2
    assert ab[0] + ab[1:] @ v == pytest.approx(second, abs=1e-5)


def test_dynamics_workspace_is_not_shared(biped):
    """Two chains of one biped keep their own Pinocchio data."""
    a, b = PinnedChain(biped, 0), PinnedChain(biped, 0)
    assert a.data is not b.data
    assert isinstance(BipedDynamics(biped).data, type(a.data))


def test_the_torque_law_is_the_torques_of_the_outputs(biped):
    """``torques`` (the hot path) is ``outputs``' four torques, bit for bit."""
    rng = np.random.default_rng(5)
    for stance in (0, 1):
        chain = PinnedChain(biped, stance)
        for _ in range(5):
            z, v = 0.3 * rng.standard_normal(10), rng.standard_normal(4)
            np.testing.assert_array_equal(chain.torques(z, v), chain.outputs(z, v)[TORQUES])


def test_an_empty_batch_gives_empty_arrays_of_the_right_shapes(biped):
    # the re-planning rows ask for no next-hold points (``ahead=False``): zero points
    chain = PinnedChain(biped, 0)
    y, y_zv, foot, foot_z1 = chain.linearize_points(np.zeros((0, 2 * NZ1 + 4)))
    assert (y.shape, y_zv.shape, foot.shape, foot_z1.shape) == ((0, 7), (0, 7, 14), (0, 2),
                                                               (0, NZ1))
