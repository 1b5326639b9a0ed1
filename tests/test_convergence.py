"""Gaits of issue #8 that used to fail or converge slowly, and the two fixes behind them.

* The later sample instants are linearised along the plan: with the rolling refresh that
  never rolled, they kept the linearisation of the step's first plan (0.17 rad off in the
  default cycle, 0.7 rad at 0.25 m/s), and the return map at 0.20 m/s had an eigenvalue
  of -0.73 (now -0.016).
* The next hold is constrained at its interior collocation points: a plan touching a bound
  at an instant no longer dips below it inside the next hold, which the next sample had to
  undo with a jump of its input (60-166 rad/s²). The torso-COM −2 cm robot of
  ``tests/test_gait_cases.py`` alternated two steps without it (cycle error 1.5e-2).

The walks are checked on the dense record, as issue #8 asks: friction within αμ0 + 1e-3,
λn ≥ λ_min − 1e-3 m g, every torque within its limit, every joint within its range.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_gait_cases import check_dense_record

from rabbit_pin.app.walk import walk
from rabbit_pin.controller import REFRESH_TOLERANCE, ChemoriController
from rabbit_pin.conventions import state_from_z
from rabbit_pin.gait import GaitParameters

STEPS = 20


def _walks_and_converges(w, biped, gait) -> None:
    s = w.summary
    assert s["status"] == "ok", s["failure"]
    assert len(s["steps"]) == STEPS
    stats = w.controller.stats
    assert stats.softened == 0 and stats.fallbacks == 0 and stats.saturations == 0
    check_dense_record(w, gait, biped)
    errors = [st["cycle_error"] for st in s["steps"]]
    assert max(errors[8:]) < 1e-6, errors
    assert s["mean_speed"] == pytest.approx(gait.speed, rel=0.02)


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.20, 0.25])
def test_fast_gaits_walk_20_steps_and_converge(biped, speed):
    """0.25 m/s used to scuff in step 2 (step 1 ended 1.0 from the cycle at 142 N·m);
    0.20 m/s walked with a cycle error of 8.4e-4 at step 8. Measured now: 8.5e-8 and
    3e-13 at step 8, peak friction ratios 0.480 and 0.332."""
    gait = GaitParameters(speed=speed)
    _walks_and_converges(walk(biped, gait, steps=STEPS), biped, gait)


def test_later_instants_are_linearised_along_the_plan(biped):
    """At every sample of a cycle step at 0.25 m/s (from Δ(Zf)), each later instant is
    linearised with the input that the plan the sample starts from holds there, to
    REFRESH_TOLERANCE (with the rolling refresh that never rolled, the instants beyond
    k + 2 kept the first plan's, 18-21 rad/s² off). The states are the plan's prediction:
    the refresh does not depend on the plant."""
    gait = GaitParameters(speed=0.25)
    ctl = ChemoriController(biped, gait)
    stance = 1
    q, v = state_from_z(biped, ctl.dyn.data, ctl.final_state.z_post, stance, 0.0)
    ctl.start_step(1, 0.0, q, v, stance)
    ctl.update(0, 0.0, q, v, stance)
    N = ctl.N
    checked = 0
    for k in range(1, N):
        plan = ctl._plan
        guess = plan.V[1:]  # the holds k … N − 1 of the last plan
        q, v = state_from_z(biped, ctl.dyn.data, plan.instants.z[k], stance, 0.0)
        replans = ctl.stats.replans
        ctl.update(k, k * gait.sample_time, q, v, stance)
        if ctl.stats.replans > replans:  # the SLP moved the instants to its own inputs
            continue
        held = np.vstack([guess[1:], guess[-1:]])  # the input held from instant k+1 … N
        off = np.abs(plan.instants.v[k + 1 : N + 1] - held).max()
        assert off <= REFRESH_TOLERANCE[2], (k, off)
        checked += 1
    assert checked >= N - 2
