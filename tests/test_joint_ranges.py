"""The joint ranges against the poses a gait needs (rabbit_pin.joint_ranges): the final pose is a
reach condition, refused with the joint and its bounds; knees that bend only backwards."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.app import walk
from rabbit_pin.effort import reach_verdict
from rabbit_pin.exceptions import InfeasibleGaitError
from rabbit_pin.final_state import final_pose
from rabbit_pin.gait import GaitParameters
from rabbit_pin.joint_ranges import final_pose_outside_ranges


@pytest.mark.parametrize("hip", ["left_hip", "right_hip"])
def test_a_final_pose_outside_a_hip_range_is_refused_with_the_joint_and_its_bounds(
    rabbit_with_limits, dyn, hip
):
    """The default pose has the swing hip at −0.1997 rad: a hip whose range stops above
    that (less the rows' margin) cannot end a step in which its leg swings (the left hip
    swings with leg 1 in stance, the right with leg 0)."""
    gait = GaitParameters()
    z1f = final_pose(dyn, gait)
    margin = gait.range_margin

    def outside(lower: float) -> str:
        b = rabbit_with_limits({hip: ('lower="-1.2"', f'lower="{lower:.12f}"')})
        return final_pose_outside_ranges(b, gait, z1f)

    for lower in (z1f[2] + 0.03, z1f[2] - 0.5 * margin):  # outside; inside but for the margin
        msg = outside(lower)
        assert f"joint {hip} (hip_sw) would be at {z1f[2]:.4f} rad" in msg
        assert f"outside [{lower + margin:.4g}, {1.2 - margin:.4g}] rad" in msg  # as held
        assert "shorter step" in msg
    assert outside(z1f[2] - margin - 1e-9) == ""  # just inside the bound the rows hold
    # a range of zero width (a <limit> without lower and upper) is said to be one
    b = rabbit_with_limits({hip: ('lower="-1.2" upper="1.2"', '')})
    msg = final_pose_outside_ranges(b, gait, z1f)
    assert "outside its URDF range [0, 0] rad" in msg and "leaves the joint no motion" in msg
    assert "shorter step" not in msg and "outside [0.002" not in msg  # no inverted bounds


@pytest.mark.parametrize(
    ("knee_range", "advice"),
    [(('lower="0.0" upper="1.5"', 'lower="0.05" upper="0.15"'), "knee_flexion=..."),
     (('lower="0.0" upper="1.5"', ''), "leaves the joint no motion")],
    ids=["knees-flexion-above-range", "no-range"],
)
def test_a_final_pose_outside_a_knee_range_gives_the_knee_advice(rabbit_with_limits, dyn,
                                                                   knee_range, advice):
    b = rabbit_with_limits({"left_knee": knee_range, "right_knee": knee_range})
    msg = final_pose_outside_ranges(b, GaitParameters(), final_pose(dyn, GaitParameters()))
    assert "knee" in msg and advice in msg and "shorter step" not in msg


def test_the_reach_verdict_refuses_the_standing_start_first(rabbit_with_limits):
    """Bird knees: the standing start's reason, as check gives it, not the final pose's."""
    b = rabbit_with_limits({k: ('lower="0.0" upper="1.5"', 'lower="-2.0" upper="0.0"')
                            for k in ("left_knee", "right_knee")})
    with pytest.raises(InfeasibleGaitError, match="standing start inside the joint ranges") as e:
        reach_verdict(b, GaitParameters())
    assert "bends only backwards" in str(e.value)


def test_the_final_pose_is_a_reach_condition_that_a_walk_without_it_may_pass(
    rabbit_with_limits, dyn
):
    """A left hip whose range stops 1 mrad beyond the pose: inside the URDF range, not
    inside the 2 mrad margin of the rows. The reach verdict gives it as the reason before
    any search (``check`` calls the gait beyond the robot; ``walk`` refuses it); the walk
    without the check goes 10 steps (its steps touch down before that pose) and keeps every
    joint inside its URDF range (the simulator fails a walk that does not)."""
    from rabbit_pin.app.walk import check_reach
    from rabbit_pin.check import check_robot

    gait = GaitParameters()
    lower = final_pose(dyn, gait)[2] - 1e-3
    b = rabbit_with_limits({"left_hip": ('lower="-1.2"', f'lower="{lower:.6f}"')})
    found, why = reach_verdict(b, gait)
    assert found is None and why.startswith("the final pose inside the joint ranges: joint ")
    assert "--no-reach-check skips" in why
    with pytest.raises(InfeasibleGaitError, match="final pose inside the joint ranges"):
        check_reach(b, gait)
    report = check_robot(b.urdf, paper=True)
    assert not report.usable and report.problem == f"its paper gait is beyond the robot ({why})"
    assert check_robot(b.urdf, paper=True, reach=False).usable
    w = walk(b, gait, steps=10)
    assert w.summary["status"] == "ok" and len(w.summary["steps"]) == 10
    leg = next(leg for leg in b.legs if leg.name == "left_hip")
    left_hip = w.result.q[:, leg.hip_q] * leg.hip_sign
    assert float(np.min(left_hip)) >= float(lower)
