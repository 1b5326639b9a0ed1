r"""The constraint rows of the QP (54): one named layout, built for many points at once.

At every point ``p`` where the controller enforces its constraints (a state ``Z_p`` and
the input ``v_p`` held there), each row is linearised around ``(Z̄_p, v̄_p)``:

.. math::

    \ell_r \le a_{p,r} + G^Z_{p,r} Z_p + G^v_{p,r} v_p \le h_r .

The layout (:data:`ROW_NAMES`), one row each:

=============== ===================================================== =====================
row             physical condition                                    linearisation
=============== ===================================================== =====================
``friction+``   ``λt − αμ0 λn ≤ 0`` (eq. 48–49, faithful form)         exact in ``v``, first
``friction-``   ``−λt − αμ0 λn ≤ 0``                                   order in ``Z``
``normal``      ``λn ≥ λ_min``                                        (analytical
``u_hip_st`` …  ``|u_i| ≤ (1 − margin)·limit_i`` (four rows)          derivatives,
                                                                      :mod:`~rabbit_pin.pinned`)
``clearance``   swing-foot height ``≥ c·sin²(πt/t_f)``                first order in ``Z1``
``range_hip_st`` …  ``lower_i + δ ≤ Xc_i ≤ upper_i − δ`` (four rows)  exact (linear in ``Z``)
=============== ===================================================== =====================

Each row is divided by its natural scale (``m g`` for forces, the effort limit for a
torque, 1 cm for the clearance, 0.1 rad for a joint range) so that the QP's rows are of
order one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .conventions import NZ1, XcLimits
from .gait import GaitParameters
from .pinned import LAM_N, LAM_T, N_OUTPUTS, QDD1, TORQUES

#: The row layout at every point.
ROW_NAMES = (
    "friction+",
    "friction-",
    "normal",
    "u_hip_st",
    "u_hip_sw",
    "u_knee_st",
    "u_knee_sw",
    "clearance",
    "range_hip_st",
    "range_hip_sw",
    "range_knee_st",
    "range_knee_sw",
)
N_ROWS = len(ROW_NAMES)
#: What each row holds, in words (for messages).
ROW_DESCRIPTIONS = (
    "friction cone (λt ≤ αμ0·λn)",
    "friction cone (−λt ≤ αμ0·λn)",
    "minimum normal force (λn ≥ λ_min)",
    "stance hip torque limit",
    "swing hip torque limit",
    "stance knee torque limit",
    "swing knee torque limit",
    "swing-foot clearance",
    "stance hip range",
    "swing hip range",
    "stance knee range",
    "swing knee range",
)
#: The unit of each row's value times its scale (:attr:`RowSet.scale`).
ROW_UNITS = ("N", "N", "N", "N·m", "N·m", "N·m", "N·m", "m", "rad", "rad", "rad", "rad")
#: Rows that depend on the dynamics outputs ``y`` (the first seven).
OUTPUT_ROWS = slice(0, 7)
CLEARANCE = 7
RANGES = slice(8, 12)
#: Scale of a clearance row [m] and of a joint-range row [rad].
CLEARANCE_SCALE = 0.01
RANGE_SCALE = 0.1
NZ = 2 * NZ1  # entries of Z = (Z1, Z2)
_NZV = NZ + 4  # entries of (Z, v)
#: Columns of a point's record (:attr:`RowBlock.record`), one row of floats per point: the
#: linearisation point ``(Z̄, v̄)``, the model's ``q̈1`` there and its gradient in ``(Z, v)``,
#: then the rows' constants, gradients (row by row) and bounds. A point is then copied,
#: stored or gathered as one row.
REC_ZV = slice(0, _NZV)
REC_QDD1 = _NZV
REC_QDD1_ZV = slice(_NZV + 1, 2 * _NZV + 1)
REC_A = slice(REC_QDD1_ZV.stop, REC_QDD1_ZV.stop + N_ROWS)
REC_G = slice(REC_A.stop, REC_A.stop + N_ROWS * _NZV)
REC_LO = slice(REC_G.stop, REC_G.stop + N_ROWS)
REC_HI = slice(REC_LO.stop, REC_LO.stop + N_ROWS)
RECORD_WIDTH = REC_HI.stop


@dataclass(frozen=True, eq=False)
class PointData:
    """Linearisations at ``P`` points, stacked.

    Attributes
    ----------
    zv
        Linearisation state and input side by side, (P, 14): ``Z`` (10), then ``v`` (4).
    y, y_zv
        :class:`~rabbit_pin.pinned.PinnedLinearization` stacked: ``y`` (P, 7) and
        ``(∂y/∂Z, ∂y/∂v)`` side by side, (P, 7, 14).
    height, height_z1
        Swing-foot height at ``z`` [m], (P,), and its gradient in ``Z1``, (P, 5).
    clearance
        Required clearance at each point [m], (P,); ``-inf`` where none applies.
    """

    zv: np.ndarray
    y: np.ndarray
    y_zv: np.ndarray
    height: np.ndarray
    height_z1: np.ndarray
    clearance: np.ndarray

    @property
    def z(self) -> np.ndarray:
        """Linearisation states (P, 10) (a view)."""
        return self.zv[:, :NZ]

    @property
    def v(self) -> np.ndarray:
        """Linearisation inputs (P, 4) (a view)."""
        return self.zv[:, NZ:]

    @property
    def y_z(self) -> np.ndarray:
        """``∂y/∂Z`` (P, 7, 10) (a view)."""
        return self.y_zv[:, :, :NZ]

    @property
    def y_v(self) -> np.ndarray:
        """``∂y/∂v`` (P, 7, 4) (a view)."""
        return self.y_zv[:, :, NZ:]

    def take(self, sl: slice) -> PointData:
        """Points ``sl`` (views)."""
        return PointData(zv=self.zv[sl], y=self.y[sl], y_zv=self.y_zv[sl],
                         height=self.height[sl], height_z1=self.height_z1[sl],
                         clearance=self.clearance[sl])


@dataclass(frozen=True, eq=False)
class RowBlock:
    """Rows ``lo ≤ a + G (Z, v) ≤ hi`` at ``P`` points, in the layout :data:`ROW_NAMES`.

    Build with :meth:`of_record`: every array is a view of ``record``.

    Attributes
    ----------
    record
        (P, :data:`RECORD_WIDTH`): each point's data as one row (columns ``REC_*``).
    a
        (P, R) constants.
    G
        (P, R, 14): the gradients in ``Z`` (10) and ``v`` (4) side by side.
    lo, hi
        (P, R) bounds, ``±inf`` where a side is free.
    """

    record: np.ndarray
    a: np.ndarray
    G: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def of_record(cls, record: np.ndarray) -> RowBlock:
        """The rows kept in ``record`` (P, :data:`RECORD_WIDTH`), as views."""
        return cls(record=record, a=record[:, REC_A],
                   G=record[:, REC_G].reshape(record.shape[0], N_ROWS, _NZV),
                   lo=record[:, REC_LO], hi=record[:, REC_HI])

    def __reduce__(self) -> tuple[object, tuple[np.ndarray]]:
        # a copy or a pickle keeps the arrays views of the record
        return RowBlock.of_record, (self.record,)

    @property
    def Gz(self) -> np.ndarray:
        """``∂/∂Z`` (P, R, 10) (a view)."""
        return self.G[:, :, :NZ]

    @property
    def Gv(self) -> np.ndarray:
        """``∂/∂v`` (P, R, 4) (a view)."""
        return self.G[:, :, NZ:]

    def values(self, z: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Row values (P, R) at states ``z`` (P, 10) and inputs ``v`` (P, 4)."""
        return (
            self.a
            + np.einsum("prk,pk->pr", self.Gz, z)
            + np.einsum("prk,pk->pr", self.Gv, v)
        )

    def part(self, sl: slice) -> RowBlock:
        """Points ``sl`` (views)."""
        return RowBlock(record=self.record[sl], a=self.a[sl], G=self.G[sl], lo=self.lo[sl],
                        hi=self.hi[sl])


class ConstraintRows:
    """The constant parts of the row layout for one stance leg.

    Parameters
    ----------
    gait
        For ``α``, ``μ0``, ``λ_min``, the torque margin and the range margin.
    limits
        The URDF limits in Xc order for this stance (:func:`~rabbit_pin.conventions.xc_limits`).
    weight
        ``m g`` [N], the scale of the force rows.
    """

    def __init__(self, gait: GaitParameters, limits: XcLimits, weight: float) -> None:
        am = gait.alpha * gait.mu0
        C = np.zeros((7, N_OUTPUTS))
        C[0, LAM_T], C[0, LAM_N] = 1.0, -am
        C[1, LAM_T], C[1, LAM_N] = -1.0, -am
        C[2, LAM_N] = 1.0
        C[3:7, TORQUES] = np.eye(4)
        scale = np.concatenate([[weight] * 3, limits.effort])
        self.C = C / scale[:, None]  # output rows per unit y, scaled
        lo = np.full(N_ROWS, -np.inf)
        hi = np.full(N_ROWS, np.inf)
        hi[0:2] = 0.0
        lo[2] = gait.min_normal_force_ratio  # λn/(m g) ≥ λ_min/(m g)
        usable = 1.0 - gait.torque_margin
        lo[3:7], hi[3:7] = -usable, usable
        lo[RANGES] = (limits.lower + gait.range_margin) / RANGE_SCALE
        hi[RANGES] = (limits.upper - gait.range_margin) / RANGE_SCALE
        self.lo, self.hi = lo, hi
        #: Rows with a finite bound (the clearance's depends on the point: see :meth:`block`).
        self.finite = np.isfinite(lo) | np.isfinite(hi)
        self.limits = limits
        self.weight = float(weight)
        # every point's record starts from this one: the joint ranges Xc = Z[1:5] exactly
        # (constants 0), the bounds of the layout (the clearance's set per point)
        start = RowBlock.of_record(np.zeros((1, RECORD_WIDTH)))
        start.G[0, RANGES, 1:NZ1] = np.eye(4) / RANGE_SCALE
        start.lo[0], start.hi[0] = lo, hi
        self._record = start.record
        #: What one unit of each row is, in :data:`ROW_UNITS`.
        self.scale = np.concatenate([scale, [CLEARANCE_SCALE], np.full(4, RANGE_SCALE)])

    def block(self, pts: PointData) -> RowBlock:
        """The rows at every point of ``pts``, linearised there (with the points' records)."""
        P = pts.zv.shape[0]
        rec = np.empty((P, RECORD_WIDTH))
        rec[:] = self._record  # a broadcast copy: np.repeat costs several times as much
        rec[:, REC_ZV] = pts.zv
        rec[:, REC_QDD1] = pts.y[:, QDD1]
        rec[:, REC_QDD1_ZV] = pts.y_zv[:, QDD1]
        block = RowBlock.of_record(rec)
        G, a = block.G, block.a
        # dynamics rows: C (y + (y_z, y_v) ((Z, v) − (z̄, v̄)))
        G[:, OUTPUT_ROWS] = self.C @ pts.y_zv
        y0 = pts.y - (pts.y_zv @ pts.zv[:, :, None])[:, :, 0]
        a[:, OUTPUT_ROWS] = y0 @ self.C.T
        # clearance: h(z̄) + ∂h (Z1 − z̄1) ≥ c
        G[:, CLEARANCE, :NZ1] = pts.height_z1 / CLEARANCE_SCALE
        a[:, CLEARANCE] = (
            pts.height - np.matmul(pts.height_z1[:, None, :], pts.zv[:, :NZ1, None])[:, 0, 0]
        ) / CLEARANCE_SCALE
        block.lo[:, CLEARANCE] = pts.clearance / CLEARANCE_SCALE
        return block
