"""``rabbit-pin walk`` and ``rabbit-pin view``: exit statuses, JSON keys, files."""

from __future__ import annotations

import json
import re

import pytest

from rabbit_pin.app.cli import main

KEYS = {"status", "failure", "robot", "gait", "cycle", "steps", "mean_speed",
        "simulated_time", "wall_time"}
STEP_KEYS = {"index", "duration", "cycle_error", "step_error", "max_abs_torque",
             "min_normal_force",
             "max_friction_ratio", "min_swing_clearance", "hip_velocity_after_impact",
             "torso_rate_after_impact"}


def test_one_step_says_why_it_has_no_mean_speed(capsys):
    assert main(["walk", "--steps", "1", "--no-reach-check"]) == 0
    assert ("walk succeeded: 1 step, mean speed n/a (it needs two steps or more)"
            in capsys.readouterr().out)


def test_walk_writes_json_plots_record_and_html(tmp_path, capsys):
    js, npz, html = tmp_path / "w.json", tmp_path / "w.npz", tmp_path / "w.html"
    rc = main(["walk", "--steps", "2", "--json", str(js), "--save", str(npz),
               "--plots", str(tmp_path / "plots"), "--html", str(html)])
    out = capsys.readouterr().out
    assert rc == 0, out
    # two steps: walked, but the second's cycle error (5.7e-5) says it is still converging
    assert "walk succeeded: 2 steps, mean speed 0.1320 m/s over the last step" in out
    assert f"wrote {js}\n" in out and f"wrote {npz}\n" in out and f"wrote {html}\n" in out
    assert "; not at a cycle yet (cycle error 5.66e-05 at the last step, not below 1e-06)" in out
    summary = json.loads(js.read_text())
    assert KEYS <= summary.keys()
    assert summary["status"] == "ok" and summary["failure"] is None
    assert summary["robot"]["total_mass"] == pytest.approx(32.0)
    assert {"speed", "step_time", "sample_time", "impact_velocity",
            "post_impact_speed"} <= summary["gait"].keys()
    assert len(summary["steps"]) == 2 and STEP_KEYS <= summary["steps"][0].keys()
    assert summary["steps"][0]["cycle_error"] is None
    assert summary["cycle"]["period"] == 1  # RABBIT's legs are copies
    assert summary["steps"][1]["cycle_error"] == summary["steps"][1]["step_error"]
    assert len(list((tmp_path / "plots").glob("fig*.png"))) == 5
    assert html.stat().st_size > 1000
    html2 = tmp_path / "again.html"
    assert main(["view", str(npz), "--html", str(html2)]) == 0
    assert html2.stat().st_size > 1000


def test_failed_walk_exits_1_and_says_so(capsys):
    """A torso turning at -300 deg/s falls backwards at once (walked without the reach
    check, which refuses it before walking)."""
    rc = main(["walk", "--steps", "3", "--no-reach-check", "--torso-rate", "-3e2"])
    out = capsys.readouterr().out
    assert rc == 1
    assert "walk FAILED (fall) after 0 steps" in out
    # the step the fall cut short is the table's last row
    assert re.search(r"^\s+0\s+0\.\d{4}\s+\(failed\)\s", out, re.MULTILINE), out


@pytest.mark.parametrize(
    "argv",
    [
        ["walk", "--sample-time", "0.07"],
        ["walk", "--step-time", "-1"],
        ["walk", "--impact-velocity", "0.1"],
        ["walk", "--speed", "3"],
        ["walk", "--steps", "1", "--json", "/nonexistent-dir/x.json"],
        ["view", "/nonexistent.npz", "--html", "/tmp/x.html"],
        ["walk", "--steps", "1", "--rate", "0", "--html", "/tmp/x.html"],
        ["walk", "--steps", "1", "--plots", "/proc/no-such/dir"],
        ["walk", "--steps", "1", "--json", "/proc/x.json"],
        ["walk", "--steps", "1", "--save", "/tmp"],
        ["walk", "--steps", "0"],
        ["walk", "--mu0", "0"],
        ["walk", "--mu0", "-0.5"],
    ],
)
def test_bad_input_is_one_line_exit_2(argv, capsys):
    """Every bad input is refused before any walking: nothing on stdout, one line on stderr."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rabbit-pin: error: "), err


def test_view_rejects_a_file_that_is_not_a_walk(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    assert main(["view", str(bad), "--html", str(tmp_path / "x.html")]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def test_a_gait_beyond_the_robot_is_refused_before_walking(tmp_path, capsys):
    """RABBIT with 5 N·m motors: the first step needs more whatever the input (the least
    peak found is ~7.6 N·m), so the walk is refused with that number, exit 2, one line."""
    from rabbit_pin.resources import urdf_path

    weak = tmp_path / "weak.urdf"
    weak.write_text(urdf_path().read_text().replace('effort="150"', 'effort="5"'))
    rc = main(["walk", "--urdf", str(weak), "--steps", "1", "--json", str(tmp_path / "w.json")])
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.out == ""  # nothing walked, nothing printed
    err = captured.err.strip()
    assert err.count("\n") == 0 and "beyond the robot" in err
    assert "% of the effort limit" in err
    assert not (tmp_path / "w.json").exists()


def test_a_one_step_walk_checks_the_first_step_only(tmp_path, capsys):
    """0.35 m/s at 0.8 s: the cycle's step is beyond the robot (it needs a friction ratio
    above αμ0), the first step is not; a walk of one step takes no step of the cycle, so
    it is not refused for one, and its step keeps the friction bound."""
    js = tmp_path / "w.json"
    args = ["walk", "--speed", "0.35", "--step-time", "0.8", "--json", str(js)]
    assert main([*args, "--steps", "2"]) == 2
    assert "a step of the cycle" in capsys.readouterr().err
    assert main([*args, "--steps", "1"]) == 0
    summary = json.loads(js.read_text())
    assert set(summary["reach"]) == {"first_step"}
    (step,) = summary["steps"]
    assert step["max_friction_ratio"] <= 0.8 * 0.6 + 1e-3


def test_the_reach_check_is_reported_and_can_be_skipped(tmp_path, capsys):
    js = tmp_path / "w.json"
    assert main(["walk", "--steps", "2", "--json", str(js)]) == 0
    assert "within reach: inputs found that meet every row" in capsys.readouterr().out
    reach = json.loads(js.read_text())["reach"]
    assert 0.0 < reach["first_step"]["torque_fraction"] < 1.0
    assert 0.0 < reach["cycle_step"]["friction_ratio"] < 0.6
    assert reach["first_step"]["least"] is False and reach["cycle_step"]["least"] is False
    assert main(["walk", "--steps", "1", "--no-reach-check", "--json", str(js)]) == 0
    assert "within reach" not in capsys.readouterr().out
    assert json.loads(js.read_text())["reach"] is None  # null: not checked


def test_two_outputs_naming_one_file_are_refused_before_walking(tmp_path, capsys):
    """``--save w.npz --html w.npz`` would leave HTML where the record should be."""
    out = tmp_path / "w.npz"
    rc = main(["walk", "--steps", "1", "--no-reach-check", "--save", str(out), "--json",
               str(tmp_path / "w.json"), "--html", str(tmp_path / "." / "w.npz")])
    captured = capsys.readouterr()
    assert rc == 2 and captured.out == ""
    err = captured.err.strip()
    assert err.count("\n") == 0
    assert "the walk record and the HTML would be one file: give each its own name" in err
    assert "--save, --html" in err
    assert not out.exists() and not (tmp_path / "w.json").exists()


def test_the_friction_coefficient_is_the_controller_s_and_the_simulator_s(tmp_path, capsys):
    """``--mu0`` sets μ0 for the controller's friction rows (αμ0), the reach check and the
    simulator's slip test: 0.3 walks inside αμ0 = 0.24; 0.1 is refused before walking with
    the friction ratio the cycle needs whatever the input (0.090 > αμ0 = 0.08)."""
    js = tmp_path / "w.json"
    assert main(["walk", "--mu0", "0.3", "--steps", "1", "--json", str(js)]) == 0
    capsys.readouterr()
    summary = json.loads(js.read_text())
    assert summary["gait"]["mu0"] == 0.3 and "mu0" in summary["gait"]["source"]["given"]
    assert summary["steps"][0]["max_friction_ratio"] <= 0.8 * 0.3 + 1e-3
    assert main(["walk", "--mu0", "0.1", "--steps", "2"]) == 2  # a step of the cycle
    captured = capsys.readouterr()
    assert captured.out == ""
    err = captured.err.strip()
    assert err.count("\n") == 0 and "beyond the robot" in err, err
    assert re.search(r"least peak friction ratio found over the controller's inputs is "
                     r"0\.09\d* .*> alpha\*mu0 = 0\.08", err), err


def test_a_walk_that_alternates_two_steps_says_so(tmp_path, capsys):
    """RABBIT at τ = 0.3 s settles into a cycle of two different steps (1.1923 and 1.1930 s):
    the one-step cycle error stalls at 4.5e-3 while the change over two steps falls below
    1e-6 by step 7. The last line names the two-step cycle, not "not at a cycle yet"."""
    js = tmp_path / "w.json"
    assert main(["walk", "--sample-time", "0.3", "--steps", "10", "--json", str(js)]) == 0
    last = next(line for line in capsys.readouterr().out.splitlines()
                if line.startswith("walk succeeded"))
    assert re.search(r"; at a cycle of 2 steps, not of 1 \(it alternates two different "
                     r"steps: the change over 2 steps is \d\.\d\de-\d\d, over 1 4\.4\de-03\)$",
                     last), last
    steps = json.loads(js.read_text())["steps"]
    assert steps[-1]["double_period_error"] < 1e-6 < steps[-1]["cycle_error"]
    assert steps[-1]["duration"] != pytest.approx(steps[-2]["duration"], abs=1e-4)
    assert steps[-1]["duration"] == pytest.approx(steps[-3]["duration"], abs=1e-9)


def test_a_walk_still_converging_is_not_called_a_two_step_cycle() -> None:
    """Near its own cycle with an eigenvalue −0.8 the change over two steps is a quarter of
    the one-step error (|1 + λ|/|λ|), which shrinks by 0.8 a step: "not at a cycle yet",
    however small the two-step change. Stalled at 4.47e-3 with the two-step change at
    8e-12, the walk alternates two steps."""
    import copy

    from rabbit_pin.app.walk import format_table, walk
    from rabbit_pin.gait import GaitParameters
    from rabbit_pin.model import load_biped

    summary = walk(load_biped(), GaitParameters(), steps=4).summary
    converging, doubled = copy.deepcopy(summary), copy.deepcopy(summary)
    for k, step in enumerate(converging["steps"][1:], start=1):
        step["cycle_error"] = 4e-6 * 0.8**k
        step["double_period_error"] = 0.25 * step["cycle_error"] if k >= 2 else None
    for step in doubled["steps"][1:]:
        step["cycle_error"], step["double_period_error"] = 4.47e-3, 8e-12
    last = format_table(converging).splitlines()[-1]
    assert "; not at a cycle yet (cycle error 2.05e-06 at the last step" in last, last
    last = format_table(doubled).splitlines()[-1]
    assert last.endswith("; at a cycle of 2 steps, not of 1 (it alternates two different "
                         "steps: the change over 2 steps is 8.00e-12, over 1 4.47e-03)"), last
