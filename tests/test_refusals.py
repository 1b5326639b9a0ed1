"""What a new user's trial of the README found: inputs that were taken without a word.

Each was a silent wrong answer, a traceback or an overwritten file. Now each is refused
with one line (the CLI, exit 2, nothing written) or a typed exception (the API), or says
on stderr what is not modelled. The URDF edits that are refused by the loader are in
``conftest.BAD_URDFS`` (``inertial_without_mass``, ``two_inertials``, ``mimic_knee``,
``range_lower_above_upper``, ``range_upper_missing``, ``zero_axis``, ``axis_without_xyz``).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from bounded import run_cli
from conftest import example_robot_urdf

from rabbit_pin import load_biped
from rabbit_pin.app.cli import build_parser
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


def test_a_mimic_on_a_locked_joint_is_allowed(tmp_path: Path) -> None:
    """Only a joint the model moves must not mimic: Bolt's abductions are locked away."""
    text = example_robot_urdf("bolt_description/robots/bolt.urdf").read_text()
    tag = '<joint name="FR_HAA" type="revolute">'
    assert tag in text
    path = tmp_path / "bolt_mimic.urdf"
    path.write_text(text.replace(tag, tag + '\n    <mimic joint="FL_HAA"/>', 1))
    biped = load_biped(path, locked={"FL_HAA": 0.0, "FR_HAA": 0.0})
    assert "FR_HAA" not in biped.model.names
    with pytest.raises(NotAPlanarBipedError, match="'FR_HAA' mimics joint 'FL_HAA'"):
        load_biped(path, locked={"FL_HAA": 0.0, "FL_HFE": 0.0})  # FR_HAA left moving


def test_nan_effort_limits_of_a_model_are_refused() -> None:
    model = pin.buildModelFromUrdf(str(RABBIT))
    model.effortLimit = np.full(model.nv, np.nan)
    with pytest.raises(NotAPlanarBipedError, match="effort limits are NaN or have a lower end"):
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
    """A hip range [0, 1.2] leaves out the standing start: not usable, reach check or not."""
    path = tmp_path / "hip_from_0.urdf"
    path.write_text(_rabbit_with('lower="-1.2" upper="1.2"', 'upper="1.2"'))
    report = check_robot(path, reach=False)
    assert not report.usable and report.problem_kind == InfeasibleGaitError.__name__
    assert "the standing start inside the joint ranges" in report.problem
    assert "joint left_hip (hip_st) would be at -0.0500 rad" in report.problem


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
    done.assert_one_error_line(rf"{option}=.*robot\.urdf': is the robot's URDF, which this "
                               rf"command reads; writing the {what} there would overwrite it")
    assert urdf.read_text() == RABBIT.read_text()


def test_view_never_writes_over_its_record(saved_walk: Path, tmp_path: Path) -> None:
    record = tmp_path / "walk.npz"
    record.write_bytes(saved_walk.read_bytes())
    done = run_cli("view", str(record), "--html", str(record), cwd=tmp_path)
    done.assert_one_error_line(r"--html=.*: is the walk record to show, which this command "
                               "reads")
    assert record.read_bytes() == saved_walk.read_bytes()


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["--table", "robot.urdf"], r"--table='robot\.urdf': is the robot's URDF"),
        (["--table", "b.csv", "--png", "fig.txt"], r"--png='fig\.txt': must name a \.png file"),
        (["--table", "b.png"], r"--table, --png='b\.png': two outputs name the same file"),
        (["--table", "t.csv", "--png", "t.csv.json"], r"--png='t\.csv\.json': must name a \.png"),
        (["--table", "robot.urdf.json"],
         r"--table='robot\.urdf\.json\.json': is the robot's URDF, .* writing the table's "
         "sidecar there"),
    ],
    ids=["table-is-urdf", "png-suffix", "table-is-png", "png-is-sidecar", "sidecar-is-urdf"],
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
    done.assert_one_error_line(r"--json=.*robot\.urdf': is the robot's URDF")
    assert urdf.read_text() == RABBIT.read_text()


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["walk", "--rate", "5"], r"--rate=5\.0: sets the playback speed of --view or --html"),
        (["analyze", "speeds", "--speed", "0.2"], r"--speed=0\.2: is set by the map's grid"),
        (["analyze", "speeds", "--step-time", "1"], r"--step-time=1\.0: is set by the map's"),
        (["analyze", "push", "--tolerance", "100"],
         r"tolerance=100\.0: must be smaller than max_impulse = 20 N·s"),
        (["analyze", "push", "--phases", "-1:0.5:3"], r"phases='-1\.0:0\.5:3': phases must lie"),
        (["walk", "--plots", "no_such_folder/figures"],
         r"cannot create the plots folder 'no_such_folder/figures'"),
    ],
    ids=["rate-without-view", "speeds-speed", "speeds-step-time", "push-tolerance",
         "negative-range", "plots-parent"],
)
def test_meaningless_options_are_refused(tmp_path: Path, args: list[str], pattern) -> None:
    run_cli(*args, cwd=tmp_path).assert_one_error_line(pattern)
    assert list(tmp_path.iterdir()) == []


def test_a_range_that_starts_negative_is_a_value() -> None:
    args = build_parser().parse_args(["analyze", "basin", "--x", "torso=0:1:2",
                                      "--y", "torso_rate=0:1:2"])
    assert args.x == "torso=0:1:2"
    args = build_parser().parse_args(["analyze", "push", "--phases", "-0.5:0.5:3"])
    assert args.phases == "-0.5:0.5:3"


def test_the_json_says_the_reach_check_was_skipped(tmp_path: Path) -> None:
    out = tmp_path / "walk.json"
    done = run_cli("walk", "--steps", "1", "--no-reach-check", "--json", str(out), cwd=tmp_path,
                   timeout=120)
    assert done.returncode == 0, done.stderr
    summary = json.loads(out.read_text())
    assert "reach" in summary and summary["reach"] is None
