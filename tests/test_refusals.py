"""What a new user's trial of the README found: inputs that were taken without a word.

Each was a silent wrong answer, a traceback or an overwritten file. Now each is refused
with one line (the CLI, exit 2, nothing written) or a typed exception (the API), or says
on stderr what is not modelled. The URDF edits that are refused by the loader are in
``conftest.BAD_URDFS`` (``inertial_without_mass``, ``two_inertials``, ``mimic_knee``,
``range_lower_above_upper``, ``range_upper_missing``, ``zero_axis``, ``axis_without_xyz``).
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from bounded import run_cli
from conftest import example_robot_urdf

from rabbit_pin import load_biped
from rabbit_pin.app import walk
from rabbit_pin.app.cli import analyze, build_parser, main
from rabbit_pin.check import check_robot, format_check
from rabbit_pin.exceptions import (
    InfeasibleGaitError,
    NotAPlanarBipedError,
    ParameterError,
    ParameterTypeError,
    URDFError,
)
from rabbit_pin.resources import urdf_path
from rabbit_pin.robots import load_robot

RABBIT = urdf_path()
RABBIT_TEXT = RABBIT.read_text()


def _rabbit_with(old: str, new: str) -> str:
    text = RABBIT.read_text()
    assert old in text
    return text.replace(old, new, 1)


# --- the loader ---------------------------------------------------------------------------
def test_joint_damping_is_said_to_be_not_modelled(tmp_path: Path, capsys) -> None:
    """The walk is frictionless whatever the URDF says: one line says so, naming the joint."""
    path = tmp_path / "damped.urdf"
    path.write_text(_rabbit_with('<joint name="right_knee" type="revolute">',
                                 '<joint name="right_knee" type="revolute">\n'
                                 '    <dynamics damping="20" friction="5"/>'))
    capsys.readouterr()
    load_biped(path)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("note: the joint damping and friction of "
                                                   "right_knee (damping 20 N m s/rad, friction 5")
    assert "are not modelled: the simulated joints are frictionless" in err
    load_biped(RABBIT)
    assert capsys.readouterr().err == ""  # RABBIT's URDF has none


def test_ranges_in_degrees_are_said_to_look_like_degrees(tmp_path: Path, capsys) -> None:
    """A range of [0, 115] "rad" is read as written (it never binds): one line says that it
    looks like degrees. Bolt's placeholder ranges of +-10 rad get no such line."""
    path = tmp_path / "degrees.urdf"
    text = RABBIT_TEXT.replace('lower="0.0" upper="1.5"', 'lower="0" upper="115"')
    path.write_text(text.replace('lower="-1.2" upper="1.2"', 'lower="-60" upper="75"'))
    capsys.readouterr()
    load_biped(path)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith(
        "note: the ranges of left_hip [-60, 75], left_knee [0, 115], right_hip [-60, 75], "
        "right_knee [0, 115] rad are wider than a full turn: they look like degrees (URDF "
        "uses radians")
    load_robot("bolt")
    load_biped(RABBIT)
    assert capsys.readouterr().err == ""


def test_masses_in_grams_are_said_to_look_like_grams(tmp_path: Path, capsys) -> None:
    """RABBIT with every mass and inertia written in grams: 32 000 kg, one line says so."""
    import re

    def in_grams(match: re.Match[str]) -> str:
        return f'{match.group(1)}="{1000.0 * float(match.group(2)):g}"'

    text = re.sub(r'(value|ixx|iyy|izz)="([-0-9.e]+)"', in_grams, RABBIT_TEXT)
    path = tmp_path / "grams.urdf"
    path.write_text(text)
    capsys.readouterr()
    assert load_biped(path).total_mass == pytest.approx(32000.0)
    assert capsys.readouterr().err == ("note: the robot weighs 32000 kg: its masses look like "
                                       "grams (URDF uses kilograms: 32000 g is 32 kg)\n")


def test_a_mimic_on_a_locked_joint_is_allowed(tmp_path: Path) -> None:
    """Only a joint the model moves must not mimic: Bolt's abductions are locked away."""
    text = example_robot_urdf("bolt_description/robots/bolt.urdf").read_text()

    def with_mimic(joint: str, of: str) -> Path:
        tag = f'<joint name="{joint}" type="revolute">'
        assert tag in text
        path = tmp_path / f"bolt_{joint}.urdf"
        path.write_text(text.replace(tag, tag + f'\n    <mimic joint="{of}"/>', 1))
        return path

    lock = {"FL_HAA": 0.0, "FR_HAA": 0.0}
    biped = load_biped(with_mimic("FR_HAA", "FL_HAA"), locked=lock)
    assert "FR_HAA" not in biped.model.names
    with pytest.raises(NotAPlanarBipedError, match="'FR_KFE' mimics joint 'FL_KFE'"):
        load_biped(with_mimic("FR_KFE", "FL_KFE"), locked=lock)  # a knee: it moves


@pytest.mark.parametrize(
    ("limits", "index", "value", "pattern"),
    [
        ("effortLimit", slice(None), np.nan,
         r"joint 'left_hip' has effort limits \[-150, nan\] \(NaN\)"),
        ("lowerPositionLimit", 2, 2.0,
         r"joint 'right_hip' has position limits \[2, 1\.2\] \(lower above upper\)"),
        ("lowerEffortLimit", 1, 200.0,
         r"joint 'left_knee' has effort limits \[200, 150\] \(lower above upper\)"),
    ],
    ids=["nan-effort", "inverted-range", "inverted-effort"],
)
def test_bad_limits_of_a_model_are_refused(limits: str, index, value: float, pattern) -> None:
    """Not Pinocchio's own ValueError, nor (an inverted range) a model loaded as it is."""
    model = pin.buildModelFromUrdf(str(RABBIT))
    array = getattr(model, limits).copy()
    array[index] = value
    setattr(model, limits, array)
    with pytest.raises(NotAPlanarBipedError, match=pattern):
        load_biped(model)


@pytest.mark.parametrize(
    ("call", "error", "pattern"),
    [
        (lambda: load_biped(RABBIT.read_text()), ParameterError,
         "urdf=.*: is XML text, not a path: write it to a file"),
        (lambda: load_biped("a" * 5000), URDFError, r"cannot be read \(File name too long\)"),
        (lambda: check_robot(123), ParameterTypeError, "urdf=123: must be a path"),
        (lambda: load_robot(None), ParameterTypeError, "robot=None: must be a robot name"),
        (lambda: load_robot(1), ParameterTypeError, "robot=1: must be a robot name"),
    ],
    ids=["xml-text", "name-too-long", "check-int", "robot-None", "robot-int"],
)
def test_api_errors_are_typed(call, error, pattern: str) -> None:
    with pytest.raises(error, match=pattern) as info:
        call()
    assert isinstance(info.value, TypeError) == (error is ParameterTypeError)


def test_check_refuses_the_standing_start_that_walk_refuses(tmp_path: Path) -> None:
    """A hip range [0, 1.2] leaves out the standing start (and the final pose): not usable,
    reach check or not, with the reason walk gives."""
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.scenario import standing_start

    path = tmp_path / "hip_from_0.urdf"
    path.write_text(_rabbit_with('lower="-1.2" upper="1.2"', 'upper="1.2"'))
    report = check_robot(path, reach=False)
    assert not report.usable and report.problem_kind == InfeasibleGaitError.__name__
    with pytest.raises(InfeasibleGaitError) as info:
        walk(load_biped(path), steps=1)
    assert str(info.value) in report.problem
    with pytest.raises(InfeasibleGaitError, match="the standing start inside the joint ranges"
                       r".*joint left_hip \(hip_st\) would be at -0\.0500 rad about \+y, "
                       r"outside its URDF range \[0, 1\.2\] rad \(about its axis, \+y\)"):
        standing_start(load_biped(path), GaitParameters())


def test_a_range_about_minus_y_is_quoted_as_the_urdf_gives_it(tmp_path: Path) -> None:
    """The left hip turned about -y with its URDF range [-1.2, 0]: about +y it is [0, 1.2],
    and the standing start (hip at -0.05 rad about +y) is outside it."""
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.scenario import standing_start

    text = RABBIT_TEXT.replace('<axis xyz="0 1 0"/>\n    <limit lower="-1.2" upper="1.2"',
                               '<axis xyz="0 -1 0"/>\n    <limit lower="-1.2" upper="0"', 1)
    assert text != RABBIT_TEXT
    path = tmp_path / "hip_about_minus_y.urdf"
    path.write_text(text)
    with pytest.raises(InfeasibleGaitError) as info:
        standing_start(load_biped(path), GaitParameters())
    assert ("joint left_hip (hip_st) would be at -0.0500 rad about +y, outside its URDF range "
            "[-1.2, 0] rad (about its axis, -y; [0, 1.2] rad about +y)") in str(info.value)
    assert "initial_knee_flexion=" in str(info.value)  # a hip: the current advice


def test_a_zero_c0_is_printed_without_a_sign() -> None:
    report = check_robot(reach=False)
    assert report.linear_model is not None and report.linear_model.c0 == 0.0
    assert re.search(r"c0 = 0 rad/s\^2", format_check(report))


# --- the command line ---------------------------------------------------------------------
@pytest.mark.parametrize(
    ("option", "what"),
    [("--json", "JSON summary"), ("--save", "walk record"), ("--html", "HTML")],
)
def test_walk_never_writes_over_its_urdf(tmp_path: Path, option: str, what: str) -> None:
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(RABBIT.read_text())
    done = run_cli("walk", "--urdf", str(urdf), "--steps", "1", "--no-reach-check", option,
                   str(tmp_path / "." / "robot.urdf"), cwd=tmp_path)
    done.assert_one_error_line(rf"{option}=.*robot\.urdf': the {what} would be written over "
                               "the robot's URDF, which this command reads")
    assert urdf.read_text() == RABBIT.read_text()


def test_view_never_writes_over_its_record(saved_walk: Path, tmp_path: Path) -> None:
    record = tmp_path / "walk.npz"
    record.write_bytes(saved_walk.read_bytes())
    done = run_cli("view", str(record), "--html", str(record), cwd=tmp_path)
    done.assert_one_error_line(r"--html=.*: the HTML would be written over the walk record to "
                               "show, which this command reads")
    assert record.read_bytes() == saved_walk.read_bytes()


def test_view_never_writes_over_the_recorded_robot(tmp_path: Path) -> None:
    """Without --urdf the robot is the one the record names: it is an input too."""
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(RABBIT.read_text())
    record = tmp_path / "walk.npz"
    walk(load_biped(urdf), steps=1).result.save(record)
    done = run_cli("view", str(record), "--html", "robot.urdf", cwd=tmp_path)
    done.assert_one_error_line(r"--html='robot\.urdf': the HTML would be written over the "
                               "robot's URDF")
    assert urdf.read_text() == RABBIT.read_text()


def test_an_output_linked_to_an_input_is_refused(tmp_path: Path) -> None:
    """A hard link is the same file under another name; a link loop is an error, not a
    traceback."""
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(RABBIT.read_text())
    os.link(urdf, tmp_path / "alias.json")
    done = run_cli("walk", "--urdf", str(urdf), "--json", "alias.json", cwd=tmp_path)
    done.assert_one_error_line(r"--json='alias\.json': the JSON summary would be written over "
                               "the robot's URDF")
    assert urdf.read_text() == RABBIT.read_text()
    (tmp_path / "loop").symlink_to("loop")
    run_cli("walk", "--json", "loop", cwd=tmp_path).assert_one_error_line(
        r"cannot write the JSON summary 'loop': .*loop")


def test_the_built_in_robot_is_an_input_of_analyze() -> None:
    """Without --urdf the robot's URDF is still read: no table may be written over it (checked
    in process, so that a failure cannot overwrite the shipped file)."""
    args = build_parser().parse_args(["analyze", "basin", "--table", str(RABBIT)])
    setup = analyze._setup(args)
    with pytest.raises(ParameterError, match=r"the table would be written over the robot's"):
        analyze._outputs(args, setup)
    assert RABBIT.read_text() == RABBIT_TEXT


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["--table", "robot.urdf"], r"--table='robot\.urdf': the table would be written over "
         "the robot's URDF"),
        (["--table", "b.csv", "--png", "fig.txt"], r"--png='fig\.txt': must name a \.png file"),
        (["--table", "b.png"], r"--table='b\.png': the table and the figure would be one file: "
         "give each its own name"),
        (["--table", "b.csv", "--png", "b.csv"], r"--png='b\.csv': must name a \.png file"),
        (["--table", "robot.urdf.json"],
         r"--table='robot\.urdf\.json': the table's sidecar 'robot\.urdf\.json\.json' would be "
         "written over the robot's URDF"),
    ],
    ids=["table-is-urdf", "png-suffix", "default-figure-is-table", "png-suffix-csv",
         "sidecar-is-urdf"],
)
def test_analyze_outputs_are_distinct_files(tmp_path: Path, args: list[str], pattern) -> None:
    urdf = tmp_path / ("robot.urdf.json.json" if "robot.urdf.json" in args else "robot.urdf")
    urdf.write_text(RABBIT.read_text())
    done = run_cli("analyze", "basin", "--urdf", str(urdf), "--steps", "1", "--workers", "0",
                   *args, cwd=tmp_path)
    done.assert_one_error_line(pattern)
    assert urdf.read_text() == RABBIT.read_text()
    assert [p.name for p in tmp_path.iterdir()] == [urdf.name]


def test_analyze_gait_never_writes_over_its_urdf(tmp_path: Path) -> None:
    urdf = tmp_path / "robot.urdf"
    urdf.write_text(RABBIT.read_text())
    done = run_cli("analyze", "gait", "--urdf", str(urdf), "--workers", "0", "--json", str(urdf),
                   cwd=tmp_path)
    done.assert_one_error_line(r"--json=.*robot\.urdf': the JSON would be written over the "
                               "robot's URDF")
    assert urdf.read_text() == RABBIT.read_text()


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["walk", "--rate", "5"], r"--rate=5\.0: sets the playback speed of --view or --html"),
        (["analyze", "speeds", "--speed", "0.2"], r"--speed=0\.2: is set by the map's grid"),
        (["analyze", "speeds", "--step-time", "1"], r"--step-time=1\.0: is set by the map's"),
        (["analyze", "push", "--tolerance", "100"],
         r"--tolerance=100\.0: must be smaller than --max-impulse = 20 N·s"),
        (["analyze", "push", "--phases", "-1:0.5:3"], r"phases='-1\.0:0\.5:3': phases must lie"),
        (["walk", "--plots", "no_such_folder/figures"],
         r"cannot create the plots folder 'no_such_folder/figures': its parent folder "
         r"'.*no_such_folder' does not exist; create it first"),
        (["walk", "my robot.urdf"], r"unrecognized arguments: my robot\.urdf; give the robot "
         r"as --urdf 'my robot\.urdf' \(see 'rabbit-pin walk --help'\)"),
        (["walk", "extra"], r"unrecognized arguments: extra \(see 'rabbit-pin walk --help'\)$"),
        (["analyze", "gait", "--bogus"],
         r"unrecognized arguments: --bogus \(see 'rabbit-pin analyze gait --help'\)$"),
        (["walk", "--robot", "heron", "b.urdf"], r"unrecognized arguments: b\.urdf; a command "
         r"takes one robot, and one is given already"),
        (["walk", "--html", ""], r"argument --html: an empty path: give the file or folder"),
        (["view", "", "--html", "x.html"], r"argument RESULT\.npz: an empty path: give the"),
    ],
    ids=["rate-without-view", "speeds-speed", "speeds-step-time", "push-tolerance",
         "negative-range", "plots-parent", "bare-urdf", "bare-word", "analysis-word",
         "second-urdf",
         "empty-html", "empty-record"],
)
def test_meaningless_options_are_refused(tmp_path: Path, args: list[str], pattern) -> None:
    run_cli(*args, cwd=tmp_path).assert_one_error_line(pattern)
    assert list(tmp_path.iterdir()) == []


def test_push_checks_its_sizes_before_the_fixed_point(tmp_path: Path, monkeypatch,
                                                    capsys) -> None:
    def no_fixed_point(*_: object) -> None:
        raise AssertionError("the fixed point was computed before the options were checked")

    monkeypatch.setattr(analyze, "_fixed_point", no_fixed_point)
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", "push", "--workers", "0", "--tolerance", "30"]) == 2
    assert "--tolerance=30.0: must be smaller than --max-impulse" in capsys.readouterr().err


def test_a_range_that_starts_negative_is_a_value() -> None:
    args = build_parser().parse_args(["analyze", "speeds", "--speeds", "-0.1:0.3:3"])
    assert args.speeds == "-0.1:0.3:3"
    args = build_parser().parse_args(["analyze", "push", "--phases", "-0.5:0.5:3"])
    assert args.phases == "-0.5:0.5:3"


# --- the second trial ------------------------------------------------------------------------
def test_the_largest_damping_still_walks_and_fails_as_a_walk() -> None:
    """At the bound the plant is stiff but integrable: the walk ends as a walk does."""
    import dataclasses

    from rabbit_pin.app import simulation_options
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.sim.options import MAX_JOINT_DAMPING

    gait = GaitParameters()
    opts = dataclasses.replace(simulation_options(gait), joint_damping=(MAX_JOINT_DAMPING,) * 4)
    result = walk(load_biped(), gait, steps=1, options=opts).result
    assert result.failure is not None and result.failure.kind == "slip"


def test_mismatch_damping_is_bounded_before_any_walk(tmp_path: Path) -> None:
    run_cli("analyze", "mismatch", "--workers", "0", "--damping", "1e200",
            cwd=tmp_path).assert_one_error_line(r"damping=1e\+200: must be at most 5000 N·m·s/rad")


def test_a_robot_choice_takes_a_mapping_and_lists() -> None:
    from rabbit_pin.robots import RobotChoice

    a = RobotChoice(robot="bolt", locked={"FL_HAA": 0.0, "FR_HAA": 0.0}, package_dirs=[Path(".")])
    b = RobotChoice(robot="bolt", locked=(("FL_HAA", 0.0), ("FR_HAA", 0.0)), package_dirs=(".",))
    assert a == b and hash(a) == hash(b) and a.locked == (("FL_HAA", 0.0), ("FR_HAA", 0.0))
    assert a.package_dirs == (".",)
    # one folder is one folder, as for load_biped (not the characters of its name)
    assert RobotChoice(package_dirs="meshes").package_dirs == ("meshes",)
    assert RobotChoice(feet=["l", "r"]).feet == ("l", "r")
    with pytest.raises(ParameterTypeError, match="feet"):  # a string: the loader refuses it
        RobotChoice(feet="l,r").load()
    with pytest.raises(ParameterTypeError, match="wants locked as"):
        RobotChoice(locked=5)


@pytest.mark.parametrize("value", [None, [0.05], "0.05"])
def test_a_simple_controller_refuses_a_sample_time_of_another_type(value) -> None:
    from rabbit_pin.sim.controllers import ZeroTorque

    with pytest.raises(ParameterTypeError, match="sample_time=.*must be a finite number > 0"):
        ZeroTorque(value)


def test_the_frame_bound_suggests_a_rate_that_meets_it() -> None:
    from rabbit_pin.viewer.frames import MAX_FRAMES, frame_count

    duration = 12.0033
    with pytest.raises(ParameterError) as info:
        frame_count(duration, 0.018)
    message = str(info.value)
    assert f"would have {int(duration * 30 / 0.018) + 1} frames" in message
    rate = float(re.search(r"use a rate of at least ([\d.e+-]+)$", message).group(1))
    assert rate > 0.018 and frame_count(duration, rate) <= MAX_FRAMES


def test_the_final_state_gives_the_hips_height_not_the_base() -> None:
    """Bolt's base link sits above its hips: the hip height is below the leg length."""
    from rabbit_pin.dynamics import BipedDynamics
    from rabbit_pin.final_state import solve_final_state
    from rabbit_pin.linear_model import linearize_torso
    from rabbit_pin.scaling import derive_gait

    biped = load_robot("bolt")
    dyn = BipedDynamics(biped)
    gait = derive_gait(biped).gait
    fs = solve_final_state(dyn, gait, linearize_torso(dyn))
    q, _ = dyn_state(dyn, fs.z)
    pin.forwardKinematics(biped.model, dyn.data, q)
    hip = dyn.data.oMi[biped.legs[0].hip_joint].translation[2]
    assert fs.hip_height == pytest.approx(hip, abs=1e-12)
    assert fs.hip_height < biped.leg_length < q[1]


def dyn_state(dyn, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from rabbit_pin.conventions import pinned_configuration

    q, k_prime = pinned_configuration(dyn.biped, dyn.data, z[:5], 0, 0.0)
    return q, k_prime @ z[5:]


def test_two_equal_difference_steps_are_refused() -> None:
    from rabbit_pin.app.analysis.fixed_point import analyze_gait

    with pytest.raises(ParameterError, match="must be two different steps"):
        analyze_gait(load_biped(), difference_steps=(1e-6, 1e-6))
