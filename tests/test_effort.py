"""The least peak effort of a step (:mod:`rabbit_pin.effort`): no better than what the
controller's own walk achieves, and a robot too weak for its gait named as such."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rabbit_pin.app.walk import check_reach, walk
from rabbit_pin.controller import ChemoriController
from rabbit_pin.conventions import state_from_z
from rabbit_pin.effort import inputs_within_rows, least_peak_effort, reach_verdict
from rabbit_pin.exceptions import InfeasibleGaitError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import load_biped
from rabbit_pin.resources import urdf_path
from rabbit_pin.scaling import derive_gait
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


@pytest.mark.parametrize("effort", [5.0, 1.0])
def test_a_robot_too_weak_for_the_gait_is_named_with_the_binding_number(tmp_path,
                                                                        default_effort, effort):
    """RABBIT with effort limits of 5 N·m: the default first step needs a peak of about
    σ*·150 N·m > 5 N·m, whatever the input, so σ* > 1 and the message gives it. At 1 N·m
    the search starts at 8.8 times the limit: in units of that start, it still holds the
    terminal conditions rather than trading them for a lower peak."""
    text = urdf_path().read_text()
    path = tmp_path / "weak.urdf"
    path.write_text(text.replace('effort="150"', f'effort="{effort:g}"'))
    gait = GaitParameters()
    e = _first_step_effort(load_biped(path), gait)
    assert default_effort.torque_fraction * 150.0 > effort  # the premise
    assert e.torque_unmet == ""
    assert e.torque_fraction > 1.0
    message = e.binding(gait)
    assert "% of the effort limit" in message
    assert f"{100 * e.torque_fraction:.1f}%" in message
    if effort == 5.0:  # the README's and docs/robots.md's example is this number
        quoted = f"{100 * e.torque_fraction:.1f}% of the effort"
        for doc in ("README.md", "docs/robots.md"):
            text = (Path(__file__).resolve().parent.parent / doc).read_text(encoding="utf-8")
            assert quoted in " ".join(text.split()), doc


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


def _outside_the_unit_interval(x: np.ndarray):
    """The peak ``|x|`` under the row ``x² ≥ 1``: its minimum is 1, at ``x = ±1``; from
    ``x = 0`` the row's gradient vanishes, so an SLP started there cannot leave."""
    from rabbit_pin.slp import Linearised

    x = np.asarray(x, dtype=float)
    one = np.ones(1)
    return Linearised(f=x.copy(), J=np.eye(1), f_time=np.zeros(1), g=x**2, G=2 * x[None, :],
                      lo=one, hi=np.full(1, np.inf), kind=np.zeros(1, dtype=int),
                      time=np.zeros(1), A=np.zeros((0, 1)), b=np.zeros(0), x=x)


def test_a_stalled_search_restarts_from_the_other_searchs_inputs_that_meet_its_rows():
    from rabbit_pin.effort import _restart
    from rabbit_pin.slp import minimise_peak

    search = _outside_the_unit_interval
    stalled = minimise_peak(search, np.zeros(1), 0.5).at
    assert not stalled.feasible()
    found, lps = _restart(search, stalled, search(np.full(1, 3.0)), 0.5, 40, 1e-9)
    assert found.feasible() and lps > 0
    assert found.peak()[0] == pytest.approx(1.0, abs=1e-8)  # the true minimum
    # nothing to restart from: inputs that do not meet the rows, or a search that did not stall
    kept, lps = _restart(search, stalled, search(np.full(1, 0.5)), 0.5, 40, 1e-9)
    assert kept is stalled and lps == 0
    met = search(np.full(1, 2.0))
    kept, lps = _restart(search, met, search(np.full(1, 3.0)), 0.5, 40, 1e-9)
    assert kept is met and lps == 0


def _step_start(ctl, gait, step):
    """The first step's standing start, or the cycle's step from the post-impact ``Zf``."""
    _, q, v, stance = standing_start(ctl.dyn, gait)
    if step:
        stance = 1 - stance
        q, v = state_from_z(ctl.biped, ctl.dyn.data, ctl.final_state.z_post, stance, 0.0)
    return q, v, stance


@pytest.mark.parametrize("step", [0, 1])
def test_inputs_that_prove_a_step_within_reach_meet_every_row_and_zf(biped, step):
    """The proof's inputs, evaluated again on a fresh controller (the rows on the nonlinear
    model, exactly at those inputs; the terminal conditions with the residuals of the
    controller's answer at sample 0, as the search has them): every row within its bounds
    and ``Z_N = Zf`` to round-off, and the peaks are the rows' own at those inputs."""
    from rabbit_pin.effort import _friction_forms, _from_sample_zero, _torque_forms
    from rabbit_pin.slp import FEASIBILITY

    gait = GaitParameters()
    ctl = ChemoriController(biped, gait)
    q, v, stance = _step_start(ctl, gait, step)
    proof = inputs_within_rows(ctl, q, v, stance, step=step)
    assert proof is not None and not proof.least and proof.inputs is not None
    assert proof.binding(gait) == ""
    x0, rows_at = _from_sample_zero(ChemoriController(biped, gait), q, v, stance, step)
    start = rows_at(x0)
    assert start.condition_miss() > 10 * FEASIBILITY  # the answer at sample 0 is no proof
    again = rows_at(proof.inputs)
    assert float(again.violation().max(initial=0.0)) <= FEASIBILITY
    assert again.condition_miss() < 1e-12
    torque, friction = _torque_forms(again).peak(), _friction_forms(
        again, gait.alpha * gait.mu0).peak()
    assert proof.torque_fraction == pytest.approx(torque[0], abs=1e-8)
    assert proof.friction_ratio == pytest.approx(friction[0], abs=1e-8)
    # the rows hold to FEASIBILITY in their units: the torque's limit, and m g for the
    # friction row (±λt − αμ0 λn)/(m g), whose λn is at least λ_min = ratio·m g
    assert 0.0 < proof.torque_fraction <= 1.0 - gait.torque_margin + FEASIBILITY
    assert 0.0 < proof.friction_ratio <= (gait.alpha * gait.mu0
                                          + FEASIBILITY / gait.min_normal_force_ratio)


def test_a_gait_beyond_the_robot_has_no_proof_and_is_refused_by_its_least_peak(tmp_path):
    """RABBIT at 5 N·m: no input meets the torque rows, so no proof is found, and the walk's
    verdict (a proof where there is one) is the least-peak search's, to the character."""
    path = tmp_path / "weak.urdf"
    path.write_text(urdf_path().read_text().replace('effort="150"', 'effort="5"'))
    weak, gait = load_biped(path), GaitParameters()
    ctl = ChemoriController(weak, gait)
    q, v, stance = _step_start(ctl, gait, 0)
    assert inputs_within_rows(ctl, q, v, stance, step=0) is None
    quick, why_quick = reach_verdict(weak, gait, least=False)
    searched, why = reach_verdict(weak, gait, least=True)
    assert why and why_quick == why
    assert quick is not None and quick.first_step.least and quick.cycle_step is None
    assert quick.as_dict() == searched.as_dict()  # (NaN times as None)
    assert quick.first_step.linear_programs == searched.first_step.linear_programs


def test_the_reach_line_says_which_peaks_it_gives():
    from rabbit_pin.effort import format_reach

    least = {"torque_fraction": 0.05, "friction_ratio": 0.054, "torque_time": 1.0,
             "friction_time": 1.0, "torque_unmet": "", "friction_unmet": "", "least": True}
    proof = dict(least, torque_fraction=0.118, friction_ratio=0.093, least=False)
    assert format_reach({"first_step": proof, "cycle_step": proof}) == (
        "within reach: inputs found that meet every row, first step torque 11.8% of the "
        "limit, |λt|/λn 0.093; a cycle step torque 11.8% of the limit, |λt|/λn 0.093 "
        "(upper bounds on the least peaks)")
    assert format_reach({"first_step": proof, "cycle_step": least}) == (
        "within reach: first step (inputs found that meet every row: upper bounds on the "
        "least peaks) torque 11.8% of the limit, |λt|/λn 0.093; a cycle step (least peaks "
        "found over the controller's inputs) torque 5.0% of the limit, |λt|/λn 0.054")
    # a summary written before the entry existed: least peaks
    old = {k: v for k, v in least.items() if k != "least"}
    assert format_reach({"first_step": old}) == format_reach({"first_step": least})


def test_check_reach_takes_least_as_a_bool(biped):
    from rabbit_pin.app.walk import check_reach
    from rabbit_pin.exceptions import ParameterTypeError

    with pytest.raises(ParameterTypeError, match="least=.yes.: must be True or False"):
        check_reach(biped, GaitParameters(), least="yes")  # type: ignore[arg-type]


def test_the_walks_reach_check_searches_only_the_step_without_a_proof(biped):
    """0.35 m/s at 0.8 s: the first step has inputs that meet every row (found in a few
    LPs), the cycle's step none (it needs a friction ratio above αμ0): the walk's verdict
    proves the one, searches the other, and refuses the gait with the search's number."""
    gait = derive_gait(biped, speed=0.35, step_time=0.8).gait
    quick, why_quick = reach_verdict(biped, gait, least=False)
    searched, why = reach_verdict(biped, gait, least=True)
    assert quick is not None and quick.cycle_step is not None
    assert searched is not None and searched.cycle_step is not None
    assert not quick.first_step.least and quick.first_step.binding(gait) == ""
    assert quick.cycle_step.least
    assert why and why_quick == why and "a step of the cycle" in why
    assert quick.as_dict()["cycle_step"] == searched.as_dict()["cycle_step"]


def test_a_proof_whose_peak_is_over_the_limit_by_the_rows_tolerance_is_not_taken(tmp_path):
    """With no torque margin the rows hold the torques to 1 + FEASIBILITY of their limit: RABBIT
    at 14 N·m has inputs that meet every row only just over the limit (binding() would
    refuse the gait on them); they prove nothing, and the search finds the step within
    reach, as the verdict of both paths then says."""
    path = tmp_path / "weak.urdf"
    path.write_text(urdf_path().read_text().replace('effort="150"', 'effort="14"'))
    weak, gait = load_biped(path), GaitParameters(torque_margin=0.0)
    quick, why_quick = reach_verdict(weak, gait, least=False)
    assert why_quick == reach_verdict(weak, gait, least=True)[1] == ""
    assert quick is not None and quick.cycle_step is not None
    for effort in (quick.first_step, quick.cycle_step):
        assert effort.binding(gait) == "" and effort.torque_fraction <= 1.0



def test_a_step_no_input_ends_at_zf_within_the_rows_is_refused_by_that_miss(biped):
    """0.4 s steps: the inputs of the cycle's step that meet every row end it a few
    thousandths from Zf, not at it; the refusal says so, with that miss (the rows, not one
    limit, bind; the README says the walk settles near Zf without the check)."""
    import re

    from rabbit_pin.slp import FEASIBILITY

    gait = derive_gait(biped, step_time=0.4).gait
    reach, why = reach_verdict(biped, gait, least=False)
    assert reach is not None and reach.cycle_step is not None
    assert "a step of the cycle: no input found meets the terminal conditions Z_N = Zf " \
           "together with every other row" in why
    found = re.search(r"end the step ([0-9.e+-]+) rad or rad/s from Zf", why)
    assert found is not None and FEASIBILITY < float(found.group(1))
    assert float(found.group(1)) == pytest.approx(2.45e-3, rel=0.01)  # as the README says
    assert reach.cycle_step.torque_unmet and reach.cycle_step.friction_unmet
    # no limit binds, and the advice says so (not "larger effort limits or friction")
    assert reach.terminal_only(gait) and reach.cycle_step.terminal_only
    assert why.endswith("; no torque or friction limit binds: the controller holds Zf only "
                        "through its cost and may walk this gait near Zf "
                        "(rabbit-pin walk --no-reach-check walks it)"), why
    with pytest.raises(InfeasibleGaitError, match=r"^infeasible gait: no inputs found that "
                       r"end a step at Zf \(a step of the cycle: no input found meets"):
        check_reach(biped, gait, least=False)


@pytest.mark.parametrize("joint", ["right_knee", "left_hip"])
def test_a_torque_refusal_names_the_joint_whose_limit_binds(tmp_path, joint):
    """One joint at 1 N·m, the others at 150: the least peak torque fraction is that joint's
    (every step needs some torque there), and the refusal names it, whichever leg stands."""
    import re

    text = urdf_path().read_text()
    at = text.index(f'<joint name="{joint}"')
    end = text.index("</joint>", at)
    path = tmp_path / "one_weak.urdf"
    path.write_text(text[:at] + text[at:end].replace('effort="150"', 'effort="1"') + text[end:])
    weak, gait = load_biped(path), GaitParameters()
    _, why = reach_verdict(weak, gait, least=False)
    found = re.search(r"% of the effort limit of (\w+) \(at t", why)
    assert found is not None and found.group(1) == joint, why


def test_a_proof_names_the_joint_its_torque_peak_is_of(tmp_path):
    """right_knee at 30 N·m, the others at 150: inputs that meet every row exist for both
    steps, and the largest torque fraction along them is right_knee's (its limit is a fifth
    of the others'), in both steps, whose stance legs differ."""
    text = urdf_path().read_text()
    at = text.index('<joint name="right_knee"')
    end = text.index("</joint>", at)
    path = tmp_path / "knee30.urdf"
    path.write_text(text[:at] + text[at:end].replace('effort="150"', 'effort="30"') + text[end:])
    reach, why = reach_verdict(load_biped(path), GaitParameters(), least=False)
    assert why == "" and reach is not None and reach.cycle_step is not None
    for name, effort in reach.as_dict().items():
        assert effort["least"] is False, name
        assert effort["torque_joint"] == "right_knee", name


def test_check_reach_takes_steps_as_a_whole_number_of_steps(biped):
    from rabbit_pin.app.walk import check_reach
    from rabbit_pin.exceptions import ParameterError, ParameterTypeError

    for bad in (True, 1.5, "1"):
        with pytest.raises(ParameterTypeError, match="steps"):
            check_reach(biped, GaitParameters(), steps=bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="steps"):
        check_reach(biped, GaitParameters(), steps=0)
    one = check_reach(biped, GaitParameters(), steps=1)
    assert one.cycle_step is None and not one.first_step.least


def test_a_friction_search_that_met_no_input_takes_the_torque_searchs_inputs(tmp_path):
    """right_hip at 1 N·m: the torque search ends at inputs that meet every row (the
    friction rows at αμ0) and Zf with σ* < 1 − margin; the friction search, restarted there,
    re-linearises with another call history and misses a row by a hair. Those inputs hold
    the friction search's rows, so their ratio bounds ρ* (≤ αμ0): a number, not 'not found'."""
    from rabbit_pin.slp import FEASIBILITY

    text = urdf_path().read_text()
    at = text.index('<joint name="right_hip"')
    end = text.index("</joint>", at)
    path = tmp_path / "hip1.urdf"
    path.write_text(text[:at] + text[at:end].replace('effort="150"', 'effort="1"') + text[end:])
    gait = GaitParameters()
    reach, why = reach_verdict(load_biped(path), gait, least=False, cycle=False)
    assert why == "" and reach is not None
    first = reach.first_step
    assert first.least and first.torque_unmet == "" and first.friction_unmet == ""
    assert first.torque_fraction <= 1.0 - gait.torque_margin
    assert 0.0 < first.friction_ratio <= (gait.alpha * gait.mu0
                                          + FEASIBILITY / gait.min_normal_force_ratio)


def test_a_terminal_only_refusal_says_which_steps_it_searched() -> None:
    """Every row met and only Z_N = Zf missed: no limit binds in the steps searched. With
    the first step refused so, the cycle's step is not searched, and the message says so;
    a limit that binds in either step keeps the advice about limits."""
    from rabbit_pin.effort import _TERMINAL_UNMET, PeakEffort, Reach

    gait = GaitParameters()
    inf = float("inf")
    miss = f"{_TERMINAL_UNMET} (the inputs found that meet the rows end the step 0.003 rad "
    terminal = PeakEffort(inf, float("nan"), inf, float("nan"), torque_unmet=miss + "or rad/s "
                          "from Zf)", friction_unmet=miss + "or rad/s from Zf)")
    within = PeakEffort(0.2, 0.5, 0.1, 0.5)
    beyond = PeakEffort(1.5, 0.5, 0.1, 0.5)  # 150 % of an effort limit
    alone = Reach(first_step=terminal, cycle_step=None)
    assert terminal.terminal_only and not within.terminal_only and alone.terminal_only(gait)
    assert "; no torque or friction limit binds in the first step from rest (a step of the " \
           "cycle was not searched): the controller holds Zf" in alone.binding(gait)
    cycle = Reach(first_step=within, cycle_step=terminal)
    assert cycle.terminal_only(gait)
    assert "; no torque or friction limit binds: the controller" in cycle.binding(gait)
    both = Reach(first_step=beyond, cycle_step=terminal)
    assert not both.terminal_only(gait)
    assert "larger effort limits or friction may bring it within reach" in both.binding(gait)
    assert Reach(first_step=within, cycle_step=within).binding(gait) == ""
