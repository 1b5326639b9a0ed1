r"""Event functions of a swing phase, and the same conditions checked at a single point.

Each event is a scalar function ``g(t, Z)``, positive while the motion is valid, read from
the swing workspace's evaluation at ``(t, Z)``. The simulator evaluates every event at the
end of each accepted integration step; a sign change in the event's direction since the
step's start is located by Brent's method on the step's dense output
(``|Δt| ≤ 4ε·(1 + |t|)``, far below the 1e-9 s the simulator promises; the integration
error of the dense output dominates, see ``docs/simulator.md``):

================ =============================================== =============================
name             ``g``                                           on a crossing
================ =============================================== =============================
swing-ground     ``z_sw`` (armed) or                             touchdown or scuff (armed),
                 ``z_sw + ground_tolerance`` (not armed)         scuff (not armed); downward
hip-height       ``z_hip − min_hip_height_ratio · ℓ``            ``"fall"``; downward
torso-angle      ``max_torso_angle − |q1|``                      ``"fall"``; downward
torso-ground     ``min_f z_f + ground_tolerance`` over the       ``"fall"``; downward (only
                 frames rigidly attached to the torso            for a robot with such a
                                                                 frame farther from the hip
                                                                 than ``min_hip_height``)
torque-limit     ``min_i (limit_i (1 + δ) − |u_i|)``             ``"torque-limit"`` (policy
                                                                 "fail"), a saturation flag
                                                                 (policy "saturate"); downward
joint-range      ``min_i min(X_i − lo_i, hi_i − X_i) + ε``        ``"joint-range"`` (range
                                                                 policy "fail"; absent with
                                                                 "ignore"); downward
lift-off         ``λn``                                          ``"stance-lift-off"``; downward
slip             ``μ0 λn − |λt|``                                ``"slip"``; downward
swing-clear      ``z_sw − ground_tolerance`` (not armed)         arms the touchdown; *upward*
torque-at-limit  ``min_i (limit_i (1 − δ) − |u_i|)``             not an outcome: starts or
                                                                 ends a stretch at the limit;
                                                                 either direction
================ =============================================== =============================

``u`` is the controller's (raw) torque and ``δ`` = :data:`TORQUE_LIMIT_RTOL` = 1e-9;
``X_i`` the four joint angles ``Xc`` (about +y, stance-relabeled), ``[lo_i, hi_i]`` the
URDF's ranges in the same labels (:func:`rabbit_pin.conventions.xc_limits`) and ``ε`` =
:data:`JOINT_RANGE_TOL` = 1e-9 rad: a joint *at* an end of its range is allowed, one
beyond it by more than ``ε`` fails (the simulator models no joint stops).

**Torque at and beyond the limit.** A torque *at* its effort limit is allowed: a
controller that clips to ``±limit`` runs on (``check_point`` and ``docs/simulator.md``
fail only a torque *beyond* it). Only ``|u_i| > limit_i (1 + δ)`` is a ``"torque-limit"``
failure, located where ``|u_i|`` crosses ``limit_i (1 + δ)``: later than the crossing of
the limit itself by ``δ·limit / |du/dt|``, 1.1e-10 s for a 150 N·m limit approached at
1400 N·m/s. The time a torque spends *at* its limit, ``|u_i| ≥ limit_i (1 − δ)``, is
measured with the torque-at-limit event and recorded per step
(:attr:`rabbit_pin.sim.StepRecord.time_at_torque_limit`).

**Touchdown at the true zero crossing.** A step starts with the swing foot at ``z = 0``
(the trailing foot at lift-off, or the initial state with both feet down), and a
downward crossing of ``z = 0`` there would be a spurious touchdown. So the touchdown is
*armed* per step: it is armed from the start when the swing foot is higher than
``ground_tolerance``, otherwise once the swing foot rises through ``+ground_tolerance``
(the swing-clear event, at which the simulator switches to the armed event set). Armed,
the swing-ground event is ``g = z_sw`` and fires at the true contact, ``z_sw = 0`` to the
root finder's precision; it is a *touchdown* when the swing foot is ahead of the stance
foot by more than ``min_step_length``, otherwise a *scuff*. Not armed, it is
``g = z_sw + ground_tolerance``: a foot that goes more than ``ground_tolerance`` below the
ground without having lifted off is a *scuff*.

A root finder only sees crossings *inside* an integration interval. At the start of every
interval (a new step or a controller sample, where the held command and hence ``u`` and
``λ`` may jump) :func:`check_point` tests the same conditions directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rabbit_pin.conventions import XC_LABELS
from rabbit_pin.model import Biped
from rabbit_pin.torso_frames import TorsoFrames

from .options import SimulationOptions
from .swing import PinnedSwingModel

#: Relative tolerance ``δ`` of the effort limits: a torque fails beyond
#: ``limit·(1 + δ)`` and is *at* the limit from ``limit·(1 − δ)`` on.
TORQUE_LIMIT_RTOL = 1e-9

#: How far a joint may be beyond an end of its URDF range before it fails [rad].
JOINT_RANGE_TOL = 1e-9

#: Event names, in priority order when two fire at the same instant. ``"swing-clear"``
#: is only in the event set of a step whose touchdown is not armed yet.
EVENT_NAMES = (
    "swing-ground",
    "hip-height",
    "torso-angle",
    "torso-ground",
    "torque-limit",
    "joint-range",
    "lift-off",
    "slip",
    "swing-clear",
    "torque-at-limit",
)

#: Failure kind of each terminal event (the swing-ground event is classified separately).
EVENT_KIND = {
    "hip-height": "fall",
    "torso-angle": "fall",
    "torso-ground": "fall",
    "lift-off": "stance-lift-off",
    "slip": "slip",
    "torque-limit": "torque-limit",
    "joint-range": "joint-range",
}



@dataclass(frozen=True)
class Thresholds:
    """The numbers the event functions compare against, in SI units.

    Attributes
    ----------
    min_hip_height
        ``min_hip_height_ratio × leg length`` [m].
    max_torso_angle
        [rad].
    mu0
        Friction coefficient [-].
    ground_tolerance
        [m].
    min_step_length
        [m].
    joint_ranges
        Whether a joint beyond its URDF range fails (range policy ``"fail"``).
    torso_ground
        Whether a frame rigidly attached to the torso can reach the ground before the hip
        falls below ``min_hip_height`` (:attr:`~rabbit_pin.torso_frames.TorsoFrames.reach`):
        the torso-ground event is then watched.
    """

    min_hip_height: float
    max_torso_angle: float
    mu0: float
    ground_tolerance: float
    min_step_length: float
    joint_ranges: bool = True
    torso_ground: bool = False

    @classmethod
    def from_options(cls, biped: Biped, options: SimulationOptions) -> Thresholds:
        """Thresholds of ``options`` for ``biped``."""
        min_hip_height = options.min_hip_height_ratio * biped.leg_length
        return cls(
            min_hip_height=min_hip_height,
            max_torso_angle=options.max_torso_angle,
            mu0=options.mu0,
            ground_tolerance=options.ground_tolerance,
            min_step_length=options.min_step_length,
            joint_ranges=options.range_policy == "fail",
            torso_ground=TorsoFrames(biped).reach >= min_hip_height,
        )


def _limit_margin(swing: PinnedSwingModel, scale: float) -> float:
    """``min_i (scale · limit_i − |u_i|)`` [N·m] over the four torques (plain floats: 4 values)."""
    return min(
        scale * lim - abs(u)
        for lim, u in zip(swing.limits.tolist(), swing.u_raw.tolist(), strict=True)
    )


def range_margin(swing: PinnedSwingModel, z: np.ndarray) -> float:
    """``min_i min(X_i − lo_i, hi_i − X_i) + ε`` [rad]: negative beyond a joint's range."""
    return JOINT_RANGE_TOL + min(
        min(x - lo, hi - x)
        for x, lo, hi in zip(z[1:5].tolist(), swing.range_lower, swing.range_upper, strict=True)
    )


def beyond_limit_margin(swing: PinnedSwingModel) -> float:
    """``min_i (limit_i (1 + δ) − |u_i|)`` [N·m]: negative when a torque is beyond its limit."""
    return _limit_margin(swing, 1.0 + TORQUE_LIMIT_RTOL)


def at_limit_margin(swing: PinnedSwingModel) -> float:
    """``min_i (limit_i (1 − δ) − |u_i|)`` [N·m]: negative when a torque is at its limit."""
    return _limit_margin(swing, 1.0 - TORQUE_LIMIT_RTOL)


@dataclass(frozen=True)
class Event:
    """One event of an :class:`EventSet`.

    Attributes
    ----------
    name
        One of :data:`EVENT_NAMES`.
    direction
        ``-1`` (fires when ``g`` goes down through 0), ``+1`` (up) or ``0`` (either).
    terminal
        Whether it ends the integration segment.
    """

    name: str
    direction: int
    terminal: bool

    def crosses(self, g_old: float, g_new: float) -> bool:
        """Whether ``g`` crossed 0 between two points in this event's direction."""
        down = g_old >= 0.0 >= g_new
        up = g_old <= 0.0 <= g_new
        if self.direction < 0:
            return down
        if self.direction > 0:
            return up
        return down or up


class EventSet:
    """The events of a swing phase for one arming state, in :data:`EVENT_NAMES` order.

    Parameters
    ----------
    thr
        Thresholds.
    torque_terminal
        Whether the torque-limit event ends the run (policy ``"fail"``).
    armed
        Whether the touchdown is armed (the swing foot has been above
        ``ground_tolerance`` in this step): the swing-ground event then fires at
        ``z_sw = 0``. Otherwise it fires at ``z_sw = −ground_tolerance``, and the
        swing-clear event fires when the foot rises through ``+ground_tolerance``.
    """

    def __init__(self, thr: Thresholds, torque_terminal: bool, armed: bool) -> None:
        self.thr = thr
        self.armed = armed
        self._level = 0.0 if armed else thr.ground_tolerance
        events = [
            Event("swing-ground", -1, True),
            Event("hip-height", -1, True),
            Event("torso-angle", -1, True),
        ]
        if thr.torso_ground:
            events.append(Event("torso-ground", -1, True))
        events += [
            Event("torque-limit", -1, torque_terminal),
        ]
        if thr.joint_ranges:
            events.append(Event("joint-range", -1, True))
        events += [
            Event("lift-off", -1, True),
            Event("slip", -1, True),
        ]
        if not armed:
            events.append(Event("swing-clear", +1, True))
        events.append(Event("torque-at-limit", 0, False))
        self.events = tuple(events)
        self.index = {e.name: i for i, e in enumerate(self.events)}

    def values(self, swing: PinnedSwingModel, z: np.ndarray) -> list[float]:
        """Every ``g`` at the workspace's current evaluation (of ``(t, z)``)."""
        thr = self.thr
        height = swing.swing_height
        lam_n, lam_t = swing.lam.tolist()
        g = [
            height + self._level,
            swing.hip_height - thr.min_hip_height,
            thr.max_torso_angle - abs(float(z[0])),
        ]
        if thr.torso_ground:
            g.append(swing.torso_lowest()[0] + thr.ground_tolerance)
        g += [
            beyond_limit_margin(swing),
        ]
        if thr.joint_ranges:
            g.append(range_margin(swing, z))
        g += [
            lam_n,
            thr.mu0 * lam_n - abs(lam_t),
        ]
        if not self.armed:
            g.append(height - thr.ground_tolerance)
        g.append(at_limit_margin(swing))
        return g

    def value(self, i: int, swing: PinnedSwingModel, z: np.ndarray) -> float:
        """``g`` of event ``i`` at the workspace's current evaluation."""
        return self.values(swing, z)[i]


def describe(
    name: str, swing: PinnedSwingModel, z: np.ndarray, thr: Thresholds, located: bool
) -> str:
    """One-line message with the numbers of event ``name`` at the last evaluation.

    ``located``: the condition was located at its threshold by the root finder (the
    message says "reached"); otherwise it was found violated at an interval start.
    """
    lam_n, lam_t = (float(x) for x in swing.lam)
    if name == "hip-height":
        verb = "fell to" if located else "is below"
        return (
            f"hip height {swing.hip_height:.9f} m {verb} the fall threshold "
            f"{thr.min_hip_height:.9f} m"
        )
    if name == "torso-angle":
        verb = "reached" if located else "is beyond"
        return (
            f"torso angle {np.degrees(z[0]):.6f} deg {verb} the limit "
            f"±{np.degrees(thr.max_torso_angle):.6f} deg"
        )
    if name == "torso-ground":
        height, frame = swing.torso_lowest()
        where = (f"went more than ground_tolerance = {thr.ground_tolerance:g} m below the "
                 "ground" if located else f"is {-height:.3e} m below the ground")
        return (
            f"frame {frame!r}, rigidly attached to the torso, {where}: only the feet may "
            "touch the ground"
        )
    if name == "lift-off":
        verb = "reached 0" if located else "< 0"
        return f"stance-foot normal force λn = {lam_n:.4g} N {verb} (the foot lifts off)"
    if name == "slip":
        ratio = abs(lam_t) / lam_n if lam_n > 0 else float("inf")
        verb = "reached" if located else "exceeds"
        return (
            f"stance foot slips: |λt|/λn = {ratio:.6g} {verb} μ0 = {thr.mu0:g} "
            f"(λn = {lam_n:.4g} N, λt = {lam_t:.4g} N)"
        )
    if name == "torque-limit":
        i = int(np.argmax(np.abs(swing.u_raw) / swing.limits))
        verb = "went beyond" if located else "is beyond"
        return (
            f"torque {XC_LABELS[i]} = {swing.u_raw[i]:.10g} N·m {verb} the effort limit "
            f"{swing.limits[i]:.6g} N·m (by more than {TORQUE_LIMIT_RTOL:g} of it)"
        )
    if name == "joint-range":
        x = z[1:5]
        over = np.maximum(np.asarray(swing.range_lower) - x, x - np.asarray(swing.range_upper))
        i = int(np.argmax(over))
        low = x[i] < swing.range_lower[i]
        end, bound = ("lower", swing.range_lower[i]) if low else ("upper", swing.range_upper[i])
        bound += 0.0  # no "-0"
        verb = "went beyond" if located else "is beyond"
        mirrored = ("; it turns about -y in the URDF, whose range is this one mirrored"
                    if swing.range_mirrored[i] else "")
        return (
            f"joint {swing.range_joints[i]} ({XC_LABELS[i]}) at {x[i]:.9f} rad {verb} the {end} "
            f"end of its URDF range, {bound:.6g} rad (angles about +y{mirrored}; by more than "
            f"{JOINT_RANGE_TOL:g} rad)"
        )
    raise AssertionError(f"internal: no description for event {name!r}")


def check_point(
    swing: PinnedSwingModel, t: float, z: np.ndarray, thr: Thresholds, torque_terminal: bool
) -> tuple[str, str] | None:
    """Test every event condition at one point; return ``(kind, message)`` or ``None``.

    Used at the start of each integration interval. Raises
    :class:`~rabbit_pin.sim.swing.NonFiniteStateError` like :meth:`PinnedSwingModel.evaluate`.
    """
    swing.evaluate(t, z)
    if swing.swing_foot[1] + thr.ground_tolerance < 0.0:
        return "scuff", (
            f"swing foot {swing.swing_foot[1]:.3e} m below the ground "
            f"(more than ground_tolerance = {thr.ground_tolerance:g} m)"
        )
    checks = (
        ("hip-height", swing.hip_height - thr.min_hip_height),
        ("torso-angle", thr.max_torso_angle - abs(float(z[0]))),
        ("torso-ground",
         swing.torso_lowest()[0] + thr.ground_tolerance if thr.torso_ground else 1.0),
        ("torque-limit", beyond_limit_margin(swing) if torque_terminal else 1.0),
        ("joint-range", range_margin(swing, z) if thr.joint_ranges else 1.0),
        ("lift-off", float(swing.lam[0])),
        ("slip", float(thr.mu0 * swing.lam[0] - abs(swing.lam[1]))),
    )
    for name, g in checks:
        if g < 0.0:
            return EVENT_KIND[name], describe(name, swing, z, thr, located=False)
    return None
