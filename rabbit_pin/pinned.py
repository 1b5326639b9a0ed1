r"""The swing phase as a fixed-base chain rooted at the stance foot, with exact derivatives.

During a swing phase the stance foot is a pivot on the ground (eq. 2). The same robot is
then a *fixed-base* five-link chain whose root joint is that pivot: stance tibia, stance
femur, torso, swing femur, swing tibia. :class:`PinnedChain` builds this chain as a second
Pinocchio model from the loaded :class:`~rabbit_pin.model.Biped` (same bodies, same
inertias, re-rooted), so that the pinned dynamics needs no contact constraint and
Pinocchio's analytical derivatives apply directly.

Coordinates
-----------
Every joint of the chain turns about +y in a frame that is world-aligned when the robot
stands upright with straight legs (``Z1 = 0``). Its angles ``θ`` are the controller's
``Z1 = (q1, hip_st, hip_sw, knee_st, knee_sw)`` (eq. 41, :mod:`rabbit_pin.conventions`)
through the constant map

.. math::

    \theta = T Z_1, \qquad
    T = \begin{pmatrix} 1 & 1 & 0 & 1 & 0 \\ 0 & 0 & 0 & -1 & 0 \\ 0 & -1 & 0 & 0 & 0 \\
    0 & 0 & 1 & 0 & 0 \\ 0 & 0 & 0 & 0 & 1 \end{pmatrix},

(the pivot turns the stance tibia by its absolute angle ``q1 + hip_st + knee_st``; the
stance knee and hip are traversed backwards). ``T`` is constant, so ``θ̇ = T Z2`` and
``θ̈ = T Z̈``.

Input–output linearisation (eq. 37–38)
--------------------------------------
With ``τ = RNEA(θ, θ̇, θ̈)`` the generalized force of the chain, the forces on ``Z1`` are
``Tᵀτ``; their first entry, the torso's, is zero (no actuator and no ground torque at a
point foot) and the other four are the joint torques ``u`` in Xc order. For a commanded
``Ẍc = v`` the torso acceleration is therefore the one unknown of ``(Tᵀτ)_0 = 0``, which is
affine in it:

.. math::

    \ddot q_1 = -\frac{T_0^T\,\mathrm{RNEA}(\theta, \dot\theta, T_{1:} v)}{T_0^T M T_0},
    \qquad u = T_{1:}^T\,\mathrm{RNEA}(\theta, \dot\theta, T (\ddot q_1, v)),

and the force of the ground on the stance foot is the total external force,
``λ = m (c̈ + g e_z)``, rows ``(λn, λt) = (z, x)`` as in eq. (28).

Derivatives
-----------
:meth:`PinnedChain.linearize` returns the exact Jacobians of ``y = (q̈1, λn, λt, u)`` with
respect to ``Z`` and ``v``: the implicit function theorem on the torso row, with
``computeRNEADerivatives`` for ``∂τ`` and ``computeCentroidalDynamicsDerivatives`` for
``∂λ``. No finite differences. :meth:`PinnedChain.linearize_points`, the controller's
batch, gets both from one ``computeRNEADerivatives`` of the chain mounted on two held
sliders (world z and x), whose forces are ``λ``. ``tests/test_pinned.py`` checks them
against central differences and the whole chain against the floating-base KKT solve of
:meth:`rabbit_pin.dynamics.BipedDynamics.pinned_inverse_dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .conventions import NZ1
from .model import Biped

#: Indices of the outputs ``y = (q̈1, λn, λt, u_hip_st, u_hip_sw, u_knee_st, u_knee_sw)``.
QDD1, LAM_N, LAM_T = 0, 1, 2
#: Slice of the four torques (Xc order) in ``y``.
TORQUES = slice(3, 7)
#: Number of outputs.
N_OUTPUTS = 7

#: ``θ = T Z1`` (module docstring). Rows: pivot, stance knee, stance hip, swing hip, swing knee.
CHAIN_FROM_Z1 = np.array(
    [
        [1.0, 1.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, -1.0, 0.0],
        [0.0, -1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0],
    ]
)
CHAIN_FROM_Z1.setflags(write=False)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The swing foot ``(x, z)`` from the pivot's Jacobian column ``(p_z, 0, −p_x)``: rows
#: (2, then 0: a basic slice, cheaper than an index array), signs.
_FOOT_FROM_PIVOT = slice(2, None, -2)
_FOOT_SIGN = np.array([-1.0, 1.0])


@dataclass(frozen=True, eq=False)
class PinnedLinearization:
    """``y = (q̈1, λn, λt, u)`` at ``(Z, v)`` and its exact Jacobians.

    Attributes
    ----------
    y
        (7,) [rad/s², N, N, N·m ×4].
    y_z
        ``∂y/∂Z`` (7 × 10).
    y_v
        ``∂y/∂v`` (7 × 4); ``y`` is exactly affine in ``v`` at fixed ``Z``.
    """

    y: np.ndarray
    y_z: np.ndarray
    y_v: np.ndarray


class PinnedChain:
    """The biped with its stance foot pinned, as a fixed-base Pinocchio chain.

    A workspace (it owns one Pinocchio ``Data``): not thread-safe; make one per thread.

    Parameters
    ----------
    biped
        The robot.
    stance
        True index (0 or 1) of the stance leg.

    Attributes
    ----------
    model, data
        The re-rooted chain (``nq = nv = 5``) and its scratch space.
    mass
        Total mass [kg].
    gravity
        Gravity magnitude [m/s²].
    swing_foot_frame, hip_joint
        Frame id of the swing foot and joint id of the stance hip in :attr:`model`.
    """

    def __init__(self, biped: Biped, stance: int) -> None:
        if stance not in (0, 1):
            raise ValueError(f"stance must be 0 or 1, got {stance!r}")
        self.stance = int(stance)
        st, sw = biped.legs[stance], biped.legs[1 - stance]
        src = biped.model
        sdata = src.createData()
        pin.forwardKinematics(src, sdata, pin.neutral(src))  # upright, straight legs: Z1 = 0
        pin.updateFramePlacements(src, sdata)
        foot = sdata.oMf[st.foot_frame].translation.copy()

        def frame_at(p: np.ndarray) -> pin.SE3:  # world-aligned, at the stance foot origin
            return pin.SE3(np.eye(3), p - foot)

        points = {
            "pivot": frame_at(foot),
            "knee_st": frame_at(sdata.oMi[st.knee_joint].translation),
            "hip_st": frame_at(sdata.oMi[st.hip_joint].translation),
            "hip_sw": frame_at(sdata.oMi[sw.hip_joint].translation),
            "knee_sw": frame_at(sdata.oMi[sw.knee_joint].translation),
        }
        # (name, parent name, the source joint whose body this joint carries)
        layout = (
            ("pivot", None, st.knee_joint),  # stance tibia
            ("knee_st", "pivot", st.hip_joint),  # stance femur
            ("hip_st", "knee_st", 1),  # torso (the body of the floating base)
            ("hip_sw", "hip_st", sw.hip_joint),  # swing femur
            ("knee_sw", "hip_sw", sw.knee_joint),  # swing tibia
        )
        model = pin.Model()
        model.name = f"{biped.name}-pinned-leg{stance}"
        model.gravity = src.gravity
        ids: dict[str, int] = {}
        for name, parent, body in layout:
            placement = points[name] if parent is None else points[parent].inverse() * points[name]
            jid = model.addJoint(ids[parent] if parent else 0, pin.JointModelRY(), placement, name)
            origin = pin.SE3(np.eye(3), foot)  # the source's world frame, seen from ours
            shift = points[name].inverse() * origin.inverse() * sdata.oMi[body]
            model.appendBodyToJoint(jid, shift.act(src.inertias[body]), pin.SE3.Identity())
            ids[name] = jid
        swing_foot = points["knee_sw"].inverse() * pin.SE3(np.eye(3), -foot) * sdata.oMf[
            sw.foot_frame
        ]
        self.swing_foot_frame = model.addFrame(
            pin.Frame("swing_foot", ids["knee_sw"], 0, swing_foot, pin.FrameType.OP_FRAME)
        )
        self.hip_joint = ids["hip_st"]
        self.model = model
        self.data = model.createData()
        self.mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
        self.gravity = float(-src.gravity.linear[2])
        self._T = np.asarray(CHAIN_FROM_Z1)
        self._T0 = self._T[:, 0].copy()
        assert np.array_equal(self._T0, np.eye(NZ1)[0])  # linearize_points relies on it
        # and on the pivot turning about +y at the origin (the swing foot from its Jacobian)
        pivot = model.jointPlacements[1]
        assert np.array_equal(pivot.translation, np.zeros(3)), pivot
        assert model.joints[1].shortname() == "JointModelRY"
        self._T1 = self._T[:, 1:].copy()
        self._build_reaction_model()

    def _build_reaction_model(self) -> None:
        """The chain on two massless sliders (world z, then x): their forces are ``λ``.

        With the sliders held (zero position, velocity and acceleration) the chain moves
        as :attr:`model` does, and RNEA's forces on the sliders are the force of the ground
        on the stance foot, ``(λn, λt)``, gravity included. One
        ``computeRNEADerivatives`` of this model (``nq = 7``) then gives the derivatives of
        ``τ`` and of ``λ`` together (:meth:`linearize_points`), in place of RNEA's and the
        centroidal dynamics' derivatives of :attr:`model`.
        """
        chain = self.model
        model = pin.Model()
        model.name = f"{chain.name}-on-sliders"
        model.gravity = chain.gravity
        slider_z = model.addJoint(0, pin.JointModelPZ(), pin.SE3.Identity(), "ground_z")
        slider_x = model.addJoint(slider_z, pin.JointModelPX(), pin.SE3.Identity(), "ground_x")
        offset = slider_x  # joint j of the chain is joint j + offset here
        for j in range(1, chain.njoints):
            parent = slider_x if chain.parents[j] == 0 else chain.parents[j] + offset
            jid = model.addJoint(parent, chain.joints[j], chain.jointPlacements[j], chain.names[j])
            model.appendBodyToJoint(jid, chain.inertias[j], pin.SE3.Identity())
        foot = chain.frames[self.swing_foot_frame]
        self._r_foot = model.addFrame(pin.Frame("swing_foot", foot.parentJoint + offset, 0,
                                                foot.placement, pin.FrameType.OP_FRAME))
        self._r_model, self._r_data = model, model.createData()
        self._r_offset = offset
        # Z ↦ the reaction model's coordinates: q = Z1 @ Tq, q̈ = v @ T1q (the sliders'
        # columns zero); (∂/∂q, ∂/∂q̇, ∂/∂q̈) side by side @ TTzv = (∂/∂Z, ∂/∂v) (the
        # sliders' rows zero, and the torso's q̈, which q̈1 gives)
        n = offset + NZ1
        self._Tq = np.zeros((NZ1, n))
        self._Tq[:, offset:] = self._T.T
        self._T1q = np.zeros((NZ1 - 1, n))
        self._T1q[:, offset:] = self._T1.T
        self._TTzv = np.zeros((3 * n, 2 * NZ1 + NZ1 - 1))
        self._TTzv[:n, :NZ1] = self._Tq.T
        self._TTzv[n : 2 * n, NZ1 : 2 * NZ1] = self._Tq.T
        self._TTzv[2 * n :, 2 * NZ1 :] = self._T1q.T
        self._Tzv = np.ascontiguousarray(self._TTzv.T)  # (Z, v) ↦ (q, q̇, q̈) at once
        # y from the reaction model's rows (λn, λt, τ (5)): u = T1ᵀ τ; q̈1 set apart
        W = np.zeros((N_OUTPUTS, offset + NZ1))
        W[LAM_N, 0] = W[LAM_T, 1] = 1.0
        W[TORQUES, offset:] = self._T1.T
        self._Wr = W

    # --- the input–output linearisation --------------------------------------------------
    def _solve(self, z: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """``θ``, ``θ̇`` and ``q̈1`` at ``(Z, v)``; leaves ``data.M`` (upper) from CRBA."""
        T = self._T
        theta = T @ z[:NZ1]
        theta_dot = T @ z[NZ1:]
        a = self._T1 @ v
        tau0 = pin.rnea(self.model, self.data, theta, theta_dot, a)
        t0 = float(tau0[0])
        M = pin.crba(self.model, self.data, theta)
        qdd1 = -t0 / float(M[0, 0])
        return theta, theta_dot, qdd1

    def outputs(self, z: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``y = (q̈1, λn, λt, u)`` (7,) at the controller state ``Z`` and input ``v = Ẍc``.

        ``Z`` is not validated (hot path): (10,) finite, in the stance leg's labels.
        """
        theta, theta_dot, qdd1 = self._solve(z, v)
        acc = self._T1 @ v + self._T0 * qdd1
        tau = pin.rnea(self.model, self.data, theta, theta_dot, acc)
        pin.centerOfMass(self.model, self.data, theta, theta_dot, acc, False)
        c_ddot = self.data.acom[0]
        y = np.empty(N_OUTPUTS)
        y[QDD1] = qdd1
        y[LAM_N] = self.mass * (c_ddot[2] + self.gravity)
        y[LAM_T] = self.mass * c_ddot[0]
        y[TORQUES] = self._T1.T @ tau
        return y

    def torques(self, z: np.ndarray, v: np.ndarray) -> np.ndarray:
        """``u`` (4,) of :meth:`outputs` alone: the torque law's hot path (no ``λ``)."""
        theta, theta_dot, qdd1 = self._solve(z, v)
        acc = self._T1 @ v
        acc[0] += qdd1  # T[:, 0] = e_0
        return self._T1.T @ pin.rnea(self.model, self.data, theta, theta_dot, acc)

    def linearize(self, z: np.ndarray, v: np.ndarray) -> PinnedLinearization:
        """``y`` at ``(Z, v)`` and its exact Jacobians ``∂y/∂Z``, ``∂y/∂v`` (module docstring)."""
        model, data = self.model, self.data
        T, T0, T1 = self._T, self._T0, self._T1
        theta, theta_dot, qdd1 = self._solve(z, v)
        acc = T1 @ v + T0 * qdd1
        dtau_dq, dtau_dv, M = pin.computeRNEADerivatives(model, data, theta, theta_dot, acc)
        M = np.triu(M) + np.triu(M, 1).T
        tau = data.tau.copy()
        _, dh_dq, dh_dv, dh_da = pin.computeCentroidalDynamicsDerivatives(
            model, data, theta, theta_dot, acc
        )
        hdot = data.dhg.linear.copy()
        # rows of dτ and dḣ (linear, world x and z) with respect to Z = (Z1, Z2) and v
        dtau_dz = np.hstack([dtau_dq @ T, dtau_dv @ T])
        dtau_da = M
        dl_dz = np.hstack([dh_dq[[2, 0]] @ T, dh_dv[[2, 0]] @ T])
        dl_da = dh_da[[2, 0]]
        # the torso row (Tᵀτ)_0 = T0·τ stays 0: implicit function for q̈1
        den = float(T0 @ dtau_da @ T0)
        y_z = np.empty((N_OUTPUTS, 2 * NZ1))
        y_v = np.empty((N_OUTPUTS, 4))
        y_z[QDD1] = -(T0 @ dtau_dz) / den
        y_v[QDD1] = -(T0 @ dtau_da @ T1) / den
        da_dz = np.outer(T0, y_z[QDD1])  # ∂θ̈/∂Z through q̈1
        da_dv = T1 + np.outer(T0, y_v[QDD1])
        y_z[TORQUES] = T1.T @ (dtau_dz + dtau_da @ da_dz)
        y_v[TORQUES] = T1.T @ (dtau_da @ da_dv)
        y_z[[LAM_N, LAM_T]] = dl_dz + dl_da @ da_dz
        y_v[[LAM_N, LAM_T]] = dl_da @ da_dv
        y = np.empty(N_OUTPUTS)
        y[QDD1] = qdd1
        y[LAM_N] = hdot[2] + self.mass * self.gravity
        y[LAM_T] = hdot[0]
        y[TORQUES] = T1.T @ tau
        return PinnedLinearization(y=y, y_z=y_z, y_v=y_v)

    def linearize_points(
        self, zv: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`linearize` and :meth:`swing_foot` (its height's gradient) at ``P`` points.

        Parameters
        ----------
        zv
            States and inputs side by side (P, 14): ``Z`` (10), then ``v`` (4).

        Returns
        -------
        y, y_zv : numpy.ndarray
            (P, 7), and (P, 7, 14): ``y_z`` (10 columns) and ``y_v`` (4) of
            :class:`PinnedLinearization` side by side.
        foot : numpy.ndarray
            Swing-foot position ``(x, z)`` relative to the stance foot (P, 2) [m].
        height_z1 : numpy.ndarray
            Gradient of the swing-foot height in ``Z1`` (P, 5).
        """
        model, data, R = self._r_model, self._r_data, self._r_offset
        P = zv.shape[0]
        n = R + NZ1
        # the sliders held at rest: (q, q̇, q̈) = (0, θ; 0, θ̇; 0, θ̈), θ̈ without the torso's
        # share (T[:, 0] = e_0 adds q̈1 to the first joint of the chain)
        qqq = zv @ self._Tzv  # (q, q̇, q̈) side by side
        q, qd, qdd = qqq[:, :n], qqq[:, n : 2 * n], qqq[:, 2 * n :]
        # per point: ∂(λn, λt, τ)/∂q, ∂/∂q̇ and ∂/∂q̈ (the mass matrix), the values, and the
        # swing foot's Jacobian; K (P, n, 3, n) holds each point's three blocks side by side
        # in each row, so that one product below takes them all (Kt: as (P, 3, n, n))
        K = np.empty((P, n, 3, n))
        Kt = K.transpose(0, 2, 1, 3)
        f = np.empty((P, n))
        qdd1 = np.empty(P)
        J = np.empty((P, 6, n))
        fid = self._r_foot
        rnea, crba, rnea_d = pin.rnea, pin.crba, pin.computeRNEADerivatives
        jac = pin.getFrameJacobian
        # q̈1 from the chain itself (the sliders held at rest add nothing to the torso row)
        chain, cdata = self.model, self.data
        for i in range(P):
            qi, qdi, ai = q[i], qd[i], qdd[i]
            th, thd = qi[R:], qdi[R:]
            qdd1[i] = q1 = -rnea(chain, cdata, th, thd, ai[R:])[0] / crba(chain, cdata, th)[0, 0]
            ai[R] += q1
            Kt[i] = rnea_d(model, data, qi, qdi, ai)  # views of data: copied here
            f[i] = data.tau
            # the joint Jacobians are those RNEA's derivatives have just computed at qi
            J[i] = jac(model, data, fid, _LWA)
        # in Z and v: θ = T Z1, θ̇ = T Z2, θ̈ = T (q̈1, v) with T[:, 0] = e_0 (M is full:
        # RNEA derivatives fill both triangles); q̈1 from the torso row τ_0 = 0 (implicit)
        # (P, 7, 14): ∂/∂Z, then ∂/∂v
        TT = self._TTzv
        Kzv = (K.reshape(P * n, 3 * n) @ TT).reshape(P, n, TT.shape[1])
        A0 = K[:, :, 2, R]  # (P, 7): ∂/∂q̈1
        q_zv = Kzv[:, R] / -A0[:, R, None]
        y_zv = self._Wr @ (Kzv + A0[:, :, None] * q_zv[:, None, :])
        y_zv[:, QDD1] = q_zv
        y = f @ self._Wr.T
        y[:, QDD1] = qdd1
        # the pivot turns about +y at the origin: its Jacobian column at the foot p is
        # e_y × p = (p_z, 0, −p_x)
        foot = J[:, _FOOT_FROM_PIVOT, R] * _FOOT_SIGN
        return y, y_zv, foot, J[:, 2] @ self._Tq.T

    # --- kinematics ----------------------------------------------------------------------
    def swing_foot(self, z1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Swing-foot position ``(x, z)`` relative to the stance foot [m] and ``∂/∂Z1`` (2 × 5)."""
        theta = self._T @ z1
        fid = self.swing_foot_frame
        J = pin.computeFrameJacobian(self.model, self.data, theta, fid, _LWA)
        p = pin.updateFramePlacement(self.model, self.data, fid).translation
        return p[[0, 2]].copy(), J[[0, 2]] @ self._T

    def swing_foot_lift(self, z: np.ndarray, v: np.ndarray) -> tuple[float, float, np.ndarray]:
        """Swing-foot height [m], vertical velocity [m/s] and acceleration as ``a + b·v``.

        At fixed ``Z`` the foot's vertical acceleration is exactly affine in ``v``:
        ``z̈ = J_z T (q̈1(v), v) + J̇_z θ̇``, with ``q̈1`` from :meth:`linearize`. Returns
        ``(height, velocity, (a, b))`` packed as ``b`` (4,) after ``a`` in one array (5,).
        """
        model, data = self.model, self.data
        T = self._T
        theta, theta_dot = T @ z[:NZ1], T @ z[NZ1:]
        fid = self.swing_foot_frame
        pin.forwardKinematics(model, data, theta, theta_dot, np.zeros(NZ1))
        drift = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear[2]
        vel = pin.getFrameVelocity(model, data, fid, _LWA).linear[2]
        J = pin.computeFrameJacobian(model, data, theta, fid, _LWA)[2] @ T  # (5,)
        height = pin.updateFramePlacement(model, data, fid).translation[2]
        lin = self.linearize(z, v)
        qdd1_0 = lin.y[QDD1] - lin.y_v[QDD1] @ v  # q̈1 at v = 0
        a = float(drift + J[0] * qdd1_0)
        b = J[0] * lin.y_v[QDD1] + J[1:]
        return float(height), float(vel), np.concatenate([[a], b])

    def com(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass ``(x, z)`` relative to the stance foot [m] and its velocity [m/s]."""
        theta, theta_dot = self._T @ z[:NZ1], self._T @ z[NZ1:]
        pin.centerOfMass(self.model, self.data, theta, theta_dot, False)
        return self.data.com[0][[0, 2]].copy(), self.data.vcom[0][[0, 2]].copy()

