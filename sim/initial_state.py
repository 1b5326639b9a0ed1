"""Initial states for :func:`rabbit_pin.sim.simulate`: a state ``Z`` pinned to the ground."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike

from rabbit_pin.conventions import state_from_z
from rabbit_pin.exceptions import SimulationInputError, StateError
from rabbit_pin.model import Biped


def pinned_initial_state(
    biped: Biped, z: ArrayLike, stance: int, foot_x: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio ``(q0, v0)`` of ``Z`` with the stance foot on the ground at ``foot_x``.

    ``q0 = K(Z1)`` and ``v0 = K'(Z1) Z2`` (:func:`rabbit_pin.conventions.state_from_z`), so
    the stance foot is at ``(foot_x, 0)`` and still: exactly what :func:`rabbit_pin.sim.simulate`
    requires.

    Parameters
    ----------
    biped
        The model.
    z
        ``(q1, Xc, q̇1, Ẋc)`` (10,) [rad, rad/s] in the labels of ``stance``.
    stance
        True index of the stance leg (0 or 1).
    foot_x
        Ground point of the stance foot [m].

    Raises
    ------
    SimulationInputError
        ``z`` has the wrong shape or is not finite, ``foot_x`` is not a finite number, or
        ``stance`` is not 0 or 1.
    """
    arr = np.asarray(z, dtype=float)
    if arr.shape != (10,) or not np.isfinite(arr).all():
        raise SimulationInputError(f"Z must be a finite array of shape (10,), got {arr!r}")
    if not (isinstance(foot_x, numbers.Real) and not isinstance(foot_x, bool)
            and math.isfinite(foot_x)):
        raise SimulationInputError(f"foot_x must be a finite number of metres, got {foot_x!r}")
    try:
        return state_from_z(biped, biped.create_data(), arr, stance, float(foot_x))
    except StateError as exc:
        raise SimulationInputError(str(exc)) from None
