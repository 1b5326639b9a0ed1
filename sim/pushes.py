r"""External pushes: an impulse on the torso at a given time, the stance foot held.

A push is an impulse ``P = (Px, Pz)`` [N·s] on the torso's centre of mass (the centre of
mass of the body carried by the floating base, with every link fixed to it) at a time
``t`` of the run (``SimulationOptions.pushes``). The torso's centre of mass is where a
push test on a real robot aims (a pendulum or a stick against the trunk), and a point of
the body the controller's reduced model is about; any other point of the torso would add
the moment ``(p − p_com) × P`` about it.

The velocity jumps at once, with the configuration unchanged and the stance foot held by
the ground's impulse ``Λ = (Λn, Λt)`` (rows normal, tangential, as the impact impulse of
:mod:`rabbit_pin.impact`):

.. math::

    \begin{bmatrix} M & J_c^T \\ J_c & 0 \end{bmatrix}
    \begin{bmatrix} \Delta v \\ -\Lambda \end{bmatrix}
    = \begin{bmatrix} J_p^T P \\ 0 \end{bmatrix},
    \qquad M\,\Delta v = J_p^T P + J_c^T \Lambda, \qquad J_c\,\Delta v = 0,

with ``M`` the plant's mass matrix (its armature included), ``J_c`` the stance foot's
contact Jacobian and ``J_p`` the Jacobian of the torso's centre of mass, rows ``(x, z)``.
The foot stays on the ground only if the ground can give ``Λ``: ``Λn ≥ 0`` (else the foot
would lift off, failure ``"lift-off-at-push"``) and ``|Λt| ≤ μ0 Λn`` (else it would slip,
``"slip-at-push"``).

What follows from the solve, and ``tests/test_pushes.py`` checks inside the simulator:
the linear momentum changes by ``P + Λ``; the angular momentum about the stance foot by
``(p_com − p_foot) × P`` (``Λ`` acts at the foot); the kinetic energy by
``P · (ṗ⁻ + ṗ⁺) / 2`` (``ṗ`` the velocity of the pushed point; ``Λ`` does no work on a
foot that does not move).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import ParameterError, ParameterTypeError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_number

#: Most pushes one run may have (each adds a row to the record and two samples).
MAX_PUSHES = 1000

#: Columns of :attr:`rabbit_pin.sim.WalkResult.pushes`.
PUSH_COLUMNS = ("time", "impulse_x", "impulse_z", "contact_normal", "contact_tangential")

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NAME = "SimulationOptions.pushes"


def check_pushes(value: Any) -> tuple[tuple[float, float, float], ...]:
    """The pushes of :class:`~rabbit_pin.sim.SimulationOptions`, checked, as ``(t, Px, Pz)``.

    Each push is ``(t, Px)`` or ``(t, Px, Pz)``: a time ``t > 0`` [s] and the impulse's
    horizontal (forward for ``Px > 0``) and vertical (up for ``Pz > 0``) components [N·s],
    all finite. They are returned sorted by time (a stable sort: pushes at one instant
    are applied in the order given), at most :data:`MAX_PUSHES` of them.

    Raises
    ------
    ParameterTypeError
        Not a sequence of sequences of numbers.
    ParameterError
        A push of another length, a number that is not finite, ``t ≤ 0``, or more than
        :data:`MAX_PUSHES` pushes.
    """
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ParameterTypeError(
            _NAME, value, "must be a sequence of (t, Px) or (t, Px, Pz) [s, N·s], "
            f"got {type(value).__name__}"
        )
    if len(value) > MAX_PUSHES:
        raise ParameterError(
            _NAME, f"{len(value)} pushes", f"a run may have at most {MAX_PUSHES} pushes"
        )
    pushes = []
    for i, push in enumerate(value):
        where = f"{_NAME}[{i}]"
        if isinstance(push, (str, bytes)) or not isinstance(push, (Sequence, np.ndarray)):
            raise ParameterTypeError(
                where, push, f"must be (t, Px) or (t, Px, Pz) [s, N·s], got {type(push).__name__}"
            )
        if len(push) not in (2, 3):
            raise ParameterError(
                where, push, f"must be (t, Px) or (t, Px, Pz) [s, N·s], got {len(push)} numbers"
            )
        t = require_number(push[0], f"{where}[0]", "[s]", positive=True)
        impulse = [require_number(p, f"{where}[{j + 1}]", "[N·s]") for j, p in enumerate(push[1:])]
        pushes.append((t, impulse[0], impulse[1] if len(impulse) == 2 else 0.0))
    return tuple(sorted(pushes, key=lambda p: p[0]))


@dataclass(frozen=True)
class PushResponse:
    """The velocity jump of one push (module docstring).

    Attributes
    ----------
    dv
        ``Δv`` (nv,) [m/s, rad/s].
    contact_impulse
        ``Λ = (Λn, Λt)`` of the ground on the stance foot [N·s].
    point
        The pushed point, the torso's centre of mass ``(x, z)`` [m].
    point_jacobian
        ``J_p`` (2 × nv), rows ``(x, z)``.
    """

    dv: np.ndarray
    contact_impulse: np.ndarray
    point: np.ndarray
    point_jacobian: np.ndarray

    def holds(self, mu0: float) -> str | None:
        """``None`` when the ground can give ``Λ``; otherwise the failure kind."""
        lam_n, lam_t = (float(x) for x in self.contact_impulse)
        if not lam_n >= 0.0:
            return "lift-off-at-push"
        if not abs(lam_t) <= mu0 * lam_n:
            return "slip-at-push"
        return None


def torso_point(biped: Biped, data: pin.Data, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The torso's centre of mass ``(x, z)`` [m] and its Jacobian (2 × nv), rows ``(x, z)``."""
    model = biped.model
    joint = int(model.frames[biped.torso_frame].parentJoint)
    pin.computeJointJacobians(model, data, q)
    J = pin.getJointJacobian(model, data, joint, _LWA)
    placement = data.oMi[joint]
    r = placement.rotation @ model.inertias[joint].lever  # joint origin → centre of mass
    Jp = J[:3] - pin.skew(r) @ J[3:]  # velocity of the point: v_origin + ω × r
    return (placement.translation + r)[[0, 2]], Jp[[0, 2]]


def push_response(
    dyn: BipedDynamics, q: np.ndarray, stance: int, impulse: Sequence[float]
) -> PushResponse:
    """Solve the impulse balance of a push at configuration ``q`` (module docstring).

    Parameters
    ----------
    dyn
        The plant's dynamics workspace.
    q
        Configuration (true legs).
    stance
        True index of the stance leg, held on the ground.
    impulse
        ``(Px, Pz)`` [N·s].
    """
    P = np.asarray(impulse, dtype=float)
    point, Jp = torso_point(dyn.biped, dyn.data, q)
    M = dyn.mass_matrix(q)
    Jc = dyn.contact_jacobian(q, stance)
    n, m = M.shape[0], Jc.shape[0]
    K = np.zeros((n + m, n + m))
    K[:n, :n], K[:n, n:], K[n:, :n] = M, Jc.T, Jc
    rhs = np.zeros(n + m)
    rhs[:n] = Jp.T @ P
    sol = np.linalg.solve(K, rhs)
    return PushResponse(dv=sol[:n], contact_impulse=-sol[n:], point=point, point_jacobian=Jp)


def describe(kind: str, t: float, impulse: Sequence[float], response: PushResponse,
             mu0: float) -> str:
    """The one-line message of a push the stance foot cannot hold."""
    lam_n, lam_t = (float(x) for x in response.contact_impulse)
    push = f"the push ({impulse[0]:.6g}, {impulse[1]:.6g}) N·s at t = {t:.9g} s"
    if kind == "lift-off-at-push":
        return (
            f"{push} would lift the stance foot off: the ground would have to pull it down, "
            f"Λn = {lam_n:.4g} N·s < 0"
        )
    ratio = abs(lam_t) / lam_n if lam_n > 0 else math.inf
    return (
        f"{push} would make the stance foot slip: its impulse (Λn, Λt) = ({lam_n:.4g}, "
        f"{lam_t:.4g}) N·s, |Λt|/Λn = {ratio:.4g} > μ0 = {mu0:g}"
    )
