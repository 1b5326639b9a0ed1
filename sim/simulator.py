r"""The hybrid simulator: swing phases in minimal coordinates, impacts, relabeling, failures.

One run of :func:`simulate` alternates

1. **swing phases**, integrated in the controller state ``Z`` (eq. 41) with the stance
   foot pinned (:mod:`rabbit_pin.sim.swing`), one accepted step at a time by a DOP853
   integrator (:mod:`rabbit_pin.sim.integrator`, ``rtol = atol = options.tolerance``). The
   integration restarts at every controller sample ``t_step + k · sample_time``, where the
   held command — and so the torque — may jump;
2. **events** (:mod:`rabbit_pin.sim.events`), checked at the end of every step and located
   by Brent's method on the step's dense output: touchdown (at the true ground crossing
   ``z_sw = 0``, armed once the swing foot has risen above ``ground_tolerance``) or scuff,
   fall, stance lift-off, slip, torque beyond its limit, and the stretches at a torque
   limit; plus a non-finite state;
3. **impacts** at touchdown (:func:`rabbit_pin.impact.apply_impact`, eq. 34–36); a feasible
   impact is followed by the relabeling (eq. 4): the swing leg becomes the stance leg,
   pinned where it touched down, and ``controller.start_step`` is called;
4. **pushes** (``SimulationOptions.pushes``, :mod:`rabbit_pin.sim.pushes`): an impulse on
   the torso at a given time, where the integration stops like at an event (inside a
   controller interval) or before the controller's update (at a sample instant), the
   velocity jumping by the contact impulse solve with the stance foot held.

The plant is ``biped`` with ``SimulationOptions.joint_armature`` added to its mass matrix
(:func:`plant`) and ``joint_damping`` as viscous joint friction.

A failure stops the run and is returned in :attr:`WalkResult.failure`; it is not raised.
Errors of the *caller* (bad inputs, a controller that returns a malformed torque) are
raised: :class:`~rabbit_pin.exceptions.SimulationInputError`,
:class:`~rabbit_pin.exceptions.ControllerOutputError`; so is an integrator that stops with a
finite state (:class:`~rabbit_pin.exceptions.IntegrationError`), which is not an outcome of
the walk.

Every controller interval is recorded at both ends: its first sample carries the new
command, and the previous interval's last sample, at the same time and state, the old one.
The output grid inside an interval is recorded from the dense output of the steps.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq

import rabbit_pin
from rabbit_pin.conventions import z_from_state
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import IntegrationError, SimulationInputError, SimulationInputTypeError
from rabbit_pin.impact import apply_impact
from rabbit_pin.model import Biped
from rabbit_pin.torso_frames import TorsoFrames

from .controller import Controller
from .events import (
    EVENT_KIND,
    EventSet,
    Thresholds,
    at_limit_margin,
    beyond_limit_margin,
    check_point,
    describe,
)
from .failure import Failure
from .integrator import DOP853Stepper, ScipyDOP853Stepper, Stepper
from .options import SimulationOptions
from .pushes import PushResponse, push_response
from .pushes import describe as describe_push
from .recorder import Recorder
from .result import MAX_RECORD_SAMPLES, StepRecord, WalkResult
from .swing import NonFiniteStateError, PinnedSwingModel

#: Longest simulated time of one run [s]: the bound of ``rabbit_pin.app.walk``
#: (``MAX_WALK_DURATION``, 500 steps of the paper's gait). A run of this length at the
#: default output step and the paper's sample time records about 144 000 samples, well
#: inside a record's :data:`~rabbit_pin.sim.result.MAX_RECORD_SAMPLES`.
MAX_DURATION = 600.0

#: The initial stance foot must be this close to the ground [m].
INITIAL_CONTACT_TOLERANCE = 1e-9
#: ... and at most this fast [m/s].
INITIAL_VELOCITY_TOLERANCE = 1e-9

_CONTROLLER_METHODS = ("start_step", "update", "torque")
#: A controller interval that would end closer than this to ``duration`` is merged [s].
_MIN_INTERVAL = 1e-12
#: Brent's method on the dense output: ``|Δt| ≤ _ROOT_TOL · (1 + |t|)``.
_ROOT_TOL = 4 * np.finfo(float).eps


# --- input validation -------------------------------------------------------------------
def _check_controller(controller: Any) -> str:
    name = type(controller).__name__
    missing = [m for m in ("sample_time", *_CONTROLLER_METHODS) if not hasattr(controller, m)]
    if missing:
        raise SimulationInputTypeError(
            f"controller {name} lacks {', '.join(missing)}; a controller needs sample_time, "
            "start_step, update and torque (see rabbit_pin.sim.controller.Controller)"
        )
    not_callable = [m for m in _CONTROLLER_METHODS if not callable(getattr(controller, m))]
    if not_callable:
        raise SimulationInputTypeError(
            f"controller {name}: {', '.join(not_callable)} not callable"
        )
    st = controller.sample_time
    if isinstance(st, bool) or not isinstance(st, (int, float)):
        raise SimulationInputTypeError(
            f"controller {name}: sample_time={st!r} must be a number of seconds (int or "
            f"float), got {type(st).__name__}"
        )
    if not (math.isfinite(st) and st > 0):
        raise SimulationInputError(
            f"controller {name}: sample_time={st!r} must be a positive finite number [s]"
        )
    assert isinstance(controller, Controller)
    return name


def _check_vector(name: str, value: Any, n: int) -> np.ndarray:
    if np.iscomplexobj(value):  # NumPy would drop the imaginary part
        raise SimulationInputTypeError(f"{name} must be real: got complex values")
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise SimulationInputTypeError(
            f"{name} must be a numeric array of shape ({n},), got {type(value).__name__}"
        ) from None
    if arr.ndim == 0:  # None, or a single number
        raise SimulationInputTypeError(
            f"{name} must be a numeric array of shape ({n},), got {type(value).__name__}"
        )
    if arr.shape != (n,):
        raise SimulationInputError(f"{name} must have shape ({n},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise SimulationInputError(
            f"{name} contains NaN or infinite values at indices "
            f"{np.flatnonzero(~np.isfinite(arr)).tolist()}"
        )
    return arr


def _check_inputs(
    biped: Biped,
    controller: Any,
    q0: Any,
    v0: Any,
    stance: Any,
    duration: Any,
    options: Any,
    max_steps: Any,
) -> tuple[str, np.ndarray, np.ndarray, int, float]:
    if not isinstance(biped, Biped):
        raise SimulationInputTypeError(
            f"biped must be a rabbit_pin Biped, got {type(biped).__name__}"
        )
    if not isinstance(options, SimulationOptions):
        raise SimulationInputTypeError(
            f"options must be a SimulationOptions, got {type(options).__name__}"
        )
    name = _check_controller(controller)
    q = _check_vector("q0", q0, biped.nq)
    v = _check_vector("v0", v0, biped.nv)
    if isinstance(stance, bool) or not isinstance(stance, (int, np.integer)):
        raise SimulationInputTypeError(
            f"stance must be 0 or 1 (an int, the true leg index), got {type(stance).__name__} "
            f"{stance!r}"
        )
    if stance not in (0, 1):
        raise SimulationInputError(f"stance must be 0 or 1 (true leg index), got {stance!r}")
    if isinstance(duration, (np.integer, np.floating)):  # NumPy's numbers are numbers
        duration = float(duration)
    if isinstance(duration, bool) or not isinstance(duration, (int, float)):
        raise SimulationInputTypeError(
            f"duration={duration!r} must be a positive finite time [s] (int or float), got "
            f"{type(duration).__name__}"
        )
    if not math.isfinite(duration) or duration <= 0:
        raise SimulationInputError(f"duration={duration!r} must be a positive finite time [s]")
    if duration > MAX_DURATION:
        raise SimulationInputError(
            f"duration={duration!r} s is more than the {MAX_DURATION:g} s a run may last; "
            "simulate a shorter time (split a longer walk into runs)"
        )
    samples = duration / options.output_step + 2.0 * duration / float(controller.sample_time)
    if samples > MAX_RECORD_SAMPLES:
        raise SimulationInputError(
            f"duration={duration!r} s would record about {samples:.3g} samples (output_step "
            f"{options.output_step:g} s, sample_time {float(controller.sample_time):g} s), more "
            f"than the {MAX_RECORD_SAMPLES} a record may have; use a larger output_step or a "
            "shorter duration"
        )
    if options.pushes and options.pushes[-1][0] >= duration:
        t_last = options.pushes[-1][0]
        raise SimulationInputError(
            f"SimulationOptions.pushes: a push at t = {t_last!r} s is not within the run "
            f"(0, {duration!r}) s; push before the end of the run or simulate longer"
        )
    if max_steps is not None and (
        isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer))
    ):
        raise SimulationInputTypeError(
            f"max_steps={max_steps!r} must be None or an integer ≥ 1, got "
            f"{type(max_steps).__name__}"
        )
    if max_steps is not None and max_steps < 1:
        raise SimulationInputError(f"max_steps={max_steps!r} must be None or an integer ≥ 1")
    dyn = BipedDynamics(biped)
    st = int(stance)
    foot = dyn.foot_position(q, st)
    if abs(foot[1]) > INITIAL_CONTACT_TOLERANCE:
        raise SimulationInputError(
            f"initial state not in single support: stance foot (leg {st}) at height "
            f"{foot[1]:.3e} m, must be on the ground (|z| ≤ {INITIAL_CONTACT_TOLERANCE:g} m); "
            "build the state with rabbit_pin.sim.pinned_initial_state"
        )
    foot_v = dyn.foot_velocity(q, v, st)
    if np.linalg.norm(foot_v) > INITIAL_VELOCITY_TOLERANCE:
        raise SimulationInputError(
            f"initial velocity moves the stance foot (leg {st}) at {foot_v} m/s; it must be "
            f"still (|ṗ| ≤ {INITIAL_VELOCITY_TOLERANCE:g} m/s); use v0 = K'(Z1)·Z2 "
            "(rabbit_pin.sim.pinned_initial_state)"
        )
    swing_z = dyn.foot_position(q, 1 - st)[1]
    if swing_z < -options.ground_tolerance:
        raise SimulationInputError(
            f"initial swing foot (leg {1 - st}) is {-swing_z:.3e} m below the ground"
        )
    torso = TorsoFrames(biped)
    height, i = torso.lowest_at(biped, q)
    if height < -options.ground_tolerance:
        raise SimulationInputError(
            f"initial state puts frame {torso.names[i]!r}, rigidly attached to the torso, "
            f"{-height:.3e} m below the ground: only the feet may touch it (a locked chain "
            "must be locked clear of the ground)"
        )
    return name, q, v, st, float(duration)


@dataclass
class _Step:
    """Bookkeeping of the step in progress."""

    index: int
    start_time: float
    stance: int
    z_start: np.ndarray
    first_row: int
    saturated: bool = False
    #: Whether the touchdown is armed: the swing foot has been above ``ground_tolerance``.
    armed: bool = False
    #: Time spent at a torque limit so far [s], and the start of the current stretch.
    at_limit: float = 0.0
    at_limit_since: float | None = None

    def enter_limit(self, t: float) -> None:
        """A torque reaches its limit at ``t`` (no-op if one already is)."""
        if self.at_limit_since is None:
            self.at_limit_since = t

    def leave_limit(self, t: float) -> None:
        """No torque is at its limit from ``t`` on (no-op if none was)."""
        if self.at_limit_since is not None:
            self.at_limit += t - self.at_limit_since
            self.at_limit_since = None


#: Result of one controller interval: ``("interval", t1, Z(t1))`` when it ran to its end,
#: ``("touchdown", t, Z⁻)`` at a swing-foot ground crossing, ``None`` after a failure.
_Outcome = tuple[str, float, np.ndarray] | None


# --- the run ----------------------------------------------------------------------------
class _Run:
    """One simulation: the integration loop and its records."""

    def __init__(
        self,
        biped: Biped,
        controller: Controller,
        controller_name: str,
        options: SimulationOptions,
    ) -> None:
        self.biped = biped
        self.controller = controller
        self.name = controller_name
        self.options = options
        self.tau = float(controller.sample_time)
        self.swing = PinnedSwingModel(biped, options.joint_damping)
        self.dyn = BipedDynamics(biped)
        self.thr = Thresholds.from_options(biped, options)
        self.fail_on_torque = options.torque_policy == "fail"
        self.events = {
            armed: EventSet(self.thr, self.fail_on_torque, armed) for armed in (False, True)
        }
        self.stepper = _stepper(options, self.swing)
        self.rec = Recorder(biped, self.swing)
        self.steps: list[StepRecord] = []
        self.touchdowns: list[tuple[float, float, float, float]] = []
        self.failure: Failure | None = None
        #: Pushes not applied yet, ``(t, Px, Pz)`` in time order, and the applied ones'
        #: rows ``(t, Px, Pz, Λn, Λt)``.
        self.pending = list(options.pushes)
        self.pushes: list[tuple[float, float, float, float, float]] = []

    # --- helpers -----------------------------------------------------------------------
    def _grid(self, t0: float, t1: float) -> np.ndarray:
        """Output grid times ``j·h`` strictly inside ``(t0, t1)``."""
        h = self.options.output_step
        j = np.arange(math.floor(t0 / h), math.ceil(t1 / h) + 1)
        tg = j * h
        return tg[(tg > t0) & (tg < t1)]

    def _install(self, command: Any) -> None:
        ctrl = self.controller

        def law(t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
            return ctrl.torque(t, q, v, stance, command)

        z_law = None
        torque_z = getattr(ctrl, "torque_z", None)
        if callable(torque_z):
            sw = self.swing

            def z_law(t: float, z: np.ndarray) -> np.ndarray:
                return torque_z(t, z, sw.stance, command)

        self.swing.set_torque_law(law, type(ctrl).__name__, saturate=not self.fail_on_torque,
                                  z_law=z_law)

    def _next_push(self) -> float:
        """Time of the next push not applied yet [s] (``inf`` when there is none)."""
        return self.pending[0][0] if self.pending else math.inf

    def _push_response(self, z: np.ndarray) -> PushResponse:
        """The velocity jump of the next push at the state ``z`` (the configuration counts)."""
        q, _ = self.swing.state(z)
        return push_response(self.dyn, q, self.swing.stance, self.pending[0][1:])

    def _apply_push(
        self, step: _Step, t: float, z: np.ndarray, response: PushResponse
    ) -> np.ndarray | None:
        """Apply the next push at ``(t, z)``: its row, the check of ``Λ``, the new ``Z``.

        Returns ``None`` (a failure) when the stance foot cannot hold the push.
        """
        _, px, pz = self.pending.pop(0)
        lam_n, lam_t = (float(x) for x in response.contact_impulse)
        self.pushes.append((t, px, pz, lam_n, lam_t))
        kind = response.holds(self.thr.mu0)
        if kind is not None:
            self._fail(kind, t, step, describe_push(kind, t, (px, pz), response, self.thr.mu0))
            return None
        if not np.any(response.dv):  # a zero impulse: nothing moves, bit for bit
            return z
        q, v = self.swing.state(z)
        return z_from_state(self.biped, q, v + response.dv, self.swing.stance)

    def _pushes_at_sample(self, step: _Step, t: float, z: np.ndarray) -> np.ndarray | None:
        """Apply the pushes due at the sample instant ``t``, before the controller's update.

        The previous interval's last sample (the old command) and the next interval's first
        (the new command) are the two sides of such a push; no other sample is recorded.
        """
        while self.pending and self.pending[0][0] <= t:
            pushed = self._apply_push(step, t, z, self._push_response(z))
            if pushed is None:
                return None
            z = pushed
        return z

    def _fail(self, kind: str, t: float, step: _Step, message: str) -> None:
        self.failure = Failure(kind=kind, time=float(t), step=step.index, message=message)
        step.leave_limit(t)  # a stretch at a torque limit ends with the run
        self._close_step(step, t)

    def _close_step(
        self,
        step: _Step,
        t_end: float,
        impact: dict[str, np.ndarray] | None = None,
    ) -> None:
        duration = float(t_end - step.start_time)
        stats = self.rec.step_statistics(step.first_row, step.start_time, duration)
        imp = impact or {}
        self.steps.append(
            StepRecord(
                index=step.index,
                start_time=step.start_time,
                duration=duration,
                stance_leg=step.stance,
                z_post_impact_start=step.z_start,
                z_pre_impact=imp.get("z_pre"),
                z_post_impact=imp.get("z_post"),
                q_pre=imp.get("q_pre"),
                v_pre=imp.get("v_pre"),
                v_post=imp.get("v_post"),
                impulse=imp.get("impulse"),
                torque_saturated=step.saturated,
                time_at_torque_limit=step.at_limit,
                **stats,
            )
        )

    def _integration_error(self, step: _Step, t0: float, t1: float, message: str) -> NoReturn:
        """Raise :class:`IntegrationError`: the integrator cannot take a step.

        Only for a *finite* last evaluation of the right-hand side; a non-finite one is a
        ``"non-finite"`` failure, handled by the caller.
        """
        sw = self.swing
        t, z = float(sw.last_t), np.array(sw.last_z, dtype=float)
        sw.evaluate(t, z)  # cached: the last evaluation, which succeeded
        raise IntegrationError(
            t,
            step.index,
            f"the {self.stepper.name} integrator stopped at t ≈ {t:.12g} s in step "
            f"{step.index} (interval [{t0:.12g}, {t1:.12g}] s): {message}; the state is "
            f"finite there (max|Z| = {np.max(np.abs(z)):.3g}, max|Z̈| = "
            f"{np.max(np.abs(sw.zdd)):.3g}, max|u| = {np.max(np.abs(sw.u)):.3g} N·m), so "
            "the torque law is not smooth inside the sample interval or the motion diverges",
        )

    # --- main loop ---------------------------------------------------------------------
    def run(
        self, q0: np.ndarray, v0: np.ndarray, stance: int, duration: float, max_steps: int | None
    ) -> tuple[str, float]:
        """Integrate until ``duration``, ``max_steps`` touchdowns or a failure.

        Returns the stop reason and the ground point of the initial stance foot.
        """
        sw, ctrl, rec, thr = self.swing, self.controller, self.rec, self.thr
        foot_x0 = float(self.dyn.foot_position(q0, stance)[0])
        z = z_from_state(self.biped, q0, v0, stance)
        sw.set_phase(stance, foot_x0)
        t = 0.0
        q, v = sw.state(z)
        ctrl.start_step(0, t, q, v, stance)
        step = _Step(0, t, stance, z.copy(), len(rec))
        while True:  # one iteration per step
            k = 0
            while True:  # one iteration per controller sample
                pushed = self._pushes_at_sample(step, t, z)
                if pushed is None:
                    return "failure", foot_x0
                z = pushed
                q, v = sw.state(z)
                command = ctrl.update(k, t, q, v, sw.stance)
                self._install(command)
                # Every interval starts with a sample of the new command; the previous
                # interval ended with one of the old command at the same time.
                rec.sample(t, z)
                try:
                    bad = check_point(sw, t, z, thr, self.fail_on_torque)
                except NonFiniteStateError as exc:
                    self._fail("non-finite", t, step, str(exc))
                    return "failure", foot_x0
                if bad is not None:
                    self._fail(bad[0], t, step, bad[1])
                    return "failure", foot_x0
                if k == 0:
                    step.armed = bool(sw.swing_foot[1] > thr.ground_tolerance)
                if beyond_limit_margin(sw) < 0:
                    step.saturated = True
                t1 = step.start_time + (k + 1) * self.tau
                if t1 > duration - _MIN_INTERVAL:
                    t1 = duration  # no sliver of an interval before the end
                outcome = self._interval(step, t, t1, z)
                if outcome is None:
                    return "failure", foot_x0
                what, t, z = outcome
                if what == "interval":
                    if t >= duration:
                        self._close_step(step, t)
                        return "duration", foot_x0
                    k += 1
                    continue
                # --- a ground crossing of the swing foot at t ----------------------------
                post = self._touchdown(step, t, z)
                if post is None:
                    return "failure", foot_x0
                z, new_stance = post
                q, v = sw.state(z)
                ctrl.start_step(step.index + 1, t, q, v, new_stance)
                at_max = max_steps is not None and len(self.touchdowns) >= max_steps
                if at_max or t >= duration - _MIN_INTERVAL:
                    self._install(ctrl.update(0, t, q, v, new_stance))
                    rec.sample(t, z)
                    return ("max_steps" if at_max else "duration"), foot_x0
                step = _Step(step.index + 1, t, new_stance, z.copy(), len(rec))
                break

    def _interval(self, step: _Step, t: float, t1: float, z: np.ndarray) -> _Outcome:
        """Integrate one controller interval ``[t, t1]`` with the installed command.

        Records the output grid inside the interval and the end point (with this
        interval's command), or the event point. The interval is split where the swing
        foot first rises above ``ground_tolerance`` (the touchdown gets armed there).
        """
        sw, rec, st = self.swing, self.rec, self.stepper
        events = self.events[step.armed]
        grid = self._grid(t, t1).tolist()
        gi = 0  # next grid time to record
        st.restart(t, z)
        sw.evaluate(t, z)  # cached: the interval start, checked by check_point
        g_old = events.values(sw, z)
        if at_limit_margin(sw) < 0:
            step.enter_limit(t)
        while True:  # one iteration per accepted step
            sw.non_finite = None
            try:
                ok = st.advance(t1)
            except NonFiniteStateError as exc:  # the safety net of the right-hand side
                self._fail("non-finite", exc.t, step, f"{exc} (inside the integration)")
                return None
            if not ok:
                bad = sw.non_finite
                if bad is None:
                    self._integration_error(step, t, t1, st.message)
                rec.sample(bad.t, bad.z)
                self._fail(
                    "non-finite",
                    bad.t,
                    step,
                    f"{bad}: the integrator cannot take any step past this time",
                )
                return None
            t_b = st.t
            # A push inside this step (one at t1 is applied at the next sample): the step
            # is cut there, like an event, unless the push moves nothing (a zero impulse).
            t_p, z_p = self._next_push(), st.y
            push: PushResponse | None = None
            if t_p < t1 and t_p <= t_b:
                z_p = st.y.copy() if t_p == t_b else st.dense(t_p)
                push = self._push_response(z_p)
            cut = push is not None and bool(np.any(push.dv))
            t_end, z_end = (t_p, z_p) if cut else (t_b, st.y)
            try:
                sw.evaluate(t_end, z_end)  # cached at t_b: the step's last evaluation
                g_new = events.values(sw, z_end)
                stop = self._step_events(step, events, g_old, g_new, t_end)
            except NonFiniteStateError as exc:  # on the dense output
                self._fail("non-finite", exc.t, step, f"{exc} (inside the integration)")
                return None
            if push is not None and (stop is None or stop[0] >= t_p):
                gi = self._record_grid(grid, gi, t_p, inclusive=False)
                rec.sample(t_p, z_p)  # before the push, with the held command
                if cut:
                    step.leave_limit(t_p)
                pushed = self._apply_push(step, t_p, z_p, push)
                if pushed is None:
                    return None
                rec.sample(t_p, pushed)  # after it, with the same command
                if cut:  # a new state: check it, and integrate on from it
                    try:
                        bad = check_point(sw, t_p, pushed, self.thr, self.fail_on_torque)
                    except NonFiniteStateError as exc:
                        self._fail("non-finite", t_p, step, str(exc))
                        return None
                    if bad is not None:
                        self._fail(bad[0], t_p, step, f"{bad[1]} (right after the push)")
                        return None
                    if beyond_limit_margin(sw) < 0:
                        step.saturated = True
                    st.restart(t_p, pushed)
                    g_old = events.values(sw, pushed)
                    if at_limit_margin(sw) < 0:
                        step.enter_limit(t_p)
                    continue
            if stop is None:
                # the interval's end is recorded after the grid up to it, but taken first,
                # while the workspace still holds the integrator's last stage there
                end = rec.row(t1, st.y) if t_b >= t1 else None
                gi = self._record_grid(grid, gi, t_b, inclusive=True)
                if end is not None:
                    step.leave_limit(t1)
                    rec.append(end)
                    return "interval", t1, st.y.copy()
                g_old = g_new
                continue
            t_stop, name = stop[0], events.events[stop[1]].name
            # the swing-clear point is not recorded: the grid up to it is, as at an interval end
            gi = self._record_grid(grid, gi, t_stop, inclusive=name == "swing-clear")
            z_e = st.y.copy() if t_stop == t_b else st.dense(t_stop)
            step.leave_limit(t_stop)
            try:
                sw.evaluate(t_stop, z_e)
            except NonFiniteStateError as exc:
                rec.sample(t_stop, z_e)
                self._fail("non-finite", t_stop, step, str(exc))
                return None
            if name == "swing-clear":  # arm the touchdown and go on from there
                step.armed = True
                events = self.events[True]
                st.restart(t_stop, z_e)
                g_old = events.values(sw, z_e)
                if at_limit_margin(sw) < 0:
                    step.enter_limit(t_stop)
                continue
            rec.sample(t_stop, z_e)
            if name != "swing-ground":
                self._fail(EVENT_KIND[name], t_stop, step, describe(name, sw, z_e, self.thr, True))
                return None
            return "touchdown", t_stop, z_e

    def _record_grid(self, grid: list[float], gi: int, t_end: float, inclusive: bool) -> int:
        """Record the grid times ``grid[gi:]`` up to ``t_end`` of the last step; next index."""
        st = self.stepper
        while gi < len(grid) and (grid[gi] <= t_end if inclusive else grid[gi] < t_end):
            tg = grid[gi]
            self.rec.sample(tg, st.y if tg == st.t else st.dense(tg))
            gi += 1
        return gi

    def _step_events(
        self,
        step: _Step,
        events: EventSet,
        g_old: list[float],
        g_new: list[float],
        t_end: float,
    ) -> tuple[float, int] | None:
        """Locate the events that fired in the last step up to ``t_end``; the first terminal one.

        ``t_end`` is the step's end, or a push inside it where the step is cut (``g_new``
        is then the value there). Non-terminal events located before the terminal one are
        applied: the saturation flag (policy ``"saturate"``) and the start or end of a
        stretch at a torque limit.
        """
        st = self.stepper
        fired = [
            i for i, e in enumerate(events.events) if e.crosses(g_old[i], g_new[i])
        ]
        if not fired:
            return None
        t_a, t_b = st.t_old, t_end
        roots = sorted((self._locate(events, i, t_a, t_b, g_old[i], g_new[i]), i) for i in fired)
        for t_e, i in roots:
            event = events.events[i]
            if event.terminal:
                return t_e, i
            if i == events.index["torque-limit"]:
                step.saturated = True
            elif g_new[i] < g_old[i]:  # torque-at-limit: into the band at the limit
                step.enter_limit(t_e)
            else:
                step.leave_limit(t_e)
        return None

    def _locate(
        self, events: EventSet, i: int, t_a: float, t_b: float, g_a: float, g_b: float
    ) -> float:
        """Root of event ``i`` on the dense output of the last step, between ``t_a`` and ``t_b``."""
        sw, st = self.swing, self.stepper

        def g(t: float) -> float:
            if t == t_a:
                return g_a
            if t == t_b:
                return g_b
            z = st.dense(t)
            sw.evaluate(t, z)
            return events.value(i, sw, z)

        if g_a == 0.0:
            return t_a
        return float(brentq(g, t_a, t_b, xtol=_ROOT_TOL, rtol=_ROOT_TOL))

    def _touchdown(self, step: _Step, t: float, z_e: np.ndarray) -> tuple[np.ndarray, int] | None:
        """Classify the ground crossing, apply the impact and relabel; ``None`` on failure."""
        sw, thr = self.swing, self.thr
        x_sw, z_sw = (float(c) for c in sw.swing_foot)
        ahead = x_sw - sw.foot_x
        leg = 1 - step.stance
        if not step.armed:
            self._fail(
                "scuff",
                t,
                step,
                f"swing foot (leg {leg}) went {thr.ground_tolerance:g} m below the ground "
                f"{ahead:.4f} m ahead of the stance foot without having lifted off in this "
                f"step (never above ground_tolerance = {thr.ground_tolerance:g} m)",
            )
            return None
        if ahead <= thr.min_step_length:
            self._fail(
                "scuff",
                t,
                step,
                f"swing foot (leg {leg}) hit the ground {abs(ahead):.4g} m "
                f"{'ahead of' if ahead >= 0.0 else 'behind'} the stance foot, not more than "
                f"min_step_length = {thr.min_step_length:.4g} m ahead",
            )
            return None
        q_pre, v_pre = sw.q.copy(), sw.v.copy()
        res = apply_impact(self.dyn, q_pre, v_pre, step.stance, thr.mu0)
        if not res.feasible:
            reasons = []
            if not res.lifts_off:
                reasons.append(
                    f"lift-off condition (eq. 35) fails: the old stance foot (leg "
                    f"{step.stance}) does not lift off, ż⁺ = {res.old_stance_velocity[0]:.3e} "
                    "m/s < 0"
                )
            if not res.in_friction_cone:
                lam_n, lam_t = (float(x) for x in res.impulse)
                ratio = f"|λt|/λn = {abs(lam_t) / lam_n:.4g}" if lam_n > 0 else "λn ≤ 0"
                reasons.append(
                    f"friction-cone condition (eq. 36) fails: impulse (λn, λt) = "
                    f"({lam_n:.4g}, {lam_t:.4g}) N·s, {ratio}, outside the cone "
                    f"μ0 = {thr.mu0:g}"
                )
            self._fail("infeasible-impact", t, step, "impact infeasible: " + "; ".join(reasons))
            return None
        new_stance = res.new_stance
        z_post = z_from_state(self.biped, q_pre, res.v_plus, new_stance)
        self.touchdowns.append((t, float(new_stance), x_sw, z_sw))
        self._close_step(
            step,
            t,
            {
                "z_pre": z_e,
                "z_post": z_post,
                "q_pre": q_pre,
                "v_pre": v_pre,
                "v_post": res.v_plus,
                "impulse": res.impulse,
            },
        )
        sw.set_phase(new_stance, x_sw)
        return z_post, new_stance


def plant(biped: Biped, options: SimulationOptions) -> Biped:
    """The simulated robot: ``biped``, with ``options.joint_armature`` on its joints.

    The armature (reflected rotor inertia [kg·m²], joint order ``(hip₀, knee₀, hip₁,
    knee₁)``) goes into a copy of the Pinocchio model (``model.armature``), whose CRBA adds
    it to the joint-space mass matrix of the swing dynamics, the impact map and the push
    solve. Without armature the biped itself is returned (its model is not copied).
    """
    if not any(options.joint_armature):
        return biped
    model = pin.Model(biped.model)
    armature = np.array(model.armature, dtype=float)
    a, b = biped.legs
    armature[[a.hip_v, a.knee_v, b.hip_v, b.knee_v]] += options.joint_armature
    model.armature = armature
    return dataclasses.replace(biped, model=model)


def _stepper(options: SimulationOptions, swing: PinnedSwingModel) -> Stepper:
    """The integrator of ``options.integrator`` on the swing-phase right-hand side."""
    tol = options.tolerance
    if options.integrator == "scipy-dop853":
        return ScipyDOP853Stepper(swing.rhs, swing.zdd.size * 2, tol, tol)
    return DOP853Stepper(swing.rhs_into, swing.zdd.size * 2, tol, tol)


def simulate(
    biped: Biped,
    controller: Controller,
    q0: np.ndarray,
    v0: np.ndarray,
    stance: int,
    duration: float,
    options: SimulationOptions | None = None,
    max_steps: int | None = None,
) -> WalkResult:
    """Simulate a walk of ``biped`` under ``controller`` from ``(q0, v0)``.

    Parameters
    ----------
    biped
        The model. The simulated robot is this one with ``options.joint_armature`` on its
        joints (:func:`plant`) and ``options.joint_damping`` as viscous joint friction;
        the controller knows neither unless it was built for them.
    controller
        Any object following :class:`rabbit_pin.sim.controller.Controller`. ``torque`` may be
        called any number of times, at any time inside the current sample interval and not in time
        order (integrator stages, root finding, output samples): it must be a function of
        its arguments and of the held command only.
    q0, v0
        Initial Pinocchio state (true legs). The stance foot must be on the ground and
        still (to 1e-9 m and 1e-9 m/s); :func:`rabbit_pin.sim.pinned_initial_state` builds
        one from ``Z``.
    stance
        True index of the initial stance leg, 0 or 1.
    duration
        Time to simulate [s], at most :data:`MAX_DURATION` (600 s).
    options
        Numerical and physical settings; ``SimulationOptions()`` by default.
    max_steps
        Stop right after this many touchdowns (the post-impact sample is recorded and the
        controller has been told of the new step, but it is not integrated), or ``None``.

    Returns
    -------
    WalkResult
        Trajectories, step records, and the failure if the walk stopped early.

    Raises
    ------
    SimulationInputTypeError
        An argument of the wrong type (also a ``TypeError``): a ``biped`` that is not a
        :class:`~rabbit_pin.model.Biped`, options that are not a
        :class:`SimulationOptions`, a controller without the protocol members, a state
        that is not a numeric array, a ``stance``, ``duration`` or ``max_steps`` that is
        not a number of the right kind.
    SimulationInputError
        A non-finite or wrongly shaped state, a stance foot off the ground or moving, a
        stance not in {0, 1}, a non-positive duration or one beyond :data:`MAX_DURATION`
        (or whose record would exceed
        :data:`~rabbit_pin.sim.result.MAX_RECORD_SAMPLES` samples), a non-positive
        ``sample_time``, ``max_steps`` below 1.
    ControllerOutputError
        ``controller.torque`` returned something other than a finite (4,) array.
    IntegrationError
        The integrator stopped although the state and its derivative were finite (a torque
        law that is not smooth inside a sample interval, or a diverging motion).
    """
    opts = SimulationOptions() if options is None else options
    name, q, v, st, dur = _check_inputs(
        biped, controller, q0, v0, stance, duration, opts, max_steps
    )
    run = _Run(plant(biped, opts), controller, name, opts)
    reason, foot_x0 = run.run(q, v, st, dur, max_steps)
    metadata = {
        "urdf": str(biped.urdf),
        "urdf_sha256": biped.urdf_sha256,
        "robot": biped.name,
        # how the URDF was reduced to this biped, so that load_record_robot loads it again
        "locked": [[name, float(value)] for name, value in biped.locked],
        "feet": [leg.foot_frame_name for leg in biped.legs],
        "dropped": list(biped.dropped),
        "options": opts.to_dict(),
        "controller": name,
        "sample_time": float(controller.sample_time),
        "duration": dur,
        "max_steps": None if max_steps is None else int(max_steps),
        "initial_stance": st,
        "initial_foot_x": foot_x0,
        "stop_reason": reason,
        "integrator": {
            "name": run.stepper.name,
            **run.stepper.counters.to_dict(),
            "model_evaluations": run.swing.evaluations,
        },
        "rabbit_pin_version": rabbit_pin.__version__,
    }
    return WalkResult(
        **run.rec.arrays(),
        touchdowns=np.array(run.touchdowns, dtype=float).reshape(-1, 4),
        pushes=np.array(run.pushes, dtype=float).reshape(-1, 5),
        steps=run.steps,
        failure=run.failure,
        metadata=metadata,
    )
