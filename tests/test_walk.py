"""The paper's walk from rest on the full nonlinear model (issue: controller and walk)."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.app.walk import walk
from rabbit_pin.gait import GaitParameters


def _check_physics(w, gait, biped, friction_bound):
    s = w.summary
    assert s["status"] == "ok", s["failure"]
    assert len(s["steps"]) == w.requested_steps
    limits = biped.effort_limits
    torque = w.result.torque
    assert np.all(np.abs(torque) <= limits + 1e-9), np.abs(torque).max(axis=0)
    assert w.controller.stats.saturations == 0
    lam = w.result.contact_force
    assert np.all(lam[:, 0] > 0.0), "the stance foot must push on the ground"
    ratio = np.abs(lam[:, 1]) / lam[:, 0]
    assert ratio.max() <= friction_bound, ratio.max()
    for st in s["steps"]:
        assert st["min_swing_clearance"] > 0.005, st
    # feet never below the ground: the stance foot is pinned, and the swing foot reaches
    # the ground only at the located touchdown (event threshold ground_tolerance, 1 nm)
    tol = w.result.options.ground_tolerance
    assert w.result.swing_height.min() >= -tol * (1 + 1e-6)


@pytest.fixture(scope="module")
def default_walk(biped):
    return walk(biped, GaitParameters(), steps=10)


def test_default_walk_converges_to_a_cycle(default_walk, biped):
    w = default_walk
    gait = GaitParameters()
    # the default walk keeps the controller's margin everywhere, not only at samples
    _check_physics(w, gait, biped, friction_bound=gait.alpha * gait.mu0)
    errors = [st["cycle_error"] for st in w.summary["steps"]]
    assert errors[0] is None
    assert max(errors[5:]) < 1e-6, errors
    assert w.summary["mean_speed"] == pytest.approx(0.132, rel=0.02)
    assert w.controller.stats.softened == 0 and w.controller.stats.fallbacks == 0


def test_qp_is_set_up_once_per_size_and_updated(default_walk):
    """PIQP solves the dual of each QP (54) that has rows (one unknown per finite bound)
    and that the exact active-set start does not settle, with a solver per size set up
    once and updated at every later solve of that size; a QP without rows is the
    Cholesky solve alone (measured: 60 without rows, 165 settled, 9 set-ups, 18 updates)."""
    ws, stats = default_walk.controller.workspace, default_walk.controller.stats
    assert stats.exact_starts > 0
    assert (ws.setup_count + ws.update_count
            == stats.solves - stats.unconstrained - stats.exact_starts)
    assert ws.setup_count < ws.update_count, (ws.setup_count, ws.update_count)
    assert stats.polished == stats.solves  # every answer made exact on its active set


def test_default_walk_is_periodic_under_relabeling(default_walk):
    """Post-impact states of the last steps agree in stance-relative coordinates, while
    the true legs alternate."""
    steps = [s for s in default_walk.result.steps if s.ended_by_impact]
    a, b = steps[-2], steps[-1]
    np.testing.assert_allclose(a.z_post_impact, b.z_post_impact, atol=1e-6)
    assert a.stance_leg != b.stance_leg


@pytest.mark.parametrize(
    ("speed", "step_time"), [(0.10, 1.0), (0.20, 0.8)], ids=["0.10m/s-1.0s", "0.20m/s-0.8s"]
)
def test_other_gaits_walk(biped, speed, step_time):
    gait = GaitParameters(speed=speed, step_time=step_time)
    w = walk(biped, gait, steps=8)
    # alpha*mu0 = 0.48 is the controller's linearised margin; on the nonlinear model the
    # 0.20 m/s gait touches 0.48002 in its first step (0.10 m/s: 0.468). The physical
    # requirement is the cone mu0 (no slip), asserted here.
    _check_physics(w, gait, biped, friction_bound=gait.mu0)
    assert w.controller.stats.softened == 0 and w.controller.stats.fallbacks == 0
    assert w.summary["mean_speed"] == pytest.approx(speed, rel=0.02)
    assert w.summary["steps"][-1]["cycle_error"] < 1e-6


def test_literal_paper_reading_walks_only_at_the_robot_s_limits(biped, default_walk):
    """Post-impact speed forced to the mean speed (the literal (43)). Since the later
    instants are re-linearised along the plan it walks (it used to fail at the second
    impact, |λt|/λn = 7.5 at t = 2.42 s), but only at the robot's limits: in every step
    more than 90 % of the torque limit (measured 138-140 N·m, six times the derived gait's
    22 N·m) and the friction ratio at its bound αμ0 (0.4802, against 0.15)."""
    gait = GaitParameters(post_impact_speed=0.132)
    w = walk(biped, gait, steps=4)
    steps = w.summary["steps"]
    assert len(steps) == 4
    derived = max(st["max_abs_torque"] for st in default_walk.summary["steps"])
    for st in steps:
        assert st["max_abs_torque"] > 0.9 * float(biped.effort_limits.min()), st
        assert st["max_abs_torque"] > 5.0 * derived, st
        assert st["max_friction_ratio"] > gait.alpha * gait.mu0 - 1e-3, st


def test_other_biped_walks_without_code_changes(any_biped):
    w = walk(any_biped, GaitParameters(), steps=4)
    assert w.summary["status"] == "ok", w.summary["failure"]


def _torques_at_samples(w, step):
    """Joint torques at the start of every hold of ``step`` (the value each command
    starts with), in time order: (samples, 4)."""
    r, tau = w.result, w.controller.sample_time
    s = r.steps[step]
    rows = []
    for k in range(int(np.floor(s.duration / tau + 1e-9)) + 1):
        at = np.flatnonzero(np.abs(r.time - (s.start_time + k * tau)) < 1e-9)
        if at.size:  # the last sample recorded at that instant starts the new hold
            rows.append(r.torque[at[-1]])
    return np.array(rows)


def test_step_zero_is_smooth(default_walk):
    """From rest, the first step does not ring: its peak torque is at most twice the
    cycle's, and no torque changes sign at three consecutive samples."""
    steps = default_walk.summary["steps"]
    assert steps[0]["max_abs_torque"] <= 2.0 * steps[-1]["max_abs_torque"]
    U = _torques_at_samples(default_walk, 0)
    assert U.shape[0] >= default_walk.controller.N  # every hold of the step
    flips = np.sign(U[1:]) * np.sign(U[:-1]) < 0  # (samples - 1, 4)
    for j in range(4):
        run = longest = 0
        for flip in flips[:, j]:
            run = run + 1 if flip else 0
            longest = max(longest, run)
        assert longest < 3, (j, U[:, j])


def test_the_fast_torque_path_changes_nothing(biped):
    """The simulator calls ``torque_z`` (the law on the integrated Z) when a controller has
    it; hiding it (only the protocol's ``torque(q, v)``) gives the same record, bit for bit."""
    from rabbit_pin.controller import ChemoriController
    from rabbit_pin.scenario import standing_start
    from rabbit_pin.sim import simulate

    gait = GaitParameters()

    class ProtocolOnly:
        def __init__(self, inner):
            self.inner, self.sample_time = inner, inner.sample_time

        def start_step(self, *args):
            return self.inner.start_step(*args)

        def update(self, *args):
            return self.inner.update(*args)

        def torque(self, *args):
            return self.inner.torque(*args)

    records, protocol_calls = [], []
    for wrap in (lambda c: c, ProtocolOnly):
        ctl = ChemoriController(biped, gait)
        calls = [0]
        torque = ctl.torque

        def counted(*args, torque=torque, calls=calls):
            calls[0] += 1
            return torque(*args)

        ctl.torque = counted  # type: ignore[method-assign]
        _, q0, v0, stance = standing_start(ctl.dyn, gait)
        records.append(simulate(biped, wrap(ctl), q0, v0, stance, 2.0, max_steps=1))
        protocol_calls.append(calls[0])
    fast, slow = records
    # the fast path never goes through torque(q, v); the protocol-only one always does
    assert protocol_calls[0] == 0 and protocol_calls[1] > 100, protocol_calls
    for name in ("time", "q", "v", "torque", "contact_force"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_the_exact_start_leaves_the_walk_as_piqp_alone_gives_it(biped, monkeypatch):
    """The QPs that the exact active-set start solves (no PIQP call) have the minimiser
    PIQP's route reaches: both end in the same exact step on the same active set, so two
    steps walked either way agree to rounding (measured: bit for bit)."""
    import rabbit_pin.controller as controller

    fast = walk(biped, GaitParameters(), steps=2)
    monkeypatch.setattr(controller, "EXACT_START_ROUNDS", 0)
    piqp_only = walk(biped, GaitParameters(), steps=2)
    assert fast.controller.stats.exact_starts > 0
    assert piqp_only.controller.stats.exact_starts == 0
    assert fast.controller.stats.solves == piqp_only.controller.stats.solves
    a, b = fast.result, piqp_only.result
    np.testing.assert_allclose(a.touchdowns, b.touchdowns, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(a.z[-1], b.z[-1], rtol=0.0, atol=1e-12)


def test_min_swing_clearance_does_not_depend_on_the_output_grid(biped):
    # Step 0's smallest height over the middle half of the step is at an end of that window
    # (the foot still rising or already sinking there). It is interpolated at the end, not
    # read at the nearest sample, so the figure is the same on any output grid; checked on
    # a 0.5 ms grid, where linear interpolation between the recorded samples around the
    # end is within (0.5 ms)²·max|z̈|/8 of the height.
    from rabbit_pin.sim import SimulationOptions

    runs = {dt: walk(biped, GaitParameters(), steps=1,
                     options=SimulationOptions(output_step=dt)).result
            for dt in (0.005, 0.0037, 0.0005)}
    clear = {dt: r.steps[0].min_swing_clearance for dt, r in runs.items()}
    assert max(clear.values()) - min(clear.values()) <= 1e-9, clear
    fine = runs[0.0005]
    s = fine.steps[0]
    t, h = fine.time, fine.swing_height
    lo, hi = s.start_time + 0.25 * s.duration, s.start_time + 0.75 * s.duration
    inside = np.flatnonzero((t >= lo) & (t <= hi))
    at_end = {lo: np.interp(lo, t, h), hi: np.interp(hi, t, h)}
    lowest = min(at_end.values())
    assert lowest < h[inside].min()  # the window's minimum is at an end, between samples
    assert clear[0.0005] == pytest.approx(lowest, abs=1e-6)
    # ... which the 5 ms grid's samples alone miss by about a millimetre
    coarse = runs[0.005]
    t5 = coarse.time
    sampled = coarse.swing_height[(t5 >= lo) & (t5 <= hi)].min()
    assert sampled - clear[0.005] > 1e-4
