"""Smoke test of ``python -m benchmarks --quick``: it runs, prints its table, writes its JSON.

No timing is asserted: the figures depend on the machine. What is checked is that every
figure of the table exists and is a number (or ``n/a`` by design) and that the QP solves
compared agree.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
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


def test_update_in_forward_dynamics_is_the_median_of_each_repeat_s_ratio(monkeypatch):
    """Two repeats, (1 ms, 2 µs) and (2 ms, 10 µs): 500 and 200 calls, median 350.

    The ratio of the two repeats' medians would be 1.5 ms / 6 µs = 250. A third repeat,
    without its bare-call time, has no ratio (and no value), not a wrong one.
    """
    for var in THREAD_VARIABLES:  # importing the benchmark sets them: restored after
        if var in os.environ:
            monkeypatch.setenv(var, os.environ[var])
        else:
            monkeypatch.delenv(var, raising=False)
    monkeypatch.syspath_prepend(str(ROOT))  # the benchmarks are not installed
    from benchmarks.__main__ import _in_forward_dynamics, summarise_walks

    rows = [_in_forward_dynamics({"update_median": 1e-3, "forward_dynamics_us": 2.0}),
            _in_forward_dynamics({"update_median": 2e-3, "forward_dynamics_us": 10.0}),
            _in_forward_dynamics({"update_median": 3e-3, "forward_dynamics_us": None})]
    figure = summarise_walks(rows)["update_in_forward_dynamics"]
    assert figure["values"] == pytest.approx([500.0, 200.0], rel=1e-15)
    assert figure["median"] == pytest.approx(350.0, rel=1e-15)
    assert (figure["min"], figure["max"]) == pytest.approx((200.0, 500.0), rel=1e-15)
