"""Smoke test of ``python -m benchmarks --quick``: it runs, prints its table, writes its JSON.

No timing is asserted: the figures depend on the machine. What is checked is that every
figure of the table exists and is a number (or ``n/a`` by design) and that the QP solves
compared agree.

The refusals are checked without measuring anything: a bad ``--repeats``, ``--json`` or
``--baseline`` is one line on stderr and exit status 2 before the first repeat; a JSON file
that cannot be written at the end is one line and status 1, the results kept elsewhere; a
baseline whose processes imported another ``rabbit_pin`` than its snapshot's fails.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_quick_benchmark_prints_the_table_and_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks", "--quick", "--json", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    text = proc.stdout
    for line in (
        "walk via rabbit_pin.app.walk: real-time factor",
        "`rabbit-pin walk` command: wall time",
        "simulator's share",
        "right-hand side, one evaluation (no torque law)",
        "bare pinocchio.forwardDynamics (floor)",
        "evaluations per simulated s",
        "integrator restarts",
        "controller update: p99",
        "controller update median / bare forwardDynamics",
        "controller torque law: per call",
        "project (exact start, else PIQP dual)",
        "PIQP on the dual + exact step, always",
        "PIQP on the primal, reused + polish",
        "naive (primal PIQP set up each time)",
        "scipy SLSQP (preconditioned)",
        "growth exponent",
        f"written: {out}",
    ):
        assert line in text, line
    results = json.loads(out.read_text())
    assert {"command", "config", "machine", "walk", "qp", "horizon", "elapsed"} <= results.keys()
    assert results["config"]["quick"] is True
    current = results["walk"]["current"]
    assert current["status"] == ["ok"]
    for key in (
        "real_time_factor", "walk_wall", "cli_real_time_factor", "cli_wall", "simulator_share",
        "rhs_us", "forward_dynamics_us", "evaluations_per_second", "restarts", "update_median",
        "update_p99", "update_in_forward_dynamics", "torque_per_call", "qp_solve_median",
        "piqp_median",
    ):  # fmt: skip
        figure = current[key]
        assert figure["min"] <= figure["median"] <= figure["max"], key
        assert figure["median"] > 0, key
    # update in bare forwardDynamics calls: each repeat's own two figures
    for update, fd, calls in zip(current["update_median"]["values"],
                                 current["forward_dynamics_us"]["values"],
                                 current["update_in_forward_dynamics"]["values"], strict=True):
        assert calls == pytest.approx(1e6 * update / fd, rel=1e-12)
    qp = results["qp"]
    # the exact routes agree to rounding (asserted inside the benchmark, 1e-9), the naive
    # PIQP and SLSQP to 1e-6; what is recorded must say so
    assert qp["instances"] > 0 and qp["primal_max_distance"] <= 1e-9
    assert qp["slsqp_max_distance"] is None or qp["slsqp_max_distance"] <= 1e-6
    assert qp["naive_max_distance"] <= 1e-6
    assert 0 <= qp["slsqp_failed"] <= qp["slsqp_tried"]
    assert 0 <= qp["project_exact_starts"] <= qp["instances"]
    rows = results["horizon"]["rows"]
    assert [r["N"] for r in rows] == [24, 48]
    assert results["horizon"]["exponent"] is not None


THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@pytest.fixture
def bench(monkeypatch):
    """``benchmarks.__main__``, imported with the thread variables restored afterwards."""
    for var in THREAD_VARIABLES:  # importing the benchmark sets them: restored after
        if var in os.environ:
            monkeypatch.setenv(var, os.environ[var])
        else:
            monkeypatch.delenv(var, raising=False)
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are not installed
    import benchmarks.__main__ as module

    return module


def test_update_in_forward_dynamics_is_the_median_of_each_repeat_s_ratio(bench):
    """Two repeats, (1 ms, 2 µs) and (2 ms, 10 µs): 500 and 200 calls, median 350.

    The ratio of the two repeats' medians would be 1.5 ms / 6 µs = 250. A third repeat,
    without its bare-call time, has no ratio (and no value), not a wrong one.
    """
    _in_forward_dynamics, summarise_walks = bench._in_forward_dynamics, bench.summarise_walks
    rows = [_in_forward_dynamics({"update_median": 1e-3, "forward_dynamics_us": 2.0}),
            _in_forward_dynamics({"update_median": 2e-3, "forward_dynamics_us": 10.0}),
            _in_forward_dynamics({"update_median": 3e-3, "forward_dynamics_us": None})]
    figure = summarise_walks(rows)["update_in_forward_dynamics"]
    assert figure["values"] == pytest.approx([500.0, 200.0], rel=1e-15)
    assert figure["median"] == pytest.approx(350.0, rel=1e-15)
    assert (figure["min"], figure["max"]) == pytest.approx((200.0, 500.0), rel=1e-15)


# --- refusals: every bad option is one line on stderr and exit status 2, before measuring ---


IS_CHECKOUT = (ROOT / ".git").exists()


def _run_module(*args, env=None):
    return subprocess.run([sys.executable, "-m", "benchmarks", *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=120)


def _assert_refused(proc, *words):
    """Exit status 2, one line ``python -m benchmarks: error: ...``, nothing measured."""
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = proc.stderr.splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("python -m benchmarks: error: "), lines[0]
    assert "Traceback" not in proc.stderr
    assert proc.stdout == "", proc.stdout  # no "repeat 1/..." line: nothing ran
    for word in words:
        assert word in lines[0], (word, lines[0])


@pytest.mark.parametrize(("value", "words"), [
    ("-1", ("--repeats", "-1 is less than 1", ">= 1")),
    ("0", ("--repeats", "0 is less than 1", ">= 1")),
    ("two", ("--repeats", "'two' is not an integer")),
    ("1.5", ("--repeats", "'1.5' is not an integer")),
])
def test_bad_repeats_are_refused_before_measuring(tmp_path, value, words):
    out = tmp_path / "b.json"
    proc = _run_module("--quick", "--repeats", value, "--json", str(out))
    _assert_refused(proc, *words)
    assert not out.exists()


def test_repeats_default_only_when_not_given(bench, tmp_path):
    out = str(tmp_path / "b.json")
    assert bench.parse_arguments(["--quick", "--json", out]).cfg.repeats == 1
    assert bench.parse_arguments(["--json", out]).cfg.repeats == 5
    assert bench.parse_arguments(["--quick", "--repeats", "3", "--json", out]).cfg.repeats == 3
    assert bench.config(False, None).repeats == 5 and bench.config(True, None).repeats == 1
    for bad in (0, -1):  # config itself refuses them too: no silent default
        with pytest.raises(ValueError, match=">= 1"):
            bench.config(True, bad)
    assert bench.positive_int("1") == 1
    for bad in ("0", "-3", "x", ""):
        with pytest.raises(argparse.ArgumentTypeError, match=">= 1"):
            bench.positive_int(bad)


def test_unwritable_json_paths_are_refused_before_measuring(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("")
    for path, words in (
        ("/proc/nope/b.json", ("--json /proc/nope/b.json", "cannot write there", "/proc/nope")),
        (str(tmp_path), ("is a folder", "give a file name")),
        (str(a_file / "b.json"), (f"{a_file} is a file, not a folder",)),
        (str(a_file / "deeper" / "b.json"), (f"{a_file} is a file, not a folder",)),
    ):
        _assert_refused(_run_module("--quick", "--json", path), *words)
    assert a_file.read_text() == ""


def test_json_folder_is_created_up_front_and_a_file_is_left_as_it_is(bench, tmp_path):
    nested = tmp_path / "a" / "b" / "out.json"
    assert bench.check_output(nested) == nested
    assert nested.parent.is_dir() and not nested.exists()
    assert list(nested.parent.iterdir()) == []  # the write test left nothing behind
    kept = tmp_path / "kept.json"
    kept.write_text("old\n")
    bench.check_output(kept)
    assert kept.read_text() == "old\n"


def test_a_json_write_failing_at_the_end_is_one_line_and_the_results_kept(
        bench, tmp_path, monkeypatch, capsys):
    out = bench.check_output(tmp_path / "out.json")
    out.mkdir()  # becomes unwritable after the check: the write fails at the end
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "spare"))
    (tmp_path / "spare").mkdir()
    assert bench.write_results(out, {"figure": 1.5}) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"python -m benchmarks: error: cannot write --json {out} (")
    (spare,) = (tmp_path / "spare").iterdir()
    assert f"the results are saved to {spare} instead" in err
    assert json.loads(spare.read_text()) == {"figure": 1.5}
    ok = tmp_path / "ok.json"
    assert bench.write_results(ok, {"figure": 2}) == 0
    assert json.loads(ok.read_text()) == {"figure": 2}


@pytest.mark.skipif(not IS_CHECKOUT, reason="not a git checkout")
def test_an_unknown_baseline_revision_is_refused_before_measuring(tmp_path):
    out = tmp_path / "b.json"
    proc = _run_module("--quick", "--baseline", "nosuchrev", "--json", str(out))
    _assert_refused(proc, f"no git revision 'nosuchrev' in {ROOT}: give a commit, tag or branch")
    for rev in ("", "-x", "--all"):  # no silent skip, no option passed on to git
        _assert_refused(_run_module("--quick", f"--baseline={rev}", "--json", str(out)),
                        f"no git revision {rev!r} in {ROOT}")
    assert not out.exists()


@pytest.mark.skipif(not IS_CHECKOUT, reason="not a git checkout")
def test_a_baseline_revision_resolves_to_its_commit(bench):
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True, check=True).stdout.strip()
    assert bench.resolve_revision("HEAD") == head
    assert bench.resolve_revision(head[:10]) == head


def test_a_baseline_outside_a_git_checkout_is_refused(bench, tmp_path, monkeypatch):
    monkeypatch.setenv("GIT_CEILING_DIRECTORIES", str(tmp_path.parent))
    with pytest.raises(ValueError, match=r"is not a git checkout \(.*\): --baseline takes a "
                                         r"revision.*run from a git clone") as info:
        bench.resolve_revision("HEAD", tmp_path)
    assert "\n" not in str(info.value) and str(tmp_path) in str(info.value)
    if IS_CHECKOUT:  # a folder inside the checkout is not its top: not that checkout
        with pytest.raises(ValueError, match=f"inside the checkout {ROOT}"):
            bench.resolve_revision("HEAD", ROOT / "benchmarks")


def test_the_baseline_runs_without_the_caller_s_pythonpath(bench, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    env = bench.baseline_env()
    assert "PYTHONPATH" not in env and env["PYTHONNOUSERSITE"] == "1"
    assert all(env[var] == "1" for var in THREAD_VARIABLES)
    assert bench._env()["PYTHONPATH"] == str(ROOT)  # the current tree's side keeps it


def test_a_baseline_that_imported_the_current_tree_fails_loudly(bench, tmp_path, monkeypatch):
    snapshot = tmp_path / "snapshot"
    inside = snapshot / "venv" / "lib" / "site-packages" / "rabbit_pin" / "__init__.py"
    bench.check_baseline_import({"module_file": str(inside)}, snapshot)
    for row in ({"module_file": str(ROOT / "rabbit_pin" / "__init__.py")}, {}):
        with pytest.raises(bench.WrongBaseline, match=f"not from the baseline's snapshot in "
                                                      f"{snapshot}"):
            bench.check_baseline_import(row, snapshot)

    # measure_walks: the baseline's probe runs with baseline_env() and is checked
    monkeypatch.setenv("PYTHONPATH", str(ROOT))
    calls = []

    def probe(python, cfg, cwd, env=None):
        calls.append((python, env))
        where = inside if python == "base-python" else ROOT / "rabbit_pin" / "__init__.py"
        return {"module_file": str(where), "status": "ok", "update_median": 1e-3,
                "forward_dynamics_us": 2.0}

    monkeypatch.setattr(bench, "run_probe", probe)
    monkeypatch.setattr(bench, "run_cli", lambda *a, **k: {})
    cfg = bench.config(True, 2)
    walks = bench.measure_walks(cfg, bench.Baseline("base-python", [], "0" * 40, snapshot))
    assert [python for python, _ in calls] == [sys.executable, "base-python"] * 2
    assert all(env is not None and "PYTHONPATH" not in env
               for python, env in calls if python == "base-python")
    assert walks["baseline"]["module_file"] == [str(inside)]
    with pytest.raises(bench.WrongBaseline):  # a wrong snapshot folder: no figures
        bench.measure_walks(cfg, bench.Baseline("base-python", [], "0" * 40, tmp_path / "x"))


def test_main_reports_a_wrong_baseline_in_one_line(bench, tmp_path, monkeypatch, capsys):
    snapshot = tmp_path / "snapshot"

    @contextlib.contextmanager
    def install(rev, sha):
        yield bench.Baseline("base-python", [], sha, snapshot)

    monkeypatch.setattr(bench, "resolve_revision", lambda rev: "0" * 40)
    monkeypatch.setattr(bench, "baseline_install", install)
    monkeypatch.setattr(bench, "run_probe", lambda python, cfg, cwd, env=None: {
        "module_file": str(ROOT / "rabbit_pin" / "__init__.py"), "status": "ok"})
    monkeypatch.setattr(bench, "run_cli", lambda *a, **k: {})
    out = tmp_path / "b.json"
    assert bench.main(["--quick", "--baseline", "old", "--json", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("python -m benchmarks: error: the baseline "
                                                   "probe imported rabbit_pin from ")
    assert not out.exists()
