"""The model-derived torso model (20) against the nonlinear pinned dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.conventions import NZ1
from rabbit_pin.linear_model import linearize_torso, paper_torso_coefficient, pinned_response


@pytest.fixture(scope="module")
def lin(dyn):
    return linearize_torso(dyn)


def _linear(lin, z, v):
    return lin.a * z[0] - lin.L0 @ z[1:NZ1] + lin.L2 @ v + lin.c0


def test_upright_is_equilibrium(dyn, lin):
    f0, lam0 = pinned_response(dyn, np.zeros(10), np.zeros(4))
    assert abs(f0) < 1e-12
    np.testing.assert_allclose(lam0, [dyn.biped.total_mass * dyn.biped.gravity, 0.0], atol=1e-9)


def test_exactly_affine_in_v(dyn, lin):
    rng = np.random.default_rng(7)
    z = np.concatenate([0.05 * rng.standard_normal(NZ1), 0.1 * rng.standard_normal(NZ1)])
    f0, _ = pinned_response(dyn, z, np.zeros(4))
    v1, v2 = rng.standard_normal(4), rng.standard_normal(4)
    f1, _ = pinned_response(dyn, z, v1)
    f2, _ = pinned_response(dyn, z, v2)
    f12, _ = pinned_response(dyn, z, v1 + v2)
    assert abs((f12 - f0) - (f1 - f0) - (f2 - f0)) < 1e-10


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_error_is_at_least_second_order(any_dyn, seed):
    """Error of (20) along a random direction: e(ε/2)/e(ε) ≤ 1/4 (observed ≈ 1/8: ε³)."""
    lin = linearize_torso(any_dyn)
    rng = np.random.default_rng(seed)
    d = rng.standard_normal(10)
    dv = rng.standard_normal(4)
    errors = []
    for eps in (0.08, 0.04, 0.02, 0.01):
        z, v = eps * d, eps * dv
        f, _ = pinned_response(any_dyn, z, v)
        errors.append(abs(f - _linear(lin, z, v)))
    ratios = np.array(errors[1:]) / np.array(errors[:-1])
    assert np.all(ratios < 0.25 * 1.05), f"seed {seed}: error ratios {ratios}, errors {errors}"


def test_force_expansion_first_order(dyn, lin):
    rng = np.random.default_rng(11)
    d, dv = rng.standard_normal(10), rng.standard_normal(4)
    d[NZ1:] = 0.0
    errs = []
    for eps in (0.02, 0.01):
        z, v = eps * d, eps * dv
        _, lam = pinned_response(dyn, z, v)
        pred = lin.lam0 + lin.lam_z @ z[:NZ1] + lin.lam_v @ v
        errs.append(np.linalg.norm(lam - pred))
    assert errs[1] / errs[0] < 0.26, errs


def test_paper_formula_cross_check(biped, lin):
    """Eq. (19) holds for *absolute* hip angles; convert our relative-angle model.

    With ``Xa = Xc + q1·e`` (``e`` selects the hips) the torso coefficient is
    ``a' = (a + L0·e) / (1 + L2·e)``, the torso pivoting about a fixed-attitude hip.
    """
    e = np.array([1.0, 1.0, 0.0, 0.0])
    a_abs = (lin.a + lin.L0 @ e) / (1.0 + lin.L2 @ e)
    torso = biped.model.inertias[1]  # the body of the floating base: the torso
    a_paper = paper_torso_coefficient(
        torso.mass, float(torso.lever[2]), float(torso.inertia[1, 1]), biped.leg_length,
        biped.gravity,
    )
    # the same number, not an approximation of it: a' = 6.532 s^-2 (docs/conventions.md)
    assert a_abs == pytest.approx(a_paper, rel=1e-9), (a_abs, a_paper)
    assert round(a_abs, 3) == 6.532
