"""What every job of a sweep needs: the robot, the gait and the simulator options.

:class:`Setup` is small, frozen and picklable: it names the URDF by path (``None`` for the
built-in RABBIT) and each worker loads the robot once (:func:`load_cached`), so that no
Pinocchio model travels between processes and every worker computes with the same model,
read from the same file.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped, load_biped
from rabbit_pin.sim import SimulationOptions


@functools.lru_cache(maxsize=8)
def load_cached(urdf: str | None) -> Biped:
    """:func:`rabbit_pin.load_biped` of ``urdf``, once per process."""
    return load_biped(urdf)


@dataclass(frozen=True)
class Setup:
    """The robot, gait and simulator options of a sweep.

    Attributes
    ----------
    urdf
        Path of the URDF, or ``None`` for the built-in RABBIT.
    gait
        Gait parameters.
    options
        Simulator options; ``None`` for :func:`rabbit_pin.app.simulation_options` of the gait.
    """

    urdf: str | None = None
    gait: GaitParameters = field(default_factory=GaitParameters)
    options: SimulationOptions | None = None

    @classmethod
    def of(cls, biped: Biped, gait: GaitParameters | None = None,
           options: SimulationOptions | None = None) -> Setup:
        """The setup of a loaded robot (named by its URDF's path)."""
        return cls(str(Path(biped.urdf)), gait if gait is not None else GaitParameters(), options)

    def biped(self) -> Biped:
        """The robot (loaded once per process)."""
        return load_cached(self.urdf)

    def simulation_options(self, gait: GaitParameters | None = None) -> SimulationOptions:
        """The simulator options (of ``gait``, by default the setup's)."""
        from ..walk import simulation_options

        if self.options is not None:
            return self.options
        return simulation_options(gait if gait is not None else self.gait)

    def describe(self) -> dict[str, Any]:
        """JSON-ready description, for a table's sidecar."""
        biped = self.biped()
        return {
            "robot": biped.name,
            "urdf": str(biped.urdf),
            "urdf_sha256": biped.urdf_sha256,
            "gait": {k: v for k, v in vars(self.gait).items()},
            "options": None if self.options is None else self.options.to_dict(),
        }
