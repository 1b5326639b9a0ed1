"""``rabbit-pin check``: the verdict on good robots, on every broken URDF of the catalogue,
and what the report shows (issue #11)."""

from __future__ import annotations

import re

import pytest

from rabbit_pin.app.cli import main
from rabbit_pin.check import check_robot, format_check
from rabbit_pin.exceptions import ParameterError
from rabbit_pin.resources import example_robot_data_file, urdf_path

GOOD = {
    "rabbit": {"robot": "rabbit"},
    "heron": {"urdf": urdf_path("heron.urdf")},
    "westervelt": {"urdf": urdf_path("westervelt_example.urdf")},
    "bolt": {"robot": "bolt"},
    "bolt_by_hand": {
        "urdf": example_robot_data_file("bolt_description/robots/bolt.urdf"),
        "locked": {"FL_HAA": 0.0, "FR_HAA": 0.0},
        "feet": ("FL_FOOT", "FR_FOOT"),
    },
}


@pytest.mark.parametrize("name", GOOD)
def test_good_robots_are_usable(name) -> None:
    report = check_robot(**GOOD[name])
    assert report.usable, report.problem
    assert report.biped is not None and report.final_state is not None
    text = format_check(report)
    assert text.splitlines()[-1] == "verdict: usable planar biped"
    for part in ("as written (yourdfpy)", "as loaded (Pinocchio)", "total mass:",
                 "effort limits [N m]:", "joint ranges [rad]:", "COM x [m]",
                 "linear torso model (20): a = ", "gait: the paper's gait scaled",
                 "final state (52): feasible", "within reach: least peaks found"):
        assert part in text, part
    # the reach check of rabbit-pin walk: every step searched is within the limits
    assert report.reach is not None and report.reach.cycle_step is not None
    for effort in (report.reach.first_step, report.reach.cycle_step):
        assert effort.torque_fraction <= 1.0 and effort.friction_ratio <= 0.6


def test_the_report_has_the_torso_model_of_the_controller() -> None:
    from rabbit_pin.controller import ChemoriController
    from rabbit_pin.robots import load_robot

    report = check_robot(robot="bolt")
    assert report.linear_model is not None
    lm = ChemoriController(load_robot("bolt")).linear_model
    assert report.linear_model.a == lm.a
    assert f"a = {lm.a:.6g} 1/s^2" in format_check(report)


def test_every_broken_urdf_gets_its_reason(bad_urdf, bad_case) -> None:
    """The whole catalogue of tests/conftest.py (missing file, entities, three legs, a
    missing knee, a wrong axis, bad masses, ...): not usable, with the loader's message."""
    report = check_robot(bad_urdf)
    assert not report.usable and report.biped is None
    assert report.problem_kind == bad_case.error.__name__
    assert re.search(bad_case.fragment, report.problem, re.IGNORECASE), report.problem
    assert format_check(report).splitlines()[-1].startswith(
        f"verdict: NOT usable ({bad_case.error.__name__}): "
    )


def test_a_readable_but_broken_urdf_is_listed_as_written(bad_urdfs, tmp_path) -> None:
    path = bad_urdfs["hip_axis_x"].materialise(tmp_path)
    text = format_check(check_robot(path))
    assert "as written (yourdfpy): robot 'rabbit', 7 links, 6 joints" in text
    assert "left_hip: revolute, torso -> left_femur axis (1, 0, 0)" in text
    assert "as loaded" not in text


@pytest.mark.parametrize(
    ("kwargs", "kind", "fragment"),
    [
        ({"feet": ("left_femur", "right_foot")}, "NotAPlanarBipedError", "0 of the named feet"),
        ({"feet": ("left_foot", "nowhere")}, "NotAPlanarBipedError", "no frame named 'nowhere'"),
        ({"locked": {"left_ankle": 0.0}}, "ParameterError", "no joint of the model"),
        ({"locked": {"left_knee": 0.3}}, "NotAPlanarBipedError", "1 joint|four|knee"),
    ],
)
def test_bad_reduction_options_are_reasons_too(kwargs, kind, fragment) -> None:
    report = check_robot(urdf_path(), **kwargs)
    assert not report.usable and report.problem_kind == kind
    assert re.search(fragment, report.problem), report.problem


def test_an_infeasible_gait_names_the_binding_condition(robot_folder) -> None:
    """RABBIT x0.5 with the paper's literal gait (the issue's first failure): the velocity
    box binds. Its derived gait is feasible."""
    from conftest import load_robot_named

    biped = load_robot_named("rabbit_x0.5", robot_folder)
    derived = check_robot(biped.urdf)
    assert derived.usable
    paper = check_robot(biped.urdf, paper=True)
    assert not paper.usable and paper.biped is not None
    assert paper.problem_kind == "InfeasibleGaitError"
    assert "binding: velocity box" in paper.problem


def test_a_robot_too_large_for_the_gaits_bounds_gets_a_verdict(tmp_path) -> None:
    """RABBIT x26 (legs of 21 m): its scaled swing clearance breaks a bound of the gait.
    The report still has the robot and its torso model, and says why in its verdict."""
    from scaled import scaled_rabbit

    urdf = tmp_path / "giant.urdf"
    urdf.write_text(scaled_rabbit(26.0, effort=26.0**4))
    report = check_robot(urdf)
    assert not report.usable and report.biped is not None and report.linear_model is not None
    assert report.problem_kind == "ParameterError"
    assert report.problem is not None and "no gait can be derived" in report.problem
    assert "swing_clearance" in report.problem
    assert format_check(report).splitlines()[-1].startswith("verdict: NOT usable (ParameterError)")


def test_a_robot_too_weak_for_its_gait_is_not_usable_and_says_by_how_much(tmp_path,
                                                                         capsys) -> None:
    """RABBIT with 5 N·m motors loads and its gait has a final state, but walk would refuse
    it: check says so with the same number (the first step's least peak torque)."""
    weak = tmp_path / "weak.urdf"
    weak.write_text(urdf_path().read_text().replace('effort="150"', 'effort="5"'))
    report = check_robot(weak)
    assert not report.usable and report.final_state is not None
    assert report.problem_kind == "InfeasibleGaitError"
    assert report.reach is not None and report.reach.cycle_step is None  # one reason is enough
    fraction = report.reach.first_step.torque_fraction
    assert fraction > 1.0
    assert report.problem is not None
    assert f"{100 * fraction:.1f}% of the effort limit" in report.problem
    assert "its derived gait is beyond the robot (the first step from rest" in report.problem
    # the command: exit 2 with that verdict; without the reach check, usable as before
    assert main(["check", str(weak)]) == 2
    assert capsys.readouterr().out.splitlines()[-1].startswith(
        "verdict: NOT usable (InfeasibleGaitError): its derived gait is beyond the robot")
    assert main(["check", str(weak), "--no-reach-check"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1] == "verdict: usable planar biped" and "within reach" not in out
    assert out.splitlines()[-2].startswith("reach check: skipped")


def test_knees_that_bend_the_other_way_are_refused_at_the_standing_start(tmp_path) -> None:
    """RABBIT's knees turned about -y with the range kept: about +y they bend only
    backwards ([-1.5, 0]). No initial_knee_flexion (in (0, pi/2)) can help, and the
    message says so, with the URDF's own range."""
    import re as _re

    from rabbit_pin import load_biped
    from rabbit_pin.app import walk
    from rabbit_pin.exceptions import InfeasibleGaitError
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.scenario import standing_start

    text = urdf_path().read_text()
    flipped, n = _re.subn(r'(<joint name="(left|right)_knee".*?)<axis xyz="0 1 0"/>',
                          r'\1<axis xyz="0 -1 0"/>', text, flags=_re.S)
    assert n == 2
    path = tmp_path / "backward_knees.urdf"
    path.write_text(flipped)
    report = check_robot(path)
    assert not report.usable and report.problem_kind == "InfeasibleGaitError"
    assert report.problem is not None and "bends only backwards" in report.problem
    with pytest.raises(InfeasibleGaitError, match="bends only backwards"):
        walk(load_biped(path), steps=1)
    with pytest.raises(InfeasibleGaitError) as info:
        standing_start(load_biped(path), GaitParameters())
    message = str(info.value)
    assert ("the standing start inside the joint ranges (joint left_knee (knee_st) bends only "
            "backwards: its URDF range [0, 1.5] rad (about its axis, -y; [-1.5, 0] rad about "
            "+y) has no positive angle") in message
    assert "rabbit-pin's gaits need knees that flex forward" in message
    assert "not supported as described, or its knee axis or range is wrong" in message
    assert "initial_knee_flexion" not in message  # advice that cannot work


def test_a_birds_knee_range_about_plus_y_is_refused_as_such(tmp_path) -> None:
    """A knee range [-2, 0] about +y (a bird's knee): the same reason, the range as written."""
    from rabbit_pin import load_biped
    from rabbit_pin.exceptions import InfeasibleGaitError
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.scenario import standing_start

    path = tmp_path / "bird_knees.urdf"
    path.write_text(urdf_path().read_text().replace('lower="0.0" upper="1.5"',
                                                    'lower="-2" upper="0"'))
    with pytest.raises(InfeasibleGaitError) as info:
        standing_start(load_biped(path), GaitParameters())
    assert ("joint left_knee (knee_st) bends only backwards: its URDF range [-2, 0] rad "
            "(about its axis, +y) has no positive angle") in str(info.value)


def test_check_takes_the_urdf_as_an_option_too(capsys) -> None:
    """As walk, info and analyze do: --urdf FILE; the positional URDF and --urdf together are
    one line, exit 2."""
    heron = str(urdf_path("heron.urdf"))
    assert main(["check", "--urdf", heron, "--no-reach-check"]) == 0
    assert "robot: heron" in capsys.readouterr().out
    assert main(["check", str(urdf_path()), "--urdf", heron]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rabbit-pin: error: --urdf="), lines
    assert "so does the positional URDF" in lines[0] and "give it once" in lines[0]
    # a URDF and --robot: the option named as walk names it
    assert main(["check", "--urdf", heron, "--robot", "heron"]) == 2
    assert capsys.readouterr().err.strip() == ("rabbit-pin: error: --robot='heron': give a "
                                               "URDF or --robot, not both")


def test_a_zero_length_tibia_is_named_by_check(capsys) -> None:
    assert main(["check", "--robot", "bolt", "--feet", "FL_LOWER_LEG,FR_LOWER_LEG"]) == 2
    verdict = capsys.readouterr().out.splitlines()[-1]
    assert "foot frame 'FL_LOWER_LEG' of leg 'FL_HFE' is at the knee joint above it" in verdict
    assert "a tibia of zero length" in verdict and "--feet FL_FOOT,FR_FOOT" in verdict


def test_check_command_exit_status(capsys, tmp_path, bad_urdfs) -> None:
    assert main(["check", "--robot", "bolt"]) == 0
    out = capsys.readouterr().out
    assert "verdict: usable planar biped" in out and "locked joints [rad]: FL_HAA = 0" in out
    assert main(["check", str(urdf_path("heron.urdf"))]) == 0
    assert "robot: heron" in capsys.readouterr().out
    bolt = str(example_robot_data_file("bolt_description/robots/bolt.urdf"))
    assert main(["check", bolt]) == 2
    assert "--lock FL_HAA=0,FR_HAA=0" in capsys.readouterr().out.splitlines()[-1]
    assert main(["check", bolt, "--lock", "FL_HAA=0,FR_HAA=0", "--feet", "FL_FOOT,FR_FOOT"]) == 0
    capsys.readouterr()
    # --lock repeated: the joints of every --lock together, as one --lock with them all
    assert main(["check", bolt, "--lock", "FL_HAA=0", "--lock", "FR_HAA=0", "--feet",
                 "FL_FOOT,FR_FOOT"]) == 0
    assert "locked joints [rad]: FL_HAA = 0, FR_HAA = 0" in capsys.readouterr().out
    path = bad_urdfs["three_legs"].materialise(tmp_path)
    assert main(["check", str(path)]) == 2
    assert "exactly two legs" in capsys.readouterr().out.splitlines()[-1]


@pytest.mark.parametrize(
    "argv",
    [
        ["check", "--robot", "atlas"],
        ["check", str(urdf_path()), "--robot", "bolt"],
        ["check", "--lock", "FL_HAA"],
        ["check", "--lock", "FL_HAA=zero"],
        ["check", "--feet", "FL_FOOT"],
        ["walk", "--robot", "bolt", "--lock", "FL_HAA=0,FL_HAA=1"],
        ["walk", "--robot", "bolt", "--lock", "FL_HAA=0", "--lock", "FL_HAA=1"],
        ["info", "--robot", "nope"],
    ],
)
def test_bad_options_are_one_line_exit_2(argv, capsys) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rabbit-pin: error: "), lines


def test_check_robot_refuses_both_a_urdf_and_a_name() -> None:
    with pytest.raises(ParameterError, match="not both"):
        check_robot(urdf_path(), robot="rabbit")


def test_a_visual_the_viewer_cannot_read_is_noted_before_the_verdict(tmp_path, capsys) -> None:
    """A package:// mesh that is nowhere: the robot walks, so check finds it usable, but
    walk --html or --view would fail on it; check says so above its verdict, and says
    nothing when every visual loads."""
    box = '<geometry><box size="0.06 0.22 0.625"/></geometry>'
    text = urdf_path().read_text()
    assert text.count(box) == 1  # the torso's
    path = tmp_path / "mesh.urdf"
    path.write_text(text.replace(
        box, '<geometry><mesh filename="package://nowhere/meshes/torso.stl"/></geometry>'))
    assert main(["check", str(path), "--no-reach-check"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[-1] == "verdict: usable planar biped"
    assert lines[-2].startswith("drawing: walk --html or --view would fail (walking would "
                                "not): cannot read the <visual> elements of"), lines[-2]
    assert "package://nowhere/meshes/torso.stl" in lines[-2] and "--package-dir" in lines[-2]
    assert main(["check", "--no-reach-check"]) == 0
    assert "drawing:" not in capsys.readouterr().out


def test_a_loaded_biped_is_checked_as_it_was_loaded() -> None:
    """check_robot takes a Biped too (what app.walk takes): a URDF's, with its inspection,
    or a Pinocchio model's given in code, without one; the verdict and the numbers are
    those of the URDF checked by path. Loading options with it are refused."""
    import pinocchio as pin

    from rabbit_pin.model import load_biped

    by_path = check_robot(reach=False)
    loaded = check_robot(load_biped(), reach=False)
    assert loaded.usable and loaded.source.startswith("loaded biped rabbit (")
    assert loaded.inspection == by_path.inspection != ""
    assert loaded.final_state is not None and by_path.final_state is not None
    assert loaded.final_state.step_length == by_path.final_state.step_length
    text = urdf_path().read_text()
    model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
    in_code = check_robot(load_biped(model), reach=False)
    assert in_code.usable and in_code.inspection == ""
    assert in_code.source == "loaded biped rabbit (a Pinocchio model given in code)"
    assert in_code.final_state is not None
    assert in_code.final_state.step_length == pytest.approx(by_path.final_state.step_length,
                                                            rel=1e-12)
    for kwargs in ({"robot": "rabbit"}, {"locked": {"x": 0.0}}, {"feet": ("a", "b")},
                   {"package_dirs": ["."]}):
        with pytest.raises(ParameterError, match="a loaded Biped is checked as it was loaded"):
            check_robot(load_biped(), **kwargs)
