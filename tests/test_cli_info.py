"""``rabbit-pin info``: the report's numbers, one-line errors with status 2, the script."""

from __future__ import annotations

import argparse
import hashlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rabbit_pin.app import cli
from rabbit_pin.info import body_infos, format_info, standing_hip_height
from rabbit_pin.resources import urdf_path

ERROR_LINE = re.compile(r"^rabbit-pin: error: \S.*$")


def _numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+", line)]


def test_info_rabbit_numbers(capsys) -> None:
    assert cli.main(["info"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "robot: rabbit" in out
    assert f"urdf: {urdf_path()}" in out
    assert f"urdf sha256: {hashlib.sha256(urdf_path().read_bytes()).hexdigest()} " in out
    assert "total mass: 32.0000 kg" in out
    assert "standing hip height: 0.8000 m" in out
    assert "effort limits [N m]: left_hip 150, left_knee 150, right_hip 150, right_knee 150" in out
    rows = {line.split()[0]: _numbers(line) for line in out.splitlines() if line.startswith("  ")}
    # mass, length (femur/tibia), COM x, COM z, I_yy
    assert rows["torso"] == [12.0, 0.0, 0.24, 1.33]
    for side in ("left", "right"):
        assert rows[f"{side}_femur"] == [6.8, 0.4, 0.0, -0.11, 0.47], side
        assert rows[f"{side}_tibia"] == [3.2, 0.4, 0.0, -0.24, 0.2], side
    assert "leg 0: hip left_hip (sign +1), knee left_knee (sign +1), foot frame left_foot" in out
    assert "leg 1: hip right_hip (sign +1), knee right_knee (sign +1), foot frame right_foot" in out


def test_info_westervelt_shows_flipped_signs(capsys) -> None:
    path = urdf_path("westervelt_example.urdf")
    assert cli.main(["info", "--urdf", str(path)]) == 0
    out = capsys.readouterr().out
    assert "robot: westervelt_example" in out
    assert "total mass: 40.0000 kg" in out
    assert "hip hipB (sign -1), knee kneeB (sign -1), foot frame toeB" in out
    assert "hip hipA (sign +1), knee kneeA (sign +1), foot frame toeA" in out
    rows = {line.split()[0]: _numbers(line) for line in out.splitlines() if line.startswith("  ")}
    assert rows["body"] == [20.0, 0.0, 0.2, 2.22]
    assert rows["thigh_b"] == [6.8, 0.4, 0.0, -0.163, 1.08]
    assert rows["shin_a"] == [3.2, 0.4, 0.0, -0.128, 0.93]


def test_info_text_is_built_from_the_model(biped) -> None:
    bodies = body_infos(biped)
    assert [b.name for b in bodies][0] == "torso" and bodies[0].length is None
    assert sum(b.mass for b in bodies) == pytest.approx(32.0, abs=1e-12)
    assert standing_hip_height(biped) == pytest.approx(0.8, abs=1e-12)
    text = format_info(biped)
    assert not text.endswith("\n") and "Traceback" not in text


def test_bad_urdf_is_one_line_and_status_2(bad_case, bad_urdf: Path, capsys) -> None:
    status = cli.main(["info", "--urdf", str(bad_urdf)])
    out, err = capsys.readouterr()
    assert status == 2, f"{bad_case.name}: status {status}"
    assert out == "", f"{bad_case.name}: wrote to stdout"
    lines = err.splitlines()
    assert len(lines) == 1 and ERROR_LINE.match(lines[0]), f"{bad_case.name}: stderr {err!r}"
    assert re.search(bad_case.fragment, lines[0], re.IGNORECASE), f"{bad_case.name}: {lines[0]}"


@pytest.mark.parametrize(
    "argv",
    [[], ["nonsense"], ["info", "--no-such-option"], ["info", "--urdf"]],
    ids=["no-command", "unknown-command", "unknown-option", "missing-value"],
)
def test_usage_errors_exit_2(argv: list[str], capsys) -> None:
    """One line, as every other error, naming the help to read."""
    assert cli.main(argv) == 2, argv
    out, err = capsys.readouterr()
    lines = err.splitlines()
    assert out == "" and len(lines) == 1 and ERROR_LINE.match(lines[0]), (argv, err)
    assert "--help')" in lines[0], lines[0]


def test_help_exits_0(capsys) -> None:
    assert cli.main(["--help"]) == 0
    assert "info" in capsys.readouterr().out
    assert cli.main(["info", "--help"]) == 0
    assert "--urdf" in capsys.readouterr().out


def test_a_registered_subcommand_is_dispatched(monkeypatch, capsys) -> None:
    """The extension pattern: one registry entry adds a subcommand with its own options."""

    def add(parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--steps", type=int, default=3)

    def run(args: argparse.Namespace) -> int:
        if args.steps < 0:
            from rabbit_pin.exceptions import ParameterError

            raise ParameterError("steps", args.steps, "must be\nnon-negative")
        print(f"walked {args.steps} steps")
        return 0

    registry = {**cli.COMMANDS, "demo": cli.Subcommand(add, run, "simulate a walk")}
    assert cli.main(["demo", "--steps", "5"], subcommands=registry) == 0
    assert capsys.readouterr().out == "walked 5 steps\n"
    assert cli.main(["demo", "--steps", "-1"], subcommands=registry) == 2
    assert capsys.readouterr().err == "rabbit-pin: error: steps=-1: must be non-negative\n"
    assert cli.main(["info"], subcommands=registry) == 0  # the built-in commands remain
    assert "total mass: 32.0000 kg" in capsys.readouterr().out
    # the default registry is untouched
    assert cli.main(["demo"]) == 2
    assert "invalid choice: 'demo'" in capsys.readouterr().err
    # or, equivalently, by registering in the module's table
    monkeypatch.setitem(cli.COMMANDS, "demo", registry["demo"])
    assert cli.main(["demo", "--steps", "1"]) == 0
    assert capsys.readouterr().out == "walked 1 steps\n"


def _script() -> Path:
    return Path(sys.executable).parent / ("rabbit-pin.exe" if os.name == "nt" else "rabbit-pin")


def _run_script(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    script = _script()
    if not script.exists():
        pytest.skip(f"console script not installed at {script}")
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    return subprocess.run(
        [str(script), *args], capture_output=True, text=True, timeout=60, env=env, cwd=cwd
    )


def test_console_script_info(tmp_path: Path) -> None:
    done = _run_script("info", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert "total mass: 32.0000 kg" in done.stdout
    assert "standing hip height: 0.8000 m" in done.stdout


@pytest.mark.parametrize(
    "name", ["missing_file", "unknown_parent_link", "billion_laughs", "three_legs", "ur5_arm"]
)
def test_console_script_bad_urdf(bad_urdfs, name: str, tmp_path: Path) -> None:
    """The real process: exactly one stderr line, even when C++ code (urdfdom) complains."""
    case = bad_urdfs[name]
    done = _run_script("info", "--urdf", str(case.materialise(tmp_path)), cwd=tmp_path)
    assert done.returncode == 2, f"{name}: {done.stderr}"
    assert done.stdout == "", name
    lines = done.stderr.splitlines()
    assert len(lines) == 1 and ERROR_LINE.match(lines[0]), f"{name}: {done.stderr!r}"
    assert re.search(case.fragment, lines[0], re.IGNORECASE), f"{name}: {lines[0]}"
