r"""Restartable embedded Runge–Kutta integrators with dense output, stepped one step at a time.

The simulator integrates one controller interval ``[t_k, t_{k+1}]`` at a time: the held
command, and so the torque, may jump at every sample. It asks its integrator for one
accepted step at a time (:meth:`Stepper.advance`), checks the event functions at the step's
end, locates their zero crossings on the step's dense output (:meth:`Stepper.dense`) and
records the output grid from it. Two integrators follow this protocol:

:class:`DOP853Stepper` (``"dop853"``, the default)
    The 8(5,3) pair of :mod:`rabbit_pin.sim.dop853` with its 7th-order dense output,
    written for this loop:

    * **a restart is one evaluation**: at a sample it evaluates ``f`` at the new start (the
      simulator needs that evaluation anyway, with the new command) and keeps the step
      size the last interval ended with. Only the first interval of a run estimates a
      first step (HNW II.4, one more evaluation);
    * **no sliver steps**: the steps of an interval are equal, ``h = (t_end − t)/n`` with
      the smallest ``n`` for which ``h`` is at most 1 % above the step-size controller's
      proposal, so an interval is never closed by a tiny last step;
    * **dense output on demand**: the three extra stages of the interpolant are evaluated
      only for a step in which an output sample falls or an event is located;
    * ``f(t₁, y₁)`` is evaluated before a step is accepted (it is the first stage of the
      next one), and a step whose stages or end derivative are not finite is rejected and
      retried shorter.

    Step-size control (HNW II.4, eq. 4.12–4.13): the error ``err`` of
    :mod:`rabbit_pin.sim.dop853` in the norm ``sc_i = atol + rtol·max(|y₀,i|, |y₁,i|)``,
    a step accepted when ``err ≤ 1``, and the next step ``h·min(6, max(0.2, 0.9·err^{-1/8}))``
    (no growth right after a rejection).

:class:`ScipyDOP853Stepper` (``"scipy-dop853"``)
    ``scipy.integrate.DOP853`` stepped the same way and restarted from scratch at every
    interval, as ``solve_ivp`` does. It is the independent reference of the accuracy
    tests and of the tolerance study in ``docs/simulator.md``; it costs about twice as many
    evaluations.

An integrator that cannot take any step past a time (the step size fell below the spacing
of floating-point numbers there) returns ``False`` from :meth:`~Stepper.advance` and says
why in :attr:`~Stepper.message`; the simulator decides whether that is a non-finite
state or an :class:`~rabbit_pin.exceptions.IntegrationError`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np
from scipy.integrate import DOP853 as _ScipyDOP853

from .dop853 import DOP853, N_STAGES, Tableau

#: ``f(t, y, out)``: writes the derivative into ``out``.
RhsInto = Callable[[float, np.ndarray, np.ndarray], None]
#: ``f(t, y) -> ẏ``.
Rhs = Callable[[float, np.ndarray], np.ndarray]

#: Step-size controller (HNW II.4, eq. 4.13): safety factor and bounds of ``h_new / h``.
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 6.0
#: An interval is done in one step when the proposed step is at most this much shorter.
STRETCH = 1.01


@dataclass
class IntegratorCounters:
    """What an integrator did (cumulative over a run).

    Attributes
    ----------
    evaluations
        Right-hand sides it evaluated (stages, end points, dense-output stages, first-step
        estimates).
    steps, rejected
        Accepted and rejected steps.
    restarts
        Restarts (one per controller interval, plus one where the touchdown is armed).
    dense_outputs
        Steps whose dense output was built.
    """

    evaluations: int = 0
    steps: int = 0
    rejected: int = 0
    restarts: int = 0
    dense_outputs: int = 0

    def to_dict(self) -> dict[str, int]:
        """Plain ``dict`` of the counters."""
        return asdict(self)


class Stepper(Protocol):
    """What the simulator needs from an integrator."""

    #: Name, as in :attr:`rabbit_pin.sim.SimulationOptions.integrator`.
    name: str
    #: Start and end of the last accepted step, and the state there.
    t_old: float
    t: float
    y: np.ndarray
    #: Why :meth:`advance` returned ``False``.
    message: str
    counters: IntegratorCounters

    def restart(self, t: float, y: np.ndarray) -> None:
        """Start (again) from ``(t, y)``; the right-hand side may have changed."""

    def advance(self, t_end: float) -> bool:
        """Take one accepted step towards ``t_end``; ``False`` when none can be taken.

        The step does not go beyond ``t_end``; ``t = t_end`` exactly when it gets there.
        """

    def dense(self, t: float) -> np.ndarray:
        """The dense output of the last accepted step at ``t_old ≤ t ≤ t``."""


def _rms(x: np.ndarray) -> float:
    return math.sqrt(float(x @ x) / x.size)


class DOP853Stepper:
    """The DOP853 pair, restartable at every controller sample (see the module docstring).

    Parameters
    ----------
    fun
        ``f(t, y, out)``; a non-finite ``out`` makes the step that asked for it rejected.
    n
        Size of ``y``.
    rtol, atol
        Tolerances of the error norm.
    tableau
        The Runge–Kutta tableau (:data:`rabbit_pin.sim.dop853.DOP853`).
    """

    name = "dop853"

    def __init__(
        self, fun: RhsInto, n: int, rtol: float, atol: float, tableau: Tableau = DOP853
    ) -> None:
        self._fun = fun
        self.rtol, self.atol = float(rtol), float(atol)
        self._A, self._c = tableau.A, tableau.c.tolist()
        self._e5, self._e3, self._D = tableau.e5, tableau.e3, tableau.D
        self._exponent = -1.0 / (tableau.estimator_order + 1)
        self._order = tableau.order
        self._K = np.zeros((self._A.shape[0], n))
        self.counters = IntegratorCounters()
        self.message = ""
        self.t_old = self.t = 0.0
        self.y = np.zeros(n)
        self._y_old = np.zeros(n)
        #: Proposed size of the next step [s]; ``None`` until the first step is estimated.
        self.h_next: float | None = None
        self._h = 0.0
        self._hA = self._A
        self._f = np.zeros(n)
        self._dense: np.ndarray | None = None

    def _eval(self, t: float, y: np.ndarray, out: np.ndarray) -> None:
        self.counters.evaluations += 1
        self._fun(t, y, out)

    def restart(self, t: float, y: np.ndarray) -> None:
        """Start from ``(t, y)``: one evaluation; the proposed step size is kept."""
        self.counters.restarts += 1
        self.t = self.t_old = float(t)
        self.y = np.array(y, dtype=float)
        self._f = np.empty_like(self.y)
        self._eval(self.t, self.y, self._f)
        self._dense = None

    def _initial_step(self, t_end: float) -> float:
        """First step size (HNW II.4, "starting step size"); one evaluation."""
        t, y, f = self.t, self.y, self._f
        sc = self.atol + self.rtol * np.abs(y)
        d0, d1 = _rms(y / sc), _rms(f / sc)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, t_end - t)
        f1 = np.empty_like(y)
        self._eval(t + h0, y + h0 * f, f1)
        d2 = _rms((f1 - f) / sc) / h0
        dmax = max(d1, d2)
        if not math.isfinite(dmax):
            return h0
        h1 = max(1e-6, h0 * 1e-3) if dmax <= 1e-15 else (0.01 / dmax) ** (1.0 / (self._order + 1))
        return min(100.0 * h0, h1)

    def advance(self, t_end: float) -> bool:
        """Take one accepted step towards ``t_end``; ``False`` if none can be taken.

        :attr:`message` then says why (the step size fell below the spacing of numbers).
        """
        t, y = self.t, self.y
        if not math.isfinite(sum(self._f.tolist())):
            self.message = f"the derivative is not finite at the start t = {t!r} s"
            return False
        if self.h_next is None:
            self.h_next = self._initial_step(t_end)
        K, A, c, fun = self._K, self._A, self._c, self._eval
        K[0] = self._f
        rejected = False
        while True:
            remaining = t_end - t
            n = max(1, math.ceil(remaining / (STRETCH * self.h_next)))
            h = remaining / n
            if h < 10.0 * (math.nextafter(t, math.inf) - t):
                self.message = (
                    f"the step size fell below the spacing of floating-point numbers at "
                    f"t = {t!r} s (no step can be taken past it)"
                )
                return False
            hA = h * A
            for i in range(1, N_STAGES):
                fun(t + c[i] * h, y + hA[i, :i] @ K[:i], K[i])
            y_new = y + hA[N_STAGES, :N_STAGES] @ K[:N_STAGES]
            err = self._error(h, y, y_new)
            if err <= 1.0:  # False for NaN
                fun(t + h, y_new, K[N_STAGES])
                if math.isfinite(sum(K[N_STAGES].tolist())):
                    break
                err = math.nan
            self.counters.rejected += 1
            factor = MIN_FACTOR if not math.isfinite(err) else SAFETY * err**self._exponent
            self.h_next = h * min(1.0, max(MIN_FACTOR, factor))
            rejected = True
        self.counters.steps += 1
        factor = MAX_FACTOR if err == 0.0 else SAFETY * err**self._exponent
        factor = min(MAX_FACTOR, max(MIN_FACTOR, factor))
        self.h_next = h * (min(1.0, factor) if rejected else factor)
        self.t_old, self._y_old = t, y
        self.t = t_end if n == 1 else t + h
        self.y = y_new
        self._f = K[N_STAGES].copy()
        self._h, self._hA = h, hA
        self._dense = None
        return True

    def _error(self, h: float, y: np.ndarray, y_new: np.ndarray) -> float:
        """The DOP853 error estimate, ``≤ 1`` for an accepted step (NaN if not finite)."""
        K = self._K[:N_STAGES]
        sc = self.atol + self.rtol * np.maximum(np.abs(y), np.abs(y_new))
        e5 = (self._e5 @ K) / sc
        e3 = (self._e3 @ K) / sc
        r5, r3 = float(e5 @ e5), float(e3 @ e3)
        denominator = r5 + 0.01 * r3
        if not denominator > 0.0:
            return 0.0 if denominator == 0.0 else math.nan
        return h * r5 / math.sqrt(denominator * y.size)

    def dense(self, t: float) -> np.ndarray:
        """The 7th-order dense output of the last step at ``t`` (built on first use)."""
        if self._dense is None:
            self._dense = self._build_dense()
        theta = (t - self.t_old) / self._h
        s = 1.0 - theta
        t2 = theta * theta
        w = np.array(
            [1.0, theta, theta * s, t2 * s, t2 * s * s, t2 * theta * s * s,
             t2 * theta * s**3, t2 * t2 * s**3]
        )  # fmt: skip
        return w @ self._dense

    def _build_dense(self) -> np.ndarray:
        """The three extra stages and the coefficients ``r_0 … r_7`` of the interpolant."""
        self.counters.dense_outputs += 1
        K, hA, h, t0, y0 = self._K, self._hA, self._h, self.t_old, self._y_old
        for i in range(N_STAGES + 1, K.shape[0]):
            self._eval(t0 + self._c[i] * h, y0 + hA[i, :i] @ K[:i], K[i])
        r = np.empty((8, y0.size))
        r[0] = y0
        r[1] = self.y - y0
        r[2] = h * K[0] - r[1]
        r[3] = r[1] - h * K[N_STAGES] - r[2]
        r[4:] = h * (self._D @ K)
        return r


class ScipyDOP853Stepper:
    """``scipy.integrate.DOP853``, restarted from scratch at every interval (the reference).

    Parameters
    ----------
    fun
        ``f(t, y) -> ẏ``.
    n
        Size of ``y``.
    rtol, atol
        Tolerances.
    """

    name = "scipy-dop853"

    def __init__(self, fun: Rhs, n: int, rtol: float, atol: float) -> None:
        self.counters = IntegratorCounters()

        def counted(t: float, y: np.ndarray) -> np.ndarray:
            self.counters.evaluations += 1
            return fun(t, y)

        self._fun = counted
        self.rtol, self.atol = float(rtol), float(atol)
        self.message = ""
        self.t_old = self.t = 0.0
        self.y = np.zeros(n)
        self._solver: Any = None
        self._bound = math.nan
        self._dense: Any = None

    def restart(self, t: float, y: np.ndarray) -> None:
        """Start from ``(t, y)``; the scipy solver is created at the next :meth:`advance`."""
        self.counters.restarts += 1
        self.t = self.t_old = float(t)
        self.y = np.array(y, dtype=float)
        self._solver = None

    def advance(self, t_end: float) -> bool:
        """One step of ``scipy.integrate.DOP853`` towards ``t_end``."""
        if self._solver is None or self._bound != t_end:
            self._solver = _ScipyDOP853(
                self._fun, self.t, self.y, t_end, rtol=self.rtol, atol=self.atol
            )
            self._bound = t_end
        solver = self._solver
        message = solver.step()
        if solver.status == "failed":
            self.message = " ".join(str(message).split()).rstrip(".")
            return False
        self.counters.steps += 1
        self.t_old, self.t, self.y = float(solver.t_old), float(solver.t), solver.y.copy()
        self._dense = None
        return True

    def dense(self, t: float) -> np.ndarray:
        """The scipy solver's dense output of the last step at ``t``."""
        if self._dense is None:
            self.counters.dense_outputs += 1
            self._dense = self._solver.dense_output()
        return np.asarray(self._dense(t), dtype=float)
