"""The least peak effort of a step (:mod:`rabbit_pin.effort`): no better than what the
controller's own walk achieves, and a robot too weak for its gait named as such."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.app.walk import walk
from rabbit_pin.controller import ChemoriController
from rabbit_pin.effort import least_peak_effort
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import load_biped
from rabbit_pin.resources import urdf_path
from rabbit_pin.scenario import standing_start


def _first_step_effort(biped, gait):
    ctl = ChemoriController(biped, gait)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    return least_peak_effort(ctl, q0, v0, stance, step=0)


@pytest.fixture(scope="module")
def default_effort(biped):
    return _first_step_effort(biped, GaitParameters())


def test_least_peaks_are_no_worse_than_the_walk_achieves(biped, default_effort):
    """The controller's own first step is one input sequence of the class minimised over,
    so its peaks, read from the dense record, bound σ* and ρ* from above."""
    gait = GaitParameters()
    w = walk(biped, gait, steps=1)
    r = w.result
    first = r.stance_leg == r.stance_leg[0]  # step 0, up to its pre-impact sample
    lam = r.contact_force[first]
    ok = np.isfinite(lam[:, 0])
    achieved_ratio = float(np.max(np.abs(lam[ok, 1]) / lam[ok, 0]))
    achieved_torque = float(np.max(np.abs(r.torque[first][ok]) / biped.effort_limits))
    e = default_effort
    assert e.torque_unmet == "" and e.friction_unmet == ""
    assert 0.0 < e.torque_fraction <= achieved_torque
    assert 0.0 < e.friction_ratio <= achieved_ratio
    assert 0.0 <= e.torque_time <= gait.step_time and 0.0 <= e.friction_time <= gait.step_time
    assert e.binding(gait) == ""


def test_a_robot_too_weak_for_the_gait_is_named_with_the_binding_number(tmp_path,
                                                                        default_effort):
    """RABBIT with effort limits of 5 N·m: the default first step needs a peak of about
    σ*·150 N·m > 5 N·m, whatever the input, so σ* > 1 and the message gives it."""
    text = urdf_path().read_text()
    path = tmp_path / "weak.urdf"
    path.write_text(text.replace('effort="150"', 'effort="5"'))
    gait = GaitParameters()
    e = _first_step_effort(load_biped(path), gait)
    assert default_effort.torque_fraction * 150.0 > 5.0  # the premise
    assert e.torque_fraction > 1.0
    message = e.binding(gait)
    assert "% of the effort limit" in message
    assert f"{100 * e.torque_fraction:.1f}%" in message


def test_too_little_friction_is_named_with_the_binding_ratio(biped, default_effort):
    """μ0 below the ρ* the default gait needs: beyond the robot, by friction."""
    mu0 = 0.5 * default_effort.friction_ratio
    gait = GaitParameters(mu0=mu0)
    e = _first_step_effort(biped, gait)
    assert e.friction_ratio > mu0
    assert "friction ratio" in e.binding(gait)


def test_a_first_sample_without_any_input_starts_the_search_from_the_row_free_plan(
        biped, monkeypatch):
    """When the controller's sample 0 falls back (no input, even softened: plan.V is None),
    the search starts from the step's row-free plan instead of failing an assertion."""
    gait = GaitParameters()
    ctl = ChemoriController(biped, gait)
    monkeypatch.setattr(ctl, "_solve_sample", lambda *args, **kwargs: None)
    _, q0, v0, stance = standing_start(ctl.dyn, gait)
    effort = least_peak_effort(ctl, q0, v0, stance, step=0, max_iterations=3)
    assert ctl.stats.fallbacks == 1
    assert effort.linear_programs > 0
    # from there too, three LPs each reach inputs that meet every row of the step
    assert effort.torque_unmet == effort.friction_unmet == ""
    assert 0.0 < effort.torque_fraction < 1.0 and 0.0 < effort.friction_ratio < gait.mu0


def test_the_reach_line_names_the_row_a_search_could_not_meet():
    from rabbit_pin.effort import format_reach

    met = {"torque_fraction": 0.05, "friction_ratio": 0.054, "torque_time": 1.0,
           "friction_time": 1.0, "torque_unmet": "", "friction_unmet": ""}
    unmet = dict(met, torque_fraction=None, torque_unmet="the clearance row at t = 0.3 s")
    line = format_reach({"first_step": met, "cycle_step": unmet})
    assert line == ("within reach: least peaks found over the controller's inputs, first step "
                    "torque 5.0% of the limit, |λt|/λn 0.054; a cycle step torque not found (no "
                    "input met the clearance row at t = 0.3 s), |λt|/λn 0.054")
