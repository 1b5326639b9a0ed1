r"""Simple controllers of the :class:`rabbit_pin.sim.controller.Controller` protocol, for tests.

* :class:`ZeroTorque` — the passive robot, ``u = 0``.
* :class:`PDPosture` — a joint-space PD law on the actuated coordinates (Xc order),

  .. math:: u = K_p\,(X_c^{ref}(s) - X_c) + K_d\,(\dot X_c^{ref}(s) - \dot X_c),

  with ``s`` the time since the start of the current step. A constant reference has
  ``Ẋc_ref = 0``, so the law is ``u = Kp (Xc_ref − Xc) − Kd Ẋc``. A scripted reference is any
  callable ``s ↦ (Xc_ref, Ẋc_ref)``, for example :class:`CubicPosture`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from rabbit_pin.conventions import NZ1, z_from_state
from rabbit_pin.exceptions import ParameterError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_number

#: A posture script: time since the step start [s] ↦ ``(Xc_ref [rad], Ẋc_ref [rad/s])``.
PostureScript = Callable[[float], tuple[np.ndarray, np.ndarray]]
Reference = ArrayLike | PostureScript


def _vector4(name: str, value: ArrayLike, nonnegative: bool = False) -> np.ndarray:
    """One number for the four joints, or four in Xc order, as a read-only (4,) array."""
    try:
        if np.iscomplexobj(value):
            raise TypeError("complex")
        arr = np.broadcast_to(np.asarray(value, dtype=float), (4,)).copy()
    except (TypeError, ValueError):
        raise ParameterError(name, value, "must be one real number or four, in Xc order "
                             "(hip_st, hip_sw, knee_st, knee_sw)") from None
    if not np.isfinite(arr).all():
        raise ParameterError(name, value, "must be finite")
    if nonnegative and (arr < 0).any():
        raise ParameterError(name, value, "must be non-negative")
    arr.setflags(write=False)
    return arr


def _check_sample_time(sample_time: float) -> float:
    """A positive finite number of seconds (``ParameterTypeError`` for a string or ``None``)."""
    return require_number(sample_time, "sample_time", "[s]", positive=True)


class ZeroTorque:
    """The passive robot: ``u = 0`` at all times.

    Parameters
    ----------
    sample_time
        Period of the (empty) sampled update [s].
    """

    def __init__(self, sample_time: float = 0.05) -> None:
        self.sample_time = _check_sample_time(sample_time)

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Nothing to do."""

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """Return an empty command."""
        return np.zeros(0)

    def torque(
        self, t: float, q: np.ndarray, v: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """Return ``u = 0`` (4,) [N·m]."""
        return np.zeros(4)


@dataclass(frozen=True)
class CubicPosture:
    """Cubic from ``start`` to ``end`` over ``duration`` with zero end rates, then held.

    Attributes
    ----------
    start, end
        ``Xc`` at ``s = 0`` and at ``s = duration`` [rad], Xc order.
    duration
        [s].
    """

    start: np.ndarray
    end: np.ndarray
    duration: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", _vector4("start", self.start))
        object.__setattr__(self, "end", _vector4("end", self.end))
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ParameterError("duration", self.duration, "must be positive and finite [s]")

    def __call__(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Xc_ref(s), Ẋc_ref(s))`` [rad, rad/s]."""
        r = min(max(s / self.duration, 0.0), 1.0)
        shape = r * r * (3.0 - 2.0 * r)
        rate = 6.0 * r * (1.0 - r) / self.duration
        delta = self.end - self.start
        return self.start + shape * delta, rate * delta


class PDPosture:
    """Joint-space PD law holding (or tracking) a posture of the actuated joints.

    Parameters
    ----------
    biped
        The model (for the stance-relative labeling of ``Xc``).
    reference
        Either a constant ``Xc_ref`` (4,) [rad] in Xc order ``(hip_st, hip_sw, knee_st,
        knee_sw)``, or a callable ``s ↦ (Xc_ref, Ẋc_ref)`` of the time since the start of
        the current step (restarts at every step).
    kp
        Stiffness, scalar or (4,) [N·m/rad].
    kd
        Damping, scalar or (4,) [N·m·s/rad].
    sample_time
        Period of :meth:`update` [s].
    hold
        ``False`` (default): the reference is evaluated at the current time in
        :meth:`torque`. ``True``: it is sampled in :meth:`update` and held until the next
        sample, like a discrete-time controller (the torque then jumps at samples).
    """

    def __init__(
        self,
        biped: Biped,
        reference: Reference,
        kp: ArrayLike = 300.0,
        kd: ArrayLike = 30.0,
        sample_time: float = 0.05,
        hold: bool = False,
    ) -> None:
        self.biped = biped
        if callable(reference):
            self._script: PostureScript = reference
        else:
            ref = _vector4("reference", reference)
            rate = np.zeros(4)
            self._script = lambda s: (ref, rate)
        self.kp = _vector4("kp", kp, nonnegative=True)
        self.kd = _vector4("kd", kd, nonnegative=True)
        self.sample_time = _check_sample_time(sample_time)
        self.hold = bool(hold)
        self._t_step = 0.0

    def reference(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """``(Xc_ref, Ẋc_ref)`` at time ``s`` since the step start [rad, rad/s]."""
        ref, rate = self._script(s)
        return np.asarray(ref, dtype=float), np.asarray(rate, dtype=float)

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Restart the reference clock at ``t``."""
        self._t_step = float(t)

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """Return ``(Xc_ref, Ẋc_ref)`` (8,) at the sample time."""
        ref, rate = self.reference(t - self._t_step)
        return np.concatenate([ref, rate])

    def torque(
        self, t: float, q: np.ndarray, v: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """``u = Kp (Xc_ref − Xc) + Kd (Ẋc_ref − Ẋc)`` (4,) in Xc order [N·m]."""
        if self.hold:
            ref, rate = command[:4], command[4:]
        else:
            ref, rate = self.reference(t - self._t_step)
        z = z_from_state(self.biped, q, v, stance)
        return self.kp * (ref - z[1:NZ1]) + self.kd * (rate - z[NZ1 + 1 :])
