r"""Coordinates, signs, frames and leg relabeling: written once, here.

This module is the single place where the Pinocchio state, the paper's coordinates and
the controller's state meet. ``docs/conventions.md`` describes the same rules in words.

Frames and signs
----------------
* The sagittal plane is x–z of the world frame: **x points in the walking direction**,
  **z points up**, y is the axis of every joint. The ground is the plane ``z = 0``.
* Pinocchio configuration (root joint ``PX · PZ · RY``, ``nq = nv = 7``)::

      q = (x_b, z_b, θ, hip₀, knee₀, hip₁, knee₁)      v = q̇

  ``(x_b, z_b)`` is the torso (base) frame origin, ``θ`` the torso pitch. Leg 0 and
  leg 1 are the two legs in Pinocchio's joint order; they are *true* legs and are never
  renamed in ``q``.
* Every angle of this module is an angle **about +y** (URDF joints about −y are
  flipped by the sign stored in :class:`~rabbit_pin.model.Leg`). A positive angle turns
  +z towards +x. Hence:

  - torso angle ``q1 = θ``: zero upright, **positive leaning forward**;
  - hip angle: zero with the leg straight below an upright torso, **positive with
    the foot behind** the hip (leg swung backwards relative to the torso);
  - knee angle: zero for a straight leg, **positive for a human-like flexion**
    (shank turned backwards, the knee ahead of the hip–foot line).

Paper coordinates
-----------------
Chemori's ``q = (q31, q41, q32, q42, q1, x, y)``, leg 1 the stance leg, leg 2 the swing
leg, ``(x, y)`` the hip in the sagittal plane (our x forward, our z up):
``q3i = π − hipᵢ``, ``q4i = kneeᵢ``. The paper's own x axis points against the walk
(its ``v_r = −0.132 m/s``); ours points along it.

Controller state
----------------
``Z = (Z1, Z2)`` with ``Z1 = (q1, Xc)`` and ``Z2 = Ż1`` (eq. 41), where

.. math:: X_c = (\mathrm{hip}_{st},\ \mathrm{hip}_{sw},\ \mathrm{knee}_{st},\ \mathrm{knee}_{sw})

the *relative* joint angles of the stance (st) and swing (sw) legs. It equals the paper's
``(π − q31, π − q32, q41, q42)``. These are relative angles (the paper calls them
"absolute"); the notes explain that either choice gives a controllable linear model,
whose numbers we take from the model itself.

Leg relabeling
--------------
At an impact the swing leg becomes the stance leg. The true state ``(q, v)`` does not
change; the stance label flips. In stance-relative coordinates relabeling is the exact
linear map :data:`Z_RELABEL` (swap stance and swing entries), and on the true Pinocchio
state the map that swaps the legs' coordinates is :func:`leg_swap_matrix`. Both are
involutions.

Torques
-------
``u`` in *Xc order* is ``(u_hip,st, u_hip,sw, u_knee,st, u_knee,sw)`` about +y. The
Pinocchio generalized force is ``tau = S_stance · u`` (:meth:`Labeling.selection`).
Torques in *joint order* are ``tau[3:]`` (URDF joint signs).

Contact quantities
------------------
Foot positions are ``(x, z)``. Contact Jacobians and forces follow the paper's (28):
rows ordered **(normal, tangential) = (z, x)**, ``λ = (λn, λt)``, the force of the ground
on the foot.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
import pinocchio as pin

from .exceptions import StateError
from .model import Biped

#: Index of the torso pitch in ``q`` and ``v``.
PITCH = 2
#: Indices of the base position ``(x, z)`` in ``q`` and ``v``.
BASE_XZ = (0, 1)
#: Size of ``Z1`` and of ``Z2``.
NZ1 = 5
#: The four joint angles ``Xc`` (eq. 41), in order, by stance-relative name.
XC_LABELS = ("hip_st", "hip_sw", "knee_st", "knee_sw")

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

#: The relabeling of the controller state (eq. 4): swap stance/swing entries of Xc and Ẋc.
Z_RELABEL: np.ndarray = np.eye(10)[[0, 2, 1, 4, 3, 5, 7, 6, 9, 8]]
Z_RELABEL.setflags(write=False)


@dataclass(frozen=True)
class Labeling:
    """Index maps for one choice of stance leg.

    Attributes
    ----------
    stance
        True index (0 or 1) of the stance leg.
    q_index
        Indices in ``q`` of ``Z1 = (q1, hip_st, hip_sw, knee_st, knee_sw)``.
    v_index
        Indices in ``v`` of ``Z2``.
    sign
        Signs turning those Pinocchio coordinates into angles about +y.
    stance_foot, swing_foot
        Frame ids of the feet.
    """

    stance: int
    q_index: np.ndarray
    v_index: np.ndarray
    sign: np.ndarray
    stance_foot: int
    swing_foot: int

    @property
    def swing(self) -> int:
        """True index of the swing leg."""
        return 1 - self.stance

    def embedding(self, nv: int) -> np.ndarray:
        """``E`` (nv × 5): ``v = E · Z2`` for the angle part of ``v`` (base rows zero)."""
        E = np.zeros((nv, NZ1))
        E[self.v_index, np.arange(NZ1)] = self.sign
        return E

    def selection(self, nv: int) -> np.ndarray:
        """``S`` (nv × 4): ``tau = S · u`` for ``u`` in Xc order (eq. 1)."""
        return self.embedding(nv)[:, 1:]


@cache
def _labeling(stance: int, legs: tuple) -> Labeling:
    st, sw = legs[stance], legs[1 - stance]
    q_index = np.array([PITCH, st.hip_q, sw.hip_q, st.knee_q, sw.knee_q])
    v_index = np.array([PITCH, st.hip_v, sw.hip_v, st.knee_v, sw.knee_v])
    sign = np.array([1.0, st.hip_sign, sw.hip_sign, st.knee_sign, sw.knee_sign])
    for arr in (q_index, v_index, sign):
        arr.setflags(write=False)  # cached and shared: never mutated by a caller
    return Labeling(
        stance=stance,
        q_index=q_index,
        v_index=v_index,
        sign=sign,
        stance_foot=st.foot_frame,
        swing_foot=sw.foot_frame,
    )


def labeling(biped: Biped, stance: int) -> Labeling:
    """Return the index maps for ``stance`` (0 or 1) on ``biped``."""
    if stance not in (0, 1):
        raise StateError(f"stance leg must be 0 or 1, got {stance!r}")
    return _labeling(int(stance), biped.legs)


@dataclass(frozen=True)
class XcLimits:
    """The URDF limits of the four actuated joints in Xc order, for one stance leg.

    Attributes
    ----------
    effort
        ``|u_i| ≤ effort_i`` [N·m].
    lower, upper
        Joint stops as angles about +y, ``lower_i ≤ Xc_i ≤ upper_i`` [rad] (a URDF joint
        about −y has its range mirrored).
    """

    effort: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def xc_limits(biped: Biped, stance: int) -> XcLimits:
    """Effort limits and joint ranges in Xc order ``(hip_st, hip_sw, knee_st, knee_sw)``."""
    lab = labeling(biped, stance)
    q_index, sign = lab.q_index[1:], lab.sign[1:]
    lo = biped.model.lowerPositionLimit[q_index]
    hi = biped.model.upperPositionLimit[q_index]
    lower = np.where(sign > 0, lo, -hi)
    upper = np.where(sign > 0, hi, -lo)
    effort = biped.model.effortLimit[lab.v_index[1:]].copy()
    for arr in (effort, lower, upper):
        arr.setflags(write=False)
    return XcLimits(effort=effort, lower=lower, upper=upper)


def xc_joint_names(biped: Biped, stance: int) -> tuple[str, ...]:
    """The URDF names of the joints of ``Xc = (hip_st, hip_sw, knee_st, knee_sw)``."""
    lab = labeling(biped, stance)
    model = biped.model
    name_at_q = {int(model.idx_qs[j]): model.names[j] for j in range(1, model.njoints)}
    return tuple(name_at_q[int(i)] for i in lab.q_index[1:])


def z_from_state(biped: Biped, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
    """Controller state ``Z = (q1, Xc, q̇1, Ẋc)`` (eq. 41) of a Pinocchio state."""
    lab = labeling(biped, stance)
    return np.concatenate([lab.sign * q[lab.q_index], lab.sign * v[lab.v_index]])


def leg_swap_matrix(biped: Biped) -> np.ndarray:
    """Permutation (nq × nq) that swaps the two legs' joint coordinates of ``q`` or ``v``.

    With identical legs this is the relabeling of the true state; applied twice it is the
    identity. (``nq = nv`` for this model.)
    """
    a, b = biped.legs
    perm = np.arange(biped.nq)
    perm[[a.hip_q, b.hip_q, a.knee_q, b.knee_q]] = [b.hip_q, a.hip_q, b.knee_q, a.knee_q]
    P = np.eye(biped.nq)[perm]
    sign = np.ones(biped.nq)
    # angles about +y are swapped: q_a' = s_a s_b q_b
    sign[[a.hip_q, b.hip_q]] = a.hip_sign * b.hip_sign
    sign[[a.knee_q, b.knee_q]] = a.knee_sign * b.knee_sign
    return sign[:, None] * P


def pinned_state(
    biped: Biped, data: pin.Data, z: np.ndarray, lab: Labeling, foot_x: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``q = K(Z1)``, ``v = K'(Z1) Z2`` and the stance foot's Jacobian, in few Pinocchio calls.

    The one implementation of ``K`` and ``K'``; :func:`pinned_configuration` and the
    simulator's right-hand side both use it. ``z`` is not validated here (hot path).

    Parameters
    ----------
    biped, data
        Model and scratch space.
    z
        Controller state ``(Z1, Z2)`` (10,), or ``Z1`` alone (5,) for ``v = 0``.
    lab
        Labeling of the stance leg (:func:`labeling`).
    foot_x
        Ground point of the stance foot [m].

    Returns
    -------
    q, v : ndarray
        Pinocchio state with the stance foot at ``(foot_x, 0)`` and still.
    J : ndarray (6 × nv)
        Stance-foot Jacobian, ``LOCAL_WORLD_ALIGNED``. It does not depend on the base
        translation (prismatic root joints), so it holds at ``q``.
    """
    model = biped.model
    q = np.zeros(model.nq)
    q[lab.q_index] = lab.sign * z[:NZ1]
    J = pin.computeFrameJacobian(model, data, q, lab.stance_foot, _LWA)
    foot = pin.updateFramePlacement(model, data, lab.stance_foot).translation
    q[0] = foot_x - foot[0]
    q[1] = -foot[2]
    v = np.zeros(model.nv)
    if z.shape[0] > NZ1:
        v[lab.v_index] = lab.sign * z[NZ1:]
        v[list(BASE_XZ)] = -(J[[0, 2]] @ v)
    return q, v, J


def pinned_configuration(
    biped: Biped,
    data: pin.Data,
    z1: np.ndarray,
    stance: int,
    foot_x: float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """``K(Z1)`` and ``K'(Z1)`` (section IV): full ``q`` with the stance foot at ``(foot_x, 0)``.

    Parameters
    ----------
    biped, data
        Model and scratch space.
    z1
        ``(q1, Xc)`` [rad].
    stance
        True index of the stance leg.
    foot_x
        Ground point of the stance foot [m].

    Returns
    -------
    q : ndarray (nq,)
        ``K(Z1)``.
    K_prime : ndarray (nv × 5)
        ``∂K/∂Z1``; the velocity is ``v = K'(Z1) · Z2`` and keeps the foot still.
    """
    lab = labeling(biped, stance)
    z1 = np.asarray(z1, dtype=float)
    if z1.shape != (NZ1,) or not np.all(np.isfinite(z1)):
        raise StateError(f"Z1 must be a finite vector of shape ({NZ1},), got {z1!r}")
    q, _, J = pinned_state(biped, data, z1, lab, foot_x)
    E = lab.embedding(biped.model.nv)
    K_prime = E.copy()
    K_prime[list(BASE_XZ), :] = -J[[0, 2], :] @ E
    return q, K_prime


def state_from_z(
    biped: Biped, data: pin.Data, z: np.ndarray, stance: int, foot_x: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio ``(q, v)`` of a controller state ``Z``, stance foot pinned at ``foot_x``."""
    z = np.asarray(z, dtype=float)
    if z.shape != (2 * NZ1,):
        raise StateError(f"Z must have shape (10,), got {z.shape}")
    q, K_prime = pinned_configuration(biped, data, z[:NZ1], stance, foot_x)
    return q, K_prime @ z[NZ1:]


def paper_coordinates(
    biped: Biped, data: pin.Data, q: np.ndarray, v: np.ndarray, stance: int
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's ``q = (q31, q41, q32, q42, q1, x, y)`` and its rate.

    ``(x, y)`` is the hip point in our sagittal axes (x forward, y ≡ our z, up).
    """
    z = z_from_state(biped, q, v, stance)
    z1, z2 = z[:NZ1], z[NZ1:]
    hip = biped.legs[0].hip_joint
    pin.forwardKinematics(biped.model, data, q, v)
    p = data.oMi[hip].translation
    pv = pin.getVelocity(biped.model, data, hip, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
    qp = np.array([np.pi - z1[1], z1[3], np.pi - z1[2], z1[4], z1[0], p[0], p[2]])
    vp = np.array([-z2[1], z2[3], -z2[2], z2[4], z2[0], pv[0], pv[2]])
    return qp, vp
