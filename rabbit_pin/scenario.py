"""The walk-from-rest scenario of section V: a standing start.

A start with the legs spread falls backwards (the centre of mass is behind the front foot
with no forward momentum; see the notes). The robot therefore starts standing: torso
upright, both knees flexed by ``initial_knee_flexion``, both feet on the ground directly
under the hip, leg 0 in stance. The paper's initial condition ``(q1, q̇1)₀ = (0, 6°)`` is
read as ``q1 = 0`` and ``q̇1 = 6°/s`` (``GaitParameters.initial_torso_rate``), starting
from rest otherwise. By default the legs are at rest and only the torso turns (the hip
joints turn at ``−q̇1``); ``GaitParameters.initial_torso_only = False`` reads "rest" as every
joint still instead, and the whole robot then starts to pivot about the stance foot.
"""

from __future__ import annotations

import numpy as np

from .conventions import (
    NZ1,
    XC_LABELS,
    pinned_configuration,
    state_from_z,
    xc_joint_names,
    xc_limits,
)
from .dynamics import BipedDynamics
from .exceptions import InfeasibleGaitError
from .gait import GaitParameters
from .joint_ranges import NO_MOTION, no_motion, require_forward_knees, urdf_range
from .model import Biped
from .torso_frames import GROUND_TOLERANCE, TorsoFrames
from .validation import require_gait, require_instance

#: The stance leg of the first step.
FIRST_STANCE = 0


def standing_pose(dyn: BipedDynamics, knee_flexion: float) -> np.ndarray:
    """``Z1`` of the standing pose: upright torso, feet under the hip, knees flexed [rad]."""
    biped = dyn.biped

    def hip_x_offset(hip: float) -> tuple[float, float]:
        z1 = np.array([0.0, hip, hip, knee_flexion, knee_flexion])
        q, K_prime = pinned_configuration(biped, dyn.data, z1, FIRST_STANCE, 0.0)
        # the base x with the foot at 0 is minus the foot's offset; d/dhip from K'
        return float(q[0]), float(K_prime[0, 1] + K_prime[0, 2])

    hip = -0.5 * knee_flexion
    for _ in range(50):
        x, dx = hip_x_offset(hip)
        if abs(x) < 1e-14:
            break
        hip -= x / dx
    x, _ = hip_x_offset(hip)
    if not np.isfinite(hip) or abs(x) > 1e-10:
        raise InfeasibleGaitError(
            "standing start with both feet under the hip",
            f"no hip angle found for knees at {knee_flexion:.3f} rad",
        )
    return np.array([0.0, hip, hip, knee_flexion, knee_flexion])


def standing_start(
    dyn: BipedDynamics | Biped, gait: GaitParameters
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Initial state of the walk from rest.

    Parameters
    ----------
    dyn
        The robot's dynamics workspace (for example ``controller.dyn``), or the
        :class:`~rabbit_pin.model.Biped` itself (a workspace is then made for it).
    gait
        Gait parameters: ``initial_knee_flexion`` and ``initial_torso_rate``.

    Returns
    -------
    z0 : ndarray (10,)
        Controller state ``(q1, Xc, q̇1, Ẋc)``.
    q0, v0 : ndarray
        Pinocchio state with the stance foot at the origin.
    stance : int
        The first stance leg (0).

    Raises
    ------
    ParameterTypeError
        ``dyn`` is neither a ``BipedDynamics`` nor a ``Biped``, or ``gait`` is not a
        ``GaitParameters``.
    InfeasibleGaitError
        No standing pose with the feet under the hip, or one with a joint outside its URDF
        range (a knee whose range lets it bend only the other way, for example).
    """
    if isinstance(dyn, Biped):
        dyn = BipedDynamics(dyn)
    dyn = require_instance(dyn, "dyn", BipedDynamics, "BipedDynamics(biped), or a Biped")
    gait = require_gait(gait)
    z0 = np.zeros(2 * NZ1)
    z0[:NZ1] = standing_pose(dyn, gait.initial_knee_flexion)
    z0[NZ1] = gait.initial_torso_rate
    if gait.initial_torso_only:  # the legs stay still: the hips turn against the torso
        z0[NZ1 + 1 : NZ1 + 3] = -gait.initial_torso_rate
    _require_in_ranges(dyn.biped, z0[1:NZ1], gait.initial_knee_flexion)
    q0, v0 = state_from_z(dyn.biped, dyn.data, z0, FIRST_STANCE, 0.0)
    torso = TorsoFrames(dyn.biped)
    height, i = torso.lowest_at(dyn.biped, q0)
    if height < -GROUND_TOLERANCE:
        raise InfeasibleGaitError(
            "the standing start clear of the ground",
            f"frame {torso.names[i]!r}, rigidly attached to the torso, would be "
            f"{-height:.3e} m below the ground: only the feet may touch it; lock that chain "
            "clear of the ground (--lock, locked=...)",
        )
    return z0, q0, v0, FIRST_STANCE


def _require_in_ranges(biped: Biped, xc: np.ndarray, knee_flexion: float) -> None:
    """Refuse a standing pose ``Xc`` with a joint outside its URDF range.

    A knee whose range about +y has no positive angle bends only backwards (a bird's
    knee): no ``initial_knee_flexion`` (which is in ``(0, π/2)``) helps, and the message
    says so rather than suggest one.
    """
    ranges = xc_limits(biped, FIRST_STANCE)
    outside = (xc < ranges.lower) | (xc > ranges.upper)
    if not outside.any():
        return
    require_forward_knees(biped, "the standing start inside the joint ranges")
    names = xc_joint_names(biped, FIRST_STANCE)
    i = int(np.argmax(outside))
    if no_motion(ranges.lower[i], ranges.upper[i]):
        raise InfeasibleGaitError(
            "the standing start inside the joint ranges",
            f"joint {names[i]} ({XC_LABELS[i]}) would be at {xc[i]:.4f} rad about +y, "
            f"outside its URDF range {urdf_range(biped, FIRST_STANCE, i)}; {NO_MOTION}",
        )
    raise InfeasibleGaitError(
        "the standing start inside the joint ranges",
        f"joint {names[i]} ({XC_LABELS[i]}) would be at {xc[i]:.4f} rad about +y, outside "
        f"its URDF range {urdf_range(biped, FIRST_STANCE, i)} (knees flexed by "
        f"initial_knee_flexion = {knee_flexion:g} rad); widen the range in the URDF, or "
        "start with another "
        "GaitParameters(initial_knee_flexion=...) from Python",
    )
