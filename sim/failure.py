"""The record of why a simulated walk stopped early, and the one numerical breakdown."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from rabbit_pin.exceptions import SimulationInputError

#: Every failure kind, exactly as stored in :attr:`Failure.kind`.
FAILURE_KINDS = (
    "fall",
    "stance-lift-off",
    "slip",
    "scuff",
    "infeasible-impact",
    "torque-limit",
    "joint-range",
    "non-finite",
    "lift-off-at-push",
    "slip-at-push",
)


@dataclass(frozen=True)
class Failure:
    """Why and when a walk stopped; the simulator returns it instead of raising.

    Attributes
    ----------
    kind
        One of :data:`FAILURE_KINDS`:

        * ``"fall"`` — hip below ``min_hip_height_ratio × leg length``,
          ``|q1| > max_torso_angle``, or a frame rigidly attached to the torso (a locked
          chain's) more than ``ground_tolerance`` below the ground;
        * ``"stance-lift-off"`` — normal force ``λn < 0`` on the stance foot;
        * ``"slip"`` — ``|λt| > μ0 λn`` on the stance foot;
        * ``"scuff"`` — the swing foot crossed the ground less than ``min_step_length``
          ahead of the stance foot;
        * ``"infeasible-impact"`` — at touchdown, the old stance foot does not lift off
          (eq. 35) or the impulse leaves the friction cone (eq. 36);
        * ``"torque-limit"`` — a torque beyond the URDF effort limit (policy ``"fail"``);
        * ``"joint-range"`` — a joint beyond its URDF range (range policy ``"fail"``);
        * ``"non-finite"`` — the state or the accelerations stopped being finite;
        * ``"lift-off-at-push"`` — a push (``SimulationOptions.pushes``) would need the
          ground to pull the stance foot down, ``Λn < 0`` (:mod:`rabbit_pin.sim.pushes`);
        * ``"slip-at-push"`` — a push's contact impulse leaves the friction cone,
          ``|Λt| > μ0 Λn``.
    time
        Simulation time of the failure [s].
    step
        Index of the step during which it happened (0 is the first).
    message
        One line with the numbers that triggered it.
    """

    kind: str
    time: float
    step: int
    message: str

    def __post_init__(self) -> None:
        if self.kind not in FAILURE_KINDS:
            raise SimulationInputError(
                f"unknown failure kind {self.kind!r}; expected one of {FAILURE_KINDS}"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain ``dict`` of the fields (JSON-serialisable)."""
        return {"kind": self.kind, "time": self.time, "step": self.step, "message": self.message}
