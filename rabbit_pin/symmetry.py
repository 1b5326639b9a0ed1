r"""Whether the two legs of a biped are the same in the sagittal plane: the period of its gait.

The controller plans every step with one linear model (20) and one final state ``Zf``,
and the relabeling ``Δ`` (eq. 4) swaps the legs at every impact. When the legs are the
same in the sagittal plane, the swing phase with either leg in stance is the same
fixed-base chain (:class:`~rabbit_pin.pinned.PinnedChain`), every step is the same map
from its post-impact state to the next, and a cyclic gait repeats every step. When they
differ, the two steps of a stride are two different maps: the cycle, if there is one,
repeats every *two* steps, and the difference of consecutive post-impact states stalls at
a value set by the difference of the legs, however well the controller converges.

The comparison is made on the two pinned chains (stance leg 0, stance leg 1), body by
body (stance tibia, stance femur, torso, swing femur, swing tibia) and for the swing foot,
on what the planar dynamics depends on: each body's mass, its centre of mass ``(x, z)`` in
its joint frame, its inertia ``I_yy`` about the centre of mass, each joint's placement
``(x, z)`` in its parent's frame (all frames world-aligned at ``Z1 = 0``), and the swing
foot's ``(x, z)`` in the swing tibia's frame. The lateral (``y``) parts, which differ
between mirror-image legs, do not enter.

The limits the controller holds shape its step map as much as the dynamics do: a torque
row that binds with one leg in stance and not with the other (one leg's motors weaker)
makes the two steps of a stride different maps with identical bodies. So the four
actuated joints' effort limits and joint ranges (:func:`~rabbit_pin.conventions.xc_limits`,
in ``Xc`` order for each stance leg) are compared too. Legs whose limits differ get the
two-step period even where no limit binds: a one-step cycle is a two-step cycle too, so
that period is never wrong, only slower to analyse.

Each difference is made relative (masses to the total mass ``m``, lengths to the leg
length ``l``, inertias to ``m l²``, efforts to the largest effort limit, angles to one
radian), and the largest is the *asymmetry*.

Tolerance
---------
The stall of the step-to-step error is proportional to the asymmetry. Measured with
Bolt's upper-leg COM offset (asymmetry 6.9e-5: COM x +1.377e-5 m on FL, −1.377e-5 m on
FR) scaled by 1 and by 0.01: the step error stalls at 1.1e-4 and 1.1e-6, about 1.6 times
the asymmetry, while the error over two steps falls below 1e-9 (and, with the legs made
identical, the step error itself falls to 2.8e-13). :data:`LEG_SYMMETRY_TOLERANCE` = 1e-9
therefore counts as identical the legs whose difference would leave the step error at
about 1.6e-9 at most, 600 times below the 1e-6 of a converged cycle; legs copied from one
another (RABBIT, HERON) differ by exactly 0.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .conventions import xc_limits
from .model import Biped
from .pinned import PinnedChain

#: Largest relative difference of the legs' sagittal parameters for which the gait is taken
#: to repeat every step (module docstring: the step error then stalls at ≤ 1.6e-9).
LEG_SYMMETRY_TOLERANCE = 1e-9

_BODIES = ("stance tibia", "stance femur", "torso", "swing femur", "swing tibia")
#: The four actuated joints in ``Xc`` order (:func:`~rabbit_pin.conventions.xc_limits`).
_XC_JOINTS = ("stance hip", "swing hip", "stance knee", "swing knee")


@dataclass(frozen=True)
class LegSymmetry:
    """How far the two legs differ in the sagittal plane.

    Attributes
    ----------
    asymmetry
        The largest relative difference of the parameters compared (module docstring) [-].
    largest
        Which parameter it is and its two values, in words (empty when the legs are equal).
    period
        Steps after which the gait repeats: 1 when ``asymmetry ≤ tolerance``, else 2.
    tolerance
        The tolerance used [-].
    """

    asymmetry: float
    largest: str
    period: int
    tolerance: float


def _parameters(biped: Biped, stance: int) -> list[tuple[str, float, str]]:
    """``(name, value, kind)`` of the parameters of the step with ``stance`` in stance."""
    chain = PinnedChain(biped, stance)
    model = chain.model
    out: list[tuple[str, float, str]] = []
    for j, body in zip(range(1, model.njoints), _BODIES, strict=True):
        inertia = model.inertias[j]
        placement = model.jointPlacements[j].translation
        out += [
            (f"{body} mass [kg]", float(inertia.mass), "mass"),
            (f"{body} centre of mass x [m]", float(inertia.lever[0]), "length"),
            (f"{body} centre of mass z [m]", float(inertia.lever[2]), "length"),
            (f"{body} inertia I_yy [kg m²]", float(inertia.inertia[1, 1]), "inertia"),
            (f"{body} joint x [m]", float(placement[0]), "length"),
            (f"{body} joint z [m]", float(placement[2]), "length"),
        ]
    foot = model.frames[chain.swing_foot_frame].placement.translation
    out += [("swing foot x [m]", float(foot[0]), "length"),
            ("swing foot z [m]", float(foot[2]), "length")]
    limits = xc_limits(biped, stance)
    for i, joint in enumerate(_XC_JOINTS):
        out += [(f"{joint} effort limit [N m]", float(limits.effort[i]), "effort"),
                (f"{joint} range lower bound [rad]", float(limits.lower[i]), "angle"),
                (f"{joint} range upper bound [rad]", float(limits.upper[i]), "angle")]
    return out


def leg_symmetry(biped: Biped, tolerance: float = LEG_SYMMETRY_TOLERANCE) -> LegSymmetry:
    """Compare the robot's legs in the sagittal plane (module docstring).

    Parameters
    ----------
    biped
        The robot.
    tolerance
        Largest relative difference for which the legs count as the same [-].

    Returns
    -------
    LegSymmetry
        The asymmetry, the parameter that sets it, and the gait's period in steps.
    """
    scale = {
        "mass": biped.total_mass,
        "length": biped.leg_length,
        "inertia": biped.total_mass * biped.leg_length**2,
        "effort": float(np.max(xc_limits(biped, 0).effort)),
        "angle": 1.0,
    }
    first, second = (_parameters(biped, stance) for stance in (0, 1))
    worst, largest = 0.0, ""
    for (name, a, kind), (_, b, _) in zip(first, second, strict=True):
        d = 0.0 if a == b else abs(a - b) / scale[kind]  # equal infinite bounds: the same
        if d > worst:
            worst = d
            largest = f"{name}: {a:.6g} with leg 0 in stance, {b:.6g} with leg 1"
    period = 1 if worst <= tolerance else 2
    return LegSymmetry(asymmetry=float(worst), largest=largest, period=period,
                       tolerance=float(tolerance))


def cycle_error(states: Sequence[np.ndarray], period: int) -> float | None:
    """The cycle error of the last of consecutive post-impact states: ``‖Z_n − Z_{n−p}‖₂``.

    ``p`` is the gait's period (:attr:`LegSymmetry.period`): the change falls to zero when
    a walk converges to its cycle, also when the legs differ. The one definition of the
    walk's summary (``cycle_error``, and ``step_error`` with ``p = 1``) and of the
    analyses' tables. ``None`` with ``p`` states or fewer.
    """
    if len(states) <= period:
        return None
    return float(np.linalg.norm(np.asarray(states[-1]) - np.asarray(states[-1 - period])))


__all__ = ["LEG_SYMMETRY_TOLERANCE", "LegSymmetry", "cycle_error", "leg_symmetry"]
