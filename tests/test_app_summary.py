"""The walk's JSON summary (``rabbit_pin.app.walk``) against its own record, by definition."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.app import walk


@pytest.fixture(scope="module")
def three_steps(biped):
    return walk(biped, steps=3)


def test_summary_is_the_record_measured(biped, three_steps) -> None:
    """Durations are the intervals between touchdowns (from t = 0); the hip velocity and
    torso rate after each impact are Pinocchio's, on the recorded post-impact state; the
    mean speed is the last touchdown's advance over the previous ones' (min(5, n − 1) steps
    back) divided by the time between them."""
    summary, result = three_steps.summary, three_steps.result
    assert summary["status"] == "ok" and summary["failure"] is None
    td = result.touchdowns
    assert td.shape == (3, 4) and len(summary["steps"]) == 3
    np.testing.assert_allclose([s["duration"] for s in summary["steps"]],
                               np.diff(np.concatenate([[0.0], td[:, 0]])), rtol=0, atol=1e-12)
    impacts = [s for s in result.steps if s.ended_by_impact]
    data = biped.model.createData()
    hip = biped.legs[0].hip_joint
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for row, step in zip(summary["steps"], impacts, strict=True):
        pin.forwardKinematics(biped.model, data, step.q_pre, step.v_post)
        hip_velocity = pin.getVelocity(biped.model, data, hip, lwa).linear
        assert row["hip_velocity_after_impact"] == pytest.approx(hip_velocity[0], abs=1e-12)
        assert row["torso_rate_after_impact"] == step.v_post[2]  # v = q̇, q[2] is the pitch
    assert summary["steps"][0]["cycle_error"] is None
    for i in (1, 2):  # the change of the post-impact state Z⁺ from the step before
        assert summary["steps"][i]["cycle_error"] == pytest.approx(
            np.linalg.norm(impacts[i].z_post_impact - impacts[i - 1].z_post_impact), rel=1e-15)
    # three touchdowns: min(5, 3 − 1) = 2 steps back, from the first touchdown to the last
    assert summary["mean_speed"] == pytest.approx((td[2, 2] - td[0, 2]) / (td[2, 0] - td[0, 0]),
                                                  rel=1e-15)
    assert summary["simulated_time"] == result.time[-1]


def test_a_step_cut_short_is_summarised_as_the_record_measured(biped, three_steps) -> None:
    """A walk that falls in step 0 has no completed step; its unfinished step carries the
    record's peaks up to the fall (the table's last row). A walk whose every step ended in a
    touchdown has none."""
    import math

    from rabbit_pin.gait import GaitParameters

    assert three_steps.summary["unfinished_step"] is None
    fell = walk(biped, GaitParameters(initial_torso_rate=math.radians(-300.0)), steps=3)
    summary, result = fell.summary, fell.result
    assert summary["status"] == "fall" and summary["steps"] == []
    rest, last = summary["unfinished_step"], result.steps[-1]
    assert not last.ended_by_impact and rest["index"] == 0
    assert rest["duration"] == pytest.approx(summary["failure"]["time"], abs=1e-12)
    assert rest["max_abs_torque"] == float(np.max(np.abs(result.torque)))
    lam = result.contact_force
    ok = np.isfinite(lam[:, 0])
    assert rest["min_normal_force"] == float(np.min(lam[ok, 0]))
    assert rest["max_friction_ratio"] == pytest.approx(
        float(np.max(np.abs(lam[ok, 1]) / lam[ok, 0])), rel=1e-15)
    # a failure at a step's first instant (duration 0) still has its step; a step of
    # duration 0 after the last touchdown of a walk that did not fail is no step
    import dataclasses

    from rabbit_pin.app.walk import summarize

    def with_last_step_of_zero_duration(r):
        steps = (*r.steps[:-1], dataclasses.replace(r.steps[-1], duration=0.0))
        return dataclasses.replace(r, steps=steps)

    at_once = summarize(biped, GaitParameters(), fell.controller,
                        with_last_step_of_zero_duration(result), 3, 0.0)
    assert at_once["unfinished_step"]["duration"] == 0.0
    ok_run = three_steps.result
    trailing = dataclasses.replace(ok_run, steps=(*ok_run.steps, dataclasses.replace(
        ok_run.steps[-1], index=3, duration=0.0, z_pre_impact=None, z_post_impact=None)))
    assert summarize(biped, GaitParameters(), three_steps.controller, trailing, 3,
                     0.0)["unfinished_step"] is None
