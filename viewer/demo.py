"""A scripted kinematic walk, to try the viewer without running the simulator.

The motion is kinematic, not dynamic: the stance leg is straight and pivots about its
foot, pinned on the ground, from the leg angle ``−α`` (foot ahead of the hip) to ``+α``;
the swing foot follows ``x`` from the previous to the next foothold along a cosine blend
at the height ``h sin(π s)``, ``s`` the step phase in [0, 1], by two-link inverse
kinematics with the knee ahead of the leg. At ``s = 1`` the swing foot reaches the ground,
the legs exchange roles and the time is repeated (pre-impact, then post-impact sample).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from rabbit_pin.model import Biped


@dataclass(frozen=True)
class ScriptedWalk:
    """A walk record satisfying :class:`~rabbit_pin.viewer.trajectory.WalkTrajectory`.

    Attributes
    ----------
    time
        ``(T,)`` sample times [s], repeated at each touchdown.
    q
        ``(T, 7)`` configurations [m, rad].
    stance_leg
        ``(T,)`` true stance leg.
    touchdowns
        ``(n, 4)`` rows (time [s], leg, foot x [m], foot z [m]).
    """

    time: np.ndarray
    q: np.ndarray
    stance_leg: np.ndarray
    touchdowns: np.ndarray


def leg_configuration(
    biped: Biped, q: np.ndarray, leg: int, femur_angle: float, tibia_angle: float
) -> None:
    """Set the joint angles of one leg from absolute segment angles about +y [rad].

    ``hip = hip_sign · (femur_angle − pitch)`` and ``knee = knee_sign · (tibia_angle −
    femur_angle)``; ``q`` is modified in place.
    """
    spec = biped.legs[leg]
    q[spec.hip_q] = spec.hip_sign * (femur_angle - q[2])
    q[spec.knee_q] = spec.knee_sign * (tibia_angle - femur_angle)


def _two_link_ik(biped: Biped, hip: np.ndarray, foot: np.ndarray) -> tuple[float, float]:
    """Absolute femur and tibia angles [rad] that put the foot at ``foot`` (x, z) [m].

    The knee is ahead of the hip–foot line; an unreachable foot stretches the leg.
    """
    lf, lt = biped.legs[0].femur_length, biped.legs[0].tibia_length
    dx, dz = foot - hip
    d = min(float(np.hypot(dx, dz)), lf + lt - 1e-12)
    psi = float(np.arctan2(-dx, -dz))
    a = float(np.arccos(np.clip((lf**2 + d**2 - lt**2) / (2.0 * lf * d), -1.0, 1.0)))
    femur = psi - a
    knee = hip + lf * np.array([-np.sin(femur), -np.cos(femur)])
    ex, ez = foot - knee
    return femur, float(np.arctan2(-ex, -ez))


def scripted_walk(
    biped: Biped,
    n_steps: int = 4,
    step_period: float = 0.5,
    half_angle: float = 0.3,
    clearance: float = 0.08,
    pitch: float = 0.08,
    sample_time: float = 0.005,
) -> ScriptedWalk:
    """Build a scripted kinematic walk of ``n_steps`` steps.

    Parameters
    ----------
    biped
        The loaded biped.
    n_steps
        Number of steps (touchdowns).
    step_period
        Duration of one step [s].
    half_angle
        Half the angle swept by the stance leg, ``α`` [rad].
    clearance
        Peak height ``h`` of the swing foot [m].
    pitch
        Torso pitch (forward lean is positive about +y) [rad].
    sample_time
        Time between samples within a step [s].

    Returns
    -------
    ScriptedWalk
        Leg 0 starts in stance with its foot at x = 0.
    """
    length = biped.leg_length
    n = max(2, int(round(step_period / sample_time)))
    s = np.linspace(0.0, 1.0, n + 1)
    times, qs, stances, touchdowns = [], [], [], []
    foot_x = 0.0
    for k in range(n_steps):
        stance = k % 2
        swing = 1 - stance
        for sk in s:
            phi = -half_angle + 2.0 * half_angle * sk
            q = np.zeros(biped.nq)
            q[0] = foot_x + length * np.sin(phi)
            q[1] = length * np.cos(phi)
            q[2] = pitch
            leg_configuration(biped, q, stance, phi, phi)
            step = 2.0 * length * np.sin(half_angle)
            blend = 0.5 - 0.5 * np.cos(np.pi * sk)
            target = np.array([foot_x - step + 2.0 * step * blend, clearance * np.sin(np.pi * sk)])
            leg_configuration(biped, q, swing, *_two_link_ik(biped, q[:2], target))
            times.append(k * step_period + sk * step_period)
            qs.append(q)
            stances.append(stance)
        foot_x += 2.0 * length * np.sin(half_angle)
        touchdowns.append(((k + 1) * step_period, swing, foot_x, 0.0))
    return ScriptedWalk(
        time=np.array(times),
        q=np.array(qs),
        stance_leg=np.array(stances, dtype=int),
        touchdowns=np.array(touchdowns, dtype=float).reshape(-1, 4),
    )


def foot_positions_in_world(biped: Biped, q: np.ndarray) -> np.ndarray:
    """World positions of the feet at ``q``, rows in leg order [m]."""
    data = biped.model.createData()
    pin.framesForwardKinematics(biped.model, data, q)
    return np.array([data.oMf[leg.foot_frame].translation.copy() for leg in biped.legs])
