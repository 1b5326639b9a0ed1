r"""The small-angle linear model of the unactuated torso (eq. 20), derived from the model.

Under exact input–output linearisation (``Ẍc = v``, stance foot pinned) the torso
acceleration is a function ``q̈1 = f(Z1, Z2, v)`` of the controller state. At the upright
pose ``Z = 0`` (torso vertical, straight legs under the hip) the velocity terms vanish
(Coriolis terms are quadratic in velocity), and its first-order expansion is the paper's

.. math:: \ddot q_1 = a\,q_1 - L_0 X_c + L_2 v \qquad (20)

The numbers are the Jacobian of the loaded model's own dynamics at that pose: this works
for any planar biped URDF. They are exact: :meth:`rabbit_pin.pinned.PinnedChain.linearize`
differentiates the pinned dynamics analytically (Pinocchio's RNEA and centroidal
derivatives), and ``f`` is exactly affine in ``v``.

The same expansion of the stance-foot force gives the friction constraint along the swing
(the faithful form of eq. 48–49, linear in the state and ``v``; the paper's ``D̄`` drops a
torso term):

.. math:: \lambda \approx \lambda_0 + C_Z Z_1 + C_v v,\qquad \lambda = (\lambda_n, \lambda_t).

Because the upright pose is mirror-symmetric, ``q̈1`` is odd in ``(Z, v)`` and the error
of (20) falls as ε³ (the notes); tests assert at least ε².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .conventions import NZ1, pinned_configuration
from .dynamics import BipedDynamics
from .pinned import LAM_N, LAM_T, QDD1, PinnedChain


@dataclass(frozen=True)
class TorsoLinearModel:
    """Coefficients of eq. (20) and of the linearised stance-foot force.

    Attributes
    ----------
    a
        Torso self-coefficient [1/s²].
    L0
        Coupling to the joint angles (4,) [1/s²]; enters as ``−L0·Xc``.
    L2
        Coupling to the joint accelerations (4,) [-].
    c0
        Torso acceleration at the linearisation pose [rad/s²] (0 for a balanced torso).
    lam0
        Stance-foot force at the pose ``(λn, λt)`` [N].
    lam_z
        ``∂λ/∂Z1`` (2 × 5) [N/rad].
    lam_v
        ``∂λ/∂v`` (2 × 4) [N·s²/rad].
    """

    a: float
    L0: np.ndarray
    L2: np.ndarray
    c0: float
    lam0: np.ndarray
    lam_z: np.ndarray
    lam_v: np.ndarray


def pinned_response(
    dyn: BipedDynamics, z: np.ndarray, xc_ddot: np.ndarray, stance: int = 0
) -> tuple[float, np.ndarray]:
    """Exact ``q̈1`` and ``λ`` under input–output linearisation at controller state ``Z``.

    Computed on the floating-base model with the stance contact (the KKT solve of
    :meth:`~rabbit_pin.dynamics.BipedDynamics.pinned_inverse_dynamics`): an independent
    reference for :class:`~rabbit_pin.pinned.PinnedChain`, not used in the loop.
    """
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, z[:NZ1], stance, 0.0)
    v = K_prime @ z[NZ1:]
    sol = dyn.pinned_inverse_dynamics(q, v, xc_ddot, stance)
    return float(sol.a[2]), sol.lam


def linearize_torso(dyn: BipedDynamics, z1_pose: np.ndarray | None = None) -> TorsoLinearModel:
    """Linearise the pinned, input–output-linearised torso dynamics (eq. 20), exactly.

    Parameters
    ----------
    dyn
        Dynamics workspace of the biped.
    z1_pose
        Pose ``Z1`` of the expansion (zero velocities, ``v = 0``); default the upright
        pose ``0``.

    Returns
    -------
    TorsoLinearModel
        ``a``, ``L0``, ``L2`` of eq. (20), and the force expansion.
    """
    z0 = np.zeros(2 * NZ1)
    if z1_pose is not None:
        z0[:NZ1] = z1_pose
    lin = PinnedChain(dyn.biped, 0).linearize(z0, np.zeros(4))
    lam = [LAM_N, LAM_T]
    return TorsoLinearModel(
        a=float(lin.y_z[QDD1, 0]),
        L0=-lin.y_z[QDD1, 1:NZ1].copy(),
        L2=lin.y_v[QDD1].copy(),
        c0=float(lin.y[QDD1]),
        lam0=lin.y[lam].copy(),
        lam_z=lin.y_z[lam, :NZ1].copy(),
        lam_v=lin.y_v[lam].copy(),
    )


def paper_torso_coefficient(
    torso_mass: float, torso_com: float, torso_inertia: float, leg_length: float, g: float
) -> float:
    """The paper's ``a`` from eq. (19), with the torso COM distance in place of ``l1/2``.

    ``a = m1·c1·g / (m1·c1² + m1·c1·(l3 + l4) + I1)``; a cross-check of the model-derived
    value, not used by the controller.
    """
    d = torso_mass * torso_com**2 + torso_mass * torso_com * leg_length + torso_inertia
    return torso_mass * torso_com * g / d
