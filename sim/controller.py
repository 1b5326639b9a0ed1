"""The interface between the simulator (the plant) and any controller.

The simulator only hands a controller what a real robot's controller would see: the
measured state. It never knows which controller it runs. A controller is any object with
these attributes (structural typing; no inheritance needed, so ``rabbit_pin`` controllers
need not import ``sim``):

``sample_time``
    Period of the sampled update [s].
``start_step(step, t, q, v, stance)``
    Called at the start of every step: at ``t = 0`` (step 0) and right after every
    impact and relabeling, with the post-impact state.
``update(k, t, q, v, stance) -> command``
    Called at the controller's sample times ``t = t_step + k·sample_time``,
    ``k = 0, 1, …`` counted from the start of the step. Its return value is held
    (zero-order hold) until the next sample.
``torque(t, q, v, stance, command) -> u``
    Continuous torque law, evaluated wherever the integrator needs it. ``u`` has shape
    (4,), in Xc order ``(hip_st, hip_sw, knee_st, knee_sw)``, about +y [N·m]
    (see :mod:`rabbit_pin.conventions`).

Optionally, ``torque_z(t, z, stance, command) -> u``: the same law given the state as the
controller's ``Z`` (eq. 41, in the stance leg's labels), which is what the simulator
integrates during a swing phase. A controller that has it saves the conversion to
``(q, v)`` and back at every evaluation; it must return exactly what ``torque`` returns
for the same state.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Controller(Protocol):
    """What the simulator calls; see the module docstring."""

    sample_time: float

    def start_step(
        self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int
    ) -> None:
        """Hook at the start of each step, with the post-impact state."""

    def update(
        self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int
    ) -> np.ndarray:
        """Sampled update at sample ``k`` of the current step; the result is held."""

    def torque(
        self, t: float, q: np.ndarray, v: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """Torques ``u`` (4,) in Xc order [N·m] for the held ``command``."""
