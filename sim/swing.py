r"""Swing-phase dynamics in minimal coordinates: the hot path of the simulator.

During a step the stance foot is pinned at the ground point ``(foot_x, 0)``. The integrated
state is the controller state ``Z = (Z1, Z2)`` (eq. 41) in stance-relative labels, and the
Pinocchio state is rebuilt from it through ``K`` and ``K'`` (section IV):

.. math::

    q = K(Z_1), \qquad \dot q = K'(Z_1)\,Z_2,

so the stance foot cannot drift: its position and velocity are zero by construction, not
by a constraint the integrator has to keep. The accelerations come from the swing-phase
dynamics (eq. 2),

.. math::

    M\ddot q + h = S u + J_1^T\lambda, \qquad J_1\ddot q + \dot J_1\dot q = 0,

and ``Z̈ = sign ⊙ q̈[v_index]``. With viscous joint friction (``SimulationOptions.
joint_damping``) each joint gets ``S u − B q̇`` instead of ``S u``, ``B`` the diagonal of the
dampings on the joint rates; rotor inertia (``joint_armature``) is in the plant model's
``M`` already (Pinocchio's ``model.armature``, which ``forwardDynamics`` adds).

:class:`PinnedSwingModel` evaluates this with one kinematics pass and one
``forwardDynamics`` call, and without building ``K`` explicitly. It relies on the base
joint being a pure translation in the x–z plane followed by the pitch (``PX · PZ · RY``):

* the joint angles and rates fix the placement of every body *relative to the base*, the
  stance-foot Jacobian and the drift ``J̇₁q̇`` (a uniform translation velocity changes no
  acceleration), so one ``forwardKinematics`` pass at ``q`` and ``q̇`` with the base
  translation and its velocity set to zero gives ``J₁``, ``J̇₁q̇`` and the feet and hip
  relative to the base;
* the base translation is then the one that puts the stance foot at ``(foot_x, 0)``, and
  its velocity ``-J₁ q̇`` (x and z rows) keeps it still: this is ``K``/``K'`` (the one
  reference implementation is :func:`rabbit_pin.conventions.pinned_state`);
* ``forwardDynamics`` (the KKT solve of :func:`rabbit_pin.dynamics.constrained_dynamics`)
  gives ``q̈`` and ``λ``.

``tests/test_sim.py::test_pinned_model_matches_library_dynamics`` checks ``q``, ``v``,
``Z̈`` and ``λ`` against :func:`~rabbit_pin.conventions.pinned_configuration` and
:meth:`~rabbit_pin.dynamics.BipedDynamics.swing_dynamics` to 1e-12 on 50 seeded states per
stance leg. The index maps of the labeling are folded into three constant matrices per
stance (``Z → (q, q̇)`` with a zero base, ``q̈ → Z̈`` and ``u → τ``), so an evaluation
allocates only its results.

The workspace keeps the last evaluation: the integrator, the event functions and the
recorder all read this one evaluation, and a repeated call at the same ``(t, Z)`` is free.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from rabbit_pin.conventions import NZ1, labeling, pinned_state, xc_joint_names, xc_limits
from rabbit_pin.exceptions import ControllerOutputError, short_repr
from rabbit_pin.model import Biped
from rabbit_pin.torso_frames import TorsoFrames

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
#: The dtype a torque law's output is read as (its kind ``"f"``: not complex).
_REAL = np.dtype(float)

#: Signature of the torque law the workspace calls: ``(t, q, v, stance) -> u``.
TorqueLaw = Callable[[float, np.ndarray, np.ndarray, int], np.ndarray]
#: ``(t, Z) -> u``: the law on the controller state (eq. 41) of the current stance leg.
ZTorqueLaw = Callable[[float, np.ndarray], np.ndarray]


#: :meth:`PinnedSwingModel.rhs` raises after this many non-finite evaluations in a row
#: (a safety net: the integrator stops long before, see :meth:`PinnedSwingModel.rhs`).
MAX_NON_FINITE_RHS = 2000


class NonFiniteStateError(ArithmeticError):
    """Internal signal: the state or its derivative is not finite (becomes a failure).

    Attributes
    ----------
    t, z
        The evaluated point.
    what
        Which quantity was not finite.
    """

    def __init__(self, t: float, what: str, z: np.ndarray) -> None:
        self.t = float(t)
        self.what = what
        self.z = np.array(z, dtype=float)
        super().__init__(f"{what} not finite at t = {self.t!r} s")


def _all_finite(x: np.ndarray) -> bool:
    """Whether every entry of ``x`` (1-D) is finite: a sum first, the fast path of the hot loop.

    The sum of finite values can only overflow when they are near ``1e308``; that case
    falls back to the exact element-wise test.
    """
    return math.isfinite(sum(x.tolist())) or bool(np.isfinite(x).all())


class PinnedSwingModel:
    """Workspace that evaluates ``Ż = f(t, Z)`` and the contact and event quantities.

    Parameters
    ----------
    biped
        The plant's model description.
    joint_damping
        Viscous friction of each joint, ``(hip₀, knee₀, hip₁, knee₁)`` [N·m·s/rad]; all
        zero (the default) evaluates exactly as without it.

    Notes
    -----
    Call :meth:`set_phase` at the start of every step and :meth:`set_torque_law` at every
    controller sample. After :meth:`evaluate`, the attributes ``q``, ``v``, ``u``
    (applied, Xc order), ``u_raw`` (before saturation), ``lam`` (``(λn, λt)`` [N]),
    ``swing_foot`` (``(x, z)`` [m]), ``hip_height`` [m] and ``zdd`` (``Z̈``) describe the
    evaluated point. ``evaluations`` counts the evaluations that were computed (not read
    from the cache), i.e. the calls of the torque law. Not thread-safe.
    """

    def __init__(self, biped: Biped, joint_damping: tuple[float, ...] = (0.0,) * 4) -> None:
        self.biped = biped
        self.model = biped.model
        self.data = biped.create_data()
        nv = self.model.nv
        self._zero_a = np.zeros(nv)
        self._nq = self.model.nq
        hip_joint = biped.legs[0].hip_joint
        self._hip_frame = self.model.getFrameId(self.model.names[hip_joint], pin.FrameType.JOINT)
        #: The frames rigidly attached to the torso (:meth:`torso_lowest`).
        self.torso = TorsoFrames(biped)
        a, b = biped.legs
        #: Indices in ``v`` of the joints in joint order ``(hip₀, knee₀, hip₁, knee₁)``.
        self.joint_v_index = np.array([a.hip_v, a.knee_v, b.hip_v, b.knee_v])
        self._limit_by_v = np.zeros(nv)
        self._limit_by_v[self.joint_v_index] = biped.effort_limits
        #: ``B`` on ``v`` [N·m·s/rad], or ``None`` without joint friction.
        self._damping_by_v: np.ndarray | None = None
        if any(joint_damping):
            self._damping_by_v = np.zeros(nv)
            self._damping_by_v[self.joint_v_index] = joint_damping
        self.saturate = False
        self.stance = -1
        self.foot_x = 0.0
        self._law: TorqueLaw | None = None
        self._z_law: ZTorqueLaw | None = None
        self._law_name = "controller"
        self._key_t = math.nan
        self._key_z = b""
        self.evaluations = 0
        self.set_phase(0, 0.0)
        # Attributes written by evaluate().
        self.q = np.zeros(self.model.nq)
        self.v = np.zeros(nv)
        self.u = np.zeros(4)
        self.u_raw = np.zeros(4)
        self.lam = np.zeros(2)
        self._swing = self._hip = np.zeros(3)
        self._base_xz = (0.0, 0.0)
        self.zdd = np.zeros(NZ1)
        #: ``(t, Z)`` of the last evaluation attempted (kept even when it raised).
        self.last_t = 0.0
        self.last_z = np.zeros(2 * NZ1)
        #: The error of the last :meth:`rhs` call if it was not finite, else ``None``.
        self.non_finite: NonFiniteStateError | None = None
        self._n_non_finite = 0

    # --- configuration -----------------------------------------------------------------
    def set_phase(self, stance: int, foot_x: float) -> None:
        """Select the stance leg (true index) and its ground point ``foot_x`` [m]."""
        lab = labeling(self.biped, stance)
        model = self.model
        nq, nv = model.nq, model.nv
        self._lab = lab
        self.stance = lab.stance
        self.foot_x = float(foot_x)
        self._stance_foot = lab.stance_foot
        self._swing_foot = lab.swing_foot
        # Z -> (q, v) with the base translation and its velocity zero
        to_qv = np.zeros((nq + nv, 2 * NZ1))
        to_qv[lab.q_index, np.arange(NZ1)] = lab.sign
        to_qv[nq + lab.v_index, NZ1 + np.arange(NZ1)] = lab.sign
        self._to_qv = to_qv
        # q̈ -> Z̈, and u (Xc order) -> tau
        to_zdd = np.zeros((NZ1, nv))
        to_zdd[np.arange(NZ1), lab.v_index] = lab.sign
        self._to_zdd = to_zdd
        self._to_tau = np.ascontiguousarray(to_zdd[1:].T)
        #: Effort limits in Xc order for this stance [N·m].
        self.limits = self._limit_by_v[lab.v_index[1:]]
        ranges = xc_limits(self.biped, lab.stance)
        #: Joint ranges in Xc order for this stance, as angles about +y [rad] (plain floats).
        self.range_lower: list[float] = ranges.lower.tolist()
        self.range_upper: list[float] = ranges.upper.tolist()
        #: The URDF name of the joint of each Xc coordinate for this stance.
        self.range_joints = xc_joint_names(self.biped, lab.stance)
        #: Whether each of those turns about -y in the URDF (its range is then mirrored).
        self.range_mirrored = tuple(bool(s < 0) for s in lab.sign[1:])
        self._key_t = math.nan

    def set_torque_law(self, law: TorqueLaw, name: str, saturate: bool,
                       z_law: ZTorqueLaw | None = None) -> None:
        """Install the torque law for the next evaluations (one controller sample).

        ``z_law(t, Z)``, when given, is the same law on the integrated state ``Z`` (it is
        called instead of ``law``, which needs ``(q, v)`` built from ``Z``).
        """
        self._law = law
        self._z_law = z_law
        self._law_name = name
        self.saturate = saturate
        self._key_t = math.nan

    # --- kinematics --------------------------------------------------------------------
    def state(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio ``(q, v) = (K(Z1), K'(Z1) Z2)`` with the stance foot pinned (fresh arrays).

        This is :func:`rabbit_pin.conventions.pinned_state`, on the workspace's own data
        (it invalidates the cached evaluation).
        """
        q, v, _ = pinned_state(self.biped, self.data, z, self._lab, self.foot_x)
        self._key_t = math.nan
        return q, v

    # --- the right-hand side -------------------------------------------------------------
    def evaluate(self, t: float, z: np.ndarray) -> None:
        """Evaluate everything at ``(t, Z)`` (cached: a repeated call is free).

        Raises
        ------
        ControllerOutputError
            The torque law returned something other than a finite array of shape (4,).
        NonFiniteStateError
            ``Z``, ``Z̈`` or ``λ`` is not finite.
        """
        zb = z.tobytes()
        if t == self._key_t and zb == self._key_z:
            return
        self.last_t, self.last_z = t, z
        if not _all_finite(z):
            raise NonFiniteStateError(t, "the state Z", z)
        model, data, foot_frame = self.model, self.data, self._stance_foot
        qv = self._to_qv @ z
        q, v = qv[: self._nq], qv[self._nq :]
        # one kinematics pass with the base translation and its velocity at zero
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        pin.computeJointJacobians(model, data)
        J = pin.getFrameJacobian(model, data, foot_frame, _LWA)
        drift = pin.getFrameClassicalAcceleration(model, data, foot_frame, _LWA).linear
        foot_v = pin.getFrameVelocity(model, data, foot_frame, _LWA).linear
        foot = pin.updateFramePlacement(model, data, foot_frame).translation
        swing = pin.updateFramePlacement(model, data, self._swing_foot).translation
        hip = pin.updateFramePlacement(model, data, self._hip_frame).translation
        # K and K': the base translation pins the stance foot at (foot_x, 0), still
        base_x, base_z = self.foot_x - foot[0], -foot[2]
        q[0], q[1] = base_x, base_z
        v[0], v[1] = -foot_v[0], -foot_v[2]
        self._swing, self._hip, self._base_xz = swing, hip, (base_x, base_z)
        law = self._law
        assert law is not None, "set_torque_law() must be called before evaluate()"
        self.evaluations += 1
        z_law = self._z_law
        raw = z_law(t, z.copy()) if z_law is not None else law(t, q.copy(), v.copy(),
                                                              self.stance)
        try:
            if getattr(raw, "dtype", _REAL).kind == "c":  # NumPy would drop the imaginary part
                raise TypeError("complex")
            u = np.asarray(raw, dtype=float)
        except (TypeError, ValueError):
            raise ControllerOutputError(
                f"{self._law_name}.torque() at t = {t:.6g} s returned {short_repr(raw)} "
                f"({type(raw).__name__}); expected 4 real numbers in Xc order (hip_st, "
                "hip_sw, knee_st, knee_sw) [N·m]"
            ) from None
        if u.shape != (4,):
            raise ControllerOutputError(
                f"{self._law_name}.torque() at t = {t:.6g} s returned shape {u.shape} "
                f"({type(raw).__name__}); expected shape (4,) in Xc order (hip_st, hip_sw, "
                "knee_st, knee_sw) [N·m]"
            )
        if not _all_finite(u):
            raise ControllerOutputError(
                f"{self._law_name}.torque() at t = {t:.6g} s returned non-finite values {u} "
                "(shape (4,)); torques must be finite [N·m]"
            )
        self.u_raw = u
        if self.saturate:
            u = np.clip(u, -self.limits, self.limits)
        self.u = u
        tau = self._to_tau @ u
        if self._damping_by_v is not None:  # the joints' viscous friction, −B q̇
            tau -= self._damping_by_v * v
        # eq. (2) with the contact rows (normal, tangential) = (z, x): J[2::-2] = rows 2, 0
        a = pin.forwardDynamics(model, data, q, v, tau, J[2::-2], drift[2::-2])
        lam = data.lambda_c.copy()
        self.zdd, self.lam = self._to_zdd @ a, lam
        if not (_all_finite(a) and _all_finite(lam)):
            raise NonFiniteStateError(t, "the accelerations", z)
        self.q, self.v = q, v
        self._key_t, self._key_z = t, zb

    def rhs(self, t: float, z: np.ndarray) -> np.ndarray:
        """``Ż = (Z2, Z̈)``: the right-hand side handed to the integrator.

        A non-finite evaluation returns NaN instead of raising, and is kept in
        :attr:`non_finite` (reset by the next finite one). An explicit Runge–Kutta step
        with a NaN stage has a NaN error estimate and is rejected, so the integrator
        shrinks the step and either steps on (the NaN came from a trial stage beyond the
        true motion) or stops at the last accepted point, which is then a genuine
        non-finite state. After :data:`MAX_NON_FINITE_RHS` non-finite evaluations in a row
        the error is raised.
        """
        out = np.empty(2 * NZ1)
        self.rhs_into(t, z, out)
        return out

    def rhs_into(self, t: float, z: np.ndarray, out: np.ndarray) -> None:
        """:meth:`rhs`, written into ``out`` (10,)."""
        try:
            self.evaluate(t, z)
        except NonFiniteStateError as exc:
            self.non_finite = exc
            self._n_non_finite += 1
            if self._n_non_finite > MAX_NON_FINITE_RHS:
                raise
            out.fill(np.nan)
            return
        self.non_finite = None
        self._n_non_finite = 0
        out[:NZ1] = z[NZ1:]
        out[NZ1:] = self.zdd

    # --- quantities derived from the last evaluation ---------------------------------------
    @property
    def swing_foot(self) -> np.ndarray:
        """Swing foot ``(x, z)`` in the world [m]."""
        bx, bz = self._base_xz
        return np.array([self._swing[0] + bx, self._swing[2] + bz])

    @property
    def swing_height(self) -> float:
        """Height of the swing foot [m]."""
        return float(self._swing[2] + self._base_xz[1])

    @property
    def hip_height(self) -> float:
        """Height of the hip [m]."""
        return float(self._hip[2] + self._base_xz[1])

    def torso_lowest(self) -> tuple[float, str]:
        """Height [m] and name of the lowest frame rigidly attached to the torso."""
        height, i = self.torso.lowest(self.data.oMi[self.torso.joint].rotation, self.hip_height)
        return height, self.torso.names[i]
