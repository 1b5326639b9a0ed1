"""The periodic gait of the default RABBIT controller: fixed point, eigenvalues, the map."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from rabbit_pin.app import simulation_options, walk
from rabbit_pin.app.analysis import (
    MidWalkController,
    PostImpactChart,
    Setup,
    StepMap,
    analyze_gait,
    find_fixed_point,
    largest_push,
)
from rabbit_pin.app.analysis.basin import (
    DEFAULT_X,
    DEFAULT_Y,
    BasinContext,
    check_basin,
    require_a_start,
    run_start,
)
from rabbit_pin.app.analysis.push import PushContext, push_sizes, survives
from rabbit_pin.controller import ChemoriController
from rabbit_pin.conventions import xc_limits
from rabbit_pin.exceptions import InfeasibleGaitError, ParameterError, StateError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.sim import pinned_initial_state, simulate
from rabbit_pin.sim.events import JOINT_RANGE_TOL

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def gait_walk(biped):
    return walk(biped, GaitParameters(), steps=6)


@pytest.fixture(scope="module")
def analysis(biped, gait_walk):
    last = gait_walk.result.steps[-1]
    return analyze_gait(biped, initial=last.z_post_impact, stance=1 - last.stance_leg,
                        noise=True)


def test_a_step_from_mid_walk_reproduces_the_walk_only_at_step_index_one(biped, gait_walk):
    gait = GaitParameters()
    step = gait_walk.result.steps[3]
    errors = {}
    for first in (0, 1):
        ctrl = MidWalkController(ChemoriController(biped, gait), first_step=first)
        q0, v0 = pinned_initial_state(biped, step.z_post_impact_start, step.stance_leg)
        r = simulate(biped, ctrl, q0, v0, step.stance_leg, 3.0, simulation_options(gait),
                     max_steps=1)
        errors[first] = np.max(np.abs(r.steps[0].z_post_impact - step.z_post_impact))
    assert errors[1] <= 1e-9
    assert errors[0] > 1e-5  # step 0 is a start from rest (its first input against zero)


def test_the_step_map_is_smooth_down_to_its_noise_floor(analysis):
    """Second differences of P grow as δ² above a floor below the integrator's tolerance."""
    noise = analysis.noise
    scales, second = np.array(noise.scales), np.array(noise.second_differences)
    assert noise.floor <= 1e-10  # SimulationOptions().tolerance: P is no noisier than that
    smooth = scales >= 1e-5  # where δ²|P''| is above the floor
    ratio = second[smooth][1:] / second[smooth][:-1]
    steps = scales[smooth][1:] / scales[smooth][:-1]
    np.testing.assert_allclose(ratio, steps**2, rtol=0.5)  # measured 99 for a step of 10
    first = np.array(noise.first_differences)[scales >= 1e-9]  # linear in δ above the noise
    lin = scales[scales >= 1e-9]
    np.testing.assert_allclose(first[1:] / first[:-1], lin[1:] / lin[:-1], rtol=0.1)


def test_the_fixed_point_reproduces_itself(biped, analysis):
    """‖P(Z*) − Z*‖∞ at the map's round-off: below its noise floor, measured 2e-13."""
    assert analysis.residual <= max(analysis.noise.floor, 1e-13) * 10
    # the residual reported is that of a map evaluated afresh at Z* (fresh controller)
    z = analysis.fixed_point
    again = StepMap(biped, GaitParameters(), simulation_options(GaitParameters()),
                    stance=analysis.stance)(z)
    assert again.z is not None
    assert np.max(np.abs(again.z - z)) == analysis.residual
    assert analysis.manifold_dimension == 9
    assert analysis.step_time == pytest.approx(1.2, abs=2e-3)
    assert analysis.mean_speed == pytest.approx(0.132, abs=1e-3)


def test_eigenvalues_do_not_depend_on_the_difference_step(analysis):
    """DP and its eigenvalues at h and 10h agree within the differences' error model.

    An entry of a central difference of step h is off by the noise of P over 2h plus the
    truncation h²|P‴|/6. The noise floor ε (second differences, up to four times the noise
    of one evaluation) bounds the first by ε/h; the second is below 1e-10 here (second
    differences of P are 7e-11 at δ = 1e-5) against ε/h ≈ 5e-7. So
    ``|DP(h1) − DP(h2)| ≤ 4ε(1/h1 + 1/h2)`` entry by entry (measured 3.7e-7 against 2.3e-6),
    and each simple eigenvalue moves by at most its condition number times ``‖ΔDP‖₂ ≤ 9 ×``
    that (first-order perturbation; measured changes 1e-10 … 6e-7). A kink of P between
    the two scales (a constraint of the QP switching) would break the first bound.
    """
    h1, h2 = analysis.difference_steps
    assert h2 == pytest.approx(10 * h1)
    J1, J2 = analysis.jacobians
    entry_bound = 4 * analysis.noise.floor * (1 / h1 + 1 / h2)
    assert np.max(np.abs(J1 - J2)) <= entry_bound
    w, left, right = scipy.linalg.eig(J1, left=True, right=True)
    condition = (np.linalg.norm(left, axis=0) * np.linalg.norm(right, axis=0)
                 / np.abs(np.sum(left.conj() * right, axis=0)))
    e1, e2 = analysis.eigenvalues
    for lam, cond in zip(w, condition, strict=True):
        i = int(np.argmin(np.abs(e1 - lam)))
        change = abs(e1[i] - e2[i])
        assert change <= cond * 9 * entry_bound, (lam, change, cond)
    assert analysis.eigenvalue_change <= np.max(condition) * 9 * entry_bound
    assert analysis.spectral_radius < 1.0
    doc = analysis.to_dict()
    for key in ("fixed_point", "residual", "eigenvalues", "spectral_radius", "step_time",
                "mean_speed"):
        assert key in doc
    assert doc["spectral_radius"] == max(np.hypot(e["real"], e["imag"])
                                         for e in doc["eigenvalues"])


def test_newton_converges_from_a_step_of_the_transient(biped, gait_walk, analysis):
    gait = GaitParameters()
    early = gait_walk.result.steps[0]  # the walk's first impact: 5e-5 from the cycle
    z0, stance = early.z_post_impact, 1 - early.stance_leg
    step_map = StepMap(biped, gait, simulation_options(gait), stance=stance)
    z, out, residuals = find_fixed_point(step_map, PostImpactChart(biped, stance, z0), z0)
    assert residuals[0] > 1e-6 and residuals[-1] <= 1e-11
    assert np.max(np.abs(z - analysis.fixed_point)) <= 1e-9


@pytest.fixture(scope="module")
def push_context(gait_walk, analysis):
    stance = 1 - gait_walk.result.steps[-1].stance_leg
    return PushContext(Setup(), tuple(analysis.fixed_point), stance, max_impulse=8.0,
                       tolerance=1.0, steps_after=2)


def test_a_push_is_bracketed_at_its_exact_phase(push_context, analysis):
    t_star = analysis.step_time
    row = largest_push(push_context, {"phase": 0.37, "direction": "forward", "step_time": t_star})
    t = row["push_time"]
    assert t == 0.37 * t_star and abs(t / 0.05 - round(t / 0.05)) > 0.1  # not at a sample
    lo, hi = row["largest_survived"], row["smallest_failed"]
    step = push_context.tolerance
    assert hi is not None and 0.0 < lo and hi == lo + step, row  # neighbours on the grid
    assert row["failure"] and row["evaluations"] == round(hi / step)  # walked up from δ
    assert survives(push_context, t, lo) == (True, "")
    assert survives(push_context, t, hi) == (False, row["failure"])


def test_the_sizes_are_walked_up_because_survival_is_not_monotone(analysis, push_context):
    """At phase 0.5, forward: 1.75 N·s is survived, 2.0 N·s fails at the impact, yet 2.5
    N·s is survived again (a bisection from 20 N·s to 0.25 N·s answered 2.5). Walking the
    sizes up answers 1.75, the last size below the first failure."""
    t_star = analysis.step_time
    context = dataclasses.replace(push_context, max_impulse=3.0, tolerance=0.25)
    row = largest_push(context, {"phase": 0.5, "direction": "forward", "step_time": t_star})
    assert (row["largest_survived"], row["smallest_failed"], row["failure"],
            row["evaluations"]) == (1.75, 2.0, "infeasible-impact", 8)
    assert survives(context, 0.5 * t_star, 2.5) == (True, "")  # the island above the failure


def test_the_sizes_walked_end_at_the_largest():
    assert push_sizes(1.0, 0.25).tolist() == [0.25, 0.5, 0.75, 1.0]
    assert push_sizes(1.0, 0.3).tolist() == pytest.approx([0.3, 0.6, 0.9, 1.0], abs=1e-15)
    assert push_sizes(0.3, 0.1)[-1] == 0.3 and push_sizes(0.3, 0.1).size == 3


def test_a_failure_at_the_push_holds_for_every_size(push_context, analysis):
    """Λ is linear in the push: the sign of Λn does not depend on its size."""
    t_star = analysis.step_time
    row = largest_push(push_context, {"phase": 0.2, "direction": "backward", "step_time": t_star})
    assert (row["largest_survived"], row["smallest_failed"], row["failure"],
            row["evaluations"]) == (0.0, 0.0, "lift-off-at-push", 1)
    t = row["push_time"]
    assert survives(push_context, t, -1e-3) == (False, "lift-off-at-push")
    assert survives(push_context, t, 0.0) == (True, "")  # a zero push is no push
    assert survives(push_context, t, +1e-3) == (True, "")  # forward is held there


def test_a_start_the_robot_cannot_be_in_is_not_walked(biped, analysis):
    """A basin start with a joint beyond its URDF range (by more than the simulator's
    tolerance, when ranges are checked) or the torso past the angle of a fall is refused;
    the fixed point itself and a joint at the end of its range are starts."""
    z_star, stance = np.array(analysis.fixed_point), analysis.stance
    options = simulation_options(GaitParameters())
    require_a_start(biped, z_star, stance, options)
    lower = xc_limits(biped, stance).lower[3]  # the swing knee's
    z = z_star.copy()
    z[4] = lower - 0.5 * JOINT_RANGE_TOL  # at its end, within the tolerance
    require_a_start(biped, z, stance, options)
    z[4] = lower - 2.0 * JOINT_RANGE_TOL
    with pytest.raises(StateError, match=r"knee_sw = .* outside its URDF range"):
        require_a_start(biped, z, stance, options)
    require_a_start(biped, z, stance, dataclasses.replace(options, range_policy="ignore"))
    z = z_star.copy()
    z[0] = options.max_torso_angle * (1.0 + 1e-9)
    with pytest.raises(StateError, match="already fallen"):
        require_a_start(biped, z, stance, options)
    z[0] = options.max_torso_angle
    require_a_start(biped, z, stance, options)


def test_a_seed_without_draws_is_refused():
    with pytest.raises(ParameterError, match="draws nothing without samples"):
        check_basin(DEFAULT_X, DEFAULT_Y, samples=None, seed=3, steps=8)
    assert check_basin(DEFAULT_X, DEFAULT_Y, samples=None, seed=None, steps=8) == (8, None,
                                                                                  None)
    assert check_basin(DEFAULT_X, DEFAULT_Y, samples=5, seed=None, steps=8) == (8, 5, 0)


def test_a_basin_job_refuses_a_start_outside_the_ranges_before_walking(biped, analysis):
    """The job raises (its row is an ``error``) instead of walking a start with the swing
    knee bent backwards (RABBIT's knee range starts at 0)."""
    z_star = tuple(float(c) for c in analysis.fixed_point)
    context = BasinContext(Setup(), (z_star,), analysis.stance, ("knee_sw", "torso_rate"), 1,
                           1e-6)
    knee = z_star[4]
    with pytest.raises(StateError, match="knee_sw"):
        run_start(context, {"sample": 0, "knee_sw": -knee - 0.1, "torso_rate": 0.0})


def test_difference_steps_too_large_for_the_map_are_named_as_such(biped, monkeypatch):
    """A perturbed step that fails inside analyze_gait's differences (Newton's or the
    eigenvalues') is its difference steps' fault: a ParameterError that says to take
    smaller ones. Elsewhere (periodic_state, the default steps) it stays an
    InfeasibleGaitError, which NoMapAround is."""
    from rabbit_pin.app.analysis import fixed_point as fp

    def no_map(*_: object, **__: object) -> None:
        raise fp.NoMapAround(2e-3)

    monkeypatch.setattr(fp, "find_fixed_point", no_map)
    monkeypatch.setattr(fp, "first_guess", lambda *_: (np.zeros(10), 0))
    with pytest.raises(ParameterError, match=r"a start 0.002 \(rad, rad/s\) away .* try "
                                             r"smaller steps"):
        fp.analyze_gait(biped, GaitParameters(), difference_steps=(2e-3, 4e-3))
    assert issubclass(fp.NoMapAround, InfeasibleGaitError)


def test_a_walk_alternating_two_steps_has_no_fixed_point_and_is_told_so(biped):
    """RABBIT at τ = 0.3 s walks a cycle of two different steps (the period doubles): the
    one-step map has no fixed point near it, and the refusal says so in words."""
    gait = dataclasses.replace(GaitParameters(), sample_time=0.3)
    w = walk(biped, gait, steps=10)
    last = w.result.steps[-1]
    z0, stance = last.z_post_impact, 1 - last.stance_leg
    step_map = StepMap(biped, gait, simulation_options(gait), stance=stance)
    with pytest.raises(InfeasibleGaitError, match=r"^infeasible gait: no periodic gait found "
                       r"near the walk \(Newton's method on the step map left a residual of "
                       r"0\.004\d* after \d+ steps; a walk that settles into a cycle of twice"):
        find_fixed_point(step_map, PostImpactChart(biped, stance, z0), z0)


def test_an_impact_map_of_lower_rank_than_the_chart_is_noted(tmp_path, capsys):
    """RABBIT with 0.5 m tibias: at its fixed point the impact map has rank 8 on the guard
    (least singular value 1.9e-9 against 4.0), one below the chart's 9 coordinates, so DP
    has an eigenvalue 0 up to the differences' error; the report says so beside the 9."""
    import re

    from rabbit_pin.app.cli import main
    from rabbit_pin.resources import urdf_path

    text = urdf_path().read_text()
    for side in ("left", "right"):  # the ankle (the foot) 0.5 m below the knee, not 0.4
        old = (f'<child link="{side}_foot"/>\n    <origin xyz="0 0 -0.4" rpy="0 0 0"/>')
        assert text.count(old) == 1
        text = text.replace(old, old.replace("-0.4", "-0.5"))
    path = tmp_path / "long_tibia.urdf"
    path.write_text(text)
    assert main(["analyze", "gait", "--workers", "0", "--urdf", str(path)]) == 0
    out = capsys.readouterr().out
    assert "post-impact manifold: dimension 8 " in out
    note = re.search(r"note: the impact map has rank 8 here, below the chart's 9 coordinates "
                     r"\(least singular value\(s\) (\S+)\): 1 eigenvalue\(s\) of DP vanish "
                     r"in exact arithmetic \(the least \|λ\| here: (\S+); the eigenvalues' "
                     r"change between the difference steps: \S+\)", out)
    assert note is not None, out
    assert float(note.group(1)) < 1e-6 and float(note.group(2)) < 1e-8
    assert main(["analyze", "gait", "--workers", "0"]) == 0  # RABBIT: rank 9, no note
    assert "note: the impact map" not in capsys.readouterr().out
