r"""The 10-state linear torso model (39)-(40) and its exact sampled-data form (53).

Under exact control of the actuated coordinates :math:`X_c \in \mathbb{R}^4`, with the
actuated *acceleration* as the new input (:math:`\ddot X_c = v`, the corrected reading of
eq. (38)), the torso obeys eq. (37):

.. math::

    \ddot q_1 = a\,q_1 - L_0 X_c + L_2 v + c_0 .

With the state ordered as in eq. (40),

.. math::

    Z = (q_1,\ X_c,\ \dot q_1,\ \dot X_c) \in \mathbb{R}^{10},
    \qquad \dot Z = A Z + B v + d,

where :math:`d = c_0\,e_6` is an optional constant drift (:math:`c_0` is the torso
acceleration at the linearisation point; zero at the upright pose, as in the paper).

Holding :math:`v` constant over each sample of length :math:`\tau` (zero-order hold) gives
the exact recursion :math:`Z_{j+1} = A_d Z_j + B_d v_j + d_d`, hence the transition
matrices of eq. (53):

.. math::

    Z(i\tau) = \Phi_i Z(0) + \Psi_i \tilde v + \gamma_i,
    \qquad \tilde v = (v_0, \dots, v_{i-1}) \in \mathbb{R}^{4i},

with :math:`\Phi_i = A_d^i`, :math:`\Psi_i = (A_d^{i-1} B_d, \dots, A_d B_d, B_d)` and
:math:`\gamma_i = \sum_{j<i} A_d^j d_d`. All functions here are pure linear algebra:
they take the numbers :math:`a`, :math:`L_0`, :math:`L_2` as inputs.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import scipy.linalg

from .exceptions import ParameterError, ProblemError

#: Dimension of the torso state ``Z`` of eq. (40).
STATE_DIM = 10
#: Dimension of the input ``v`` (accelerations of ``Xc``) of eq. (39).
INPUT_DIM = 4


def _finite_float(name: str, value: float) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, value, "must be a real number") from exc
    if not np.isfinite(out):
        raise ParameterError(name, value, "must be finite")
    return out


def _vector(name: str, value: np.ndarray, size: int) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ProblemError(f"{name} must have shape ({size},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite, got {arr}")
    return arr


def _matrix(name: str, value: np.ndarray, rows: int | None, cols: int | None) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if (
        arr.ndim != 2
        or (rows is not None and arr.shape[0] != rows)
        or (cols is not None and arr.shape[1] != cols)
    ):
        expected = f"({'n' if rows is None else rows}, {'m' if cols is None else cols})"
        raise ProblemError(f"{name} must have shape {expected}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite")
    return arr


def linear_torso_system(
    a: float, L0: np.ndarray, L2: np.ndarray, c0: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Build the continuous-time linear torso model, eqs. (37)-(40).

    .. math::

        \dot Z = A Z + B v + d, \qquad
        A = \begin{pmatrix} 0 & 0 & 1 & 0 \\ 0 & 0 & 0 & I_4 \\
        a & -L_0 & 0 & 0 \\ 0 & 0 & 0 & 0 \end{pmatrix}, \quad
        B = \begin{pmatrix} 0 \\ 0 \\ L_2 \\ I_4 \end{pmatrix}, \quad
        d = \begin{pmatrix} 0 \\ 0 \\ c_0 \\ 0 \end{pmatrix}.

    This is the corrected reading of (38): ``v`` is the actuated *acceleration*,
    :math:`\ddot X_c = v`, as ``B`` in (40) and the state ``Z`` imply.

    Parameters
    ----------
    a
        Torso "gravity" coefficient of eq. (20) [1/s²].
    L0
        Row vector :math:`L_0` of eq. (20), shape (4,) [1/s²].
    L2
        Row vector :math:`L_2` of eq. (20), shape (4,) [-].
    c0
        Affine constant: torso acceleration at the linearisation point [rad/s²].
        Zero at the upright pose of the paper.

    Returns
    -------
    A : numpy.ndarray
        State matrix, shape (10, 10), for :math:`Z = (q_1, X_c, \dot q_1, \dot X_c)`.
    B : numpy.ndarray
        Input matrix, shape (10, 4).
    d : numpy.ndarray
        Constant drift, shape (10,): zero except ``d[5] = c0``.

    Raises
    ------
    ParameterError
        If ``a`` or ``c0`` is not a finite number.
    ProblemError
        If ``L0`` or ``L2`` does not have shape (4,) or is not finite.
    """
    a = _finite_float("a", a)
    c0 = _finite_float("c0", c0)
    L0 = _vector("L0", L0, INPUT_DIM)
    L2 = _vector("L2", L2, INPUT_DIM)
    A = np.zeros((STATE_DIM, STATE_DIM))
    A[0, 5] = 1.0
    A[1:5, 6:10] = np.eye(INPUT_DIM)
    A[5, 0] = a
    A[5, 1:5] = -L0
    B = np.zeros((STATE_DIM, INPUT_DIM))
    B[5, :] = L2
    B[6:10, :] = np.eye(INPUT_DIM)
    d = np.zeros(STATE_DIM)
    d[5] = c0
    return A, B, d


def zero_order_hold(
    A: np.ndarray, B: np.ndarray, tau: float, d: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Discretise :math:`\dot Z = A Z + B v + d` exactly under a zero-order hold of ``v``.

    Uses the matrix exponential of the augmented matrix

    .. math::

        \exp\left(\tau \begin{pmatrix} A & B & d \\ 0 & 0 & 0 \end{pmatrix}\right)
        = \begin{pmatrix} A_d & B_d & d_d \\ 0 & I & 0 \\ 0 & 0 & 1 \end{pmatrix},

    so that :math:`A_d = e^{A\tau}`, :math:`B_d = \int_0^\tau e^{As}\,ds\,B` and
    :math:`d_d = \int_0^\tau e^{As}\,ds\,d`, with no inversion of ``A``.

    Parameters
    ----------
    A
        State matrix, shape (n, n).
    B
        Input matrix, shape (n, m).
    tau
        Sample time [s], strictly positive.
    d
        Constant drift, shape (n,). Zero if omitted.

    Returns
    -------
    Ad : numpy.ndarray
        Shape (n, n).
    Bd : numpy.ndarray
        Shape (n, m).
    dd : numpy.ndarray
        Shape (n,); zero when ``d`` is omitted.

    Raises
    ------
    ParameterError
        If ``tau`` is not a finite positive number.
    ProblemError
        If the shapes are inconsistent or an entry is not finite.
    """
    tau = _finite_float("tau", tau)
    if tau <= 0.0:
        raise ParameterError("tau", tau, "the sample time must be > 0 [s]")
    A = _matrix("A", A, None, None)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ProblemError(f"A must be square, got {A.shape}")
    B = _matrix("B", B, n, None)
    m = B.shape[1]
    dvec = np.zeros(n) if d is None else _vector("d", d, n)
    M = np.zeros((n + m + 1, n + m + 1))
    M[:n, :n] = A
    M[:n, n : n + m] = B
    M[:n, n + m] = dvec
    E = scipy.linalg.expm(M * tau)
    return E[:n, :n].copy(), E[:n, n : n + m].copy(), E[:n, n + m].copy()


class StackedPrediction(NamedTuple):
    r"""Condensed prediction of the states over a shrinking horizon.

    For a step at sample ``k`` with horizon ``h = N - k``,

    .. math::

        \begin{pmatrix} Z_{k+1} \\ \vdots \\ Z_N \end{pmatrix}
        = S_z Z_k + S_v \begin{pmatrix} v_k \\ \vdots \\ v_{N-1} \end{pmatrix} + s_d .

    Attributes
    ----------
    S_z
        Shape (n h, n): rows ``n (j-1) : n j`` are :math:`\Phi_j`.
    S_v
        Shape (n h, m h), block lower triangular: rows of block ``j`` are
        :math:`\Psi_j` restricted to its first ``m h`` columns.
    s_d
        Shape (n h,): the stacked drift terms :math:`\gamma_j`.
    """

    S_z: np.ndarray
    S_v: np.ndarray
    s_d: np.ndarray


@dataclass(frozen=True, eq=False)
class Transitions:
    r"""The i-step transition matrices of eq. (53), for ``i = 0 .. n``.

    .. math::

        Z_i = \Phi_i Z_0 + \Psi_i \tilde v + \gamma_i, \qquad
        \tilde v = (v_0, \dots, v_{n-1}),

    where ``Psi[i]`` has non-zeros only in its first ``m i`` columns, so the same
    array serves every shorter input sequence. The system is time invariant, so the
    same matrices predict ``Z_{k+i}`` from ``Z_k`` and ``(v_k, ..., v_{k+i-1})``.
    Build with :func:`transition_matrices`. The arrays are read-only.

    Attributes
    ----------
    Phi
        Shape (n+1, nx, nx): :math:`\Phi_i = A_d^i`.
    Psi
        Shape (n+1, nx, m n): :math:`\Psi_i`, block ``j`` (columns ``m j : m (j+1)``)
        equal to :math:`A_d^{i-1-j} B_d` for ``j < i``, zero otherwise.
    gamma
        Shape (n+1, nx): :math:`\gamma_i = \sum_{j<i} A_d^j d_d`.
    """

    Phi: np.ndarray
    Psi: np.ndarray
    gamma: np.ndarray
    # Φ_1 … Φ_n, Ψ_1 … Ψ_n and γ_1 … γ_n stacked as 2-D views (no copies): the horizon's
    # blocks are then one matrix–vector product (a batched one costs twice as much)
    _Phi_rows: np.ndarray = field(init=False, repr=False)
    _Psi_rows: np.ndarray = field(init=False, repr=False)
    _gamma_rows: np.ndarray = field(init=False, repr=False)
    _nx: int = field(init=False, repr=False)
    _m: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        nx, n = self.Phi.shape[1], self.Phi.shape[0] - 1
        object.__setattr__(self, "_Phi_rows", self.Phi[1:].reshape(n * nx, nx))
        object.__setattr__(self, "_Psi_rows", self.Psi[1:].reshape(n * nx, self.Psi.shape[2]))
        object.__setattr__(self, "_gamma_rows", self.gamma[1:].reshape(-1))
        object.__setattr__(self, "_nx", int(nx))
        object.__setattr__(self, "_m", int(self.Psi.shape[2]) // n if n else 0)

    def __reduce__(self) -> tuple[object, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        # a copy or a pickle rebuilds the views instead of copying them
        return Transitions, (self.Phi, self.Psi, self.gamma)

    @property
    def horizon(self) -> int:
        """Number of samples ``n`` covered by the matrices."""
        return int(self.Phi.shape[0]) - 1

    @property
    def state_dim(self) -> int:
        """Dimension ``nx`` of the state."""
        return self._nx

    @property
    def input_dim(self) -> int:
        """Dimension ``m`` of one input sample."""
        return self._m

    def _check_k(self, k: int, N: int | None) -> tuple[int, int]:
        n_total = self.horizon if N is None else int(N)
        if not 1 <= n_total <= self.horizon:
            raise ParameterError("N", N, f"must be in [1, {self.horizon}]")
        if not 0 <= int(k) < n_total:
            raise ParameterError("k", k, f"must be in [0, {n_total - 1}] for N={n_total}")
        return int(k), n_total - int(k)

    def final(self, k: int, N: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""Map from :math:`(Z_k, v_k..v_{N-1})` to the final state :math:`Z_N`, eq. (54).

        Parameters
        ----------
        k
            Current sample, ``0 <= k < N``.
        N
            Number of samples in the step (defaults to :attr:`horizon`).

        Returns
        -------
        Phi : numpy.ndarray
            :math:`\Phi_{N-k}`, shape (nx, nx).
        Psi : numpy.ndarray
            :math:`\Psi_{N-k}`, shape (nx, m (N-k)).
        gamma : numpy.ndarray
            :math:`\gamma_{N-k}`, shape (nx,).
        """
        _, h = self._check_k(k, N)
        return self.Phi[h], self.Psi[h, :, : self.input_dim * h], self.gamma[h]

    def free(self, k: int, z: np.ndarray, N: int | None = None) -> np.ndarray:
        """The states ``Z_{k+1} … Z_N`` with zero inputs: ``Φ_i Z_k + γ_i``, (N − k, nx).

        ``S_z Z_k + s_d`` of :meth:`stacked`, without copies.
        """
        _, h = self._check_k(k, N)
        return self.free_flat(h, z).reshape(h, -1)

    def free_flat(self, h: int, z: np.ndarray) -> np.ndarray:
        """:meth:`free` over ``h`` samples, flattened (10h,), unchecked (the hot path)."""
        rows = self._nx * h
        return self._Phi_rows[:rows] @ z + self._gamma_rows[:rows]

    def forced_flat(self, h: int, v: np.ndarray) -> np.ndarray:
        """:meth:`forced` over ``h`` samples, flattened (10h,), unchecked (the hot path)."""
        return self._Psi_rows[: self._nx * h, : self._m * h] @ v

    def forced(self, k: int, v: np.ndarray, N: int | None = None) -> np.ndarray:
        """The inputs' share of ``Z_{k+1} … Z_N``: ``Ψ_i ṽ``, (N − k, nx).

        ``S_v ṽ`` of :meth:`stacked` without forming ``S_v``; ``ṽ = (v_k, …, v_{N−1})``
        flattened, of length ``m (N − k)``.
        """
        _, h = self._check_k(k, N)
        return self.forced_flat(h, v).reshape(h, -1)

    def stacked(self, k: int, N: int | None = None) -> StackedPrediction:
        """Stacked prediction of ``Z_{k+1} .. Z_N`` for a step at sample ``k``.

        This is what condensing an MPC over the shrinking horizon ``N - k`` of
        eq. (54) needs. No matrix product is done: the blocks are slices of the
        arrays built once by :func:`transition_matrices`.

        Parameters
        ----------
        k
            Current sample, ``0 <= k < N``.
        N
            Number of samples in the step (defaults to :attr:`horizon`).

        Returns
        -------
        StackedPrediction
            ``(S_z, S_v, s_d)`` of shapes (nx h, nx), (nx h, m h), (nx h,), ``h = N - k``.
        """
        _, h = self._check_k(k, N)
        nx, m = self.state_dim, self.input_dim
        S_z = self.Phi[1 : h + 1].reshape(nx * h, nx)
        S_v = self.Psi[1 : h + 1, :, : m * h].reshape(nx * h, m * h)
        s_d = self.gamma[1 : h + 1].reshape(nx * h)
        return StackedPrediction(S_z, S_v, s_d)


def transition_matrices(
    Ad: np.ndarray, Bd: np.ndarray, n: int, dd: np.ndarray | None = None
) -> Transitions:
    r"""Build the transition matrices :math:`\Phi_i, \Psi_i, \gamma_i` of eq. (53).

    Uses the recursion :math:`\Phi_{i+1} = A_d \Phi_i`,
    :math:`\Psi_{i+1} = A_d \Psi_i + [0 \cdots B_d \cdots 0]` (``B_d`` in block ``i``)
    and :math:`\gamma_{i+1} = A_d \gamma_i + d_d`, from
    :math:`\Phi_0 = I, \Psi_0 = 0, \gamma_0 = 0`.

    Parameters
    ----------
    Ad
        Sampled state matrix, shape (nx, nx).
    Bd
        Sampled input matrix, shape (nx, m).
    n
        Number of samples, ``n >= 1`` (``N`` of the paper).
    dd
        Sampled drift, shape (nx,). Zero if omitted.

    Returns
    -------
    Transitions
        ``Phi`` (n+1, nx, nx), ``Psi`` (n+1, nx, m n), ``gamma`` (n+1, nx).

    Raises
    ------
    ParameterError
        If ``n`` is not an integer ``>= 1``.
    ProblemError
        If the shapes are inconsistent or an entry is not finite.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ParameterError("n", n, "the number of samples must be an integer >= 1")
    n = int(n)
    Ad = _matrix("Ad", Ad, None, None)
    nx = Ad.shape[0]
    if Ad.shape != (nx, nx):
        raise ProblemError(f"Ad must be square, got {Ad.shape}")
    Bd = _matrix("Bd", Bd, nx, None)
    m = Bd.shape[1]
    ddv = np.zeros(nx) if dd is None else _vector("dd", dd, nx)

    Phi = np.empty((n + 1, nx, nx))
    Psi = np.zeros((n + 1, nx, m * n))
    gamma = np.empty((n + 1, nx))
    Phi[0] = np.eye(nx)
    gamma[0] = 0.0
    for i in range(n):
        Phi[i + 1] = Ad @ Phi[i]
        Psi[i + 1, :, : m * i] = Ad @ Psi[i, :, : m * i]
        Psi[i + 1, :, m * i : m * (i + 1)] = Bd
        gamma[i + 1] = Ad @ gamma[i] + ddv
    for arr in (Phi, Psi, gamma):
        arr.flags.writeable = False
    return Transitions(Phi=Phi, Psi=Psi, gamma=gamma)


def intra_hold_maps(
    A: np.ndarray, B: np.ndarray, tau: float, fractions: np.ndarray, d: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""The state at fractions ``s`` of one hold: ``Z(sτ) = Φ_s Z(0) + Γ_s v + γ_s``.

    The zero-order hold (53) evaluated inside the sample: ``Φ_s = e^{A sτ}``,
    ``Γ_s = ∫_0^{sτ} e^{Ar} dr B`` and ``γ_s`` likewise for the drift, by
    :func:`zero_order_hold` at ``sτ`` (``s = 0`` gives ``I``, 0, 0).

    Parameters
    ----------
    A, B, d
        The continuous-time system (39)–(40), as for :func:`zero_order_hold`.
    tau
        Sample time [s].
    fractions
        ``s`` values in ``[0, 1]``, shape (c,).

    Returns
    -------
    Phi, Gamma, gamma : numpy.ndarray
        Shapes (c, n, n), (c, n, m), (c, n).
    """
    s = np.asarray(fractions, dtype=float)
    if s.ndim != 1 or np.any(s < 0.0) or np.any(s > 1.0):
        raise ProblemError(f"fractions must be a 1-D array in [0, 1], got {fractions!r}")
    A = _matrix("A", A, None, None)
    n, m = A.shape[0], np.asarray(B).shape[1]
    Phi = np.empty((s.size, n, n))
    Gamma = np.empty((s.size, n, m))
    gamma = np.empty((s.size, n))
    for i, si in enumerate(s):
        if si == 0.0:
            Phi[i], Gamma[i], gamma[i] = np.eye(n), 0.0, 0.0
        else:
            Phi[i], Gamma[i], gamma[i] = zero_order_hold(A, B, si * float(tau), d)
    for arr in (Phi, Gamma, gamma):
        arr.flags.writeable = False
    return Phi, Gamma, gamma
