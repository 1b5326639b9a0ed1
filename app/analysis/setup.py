"""What every job of a sweep needs: the robot, the gait and the simulator options.

:class:`Setup` is small, frozen and picklable: it names the robot by a
:class:`~rabbit_pin.robots.RobotChoice` (a built-in robot's name or a URDF's path, the
joints locked, the feet, the package folders) and each worker loads the robot once
(:func:`load_cached`, keyed on that hashable choice), so that no Pinocchio model travels
between processes and every worker computes with the same model, read from the same file.

The gait's period (:attr:`Setup.period`) is the walk's: one step when the legs are the same
in the sagittal plane, two when they differ (:func:`rabbit_pin.symmetry.leg_symmetry`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

from rabbit_pin.exceptions import ParameterTypeError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped
from rabbit_pin.robots import RobotChoice
from rabbit_pin.sim import SimulationOptions
from rabbit_pin.symmetry import leg_symmetry


@functools.lru_cache(maxsize=8)
def load_cached(choice: RobotChoice) -> Biped:
    """``choice.load()``, once per process."""
    return choice.load()


def gait_period(*bipeds: Biped) -> int:
    """Steps after which the closed-loop gait repeats, for a controller and a plant.

    The period of each robot is :func:`rabbit_pin.symmetry.leg_symmetry`'s (the walk's);
    the loop repeats after the longest (1 or 2 steps).
    """
    return max(leg_symmetry(b).period for b in bipeds)


@dataclass(frozen=True)
class Setup:
    """The robot, gait and simulator options of a sweep.

    Attributes
    ----------
    robot
        Which robot (default: the built-in RABBIT).
    gait
        Gait parameters; ``None`` (the default) for the gait derived from the robot
        (:func:`rabbit_pin.scaling.derive_gait`, as ``rabbit-pin walk`` without gait
        options: the paper's gait for RABBIT), filled in at construction.
    options
        Simulator options; ``None`` for :func:`rabbit_pin.app.simulation_options` of the gait.

    Raises
    ------
    ParameterTypeError
        ``robot`` is not a :class:`~rabbit_pin.robots.RobotChoice`.
    RabbitPinError
        With ``gait=None``: what loading the robot raises.
    """

    robot: RobotChoice = field(default_factory=RobotChoice)
    gait: GaitParameters = None  # type: ignore[assignment]  # filled in by __post_init__
    options: SimulationOptions | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.robot, RobotChoice):
            raise ParameterTypeError(
                "robot", self.robot, "must be a RobotChoice, e.g. RobotChoice(robot='bolt')"
            )
        if self.gait is None:
            from rabbit_pin.scaling import derive_gait

            object.__setattr__(self, "gait", derive_gait(self.biped()).gait)

    def biped(self) -> Biped:
        """The robot (loaded once per process)."""
        return load_cached(self.robot)

    @property
    def period(self) -> int:
        """Steps after which the gait repeats (:func:`gait_period` of the robot)."""
        return gait_period(self.biped())

    def simulation_options(self) -> SimulationOptions:
        """The simulator options: the setup's, else those of its gait."""
        from ..walk import simulation_options

        if self.options is not None:
            return self.options
        return simulation_options(self.gait)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description, for a table's sidecar."""
        biped = self.biped()
        return {
            "robot": biped.name,
            "choice": self.robot.describe(),
            "urdf": str(biped.urdf),
            "urdf_sha256": biped.urdf_sha256,
            "locked": dict(biped.locked),
            "period": self.period,
            "gait": {k: v for k, v in vars(self.gait).items()},
            "options": None if self.options is None else self.options.to_dict(),
        }
