r"""Rigid-body dynamics of the planar biped (eq. 1–2), on Pinocchio.

:class:`BipedDynamics` is a workspace: it owns one Pinocchio ``Data`` for one
:class:`~rabbit_pin.model.Biped`. It is not thread-safe; make one per thread.

The equations of motion in swing phase (eq. 2) are

.. math::

    M(q)\,\ddot q + h(q, \dot q) = S\,u + J_1^T(q)\,\lambda, \qquad
    J_1(q)\,\ddot q + \dot J_1\dot q = 0,

with ``h = N(q, q̇)q̇ + G(q)`` (RNEA), ``M`` from CRBA, and ``J1`` the 2 × 7 planar
Jacobian of the stance foot, rows (normal, tangential) = (z, x) as in eq. (28).
The drift ``J̇q̇`` is the foot's classical acceleration at zero joint acceleration
(``getFrameJacobianTimeVariation`` is wrong with a composite root joint in Pinocchio 4.1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .conventions import Labeling, labeling
from .exceptions import StateError
from .model import Biped

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: Rows of a 6-D Jacobian that give the planar contact rows (normal z, tangential x).
CONTACT_ROWS = (2, 0)


def constrained_dynamics(
    model: pin.Model,
    data: pin.Data,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    J: np.ndarray,
    drift: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Solve eq. (2) for a given contact: ``q̈`` and ``λ``.

    .. math:: M\ddot q + h = \tau + J^T\lambda, \qquad J\ddot q + \dot J\dot q = 0,

    solved by Pinocchio's ``forwardDynamics`` (its ``lambda_c`` has the sign of ``λ``
    here). Used by :meth:`BipedDynamics.swing_dynamics`; the simulator's right-hand side
    (``sim/swing.py``) makes the same call inline, without this copy of ``q̈``, and
    ``tests/test_sim.py`` compares the two.

    Parameters
    ----------
    model, data
        Pinocchio model and scratch space.
    q, v, tau
        State and generalized force.
    J
        Contact Jacobian (2 × nv), rows (normal, tangential).
    drift
        ``J̇ q̇`` (2,), same rows.
    """
    a = pin.forwardDynamics(model, data, q, v, tau, J, drift)
    return a.copy(), data.lambda_c.copy()


@dataclass(frozen=True)
class SwingAcceleration:
    """Solution of the swing-phase dynamics (eq. 2).

    Attributes
    ----------
    a
        Generalized acceleration ``q̈`` (nv,).
    lam
        Stance-foot force ``(λn, λt)`` [N].
    u
        Torques in Xc order [N·m].
    """

    a: np.ndarray
    lam: np.ndarray
    u: np.ndarray


class BipedDynamics:
    """Dynamics workspace for one biped: mass matrix, bias, contact Jacobians, KKT solves.

    Parameters
    ----------
    biped
        The model description.
    """

    def __init__(self, biped: Biped) -> None:
        self.biped = biped
        self.model = biped.model
        self.data = biped.create_data()
        self._zero = np.zeros(self.model.nv)

    # --- checks ---------------------------------------------------------------------------
    def _check(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        if q.shape != (self.model.nq,):
            raise StateError(f"q must have shape ({self.model.nq},), got {q.shape}")
        if v is not None and v.shape != (self.model.nv,):
            raise StateError(f"v must have shape ({self.model.nv},), got {v.shape}")

    # --- eq. (1) ---------------------------------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` by CRBA, symmetric (nv × nv) [kg, kg·m, kg·m²]."""
        self._check(q)
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``h(q, q̇) = N(q, q̇)q̇ + G(q)`` by RNEA [N, N·m]."""
        self._check(q, v)
        return pin.nonLinearEffects(self.model, self.data, q, v).copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """``G(q)`` [N, N·m]."""
        self._check(q)
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def rnea(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Inverse dynamics ``M a + h`` by RNEA."""
        self._check(q, v)
        return pin.rnea(self.model, self.data, q, v, a).copy()

    # --- feet --------------------------------------------------------------------------------
    def foot_position(self, q: np.ndarray, leg: int) -> np.ndarray:
        """Foot of true leg ``leg`` in the world, ``(x, z)`` [m]."""
        self._check(q)
        fid = self.biped.legs[leg].foot_frame
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).translation[[0, 2]].copy()

    def foot_velocity(self, q: np.ndarray, v: np.ndarray, leg: int) -> np.ndarray:
        """Foot velocity ``(ẋ, ż)`` [m/s]."""
        self._check(q, v)
        fid = self.biped.legs[leg].foot_frame
        pin.forwardKinematics(self.model, self.data, q, v)
        return pin.getFrameVelocity(self.model, self.data, fid, _LWA).linear[[0, 2]].copy()

    def contact_jacobian(self, q: np.ndarray, leg: int) -> np.ndarray:
        """``J_i(q) = ∂(z, x)/∂q`` of the foot of leg ``leg`` (eq. 28), 2 × nv."""
        self._check(q)
        fid = self.biped.legs[leg].foot_frame
        J = pin.computeFrameJacobian(self.model, self.data, q, fid, _LWA)
        return J[list(CONTACT_ROWS), :].copy()

    def contact_drift(self, q: np.ndarray, v: np.ndarray, leg: int) -> np.ndarray:
        """``J̇_i(q, q̇) q̇``, rows (z, x) [m/s²]: the foot acceleration when ``q̈ = 0``."""
        self._check(q, v)
        fid = self.biped.legs[leg].foot_frame
        pin.forwardKinematics(self.model, self.data, q, v, self._zero)
        acc = pin.getFrameClassicalAcceleration(self.model, self.data, fid, _LWA).linear
        return acc[list(CONTACT_ROWS)].copy()

    def hip_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the hip point ``(x, z)`` (the paper's ``(x, y)``), 2 × nv."""
        self._check(q)
        hip = self.biped.legs[0].hip_joint
        pin.computeJointJacobians(self.model, self.data, q)
        J = pin.getJointJacobian(self.model, self.data, hip, _LWA)
        return J[[0, 2], :].copy()

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the centre of mass ``(x, z)``, 2 × nv."""
        self._check(q)
        J = pin.jacobianCenterOfMass(self.model, self.data, q)
        return J[[0, 2], :].copy()

    # --- eq. (2) -----------------------------------------------------------------------------
    def _stance_terms(
        self, q: np.ndarray, v: np.ndarray, stance: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, Labeling]:
        lab = labeling(self.biped, stance)
        M = self.mass_matrix(q)
        h = self.bias(q, v)
        J = self.contact_jacobian(q, stance)
        drift = self.contact_drift(q, v, stance)
        return M, h, J, drift, lab

    def swing_dynamics(
        self, q: np.ndarray, v: np.ndarray, u: np.ndarray, stance: int
    ) -> SwingAcceleration:
        """Forward swing-phase dynamics (eq. 2) with the stance foot pinned.

        Parameters
        ----------
        q, v
            Pinocchio state.
        u
            Torques in Xc order ``(hip_st, hip_sw, knee_st, knee_sw)`` [N·m].
        stance
            True index of the stance leg.

        Returns
        -------
        SwingAcceleration
            ``q̈`` and the stance-foot force ``λ = (λn, λt)``.
        """
        u = np.asarray(u, dtype=float)
        if u.shape != (4,):
            raise StateError(f"u must have shape (4,) in Xc order, got {u.shape}")
        self._check(q, v)
        lab = labeling(self.biped, stance)
        J = self.contact_jacobian(q, stance)
        drift = self.contact_drift(q, v, stance)
        tau = lab.selection(self.model.nv) @ u
        a, lam = constrained_dynamics(self.model, self.data, q, v, tau, J, drift)
        return SwingAcceleration(a=a, lam=lam, u=u.copy())

    def pinned_inverse_dynamics(
        self, q: np.ndarray, v: np.ndarray, xc_ddot: np.ndarray, stance: int
    ) -> SwingAcceleration:
        r"""Input–output linearisation: torques that give ``Ẍc = xc_ddot`` with the foot pinned.

        Solves, for ``(q̈, λ, u)``,

        .. math::

            M\ddot q - J_1^T\lambda - S u = -h,\quad J_1\ddot q = -\dot J_1\dot q,\quad
            E_c^T \ddot q = \ddot X_c,

        a square linear system (nv + 2 + 4 unknowns). The torso acceleration ``q̈1`` is
        ``a[2]``; this is the exact counterpart of the paper's eq. (20).
        """
        xc_ddot = np.asarray(xc_ddot, dtype=float)
        if xc_ddot.shape != (4,):
            raise StateError(f"Xc acceleration must have shape (4,), got {xc_ddot.shape}")
        M, h, J, drift, lab = self._stance_terms(q, v, stance)
        nv = self.model.nv
        E = lab.embedding(nv)
        S = E[:, 1:]
        n = nv + 2 + 4
        A = np.zeros((n, n))
        A[:nv, :nv] = M
        A[:nv, nv : nv + 2] = -J.T
        A[:nv, nv + 2 :] = -S
        A[nv : nv + 2, :nv] = J
        A[nv + 2 :, :nv] = E[:, 1:].T
        rhs = np.concatenate([-h, -drift, xc_ddot])
        sol = np.linalg.solve(A, rhs)
        return SwingAcceleration(a=sol[:nv], lam=sol[nv : nv + 2], u=sol[nv + 2 :])

    # --- invariants ------------------------------------------------------------------------
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """``½ q̇ᵀ M q̇`` [J]."""
        M = self.mass_matrix(q)
        return float(0.5 * v @ M @ v)

    def potential_energy(self, q: np.ndarray) -> float:
        """Gravitational potential energy, zero at ``z = 0`` [J]."""
        self._check(q)
        return float(pin.computePotentialEnergy(self.model, self.data, q))

    def total_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic plus potential energy [J]."""
        return self.kinetic_energy(q, v) + self.potential_energy(q)

    def com(self, q: np.ndarray, v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass ``(x, z)`` [m] and its velocity [m/s]."""
        self._check(q, v)
        vv = self._zero if v is None else v
        pin.centerOfMass(self.model, self.data, q, vv)
        return self.data.com[0][[0, 2]].copy(), self.data.vcom[0][[0, 2]].copy()

    def angular_momentum_about(self, q: np.ndarray, v: np.ndarray, point: np.ndarray) -> float:
        """Angular momentum about the world y axis through ``point = (x, z)`` [kg·m²/s].

        Positive about +y (turning +z towards +x).
        """
        self._check(q, v)
        pin.computeCentroidalMomentum(self.model, self.data, q, v)
        hg = self.data.hg
        c = self.data.com[0]
        r = c - np.array([point[0], 0.0, point[1]])
        L = hg.angular + np.cross(r, hg.linear)
        return float(L[1])
