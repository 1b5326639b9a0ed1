r"""The matrices of the shrinking-horizon QP (54) that depend on the sample index only.

Built once per controller (the "MPC QP" of a condensed MPC): the exact zero-order-hold
prediction of the linear torso system (39)–(40) (eq. 53), its response to a torso
acceleration residual held over each sample, the states inside the applied hold, and
for every sample ``k`` the Hessian of (54) and its inverse.

Cost
----
At sample ``k``, with ``ṽ = (v_k … v_{N−1})`` and ``Z_{k+j} = Φ_j Z_k + Ψ_j ṽ + γ_j + R_j r``
(``r`` the residual of each hold),

.. math::

    J = \sum_{j=1}^{N-k} (Z_{k+j} - \bar Z_{k+j})^T W_j (Z_{k+j} - \bar Z_{k+j})
      + w_v \tau \|\tilde v - \tilde v^{ref}\|^2
      + \frac{w_j}{\tau} \sum_{j} \|v_{k+j} - v_{k+j-1}\|^2,

``W_j = τ·diag(w_θ, w_x·1_4, 0_5)`` plus ``W_f`` at ``j = N − k``, ``Z̄`` the reference
(and ``Zf`` at the end). Written as ``½ṽᵀPṽ + cᵀṽ``: ``P = Ψᵀ W Ψ + w_v τ I + (w_j/τ) DᵀD``
depends on ``k`` only; ``c`` is formed at every sample (:meth:`HorizonCost.linear_term`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from .conventions import NZ1
from .discretization import (
    Transitions,
    intra_hold_maps,
    linear_torso_system,
    transition_matrices,
    zero_order_hold,
)
from .gait import GaitParameters
from .linear_model import TorsoLinearModel

_NX = 2 * NZ1
_NU = 4
#: LAPACK's triangular solve with a Cholesky factor (low call overhead in the hot loop).
_potrs = scipy.linalg.lapack.get_lapack_funcs("potrs", dtype=np.float64)


@dataclass(frozen=True, eq=False)
class Prediction:
    """The linear model's predictions over one step (eq. 53), built once.

    Attributes
    ----------
    transitions
        ``Φ_i``, ``Ψ_i``, ``γ_i`` of eq. (53), ``i = 0 … N``.
    residual
        The same for a torso-acceleration residual ``r`` held over each sample (the input
        ``e_{q̈1}``, one per sample).
    fractions
        Collocation points of the applied hold, as fractions of ``τ`` (0 and 1 included).
    hold_phi, hold_gamma, hold_drift, hold_residual
        ``Z(sτ) = Φ_s Z + Γ_s v + γ_s + ρ_s r`` inside a hold for a constant residual
        ``r``, shapes (C, 10, 10), (C, 10, 4), (C, 10), (C, 10).
    hold_profile
        ``Z(sτ)`` for a residual linear between the collocation points, ``Σ_c R_{s,c} r_c``,
        shape (C, 10, C): the residual's effect inside the applied hold, where it is known
        at every point.
    hold_phi_rows, hold_gamma_rows, hold_profile_rows
        ``hold_phi``, ``hold_gamma`` and ``hold_profile`` as 2-D views, one row per state
        entry of each point (C·10, ·): one matrix product for the C points.
    """

    transitions: Transitions
    residual: Transitions
    fractions: np.ndarray
    hold_phi: np.ndarray
    hold_gamma: np.ndarray
    hold_drift: np.ndarray
    hold_residual: np.ndarray
    hold_profile: np.ndarray
    # hold_phi, hold_gamma and hold_profile as 2-D views (C·10 rows): one matrix product
    # in place of C small ones
    hold_phi_rows: np.ndarray = field(init=False, repr=False)
    hold_gamma_rows: np.ndarray = field(init=False, repr=False)
    hold_profile_rows: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        C = self.fractions.size
        for name, arr in (("hold_phi_rows", self.hold_phi), ("hold_gamma_rows", self.hold_gamma),
                          ("hold_profile_rows", self.hold_profile)):
            object.__setattr__(self, name, arr.reshape(C * _NX, -1))

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        # a copy or a pickle rebuilds the views instead of copying them
        return Prediction, (self.transitions, self.residual, self.fractions, self.hold_phi,
                            self.hold_gamma, self.hold_drift, self.hold_residual,
                            self.hold_profile)

    @classmethod
    def build(cls, lm: TorsoLinearModel, gait: GaitParameters) -> Prediction:
        """The predictions of (20) sampled at ``gait.sample_time`` over ``N`` samples."""
        tau, N = gait.sample_time, gait.samples_per_step
        A, B, d = linear_torso_system(lm.a, lm.L0, lm.L2, lm.c0)
        Ad, Bd, dd = zero_order_hold(A, B, tau, d)
        e_r = np.zeros((_NX, 1))
        e_r[NZ1, 0] = 1.0  # a residual adds to q̈1
        _, Er, _ = zero_order_hold(A, e_r, tau)
        fractions = np.linspace(0.0, 1.0, gait.collocation_points)
        phi, gamma, drift = intra_hold_maps(A, B, tau, fractions, d)
        rho = intra_hold_maps(A, e_r, tau, fractions)[1][:, :, 0]
        rho.flags.writeable = False
        return cls(
            hold_profile=_hat_response(lm.a, tau, fractions),
            transitions=transition_matrices(Ad, Bd, N, dd),
            residual=transition_matrices(Ad, Er, N),
            fractions=fractions,
            hold_phi=phi,
            hold_gamma=gamma,
            hold_drift=drift,
            hold_residual=rho,
        )

    def hold_states(self, z: np.ndarray, v: np.ndarray, r: float | np.ndarray) -> np.ndarray:
        """States at the collocation points of the applied hold, (C, 10).

        ``r`` is the torso residual: one value for the hold, or its values at the
        collocation points (C,), linear in between.
        """
        base = ((self.hold_phi_rows @ z + self.hold_gamma_rows @ v).reshape(-1, _NX)
                + self.hold_drift)
        if np.ndim(r) == 0:
            return base + self.hold_residual * r
        return base + (self.hold_profile_rows @ np.asarray(r)).reshape(-1, _NX)


def _hat_response(a: float, tau: float, fractions: np.ndarray) -> np.ndarray:
    r"""``R_{s,c}``: the state at ``sτ`` driven by the hat function ``φ_c`` on ``q̈1``.

    A residual on ``q̈1`` moves only ``(q1, q̇1)``, through ``q̈1 = a q1 + r`` (the rows of
    (40) for ``Xc`` do not depend on ``q1``), so ``R = ∫_0^{sτ} K(sτ − t) φ_c(t) dt`` with
    ``K(u) = (sinh(√a u)/√a, cosh(√a u))`` (``(u, 1)`` for ``a = 0``, ``sin`` for ``a < 0``),
    by Gauss–Legendre quadrature on every segment (exact to rounding: 16 nodes on a smooth
    integrand).
    """
    C = fractions.size
    out = np.zeros((C, _NX, C))
    nodes, weights = np.polynomial.legendre.leggauss(16)
    t_nodes = fractions * tau

    def kernel(u: np.ndarray) -> np.ndarray:
        if a > 0:
            w = np.sqrt(a)
            return np.vstack([np.sinh(w * u) / w, np.cosh(w * u)])
        if a < 0:
            w = np.sqrt(-a)
            return np.vstack([np.sin(w * u) / w, np.cos(w * u)])
        return np.vstack([u, np.ones_like(u)])

    for si in range(1, C):
        end = t_nodes[si]
        for seg in range(si):
            lo, hi = t_nodes[seg], t_nodes[seg + 1]
            t = 0.5 * (hi - lo) * (nodes + 1.0) + lo
            wq = 0.5 * (hi - lo) * weights
            K = kernel(end - t)  # (2, 16)
            left = (hi - t) / (hi - lo)  # hat of node seg on this segment
            right = (t - lo) / (hi - lo)  # hat of node seg + 1
            out[si, [0, NZ1], seg] += K @ (wq * left)
            out[si, [0, NZ1], seg + 1] += K @ (wq * right)
    out.flags.writeable = False
    return out


#: Largest number of input segments of the QP (54): with ``N ≤ MAX_SEGMENTS`` every hold has
#: its own input (the paper's (54) exactly); beyond, later holds share inputs in blocks.
MAX_SEGMENTS = 24


@dataclass(frozen=True, eq=False)
class Segments:
    """Which holds share an input in the QP at one sample (move blocking).

    The step's ``N`` holds are cut once into ``B = min(N, MAX_SEGMENTS)`` blocks of nearly
    equal length. At sample ``k`` the applied hold ``k`` is always a segment of its own;
    the rest of its block is the next, then one segment per later block. With
    ``N ≤ MAX_SEGMENTS`` every block is one hold, so every hold ``k … N−1`` has its own input.

    Attributes
    ----------
    start, stop
        Absolute hold indices ``[start, stop)`` of each segment, shape (s,).
    of_hold
        Segment of each hold ``k … N−1``, shape (n,).
    offsets
        ``start − k``: each segment's first hold among the holds ``k … N−1``, shape (s,).
    single
        Whether every segment is one hold (then :meth:`expand` and :meth:`gather` copy).
    """

    start: np.ndarray
    stop: np.ndarray
    of_hold: np.ndarray
    offsets: np.ndarray
    single: bool = False

    @classmethod
    def at(cls, k: int, N: int) -> Segments:
        """The segments of sample ``k`` of a step of ``N`` holds."""
        edges = np.round(np.linspace(0, N, min(N, MAX_SEGMENTS) + 1)).astype(int)
        block_end = int(edges[np.searchsorted(edges, k, side="right")])
        cuts = [k, k + 1] + ([block_end] if block_end > k + 1 else [])
        cuts += [int(e) for e in edges if e > max(k + 1, block_end)]
        start, stop = np.array(cuts[:-1]), np.array(cuts[1:])
        of_hold = np.repeat(np.arange(start.size), stop - start)
        offsets = start - k
        for arr in (start, stop, of_hold, offsets):
            arr.flags.writeable = False
        return cls(start=start, stop=stop, of_hold=of_hold, offsets=offsets,
                   single=start.size == N - k)

    @property
    def count(self) -> int:
        """Number of segments."""
        return int(self.start.size)

    @property
    def lengths(self) -> np.ndarray:
        """Holds per segment."""
        return self.stop - self.start

    def expand(self, x: np.ndarray) -> np.ndarray:
        """Per-hold inputs (n, 4) of segment inputs ``x`` (4s,)."""
        if self.single:
            return x.reshape(-1, _NU).copy()
        return x.reshape(-1, _NU)[self.of_hold]

    def gather(self, V: np.ndarray) -> np.ndarray:
        """Segment inputs (4s,) from per-hold inputs (n, 4): each segment's first hold's."""
        if self.single and V.shape[0] == self.offsets.size:
            return V.flatten()
        return V[self.offsets].reshape(-1)


def blocked_sensitivity(prediction: Prediction, seg: Segments, k: int, N: int) -> np.ndarray:
    """``∂Z_{k+j}/∂x`` for ``j = 1 … N−k`` with segment inputs ``x``, shape (10n, 4s).

    ``Σ_{i ∈ segment, i < k+j} A_d^{k+j−1−i} B_d``, a difference of prefix sums of
    ``A_d^m B_d`` (the columns of ``Ψ``), so no product with a blocking matrix is formed.
    """
    n = N - k
    Psi = prediction.transitions.Psi  # (N+1, 10, 4N); Psi[i][:, 4l:4l+4] = A^(i-1-l) B
    powers = Psi[N, :, :].reshape(_NX, N, _NU)[:, ::-1, :]  # powers[:, m] = A^m B
    prefix = np.zeros((N + 1, _NX, _NU))
    prefix[1:] = np.cumsum(np.transpose(powers, (1, 0, 2)), axis=0)  # Σ_{m<M} A^m B
    j = np.arange(1, n + 1)[:, None]  # states k + j
    hi = np.clip(k + j - seg.start[None, :], 0, None)  # m ranges over [k+j−stop, k+j−start)
    lo = np.clip(k + j - seg.stop[None, :], 0, None)
    S = prefix[hi] - prefix[lo]  # (n, s, 10, 4)
    return np.transpose(S, (0, 2, 1, 3)).reshape(n * _NX, seg.count * _NU)


@dataclass(frozen=True, eq=False)
class HorizonCost:
    """The Hessians of (54) for every sample index, their factors, and the blocked ``Ψ``.

    Index ``k = 0 … N−1`` is sample ``k`` with the input applied before it in the
    smoothness term; index ``N`` is sample 0 of a step after an impact, which has no
    input before it. The unknowns of index ``k`` are its :class:`Segments`' inputs.

    Attributes
    ----------
    segments
        Per index, the inputs' segments.
    sensitivity
        Per index, ``∂(Z_{k+1} … Z_N)/∂x`` (10n × 4s) (:func:`blocked_sensitivity`).
    hessian, hessian_chol
        Per index: ``P`` and its Cholesky factor (lower) (4s × 4s).
    weights
        Per index: the diagonal of ``W`` (10n,).
    w_input, w_smooth
        The per-sample weights ``w_v τ`` and ``w_j/τ``.
    """

    segments: tuple[Segments, ...]
    sensitivity: tuple[np.ndarray, ...]
    hessian: tuple[np.ndarray, ...]
    hessian_chol: tuple[np.ndarray, ...]
    weights: tuple[np.ndarray, ...]
    w_input: float
    w_smooth: float

    @classmethod
    def build(cls, prediction: Prediction, gait: GaitParameters) -> HorizonCost:
        """Hessians for every sample index (module docstring)."""
        g, tau, N = gait, gait.sample_time, gait.samples_per_step
        w = np.zeros(_NX)
        w[0] = g.torso_weight * tau
        w[1:NZ1] = g.tracking_weight * tau
        w_input = g.input_weight * tau
        w_smooth = g.smoothing_weight / tau
        w_final = np.concatenate(
            [np.full(NZ1, g.terminal_position_weight), np.full(NZ1, g.terminal_velocity_weight)]
        )
        segs: list[Segments] = []
        sens: list[np.ndarray] = []
        hess: list[np.ndarray] = []
        chol: list[np.ndarray] = []
        ws: list[np.ndarray] = []
        for index in range(N + 1):
            k = 0 if index == N else index
            n = N - k
            seg = segs[0] if index == N else Segments.at(k, N)
            if index == N:
                S_v = sens[0]
            elif k and seg.single and segs[0].single:
                # the system is time invariant: with one hold per segment, index k's is the
                # trailing block of index 0's, the same numbers (a view: one matrix stays
                # in cache from sample to sample)
                S_v = sens[0][_NX * k :, _NU * k :]
            else:
                S_v = blocked_sensitivity(prediction, seg, k, N)
            W = np.tile(w, (n, 1))
            W[-1] = W[-1] + w_final
            W = W.reshape(-1)
            S_c = np.ascontiguousarray(S_v)
            WS = S_c * W[:, None]
            m = _NU * seg.count
            # Σ over holds of ‖v − v_ref‖²: each segment counts its holds; the smoothness
            # compares consecutive segments (equal inside one), the first with the input before
            D = np.eye(m) - np.eye(m, k=-_NU)
            if index == N:
                D = D[_NU:]
            reg = np.diag(np.repeat(seg.lengths, _NU).astype(float))
            P = S_c.T @ WS + w_input * reg + w_smooth * (D.T @ D)
            P = 0.5 * (P + P.T)
            L = scipy.linalg.cholesky(P, lower=True)
            for arr in (S_v, P, L, W):
                arr.flags.writeable = False
            segs.append(seg)
            sens.append(S_v)
            hess.append(P)
            chol.append(L)
            ws.append(W)
        return cls(segments=tuple(segs), sensitivity=tuple(sens), hessian=tuple(hess),
                   hessian_chol=tuple(chol), weights=tuple(ws), w_input=w_input,
                   w_smooth=w_smooth)

    def solve(self, index: int, rhs: np.ndarray) -> np.ndarray:
        """``P⁻¹ rhs`` for the Hessian of ``index`` (Cholesky, backward stable)."""
        x, info = _potrs(self.hessian_chol[index], rhs, lower=1)
        if info != 0:  # pragma: no cover - LAPACK argument errors only
            raise ValueError(f"potrs failed with info={info}")
        return x

    def linear_term(
        self,
        index: int,
        free: np.ndarray,
        target: np.ndarray,
        v_ref: np.ndarray,
        v_before: np.ndarray | None,
    ) -> np.ndarray:
        """``c`` of ``½xᵀPx + cᵀx`` at a sample.

        Parameters
        ----------
        index
            The Hessian index (module docstring).
        free
            The prediction with ``x = 0``, (10n,).
        target
            ``Z̄`` stacked, (10n,).
        v_ref
            The reference input of every hold, (4n,).
        v_before
            The input applied before (``None`` after an impact).
        """
        seg = self.segments[index]
        if seg.single:
            per_segment = v_ref
        else:
            per_segment = np.add.reduceat(v_ref.reshape(-1, _NU), seg.offsets, axis=0)
        weighted = self.weights[index] * (target - free)
        c = -(self.sensitivity[index].T @ weighted) - self.w_input * per_segment.reshape(-1)
        if v_before is not None:
            c[:_NU] -= self.w_smooth * v_before
        return c

    @staticmethod
    def estimated_bytes(gait: GaitParameters) -> int:
        """Memory the matrices of :meth:`build` and of :class:`Prediction` take [bytes]."""
        N = gait.samples_per_step
        single = Segments.at(0, N).single
        per_index = 0
        for k in range(N):
            seg = Segments.at(k, N)
            n, s = N - k, seg.count
            shared = k > 0 and single and seg.single  # a view of index 0's sensitivity
            per_index += 2 * (4 * s) ** 2 + (0 if shared else 10 * n * 4 * s) + 10 * n
        transitions = (N + 1) * (_NX * _NX + _NX * 4 * N + _NX + _NX * N)
        return 8 * (per_index * 17 // 16 + transitions)
