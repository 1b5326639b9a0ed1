r"""Cubic reference trajectories of :math:`X_c`, eqs. (21)-(22), and the torso response, (23)-(27).

Each of the four components of :math:`X_c` follows, on :math:`[t_0, t_f]`, the unique
cubic that meets its four boundary conditions. Written as in eq. (21),

.. math::

    X_c(t) = \Phi(t)\,\Psi\,\mathcal{X}, \qquad
    \Phi(t) = I_4 \otimes \varphi(s), \qquad
    \varphi(s) = (1,\ s,\ s^2/2,\ s^3/6), \qquad s = t - t_0 .

Ordering conventions (tested in ``tests/test_reference.py``):

* :math:`\mathcal{X} \in \mathbb{R}^{16}` is stacked **by quantity**, as in eq. (22):
  ``X = (Xc(t0), Xcdot(t0), Xc(tf), Xcdot(tf))``, so ``X[4*q + j]`` is quantity ``q``
  (0: position at t0, 1: velocity at t0, 2: position at tf, 3: velocity at tf) of
  component ``j``. Use :func:`stack_boundary` to build it.
* The coefficient vector :math:`c = \Psi \mathcal{X} \in \mathbb{R}^{16}` is stacked
  **by component**, because :math:`\Phi(t)` is block diagonal: ``c[4*j + r]`` is the
  ``r``-th derivative at ``t0`` of component ``j``.
* :math:`\Psi` is the inverse of the stacked boundary matrix
  :math:`(\Phi(t_0);\ \dot\Phi(t_0);\ \Phi(t_f);\ \dot\Phi(t_f))`, whose four row blocks
  produce exactly the four quantity blocks of :math:`\mathcal{X}`; the two orderings
  are therefore consistent with each other, as the paper writes them.

Time is measured from :math:`t_0` (:math:`s = t - t_0`) for conditioning: the paper's
:math:`\Phi(t)` uses absolute time, which changes :math:`\Psi` but not the product
:math:`\Phi(t)\Psi`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .exceptions import ParameterError, ProblemError

#: Number of actuated coordinates (components of ``Xc``).
N_ACTUATED = 4
#: Dimension of the boundary vector :math:`\mathcal{X}` of eq. (22).
BOUNDARY_DIM = 16


def _interval(t0: float, tf: float) -> tuple[float, float]:
    t0f, tff = float(t0), float(tf)
    if not np.isfinite(t0f):
        raise ParameterError("t0", t0, "must be finite [s]")
    if not np.isfinite(tff):
        raise ParameterError("tf", tf, "must be finite [s]")
    if tff <= t0f:
        raise ParameterError("tf", tf, f"must be > t0 = {t0f!r} [s]")
    return t0f, tff


def _row4(name: str, value: np.ndarray) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (N_ACTUATED,):
        raise ProblemError(f"{name} must have shape ({N_ACTUATED},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{name} must be finite, got {arr}")
    return arr


def cubic_basis(s: float | np.ndarray, derivative: int = 0) -> np.ndarray:
    r"""Evaluate :math:`\varphi(s) = (1, s, s^2/2, s^3/6)` or one of its derivatives.

    Parameters
    ----------
    s
        Time since :math:`t_0` [s], scalar or array of any shape.
    derivative
        Order of the derivative, 0 to 3 (higher orders give zero).

    Returns
    -------
    numpy.ndarray
        Shape ``s.shape + (4,)``. For ``derivative = 1``:
        :math:`\dot\varphi = (0, 1, s, s^2/2)`; for 2: :math:`(0, 0, 1, s)`.
    """
    if isinstance(derivative, bool) or not isinstance(derivative, (int, np.integer)):
        raise ParameterError("derivative", derivative, "must be an integer >= 0")
    if derivative < 0:
        raise ParameterError("derivative", derivative, "must be an integer >= 0")
    s_arr = np.asarray(s, dtype=float)
    out = np.zeros(s_arr.shape + (4,))
    factorial = (1.0, 1.0, 2.0, 6.0)
    for r in range(int(derivative), 4):
        p = r - int(derivative)
        out[..., r] = s_arr**p / factorial[p]
    return out


def basis_matrix(s: float, derivative: int = 0) -> np.ndarray:
    r"""Block-diagonal basis :math:`\Phi(t) = I_4 \otimes \varphi(s)` of eq. (21).

    Parameters
    ----------
    s
        Time since :math:`t_0` [s] (a scalar).
    derivative
        Order of the time derivative of :math:`\Phi`.

    Returns
    -------
    numpy.ndarray
        Shape (4, 16): row ``j`` holds :math:`\varphi^{(derivative)}(s)` in columns
        ``4 j : 4 j + 4``.
    """
    phi = cubic_basis(float(s), derivative)
    return np.kron(np.eye(N_ACTUATED), phi[None, :])


def boundary_matrix(t0: float, tf: float) -> np.ndarray:
    r"""Stacked boundary matrix :math:`(\Phi(t_0); \dot\Phi(t_0); \Phi(t_f); \dot\Phi(t_f))`.

    Parameters
    ----------
    t0, tf
        Interval ends [s], ``tf > t0``.

    Returns
    -------
    numpy.ndarray
        Shape (16, 16); maps the by-component coefficients to :math:`\mathcal{X}`
        (by quantity).
    """
    t0, tf = _interval(t0, tf)
    T = tf - t0
    return np.vstack(
        [basis_matrix(0.0, 0), basis_matrix(0.0, 1), basis_matrix(T, 0), basis_matrix(T, 1)]
    )


def boundary_inverse(t0: float, tf: float) -> np.ndarray:
    r"""Compute the matrix :math:`\Psi` of eq. (21) in closed form.

    Per component, with :math:`T = t_f - t_0`, the coefficients (value, rate,
    acceleration, jerk at :math:`t_0`) of the Hermite cubic are

    .. math::

        \begin{pmatrix} c_0 \\ c_1 \\ c_2 \\ c_3 \end{pmatrix} =
        \begin{pmatrix} 1 & 0 & 0 & 0 \\ 0 & 1 & 0 & 0 \\
        -6/T^2 & -4/T & 6/T^2 & -2/T \\ 12/T^3 & 6/T^2 & -12/T^3 & 6/T^2 \end{pmatrix}
        \begin{pmatrix} x(t_0) \\ \dot x(t_0) \\ x(t_f) \\ \dot x(t_f) \end{pmatrix}.

    Parameters
    ----------
    t0, tf
        Interval ends [s], ``tf > t0``.

    Returns
    -------
    numpy.ndarray
        :math:`\Psi`, shape (16, 16), the inverse of :func:`boundary_matrix`:
        ``Psi[4 j + r, 4 q + j] = H[r, q]`` with ``H`` the 4x4 matrix above.

    Raises
    ------
    ParameterError
        If ``tf <= t0``.
    """
    t0, tf = _interval(t0, tf)
    T = tf - t0
    H = np.array(
        [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [-6.0 / T**2, -4.0 / T, 6.0 / T**2, -2.0 / T],
            [12.0 / T**3, 6.0 / T**2, -12.0 / T**3, 6.0 / T**2],
        ]
    )
    Psi = np.zeros((BOUNDARY_DIM, BOUNDARY_DIM))
    for j in range(N_ACTUATED):
        Psi[4 * j : 4 * j + 4, j::N_ACTUATED] = H
    return Psi


def stack_boundary(x0: np.ndarray, xd0: np.ndarray, xf: np.ndarray, xdf: np.ndarray) -> np.ndarray:
    r"""Stack the boundary conditions into :math:`\mathcal{X}` of eq. (22), by quantity.

    Parameters
    ----------
    x0, xd0
        :math:`X_c(t_0)` [rad] and :math:`\dot X_c(t_0)` [rad/s], shape (4,) each.
    xf, xdf
        :math:`X_c(t_f)` [rad] and :math:`\dot X_c(t_f)` [rad/s], shape (4,) each.

    Returns
    -------
    numpy.ndarray
        ``(x0, xd0, xf, xdf)``, shape (16,).
    """
    return np.concatenate([_row4("x0", x0), _row4("xd0", xd0), _row4("xf", xf), _row4("xdf", xdf)])


@dataclass(frozen=True, eq=False)
class CubicReference:
    r"""Cubic reference of :math:`X_c` on :math:`[t_0, t_f]`, eq. (21).

    Build with :meth:`from_boundary`. Evaluation outside :math:`[t_0, t_f]`
    extrapolates the cubics.

    Attributes
    ----------
    t0, tf
        Interval ends [s].
    boundary
        :math:`\mathcal{X}`, shape (16,), stacked by quantity (see the module docstring).
    coefficients
        :math:`\Psi \mathcal{X}`, shape (16,), stacked by component: ``coefficients[4 j + r]``
        is the ``r``-th time derivative of component ``j`` at ``t0``.
    """

    t0: float
    tf: float
    boundary: np.ndarray
    coefficients: np.ndarray

    @classmethod
    def from_boundary(
        cls,
        x0: np.ndarray,
        xd0: np.ndarray,
        xf: np.ndarray,
        xdf: np.ndarray,
        t0: float,
        tf: float,
    ) -> CubicReference:
        r"""Build the reference from its four boundary conditions.

        Parameters
        ----------
        x0, xd0
            :math:`X_c(t_0)` [rad] and :math:`\dot X_c(t_0)` [rad/s], shape (4,).
        xf, xdf
            :math:`X_c(t_f)` [rad] and :math:`\dot X_c(t_f)` [rad/s], shape (4,).
        t0, tf
            Interval ends [s], ``tf > t0``.

        Returns
        -------
        CubicReference
            The reference.

        Raises
        ------
        ParameterError
            If ``tf <= t0``.
        ProblemError
            If a boundary vector does not have shape (4,) or is not finite.
        """
        t0f, tff = _interval(t0, tf)
        X = stack_boundary(x0, xd0, xf, xdf)
        coeffs = boundary_inverse(t0f, tff) @ X
        X.flags.writeable = False
        coeffs.flags.writeable = False
        return cls(t0=t0f, tf=tff, boundary=X, coefficients=coeffs)

    def _evaluate(self, t: float | np.ndarray, derivative: int) -> np.ndarray:
        phi = cubic_basis(np.asarray(t, dtype=float) - self.t0, derivative)
        return phi @ self.coefficients.reshape(N_ACTUATED, 4).T

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """Evaluate the reference :math:`X_c(t)` [rad], shape ``t.shape + (4,)``."""
        return self._evaluate(t, 0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        r"""Evaluate the reference :math:`\dot X_c(t)` [rad/s], shape ``t.shape + (4,)``."""
        return self._evaluate(t, 1)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        r"""Evaluate the reference :math:`\ddot X_c(t)` [rad/s²], shape ``t.shape + (4,)``."""
        return self._evaluate(t, 2)


def torso_response(
    a: float, L0: np.ndarray, L2: np.ndarray, t0: float, tf: float
) -> tuple[np.ndarray, np.ndarray]:
    r"""Torso state at :math:`t_f` under perfect tracking of the cubic, eqs. (23)-(27).

    With :math:`\Theta = (q_1, \dot q_1)`, injecting (21) into (20) gives

    .. math::

        \ddot q_1 = a q_1 - L_0 \Phi(t) \Psi \mathcal{X} + L_2 \ddot\Phi(t) \Psi \mathcal{X},

    which corrects two typos of eq. (23) as printed,
    :math:`-(L_0 \Phi + L_2 \dot\Phi)\Psi\mathcal{X}`: the input of (20) is
    :math:`\ddot X_c`, not :math:`\dot X_c`, and it enters with a plus sign. Then, as in
    (24)-(27),

    .. math::

        \Theta(t_f) = \bar A\,\Theta(t_0) + \bar B\,\mathcal{X}, \quad
        \bar A = e^{A T}, \quad
        \bar B = \int_{t_0}^{t_f} e^{A (t_f - t)} B(t)\,dt, \quad
        A = \begin{pmatrix} 0 & 1 \\ a & 0 \end{pmatrix}, \quad T = t_f - t_0 .

    :math:`\bar B` is exact: :math:`B(t)` is a polynomial, :math:`B(t) = e_2 \varphi(s) R`
    with :math:`R \in \mathbb{R}^{4 \times 16}` and :math:`\varphi(s) = e_1^T e^{S s}`
    (``S`` the upper shift matrix), so by Van Loan's formula
    :math:`\int_0^T e^{A(T-s)} e_2 e_1^T e^{S s} ds` is the upper-right block of
    :math:`\exp\left(T \begin{pmatrix} A & e_2 e_1^T \\ 0 & S \end{pmatrix}\right)`.

    Parameters
    ----------
    a
        Coefficient of eq. (20) [1/s²].
    L0, L2
        Row vectors of eq. (20), shape (4,) each.
    t0, tf
        Interval ends [s], ``tf > t0``.

    Returns
    -------
    Abar : numpy.ndarray
        :math:`\bar A`, shape (2, 2).
    Bbar : numpy.ndarray
        :math:`\bar B`, shape (2, 16), acting on :math:`\mathcal{X}` stacked by quantity.

    Raises
    ------
    ParameterError
        If ``a`` is not finite or ``tf <= t0``.
    ProblemError
        If ``L0`` or ``L2`` does not have shape (4,) or is not finite.
    """
    a_f = float(a)
    if not np.isfinite(a_f):
        raise ParameterError("a", a, "must be finite [1/s²]")
    L0 = _row4("L0", L0)
    L2 = _row4("L2", L2)
    t0, tf = _interval(t0, tf)
    T = tf - t0
    Psi = boundary_inverse(t0, tf)
    # B(s) X = e_2 * sum_m phi_m(s) * (R[m] @ X), with phi = (1, s, s²/2, s³/6), because
    # Phi(s) = sum_m phi_m(s) kron(I, e_m^T) and Phiddot(s) = phi_0 kron(I, e_2^T)
    # + phi_1 kron(I, e_3^T).
    eye4 = np.eye(4)
    R = np.empty((4, BOUNDARY_DIM))
    for m in range(4):
        row = -np.kron(L0, eye4[m])
        if m < 2:
            row = row + np.kron(L2, eye4[m + 2])
        R[m] = row @ Psi
    A = np.array([[0.0, 1.0], [a_f, 0.0]])
    M = np.zeros((6, 6))
    M[:2, :2] = A
    M[1, 2] = 1.0  # e_2 e_1^T
    M[2:, 2:] = np.diag(np.ones(3), k=1)  # phi' = phi S
    E = scipy.linalg.expm(M * T)
    Abar = E[:2, :2].copy()
    Bbar = E[:2, 2:] @ R
    return Abar, Bbar


#: Index of the swing knee in Xc (conventions).
SWING_KNEE = 3


@dataclass(frozen=True, eq=False)
class StepReference:
    r"""The reference of one step: the cubic (21) plus a swing-knee bump.

    .. math:: X_c^{ref}(t) = \Phi(t)\Psi\mathcal{X} + b\,\sin^2(\pi t / t_f)\, e_{sw\,knee},

    The bump lifts the swing foot at mid-step (the paper is silent on clearance); it has
    zero value and rate at both ends, so the boundary conditions (22) still hold.

    Attributes
    ----------
    cubic
        The cubic of eq. (21) on ``[0, t_f]``.
    bump
        ``b`` [rad].
    """

    cubic: CubicReference
    bump: float

    @classmethod
    def between(
        cls, z_start: np.ndarray, z_final: np.ndarray, step_time: float, bump: float
    ) -> StepReference:
        """The reference from state ``Z(0)`` to ``Z^f`` (10,) each, over ``[0, t_f]``."""
        cubic = CubicReference.from_boundary(
            z_start[1:5], z_start[6:10], z_final[1:5], z_final[6:10], 0.0, step_time
        )
        return cls(cubic=cubic, bump=float(bump))

    def _bump(self, t: np.ndarray, derivative: int) -> np.ndarray:
        w = np.pi / self.cubic.tf
        b = self.bump
        if derivative == 0:
            return b * np.sin(w * t) ** 2
        if derivative == 1:
            return b * w * np.sin(2.0 * w * t)
        return 2.0 * b * w * w * np.cos(2.0 * w * t)

    def _with_bump(self, t: float | np.ndarray, derivative: int) -> np.ndarray:
        t_arr = np.asarray(t, dtype=float)
        out = np.array(self.cubic._evaluate(t_arr, derivative))
        out[..., SWING_KNEE] += self._bump(t_arr, derivative)
        return out

    def position(self, t: float | np.ndarray) -> np.ndarray:
        """``Xc_ref(t)`` [rad], shape ``t.shape + (4,)``."""
        return self._with_bump(t, 0)

    def velocity(self, t: float | np.ndarray) -> np.ndarray:
        """``Ẋc_ref(t)`` [rad/s]."""
        return self._with_bump(t, 1)

    def acceleration(self, t: float | np.ndarray) -> np.ndarray:
        """``Ẍc_ref(t)`` [rad/s²]."""
        return self._with_bump(t, 2)

    def torso_end_state(
        self, a: float, L0: np.ndarray, L2: np.ndarray, c0: float, theta0: np.ndarray
    ) -> np.ndarray:
        r"""``Θ(t_f) = (q_1, \dot q_1)(t_f)`` under perfect tracking, eqs. (23)–(27).

        The linear torso model (20), ``q̈1 = a q1 − L0·Xc + L2·Ẍc + c0``, driven by this
        reference from ``Θ(0) = theta0``. The cubic part is exact (Van Loan,
        :func:`torso_response`); the bump's is the variation-of-constants integral, by
        Gauss–Legendre quadrature on 64 nodes (the integrand is smooth; error < 1e-12).
        """
        tf = self.cubic.tf
        Abar, Bbar = torso_response(a, L0, L2, 0.0, tf)
        theta = Abar @ np.asarray(theta0, dtype=float) + Bbar @ self.cubic.boundary
        # constant drift c0 and the bump: ∫ e^{A(tf−s)} e_2 f(s) ds
        nodes, weights = np.polynomial.legendre.leggauss(64)
        s = 0.5 * tf * (nodes + 1.0)
        f = c0 - L0[SWING_KNEE] * self._bump(s, 0) + L2[SWING_KNEE] * self._bump(s, 2)
        r = math.sqrt(a) if a > 0 else 0.0
        tau = tf - s
        if r > 0.0:
            col = np.vstack([np.sinh(r * tau) / r, np.cosh(r * tau)])  # e^{Aτ} e_2
        else:
            col = np.vstack([tau, np.ones_like(tau)])
        theta += 0.5 * tf * (col * f) @ weights
        return theta
