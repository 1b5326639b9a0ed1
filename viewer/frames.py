r"""Resampling a walk record into animation frames (pure NumPy, no Meshcat).

Rule
----
With a display rate ``fps`` [frames/s] and a playback factor ``rate`` (``2`` plays twice as
fast as real time), frame ``k`` is shown ``k / fps`` seconds after the start and displays the
walk at time

.. math::

    t_k = t_0 + k \, \frac{\mathrm{rate}}{\mathrm{fps}}, \qquad
    k = 0, 1, \dots, K - 1, \qquad
    K = \left\lfloor \frac{(t_\mathrm{end} - t_0)\,\mathrm{fps}}{\mathrm{rate}}
        \right\rfloor + 1,

so the first frame is the first sample, and no frame lies after the last sample (the
floor is taken with a relative tolerance of 1e-9 so that a duration that is an exact
multiple of the frame period keeps its last frame).

Between samples ``q`` is interpolated linearly (every coordinate of the planar model is a
translation or an angle about ``y``). When ``t_k`` falls exactly on a repeated time (an
impact), the frame takes the *last* sample with that time: the post-impact state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.validation import require_number

from .trajectory import CheckedTrajectory

#: Default display rate of the animation [frames/s].
DEFAULT_FPS = 30.0
#: Most frames of one animation: 11 minutes at 30 frames/s, enough for the longest walk
#: that ``rabbit_pin.app.walk`` runs (600 s) at real time. An exported page costs about
#: 1 kB of HTML, 10 kB of memory and 0.4 ms per frame (measured), so 20 000 frames are
#: 20 MB of HTML and 200 MB of memory at most.
MAX_FRAMES = 20_000

_FLOOR_RTOL = 1e-9


@dataclass(frozen=True)
class AnimationFrames:
    """Walk states resampled at the display rate.

    Attributes
    ----------
    times
        ``(K,)`` walk time shown by each frame [s].
    q
        ``(K, nq)`` configuration shown by each frame [m, rad].
    stance_leg
        ``(K,)`` stance leg of the sample each frame starts from.
    fps
        Display rate [frames/s]: frame ``k`` is shown at ``k / fps`` seconds.
    rate
        Playback factor (walk seconds per displayed second).
    """

    times: np.ndarray
    q: np.ndarray
    stance_leg: np.ndarray
    fps: float
    rate: float

    def __len__(self) -> int:
        return int(self.times.size)

    @property
    def period(self) -> float:
        """Display time between two frames [s]."""
        return 1.0 / self.fps


def check_rate(rate: float, fps: float) -> None:
    """Raise :class:`~rabbit_pin.exceptions.ParameterError` unless both are positive, finite.

    Parameters
    ----------
    rate
        Playback factor.
    fps
        Display rate [frames/s].
    """
    require_number(rate, "rate", "(the playback factor)", positive=True)
    require_number(fps, "fps", "[frames/s]", positive=True)


def _round_up(value: float, digits: int = 4) -> float:
    """``value`` > 0 rounded up to ``digits`` significant digits (a bound printed as kept)."""
    exponent = math.floor(math.log10(value)) - (digits - 1)
    return math.ceil(value / 10.0**exponent) * 10.0**exponent


def frame_count(duration: float, rate: float = 1.0, fps: float = DEFAULT_FPS) -> int:
    """Number of frames ``K = floor(duration · fps / rate) + 1`` (see the module rule).

    Parameters
    ----------
    duration
        Walk duration ``t_end − t_0`` [s], finite and ``≥ 0``.
    rate
        Playback factor.
    fps
        Display rate [frames/s].

    Returns
    -------
    int
        The number of frames.

    Raises
    ------
    ParameterError
        ``rate`` or ``fps`` is not positive and finite, ``duration`` is not finite or is
        negative, or there would be more than :data:`MAX_FRAMES` frames.
    """
    check_rate(rate, fps)
    duration = require_number(duration, "duration", "[s]")
    if duration < 0.0:
        raise ParameterError(
            "duration", duration, "must be ≥ 0 [s]: it is the walk's last time minus its first"
        )
    x = duration * fps / rate
    if not x < MAX_FRAMES:  # checked before any frame is computed
        count = f"{math.floor(x) + 1}" if x < 1e15 else f"{x:.3g}"
        raise ParameterError(
            "rate",
            rate,
            f"the animation of {duration:.4g} s of walk at {fps:g} frames/s would have "
            f"{count} frames, more than the {MAX_FRAMES} allowed; use a rate of at least "
            f"{_round_up(duration * fps / (MAX_FRAMES - 1)):.4g}",
        )
    return int(np.floor(x * (1.0 + _FLOOR_RTOL) + _FLOOR_RTOL)) + 1


def sample_configurations(time: np.ndarray, q: np.ndarray, at: np.ndarray) -> np.ndarray:
    """Interpolate configurations linearly, taking post-impact samples at repeated times.

    Parameters
    ----------
    time
        ``(T,)`` non-decreasing sample times [s].
    q
        ``(T, nq)`` configurations.
    at
        ``(K,)`` query times [s], within ``[time[0], time[-1]]`` (clipped otherwise).

    Returns
    -------
    numpy.ndarray
        ``(K, nq)`` configurations. For ``time[j] ≤ t < time[j+1]`` with ``j`` the last
        sample whose time is ``≤ t``:
        ``q = q[j] + (t − time[j]) / (time[j+1] − time[j]) · (q[j+1] − q[j])``.
    """
    at = np.clip(np.asarray(at, dtype=float), time[0], time[-1])
    j = np.searchsorted(time, at, side="right") - 1
    j = np.clip(j, 0, time.size - 1)
    nxt = np.minimum(j + 1, time.size - 1)
    dt = time[nxt] - time[j]
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.where(dt > 0.0, (at - time[j]) / np.where(dt > 0.0, dt, 1.0), 0.0)
    return q[j] + s[:, None] * (q[nxt] - q[j])


def compute_frames(
    trajectory: CheckedTrajectory, rate: float = 1.0, fps: float = DEFAULT_FPS
) -> AnimationFrames:
    """Resample a checked walk record at the display rate (see the module rule).

    Parameters
    ----------
    trajectory
        The checked walk record (:func:`rabbit_pin.viewer.trajectory.check_trajectory`).
    rate
        Playback factor: 1 is real time, 2 twice as fast.
    fps
        Display rate [frames/s].

    Returns
    -------
    AnimationFrames
        One frame per displayed sample.

    Raises
    ------
    ParameterError
        ``rate`` or ``fps`` is not positive and finite.
    """
    n = frame_count(trajectory.duration, rate, fps)
    t0 = float(trajectory.time[0])
    times = t0 + np.arange(n) * (rate / fps)
    times = np.minimum(times, trajectory.time[-1])
    q = sample_configurations(trajectory.time, trajectory.q, times)
    j = np.clip(np.searchsorted(trajectory.time, times, side="right") - 1, 0, None)
    return AnimationFrames(
        times=times, q=q, stance_leg=trajectory.stance_leg[j], fps=float(fps), rate=float(rate)
    )
