r"""The URDF joint ranges against the poses a gait needs: the standing start, the final pose.

Angles are about +y, in ``Xc = (hip_st, hip_sw, knee_st, knee_sw)`` order for a stance leg
(:func:`~rabbit_pin.conventions.xc_limits`, which mirrors the range of a joint about −y).
A range is quoted as the URDF writes it, and about +y when the two differ
(:func:`urdf_range`), so that a message can be checked against the file.

* **Knees that bend only backwards** (a range about +y with no positive angle, a bird's
  knee) are refused whatever the gait (:func:`require_forward_knees`): every gait of
  rabbit-pin flexes the knees to positive angles.
* **The final pose** ``Z1f`` (:func:`~rabbit_pin.final_state.final_pose`), where every step
  ends with either leg in stance, inside the ranges less ``range_margin``
  (:func:`final_pose_outside_ranges`): the controller's joint-range rows
  (:mod:`rabbit_pin.rows`) cannot be met at ``Zf`` otherwise. This is a reach condition
  (:func:`rabbit_pin.effort.reach_verdict` checks it first, after the standing start),
  not a property of the impact map: a walk without the reach check may still go, its
  steps touching down before the pose that ``Zf`` asks for.
* **A range of zero width** (a ``<limit>`` without ``lower`` and ``upper`` is ``[0, 0]``
  in the URDF specification) is said to be one wherever a pose falls outside it.
"""

from __future__ import annotations

import numpy as np

from .conventions import NZ1, XC_LABELS, labeling, xc_joint_names, xc_limits
from .exceptions import InfeasibleGaitError
from .gait import GaitParameters
from .model import Biped


def urdf_range(biped: Biped, stance: int, i: int) -> str:
    """The URDF range of joint ``i`` of ``Xc`` as the file gives it, and about +y if it differs.

    A joint whose axis is −y has its range mirrored about +y: URDF ``[0, 2]`` about −y is
    ``[-2, 0]`` about +y.
    """
    lab = labeling(biped, stance)
    q = int(lab.q_index[1 + i])
    lo, hi = biped.model.lowerPositionLimit[q] + 0.0, biped.model.upperPositionLimit[q] + 0.0
    if lab.sign[1 + i] > 0:
        return f"[{lo:.4g}, {hi:.4g}] rad (about its axis, +y)"
    return (f"[{lo:.4g}, {hi:.4g}] rad (about its axis, -y; [{-hi + 0.0:.4g}, "
            f"{-lo + 0.0:.4g}] rad about +y)")


#: What a joint whose range leaves it no motion is told.
NO_MOTION = ("that range leaves the joint no motion (a <limit> without lower and upper is "
             "[0, 0] in the URDF specification): give the joint's range in the URDF")


def no_motion(lower: float, upper: float, margin: float = 0.0) -> bool:
    """Whether a range ``[lower, upper]`` less ``margin`` at each end leaves no motion."""
    return upper - lower <= 2.0 * margin


def require_forward_knees(biped: Biped, what: str) -> None:
    """Refuse a robot with a knee whose range, not empty, has no positive angle about +y.

    Raises
    ------
    InfeasibleGaitError
        ``what`` (the condition that fails, in words) and the knee, with its range.
    """
    ranges, names = xc_limits(biped, 0), xc_joint_names(biped, 0)
    for i in (2, 3):  # both knees, in Xc order
        if ranges.upper[i] <= 0.0 and not no_motion(ranges.lower[i], ranges.upper[i]):
            raise InfeasibleGaitError(
                what,
                f"joint {names[i]} ({XC_LABELS[i]}) bends only backwards: its URDF range "
                f"{urdf_range(biped, 0, i)} has no positive angle; rabbit-pin's gaits need "
                "knees that flex forward, to positive angles about +y (the shank turned "
                "back: docs/conventions.md), so this robot is not supported as described, "
                "or its knee axis or range is wrong",
            )


def final_pose_outside_ranges(biped: Biped, gait: GaitParameters, z1f: np.ndarray) -> str:
    """Why the final pose ``Z1f`` (5,) is outside the ranges less ``range_margin``, or ``""``.

    Both labelings are checked (every step ends at ``Z1f``, with either leg in stance).
    The text names the joint, its angle, the bounds the rows hold and what to change.
    """
    z1f = np.asarray(z1f, dtype=float)
    if z1f.shape != (NZ1,):
        raise ValueError(f"z1f must be the final pose Z1f of shape ({NZ1},), got {z1f.shape}")
    margin = gait.range_margin
    xc = z1f[1:]
    for stance in (0, 1):
        limits = xc_limits(biped, stance)
        lower, upper = limits.lower + margin, limits.upper - margin
        outside = (xc < lower) | (xc > upper)
        if not outside.any():
            continue
        i = int(np.argmax(np.where(outside, np.maximum(lower - xc, xc - upper), -np.inf)))
        where = (f"joint {xc_joint_names(biped, stance)[i]} ({XC_LABELS[i]}) would be at "
                 f"{xc[i]:.4f} rad at the end of every step it takes as {XC_LABELS[i]} "
                 f"(angles about +y; step {gait.step_length:.4f} m, knees flexed by "
                 f"knee_flexion = {gait.knee_flexion:g} rad)")
        urdf = urdf_range(biped, stance, i)
        if no_motion(limits.lower[i], limits.upper[i], margin):
            return f"{where}, outside its URDF range {urdf}; {NO_MOTION}"
        if i < 2:  # a hip: the step length sets it
            advice = ("take a shorter step (lower the speed or the step time) or widen the "
                      "range in the URDF")
        else:
            advice = ("set GaitParameters(knee_flexion=...) inside the range from Python, "
                      "or widen the range in the URDF")
        return (f"{where}, outside [{lower[i]:.4g}, {upper[i]:.4g}] rad: its URDF range "
                f"{urdf} less the range margin {margin:g} rad; {advice}")
    return ""


#: The condition :func:`final_pose_outside_ranges` checks, as the reach verdict names it.
FINAL_POSE_IN_RANGES = "the final pose inside the joint ranges"


__all__ = ["FINAL_POSE_IN_RANGES", "NO_MOTION", "final_pose_outside_ranges", "no_motion",
           "require_forward_knees", "urdf_range"]
