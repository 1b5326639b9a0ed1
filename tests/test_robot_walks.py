"""Every robot of the URDF swap walks 10 steps from rest with its derived gait (issue #11).

One walk per robot, through the command line as a user runs it (``rabbit-pin walk
--robot bolt``, ``--robot heron``, ``--urdf`` for the scaled RABBITs written from
rabbit.urdf), with the current controller. The requirement is asserted as the issue
states it, one test per part, so that an expected failure marks only the part that fails:

* no failure of any kind in 10 steps (no fall, scuff, slip, lift-off, infeasible impact,
  torque limit, clipped torque, non-finite state or time-out);
* the cycle error (norm of the change of the post-impact state over the gait's period:
  one step, two for Bolt, whose legs differ) below 1e-6 from step 5 on;
* the mean speed within 2 % of the derived speed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from conftest import SCALED, load_robot_named

from rabbit_pin.app.cli import main
from rabbit_pin.gait import GaitParameters
from rabbit_pin.scaling import derive_gait

pytestmark = pytest.mark.slow

ROBOTS = ("bolt", "heron", "rabbit_x0.5", "rabbit_x1.5")

def _cli_walk(name: str, folder: Path) -> dict[str, Any]:
    js = folder / f"{name}.json"
    if name in SCALED:
        load_robot_named(name, folder)  # writes the scaled URDF
        robot = ["--urdf", str(folder / f"{name}.urdf")]
    else:
        robot = ["--robot", name]
    extra = ["--html", str(folder / f"{name}.html")] if name == "bolt" else []
    rc = main(["walk", *robot, "--steps", "10", "--json", str(js), *extra])
    summary: dict[str, Any] = json.loads(js.read_text())
    summary["exit_status"] = rc
    return summary


@pytest.fixture(scope="module")
def walks(robot_folder: Path) -> dict[str, dict[str, Any]]:
    """The summary of each robot's walk, computed once (lazily, per robot)."""

    class Lazy(dict[str, dict[str, Any]]):
        def __missing__(self, name: str) -> dict[str, Any]:
            self[name] = _cli_walk(name, robot_folder)
            return self[name]

    return Lazy()


@pytest.mark.parametrize("name", ROBOTS)
def test_walks_ten_steps_with_no_failure(walks, robot_folder, name) -> None:
    s = walks[name]
    assert s["status"] == "ok" and s["failure"] is None, s["failure"]
    assert s["exit_status"] == 0
    assert len(s["steps"]) == 10
    assert s["controller"]["torque_saturations"] == 0
    biped = load_robot_named(name, robot_folder)
    limit = float(biped.effort_limits.min())
    assert max(st["max_abs_torque"] for st in s["steps"]) <= limit
    assert all(st["min_normal_force"] > 0.0 for st in s["steps"])
    assert s["gait"]["source"]["base"] == "derived" and s["gait"]["source"]["given"] == []
    if name == "bolt":
        assert (robot_folder / "bolt.html").stat().st_size > 10_000  # meshes found


@pytest.mark.parametrize("name", ROBOTS)
def test_cycle_error_is_below_1e_6_by_step_5(walks, name) -> None:
    errors = [st["cycle_error"] for st in walks[name]["steps"]]
    period = walks[name]["cycle"]["period"]
    assert len(errors) == 10 and errors[:period] == [None] * period
    assert max(errors[5:]) < 1e-6, errors


@pytest.mark.parametrize("name", ROBOTS)
def test_the_cycle_error_is_taken_over_the_gait_s_period(walks, name) -> None:
    """Bolt's upper legs differ (COM x = ±1.377e-5 m): its gait repeats every two steps, the
    change over one step stalls at about 1.6 x its asymmetry 6.9e-5, and the summary says
    so; the other robots' legs are copies and their cycle is one step."""
    s = walks[name]
    steps = s["steps"]
    if name == "bolt":
        assert s["cycle"]["period"] == 2
        assert s["cycle"]["leg_asymmetry"] == pytest.approx(6.885e-5, rel=1e-6)
        assert "femur centre of mass x" in s["cycle"]["largest_leg_difference"]
        stalled = [st["step_error"] for st in steps[5:]]
        assert min(stalled) > 1.0 * s["cycle"]["leg_asymmetry"], stalled
    else:
        assert s["cycle"]["period"] == 1 and s["cycle"]["leg_asymmetry"] == 0.0
        assert all(st["step_error"] == st["cycle_error"] for st in steps)


@pytest.mark.parametrize("name", ROBOTS)
def test_mean_speed_is_the_derived_speed(walks, robot_folder, name) -> None:
    derived = derive_gait(load_robot_named(name, robot_folder)).gait.speed
    assert walks[name]["gait"]["speed"] == derived
    assert walks[name]["mean_speed"] == pytest.approx(derived, rel=0.02)


def test_scaled_rabbits_walk_rabbits_walk_in_their_units(walks, biped) -> None:
    """Dynamic similarity: the scaled RABBITs walk RABBIT's derived walk, with times x√s,
    lengths x s and torques x s⁴ (from 0.5 to 1.5, in steady walking)."""
    from rabbit_pin.app import walk

    rabbit = walk(biped, derive_gait(biped), steps=6).summary
    assert derive_gait(biped).gait == GaitParameters()
    ref = rabbit["steps"][5]
    for name, (scale, _) in SCALED.items():
        step = walks[name]["steps"][5]
        assert step["duration"] == pytest.approx(ref["duration"] * math.sqrt(scale), rel=1e-5)
        # extrema over the recorded samples, whose 5 ms grid does not scale with the walk
        assert step["min_swing_clearance"] == pytest.approx(
            ref["min_swing_clearance"] * scale, rel=1e-2
        )
        assert step["max_abs_torque"] == pytest.approx(ref["max_abs_torque"] * scale**4, rel=1e-3)
        assert step["max_friction_ratio"] == pytest.approx(ref["max_friction_ratio"], rel=1e-3)
