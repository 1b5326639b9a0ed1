r"""Event functions of a swing phase, and the same conditions checked at a single point.

Each event is a scalar function ``g(t, Z)`` that is positive while the motion is valid;
``solve_ivp`` locates its zero crossing in the given direction by root finding on the
dense output (Brent's method, ``|Δt| ≤ 4 ε t``, far below the 1e-9 s the simulator
promises; the integration error of the dense output dominates, see ``docs/simulator.md``):

============== ========================================= =====================================
name           ``g``                                     on a crossing
============== ========================================= =====================================
swing-ground   ``z_sw`` (armed) or                       touchdown or scuff (armed),
               ``z_sw + ground_tolerance`` (not armed)   scuff (not armed); downward
hip-height     ``z_hip − min_hip_height_ratio · ℓ``      ``"fall"``; downward
torso-angle    ``max_torso_angle − |q1|``                ``"fall"``; downward
torque-limit   ``min_i (limit_i − |u_i|)``               ``"torque-limit"`` (policy "fail"),
                                                         a saturation flag (policy "saturate")
lift-off       ``λn``                                    ``"stance-lift-off"``; downward
slip           ``μ0 λn − |λt|``                          ``"slip"``; downward
swing-clear    ``z_sw − ground_tolerance`` (not armed)   arms the touchdown; *upward*
============== ========================================= =====================================

**Touchdown at the true zero crossing.** A step starts with the swing foot at ``z = 0``
(the trailing foot at lift-off, or the initial state with both feet down), and a
downward crossing of ``z = 0`` there would be a spurious touchdown. So the touchdown is
*armed* per step: it is armed from the start when the swing foot is higher than
``ground_tolerance``, otherwise once the swing foot rises through ``+ground_tolerance``
(the swing-clear event, which stops the integration so that the armed event set takes
over). Armed, the swing-ground event is ``g = z_sw`` and fires at the true contact,
``z_sw = 0`` to the root finder's precision; it is a *touchdown* when the swing foot is
ahead of the stance foot by more than ``min_step_length``, otherwise a *scuff*. Not armed,
it is ``g = z_sw + ground_tolerance``: a foot that goes more than ``ground_tolerance``
below the ground without having lifted off is a *scuff*.

A root finder only sees crossings *inside* an integration interval. At the start of every
interval (a new step or a controller sample, where the held command and hence ``u`` and
``λ`` may jump) :func:`check_point` tests the same conditions directly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rabbit_pin.model import Biped

from .options import SimulationOptions
from .swing import PinnedSwingModel

#: Event names, in priority order when two fire at the same instant. ``"swing-clear"``
#: is only in the event set of a step whose touchdown is not armed yet.
EVENT_NAMES = (
    "swing-ground",
    "hip-height",
    "torso-angle",
    "torque-limit",
    "lift-off",
    "slip",
    "swing-clear",
)

#: Failure kind of each terminal event (the swing-ground event is classified separately).
EVENT_KIND = {
    "hip-height": "fall",
    "torso-angle": "fall",
    "lift-off": "stance-lift-off",
    "slip": "slip",
    "torque-limit": "torque-limit",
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
    """

    min_hip_height: float
    max_torso_angle: float
    mu0: float
    ground_tolerance: float
    min_step_length: float

    @classmethod
    def from_options(cls, biped: Biped, options: SimulationOptions) -> Thresholds:
        """Thresholds of ``options`` for ``biped``."""
        return cls(
            min_hip_height=options.min_hip_height_ratio * biped.leg_length,
            max_torso_angle=options.max_torso_angle,
            mu0=options.mu0,
            ground_tolerance=options.ground_tolerance,
            min_step_length=options.min_step_length,
        )


EventFunction = Callable[[float, np.ndarray], float]


def _event(fun: EventFunction, terminal: bool, direction: float = -1.0) -> EventFunction:
    fun.terminal = terminal  # type: ignore[attr-defined]
    fun.direction = direction  # type: ignore[attr-defined]
    return fun


def make_events(
    swing: PinnedSwingModel, thr: Thresholds, torque_terminal: bool, armed: bool
) -> list[EventFunction]:
    """Event functions for ``solve_ivp``, in the order of :data:`EVENT_NAMES`.

    Parameters
    ----------
    swing
        The workspace whose cached evaluation the functions read.
    thr
        Thresholds.
    torque_terminal
        Whether the torque-limit event stops the integration (policy ``"fail"``).
    armed
        Whether the touchdown is armed (the swing foot has been above
        ``ground_tolerance`` in this step): the swing-ground event then fires at
        ``z_sw = 0``. Otherwise it fires at ``z_sw = −ground_tolerance``, and the
        swing-clear event (last in the list) fires when the foot rises through
        ``+ground_tolerance``.
    """
    ev = swing.evaluate
    level = 0.0 if armed else thr.ground_tolerance

    def swing_ground(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return float(swing.swing_foot[1]) + level

    def swing_clear(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return float(swing.swing_foot[1]) - thr.ground_tolerance

    def hip_height(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return swing.hip_height - thr.min_hip_height

    def torso_angle(t: float, z: np.ndarray) -> float:
        return thr.max_torso_angle - abs(float(z[0]))

    def lift_off(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return float(swing.lam[0])

    def slip(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return float(thr.mu0 * swing.lam[0] - abs(swing.lam[1]))

    def torque_limit(t: float, z: np.ndarray) -> float:
        ev(t, z)
        return swing.torque_margin()

    events = [
        _event(swing_ground, True),
        _event(hip_height, True),
        _event(torso_angle, True),
        _event(torque_limit, torque_terminal),
        _event(lift_off, True),
        _event(slip, True),
    ]
    if not armed:
        events.append(_event(swing_clear, True, direction=1.0))
    return events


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
        i = int(np.argmax(np.abs(swing.u_raw) - swing.limits))
        joint = ("hip_st", "hip_sw", "knee_st", "knee_sw")[i]
        verb = "reached" if located else "beyond"
        return (
            f"torque {joint} = {swing.u_raw[i]:.6g} N·m {verb} the effort limit "
            f"{swing.limits[i]:.6g} N·m"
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
        ("torque-limit", swing.torque_margin() if torque_terminal else 1.0),
        ("lift-off", float(swing.lam[0])),
        ("slip", float(thr.mu0 * swing.lam[0] - abs(swing.lam[1]))),
    )
    for name, g in checks:
        if g < 0.0:
            return EVENT_KIND[name], describe(name, swing, z, thr, located=False)
    return None
