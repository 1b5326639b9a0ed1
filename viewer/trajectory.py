"""The walk record the viewer reads, as a duck-typed protocol, and its validation.

The viewer does not import the simulator. Any object with the four attributes of
:class:`WalkTrajectory` can be displayed: the simulator's result, an ``npz`` file loaded
into a small dataclass, or a scripted motion in a test.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from rabbit_pin.exceptions import ResultFileError


@runtime_checkable
class WalkTrajectory(Protocol):
    """What the viewer needs from a walk record.

    Attributes
    ----------
    time
        ``(T,)`` sample times [s], non-decreasing. A time appears twice at an impact: the
        first sample is the pre-impact state, the second the post-impact state.
    q
        ``(T, 7)`` Pinocchio configurations ``(x, z, pitch, hip₀, knee₀, hip₁, knee₁)`` of
        the true robot [m, rad]. Legs are never relabeled in ``q``: leg 0 stays leg 0.
    stance_leg
        ``(T,)`` index (0 or 1) of the true leg in stance.
    touchdowns
        ``(n, 4)`` rows ``(time [s], leg index, foot x [m], foot z [m])``, one per
        touchdown; ``(0, 4)`` when there is none.
    """

    @property
    def time(self) -> np.ndarray:
        """Sample times [s]."""
        ...

    @property
    def q(self) -> np.ndarray:
        """Configurations, one row per sample [m, rad]."""
        ...

    @property
    def stance_leg(self) -> np.ndarray:
        """Index of the stance leg at each sample."""
        ...

    @property
    def touchdowns(self) -> np.ndarray:
        """Touchdown rows ``(time [s], leg, foot x [m], foot z [m])``."""
        ...


@dataclass(frozen=True)
class CheckedTrajectory:
    """A :class:`WalkTrajectory` whose arrays have been checked and copied to float/int.

    Attributes
    ----------
    time
        ``(T,)`` sample times [s], non-decreasing, finite.
    q
        ``(T, nq)`` configurations [m, rad], finite.
    stance_leg
        ``(T,)`` stance-leg indices in {0, 1}.
    touchdowns
        ``(n, 4)`` touchdown rows (time [s], leg, x [m], z [m]).
    """

    time: np.ndarray
    q: np.ndarray
    stance_leg: np.ndarray
    touchdowns: np.ndarray

    @property
    def duration(self) -> float:
        """Last time minus first time [s]."""
        return float(self.time[-1] - self.time[0])


def check_trajectory(trajectory: WalkTrajectory, nq: int) -> CheckedTrajectory:
    """Check the shapes and values of a walk record and return clean copies.

    Parameters
    ----------
    trajectory
        Any object with the attributes of :class:`WalkTrajectory`.
    nq
        Expected configuration size (7 for a planar biped).

    Returns
    -------
    CheckedTrajectory
        Float (and int) copies of the arrays.

    Raises
    ------
    ResultFileError
        An attribute is missing, has the wrong shape, is not finite, or the times
        decrease.
    """
    arrays = {}
    for name in ("time", "q", "stance_leg", "touchdowns"):
        try:
            arrays[name] = np.asarray(getattr(trajectory, name))
        except AttributeError:
            raise ResultFileError(
                f"walk record has no attribute {name!r}; a walk record needs time, q, "
                "stance_leg and touchdowns"
            ) from None
    time = np.asarray(arrays["time"], dtype=float)
    if time.ndim != 1 or time.size == 0:
        raise ResultFileError(f"walk record: time has shape {time.shape}, expected (T,), T ≥ 1")
    n = time.size
    if not np.all(np.isfinite(time)):
        raise ResultFileError("walk record: time contains non-finite values")
    if np.any(np.diff(time) < 0.0):
        k = int(np.argmax(np.diff(time) < 0.0))
        raise ResultFileError(
            f"walk record: time decreases at sample {k + 1} ({time[k]} s -> {time[k + 1]} s)"
        )
    q = np.asarray(arrays["q"], dtype=float)
    if q.shape != (n, nq):
        raise ResultFileError(f"walk record: q has shape {q.shape}, expected ({n}, {nq})")
    finite = np.all(np.isfinite(q), axis=1)
    if not np.all(finite):
        first = int(np.argmin(finite))
        raise ResultFileError(
            f"walk record: q is not finite at {int(np.sum(~finite))} of its {n} samples, the "
            f"first at sample {first} (t = {time[first]:.9g} s); only a trailing run may be "
            "(a walk that failed as 'non-finite'), which finite_prefix() and rabbit-pin view cut"
        )
    stance = np.asarray(arrays["stance_leg"])
    if stance.shape != (n,):
        raise ResultFileError(f"walk record: stance_leg has shape {stance.shape}, expected ({n},)")
    if not np.all(np.isin(stance, (0, 1))):
        raise ResultFileError("walk record: stance_leg must contain only 0 and 1")
    touchdowns = np.asarray(arrays["touchdowns"], dtype=float)
    if touchdowns.size == 0:
        touchdowns = np.zeros((0, 4))
    if touchdowns.ndim != 2 or touchdowns.shape[1] != 4:
        raise ResultFileError(
            f"walk record: touchdowns has shape {touchdowns.shape}, expected (n, 4)"
        )
    if not np.all(np.isfinite(touchdowns)):
        raise ResultFileError("walk record: touchdowns contains non-finite values")
    if not np.all(np.isin(touchdowns[:, 1], (0.0, 1.0))):
        raise ResultFileError("walk record: touchdown leg indices must be 0 or 1")
    return CheckedTrajectory(
        time=time.copy(), q=q.copy(), stance_leg=stance.astype(int), touchdowns=touchdowns.copy()
    )


def finite_prefix(trajectory: WalkTrajectory, nq: int) -> tuple[CheckedTrajectory, int]:
    """The walk up to its last finite configuration, checked, and how many samples were cut.

    A walk that fails as ``"non-finite"`` ends with samples whose state is NaN or infinite
    (the point where the integrator stopped): there is nothing to draw there, and the
    motion before it is the interesting part. Only such a trailing run is cut; a
    non-finite configuration before a finite one is an error, as in
    :func:`check_trajectory`.

    Raises
    ------
    ResultFileError
        What :func:`check_trajectory` raises; or no configuration is finite.
    """
    try:
        time = np.asarray(trajectory.time, dtype=float)
        q = np.asarray(trajectory.q, dtype=float)
    except AttributeError:
        return check_trajectory(trajectory, nq), 0  # says which attribute is missing
    if q.ndim != 2 or q.shape[0] != time.shape[0] or q.shape[0] == 0:
        return check_trajectory(trajectory, nq), 0  # says what is wrong with the shapes
    finite = np.all(np.isfinite(q), axis=1)
    if not finite.any():
        raise ResultFileError(
            f"walk record: none of its {q.shape[0]} configurations q is finite; nothing to draw"
        )
    keep = int(np.flatnonzero(finite)[-1]) + 1
    if keep == q.shape[0]:
        return check_trajectory(trajectory, nq), 0
    touchdowns = np.asarray(trajectory.touchdowns, dtype=float)
    if touchdowns.ndim == 2 and touchdowns.shape[1] == 4:
        touchdowns = touchdowns[touchdowns[:, 0] <= time[keep - 1]]
    cut = _Slice(
        time=time[:keep],
        q=q[:keep],
        stance_leg=np.asarray(trajectory.stance_leg)[:keep],
        touchdowns=touchdowns,  # cut above when well formed; check_trajectory says if not
    )
    return check_trajectory(cut, nq), q.shape[0] - keep


@dataclass(frozen=True)
class _Slice:
    """The first samples of a walk record (a :class:`WalkTrajectory`)."""

    time: np.ndarray
    q: np.ndarray
    stance_leg: np.ndarray
    touchdowns: np.ndarray
