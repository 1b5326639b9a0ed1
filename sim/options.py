"""Numerical and physical settings of the hybrid simulator, in one frozen dataclass."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.torso_frames import GROUND_TOLERANCE
from rabbit_pin.validation import require_number, require_numbers

from .pushes import check_pushes

#: Accepted values of :attr:`SimulationOptions.torque_policy`.
TORQUE_POLICIES = ("fail", "saturate")
#: What a joint beyond its URDF range does: end the run, or nothing (no stops modelled).
RANGE_POLICIES = ("fail", "ignore")

#: Accepted values of :attr:`SimulationOptions.integrator` (see :mod:`rabbit_pin.sim.integrator`).
INTEGRATORS = ("dop853", "scipy-dop853")

#: Largest joint damping of a plant [N·m·s/rad]: far beyond any motor (RABBIT falls from
#: 2 N·m·s/rad). Far above it the swing dynamics is too stiff for an explicit integrator to
#: start in double precision (1e200 gave a time constant ``I / c`` near 1e-200 s).
MAX_JOINT_DAMPING = 1e4
#: Largest reflected rotor inertia of a joint [kg·m²], likewise far beyond any motor.
MAX_JOINT_ARMATURE = 1e4
#: Nominal step length of the paper's scenario, ``|v_r| · t_f`` = 0.132 m/s × 1.2 s [m].
NOMINAL_STEP_LENGTH = 0.158


@dataclass(frozen=True)
class SimulationOptions:
    """Settings of :func:`rabbit_pin.sim.simulate`, checked on construction.

    Attributes
    ----------
    tolerance
        Relative *and* absolute tolerance of the integrator (``rtol = atol``) on the
        minimal state ``Z`` [rad, rad/s]. The default 1e-10 keeps the energy of a passive
        swing to ≈1e-11 relative and touchdown times to ≈1e-10 s (see ``docs/simulator.md``).
    integrator
        ``"dop853"``: the simulator's own DOP853, restarted cheaply at every controller
        sample. ``"scipy-dop853"``: ``scipy.integrate.DOP853``, restarted from scratch at
        every sample, the independent reference of the accuracy tests.
    output_step
        Spacing of the output grid ``t = j · output_step`` [s]. Event times are added.
    mu0
        Ground friction coefficient ``μ0`` [-]: the stance foot slips when
        ``|λt| > μ0 λn``; the impact impulse must lie in the same cone (eq. 33).
    min_step_length
        A downward crossing of the ground by the swing foot is a *touchdown* only when the
        swing foot is ahead of the stance foot by more than this [m]; otherwise it is a
        *scuff*. Non-negative. Default: half the nominal step, 0.5 × 0.158 m.
    ground_tolerance
        Height band that arms the touchdown [m]. The touchdown of a step is located at
        the true crossing ``z_sw = 0``, but only once the swing foot has been higher than
        ``ground_tolerance`` in that step, so the trailing foot, which leaves the ground
        from ``z = 0``, never triggers it. A swing foot that goes below
        ``−ground_tolerance`` without having risen above ``+ground_tolerance`` is a scuff.
    min_hip_height_ratio
        Fall when the hip is lower than this fraction of the leg length [-].
    max_torso_angle
        Fall when ``|q1|`` exceeds this [rad]. Default 45°.
    torque_policy
        ``"fail"``: a torque beyond the URDF effort limit stops the run with a
        ``"torque-limit"`` failure; a torque *at* the limit (a controller that clips) is
        allowed. ``"saturate"``: torques are clipped to the limits and the step record is
        flagged (``torque_saturated``). Either way the time spent at a limit is recorded
        (``StepRecord.time_at_torque_limit``).
    range_policy
        ``"fail"``: a joint beyond its URDF range (by more than
        :data:`~rabbit_pin.sim.events.JOINT_RANGE_TOL`) stops the run with a
        ``"joint-range"`` failure, located where it leaves the range; a joint *at* an end
        of its range is allowed. ``"ignore"``: ranges are not checked (the simulator
        models no joint stops, so a motion beyond them is not the robot's; for scripted
        studies of the bare dynamics).
    pushes
        External impulses on the torso's centre of mass, ``(t, Px)`` or ``(t, Px, Pz)``
        [s, N·s], each applied at the simulated time ``0 < t < duration`` with the stance
        foot held (:mod:`rabbit_pin.sim.pushes`). Stored sorted by time as
        ``(t, Px, Pz)`` triples; at most :data:`~rabbit_pin.sim.pushes.MAX_PUSHES`.
    joint_damping
        Viscous friction ``b`` of each joint [N·m·s/rad], in joint order
        ``(hip₀, knee₀, hip₁, knee₁)`` (the legs in the URDF's joint order, as the recorded
        torques): the joint gets ``u − b·q̇`` with ``u`` the motor torque and ``q̇`` its
        rate. A property of the plant that the controller does not know; non-negative,
        at most :data:`MAX_JOINT_DAMPING`.
    joint_armature
        Rotor inertia reflected through the gear, ``gear² · J_rotor`` [kg·m²], of each
        joint in the same order: added to the diagonal of the plant's joint-space mass
        matrix (Pinocchio's ``model.armature``), so it enters the swing dynamics, the
        impact map and the push solve, and the kinetic energy. Non-negative, at most
        :data:`MAX_JOINT_ARMATURE`.

    All zero (the default), the plant is the URDF's and the run is the same bit for bit as
    without these fields.
    """

    tolerance: float = 1e-10  # [-] rtol = atol on Z
    output_step: float = 0.005  # [s]
    mu0: float = 0.6  # [-]
    min_step_length: float = 0.5 * NOMINAL_STEP_LENGTH  # [m]
    ground_tolerance: float = GROUND_TOLERANCE  # [m] (1e-9)
    min_hip_height_ratio: float = 0.6  # [leg lengths]
    max_torso_angle: float = math.radians(45.0)  # [rad]
    torque_policy: str = "fail"
    range_policy: str = "fail"
    integrator: str = "dop853"
    pushes: tuple[tuple[float, ...], ...] = ()  # [(s, N·s, N·s)]
    joint_damping: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # [N·m·s/rad]
    joint_armature: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0)  # [kg·m²]

    def __post_init__(self) -> None:
        positive = {
            "tolerance": "[-]",
            "output_step": "[s]",
            "mu0": "[-]",
            "ground_tolerance": "[m]",
            "min_hip_height_ratio": "[-]",
            "max_torso_angle": "[rad]",
        }
        for name, unit in positive.items():
            self._set(name, require_number(getattr(self, name), _field(name), unit, positive=True))
        self._set(
            "min_step_length",
            require_number(self.min_step_length, _field("min_step_length"), "[m]"),
        )
        if self.min_step_length < 0:
            raise ParameterError(
                _field("min_step_length"),
                self.min_step_length,
                "must be non-negative [m] (the swing foot must touch down ahead of the stance "
                "foot)",
            )
        if self.tolerance < 1e-14:
            raise ParameterError(
                _field("tolerance"),
                self.tolerance,
                "below 1e-14 the integrator cannot meet it in double precision; use 1e-14 or "
                "more",
            )
        if self.max_torso_angle >= math.pi / 2:
            raise ParameterError(
                _field("max_torso_angle"), self.max_torso_angle, "must be below π/2 rad"
            )
        self._set("pushes", check_pushes(self.pushes))
        for name, unit, top in (("joint_damping", "[N·m·s/rad]", MAX_JOINT_DAMPING),
                                ("joint_armature", "[kg·m²]", MAX_JOINT_ARMATURE)):
            checked = require_numbers(getattr(self, name), _field(name), 4, unit, nonnegative=True)
            if max(checked) > top:
                raise ParameterError(_field(name), checked, f"must be at most {top:g} {unit} "
                                     "for each joint, far beyond any motor")
            self._set(name, checked)
        for name, choices in (("torque_policy", TORQUE_POLICIES), ("range_policy", RANGE_POLICIES),
                              ("integrator", INTEGRATORS)):
            if not isinstance(getattr(self, name), str) or getattr(self, name) not in choices:
                raise ParameterError(_field(name), getattr(self, name), f"must be one of {choices}")

    def _set(self, name: str, value: Any) -> None:
        """Store a checked field in its canonical type (the dataclass is frozen)."""
        object.__setattr__(self, name, value)

    def to_dict(self) -> dict[str, Any]:
        """Plain ``dict`` of the fields (JSON-serialisable: the pushes as lists)."""
        values = asdict(self)
        values["pushes"] = [list(p) for p in self.pushes]
        for name in ("joint_damping", "joint_armature"):
            values[name] = list(values[name])
        return values

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SimulationOptions:
        """Inverse of :meth:`to_dict`."""
        return cls(**values)


def _field(name: str) -> str:
    """The name of a field in error messages: ``SimulationOptions.tolerance``."""
    return f"SimulationOptions.{name}"
