"""The sampled record of a run: one row per output sample, stacked into arrays at the end.

:meth:`Recorder.sample` evaluates the swing workspace at ``(t, Z)`` (free when it still
holds that evaluation: an interval's end is taken with :meth:`Recorder.row` before the
output grid's points) and keeps what only that evaluation knows: the state, the applied
torque in Xc order, the contact force, the swing-foot height and the hip's position and
velocity. Everything that follows from these is computed once per run in
:meth:`Recorder.arrays`, over all rows at once: the torques in joint order (the
labeling's signed permutation of ``u``) and the paper's coordinates
(:func:`rabbit_pin.conventions.paper_coordinates`, whose angle part is a signed copy of
``Z`` and whose hip point is the one recorded here; ``tests/test_sim.py`` checks the two
agree bit for bit).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from rabbit_pin.conventions import NZ1, labeling
from rabbit_pin.model import Biped

from .swing import NonFiniteStateError, PinnedSwingModel

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NAN4 = np.full(4, np.nan)
_NAN2 = np.full(2, np.nan)


class Recorder:
    """Accumulates output samples (rows).

    Parameters
    ----------
    biped
        The model.
    swing
        The workspace whose evaluations are recorded.
    """

    def __init__(self, biped: Biped, swing: PinnedSwingModel) -> None:
        self.biped = biped
        self.swing = swing
        self._data = biped.create_data()
        self._hip = biped.legs[0].hip_joint
        self.time: list[float] = []
        self._stance: list[int] = []
        self._z: list[np.ndarray] = []
        self._q: list[np.ndarray] = []
        self._v: list[np.ndarray] = []
        self._u: list[np.ndarray] = []
        self._lam: list[np.ndarray] = []
        self._height: list[float] = []
        self._hip_xzv: list[tuple[float, float, float, float]] = []
        # joint-order torques of u (Xc order), per true stance leg: tau[joint_v_index] = M u
        nv = biped.model.nv
        self._to_joint = {
            s: labeling(biped, s).selection(nv)[swing.joint_v_index] for s in (0, 1)
        }

    def __len__(self) -> int:
        return len(self.time)

    def sample(self, t: float, z: np.ndarray) -> None:
        """Record the state ``z`` at ``t`` with the swing workspace's current phase and law."""
        self.append(self.row(t, z))

    def row(self, t: float, z: np.ndarray) -> tuple[Any, ...]:
        """What :meth:`sample` records at ``(t, z)``, not yet recorded (:meth:`append`).

        Taken while the workspace still holds the evaluation at ``(t, z)`` (the integrator's
        last stage at an interval end), it costs no evaluation of the dynamics.
        """
        sw = self.swing
        try:
            sw.evaluate(t, z)
            q, v, u, lam = sw.q, sw.v, sw.u.copy(), sw.lam
            height = sw.swing_height
        except NonFiniteStateError:
            q, v = sw.state(z)
            u, lam, height = _NAN4, _NAN2, math.nan
        model, data = self.biped.model, self._data
        pin.forwardKinematics(model, data, q, v)
        p = data.oMi[self._hip].translation
        w = pin.getVelocity(model, data, self._hip, _LWA).linear
        return (float(t), sw.stance, np.array(z, dtype=float), q, v, u, lam, height,
                (p[0], p[2], w[0], w[2]))

    def append(self, row: tuple[Any, ...]) -> None:
        """Record a row of :meth:`row`."""
        t, stance, z, q, v, u, lam, height, hip = row
        self.time.append(t)
        self._stance.append(stance)
        self._z.append(z)
        self._q.append(q)
        self._v.append(v)
        self._u.append(u)
        self._lam.append(lam)
        self._height.append(height)
        self._hip_xzv.append(hip)

    def arrays(self) -> dict[str, np.ndarray]:
        """The sampled arrays of :class:`~rabbit_pin.sim.WalkResult`."""
        n = len(self.time)
        z = np.array(self._z, dtype=float).reshape(n, 2 * NZ1)
        stance = np.array(self._stance, dtype=np.int64)
        u = np.array(self._u, dtype=float).reshape(n, 4)
        torque = np.empty((n, 4))
        for s, M in self._to_joint.items():
            rows = stance == s
            torque[rows] = u[rows] @ M.T
        hip = np.array(self._hip_xzv, dtype=float).reshape(n, 4)
        z1, z2 = z[:, :NZ1], z[:, NZ1:]
        # paper_coordinates: (q31, q41, q32, q42, q1, x, y) = (π − hip_st, knee_st, π − hip_sw,
        # knee_sw, q1, hip x, hip z), and their rates
        paper_q = np.column_stack(
            [np.pi - z1[:, 1], z1[:, 3], np.pi - z1[:, 2], z1[:, 4], z1[:, 0], hip[:, 0], hip[:, 1]]
        )
        paper_v = np.column_stack(
            [-z2[:, 1], z2[:, 3], -z2[:, 2], z2[:, 4], z2[:, 0], hip[:, 2], hip[:, 3]]
        )
        return {
            "time": np.array(self.time, dtype=float),
            "q": np.array(self._q, dtype=float).reshape(n, -1),
            "v": np.array(self._v, dtype=float).reshape(n, -1),
            "paper_q": paper_q,
            "paper_v": paper_v,
            "z": z,
            "stance_leg": stance,
            "torque": torque,
            "contact_force": np.array(self._lam, dtype=float).reshape(n, 2),
            "swing_height": np.array(self._height, dtype=float),
        }

    def step_statistics(self, i0: int, start: float, duration: float) -> dict[str, float]:
        """Torque, force and clearance statistics over the rows ``i0:`` of one step."""
        u = np.array(self._u[i0:], dtype=float).reshape(-1, 4)
        lam = np.array(self._lam[i0:], dtype=float).reshape(-1, 2)
        t = np.array(self.time[i0:], dtype=float)
        h = np.array(self._height[i0:], dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(lam[:, 0] > 0, np.abs(lam[:, 1]) / lam[:, 0], np.inf)
        ratio[np.isnan(lam[:, 0])] = np.nan
        lo, hi = start + 0.25 * duration, start + 0.75 * duration
        mid = (t >= lo) & (t <= hi)
        # the window's ends too, between the samples: where the foot still rises (or
        # already sinks) the smallest height is at an end, and the samples alone would
        # give one that moves with the output grid
        ends = [self._height_at(i0, t, h, end) for end in (lo, hi)] if mid.any() else []
        return {
            "max_abs_torque": _nan_reduce(np.max, np.abs(u)),
            "min_normal_force": _nan_reduce(np.min, lam[:, 0]),
            "max_friction_ratio": _nan_reduce(np.max, ratio),
            "min_swing_clearance": _nan_reduce(np.min, np.append(h[mid], ends)),
        }

    def _height_at(self, i0: int, t: np.ndarray, h: np.ndarray, at: float) -> float:
        """The swing-foot height at ``at`` [s], inside the rows ``i0:`` (times ``t``).

        The cubic Hermite interpolant of the height and its rate at the two samples around
        ``at``: within ``Δt⁴/384 · max|h⁗|`` of the height (about 1e-9 m for the paper's
        5 ms output step), as against ``Δt · |ḣ|`` for the nearest sample. NaN where
        there is no sample on one side, or a sample is not finite.
        """
        k = int(np.searchsorted(t, at, side="left"))  # first sample at or after ``at``
        if k == t.size:
            return math.nan
        if t[k] == at:
            return float(h[k])
        if k == 0:
            return math.nan
        j = k - 1
        (h0, r0), (h1, r1) = (self._height_rate(i0 + i) for i in (j, k))
        dt = float(t[k] - t[j])
        s = (at - float(t[j])) / dt
        return ((2 * s**3 - 3 * s**2 + 1) * h0 + (s**3 - 2 * s**2 + s) * dt * r0
                + (-2 * s**3 + 3 * s**2) * h1 + (s**3 - s**2) * dt * r1)

    def _height_rate(self, row: int) -> tuple[float, float]:
        """Swing-foot height [m] and its rate [m/s] at a recorded row."""
        model, data = self.biped.model, self._data
        foot = labeling(self.biped, self._stance[row]).swing_foot
        pin.forwardKinematics(model, data, self._q[row], self._v[row])
        height = float(pin.updateFramePlacement(model, data, foot).translation[2])
        rate = float(pin.getFrameVelocity(model, data, foot, _LWA).linear[2])
        return height, rate


def _nan_reduce(fun: Any, values: np.ndarray) -> float:
    """``fun`` over the non-NaN entries of ``values``; NaN when there are none."""
    kept = values[~np.isnan(values)]
    return float(fun(kept)) if kept.size else math.nan
