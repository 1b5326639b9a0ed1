"""Sweeps: bit-identical results on a local pool and on Dask, Ctrl-C and --resume, bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from bounded import run_cli

from rabbit_pin.app.analysis import (
    Case,
    InlineExecutor,
    Setup,
    Sweep,
    default_cases,
    mismatch_sweep,
    open_executor,
    read_table,
    run_sweep,
)
from rabbit_pin.exceptions import ClusterError, ResultFileError

#: A small real sweep: three plants, two steps each (about 1 s of work).
CASES = (Case("nominal", 0.0), Case("torso-mass", 0.2), Case("inertia", -0.2))


def _sweep():
    return mismatch_sweep(Setup(), CASES, steps=2)


def _sorted_text(path: Path) -> list[str]:
    header, *rows = path.read_text().splitlines()
    return [header, *sorted(rows)]


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_pool_table_bit_for_bit(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    with open_executor(workers=1) as ex:
        local = run_sweep(_sweep(), tmp_path / "local.csv", ex, progress=False)
    # `--dask local`: a LocalCluster of worker processes, where dask.distributed is
    # imported before rabbit_pin (the case the BLAS pinning is for)
    with open_executor(workers=1, dask="local") as ex:
        dask = run_sweep(_sweep(), tmp_path / "dask.csv", ex, progress=False)
    inline = run_sweep(_sweep(), tmp_path / "inline.csv", InlineExecutor(), progress=False)
    assert local.ran == dask.ran == inline.ran == 3
    assert all(r["walks"] == "true" for r in local.rows)
    # one BLAS thread everywhere (rabbit_pin pins it, also when numpy came first):
    # the same sums in the same order, so the same digits
    text = _sorted_text(tmp_path / "local.csv")
    assert _sorted_text(tmp_path / "dask.csv") == text
    assert _sorted_text(tmp_path / "inline.csv") == text


@pytest.mark.parametrize(
    ("first", "env", "threads"),
    [("", {}, 1), ("numpy", {}, 1), ("dask.distributed", {}, 1),
     ("numpy", {"OPENBLAS_NUM_THREADS": "2"}, 2)],
)
def test_blas_runs_on_one_thread_whatever_was_imported_first(first, env, threads) -> None:
    """The cause of the old Dask difference: dask.distributed imports numpy before rabbit_pin,
    whose BLAS then ran on every core (threaded sums: 1e-13 on a walk's mean speed)."""
    pytest.importorskip("threadpoolctl")
    if first == "dask.distributed":
        pytest.importorskip("dask.distributed")
    code = (f"import {first}\n" if first else "") + (
        # rabbit_pin loads numpy on first use only (its names load lazily): numpy after it
        "import rabbit_pin, numpy, threadpoolctl\n"
        "print(max(i['num_threads'] for i in threadpoolctl.threadpool_info()"
        " if i['user_api'] == 'blas'))"
    )
    clean = {k: v for k, v in os.environ.items() if k not in
             ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env={**clean, **env}, timeout=60)
    assert done.returncode == 0, done.stderr[-2000:]
    assert int(done.stdout) == threads


def test_resume_skips_the_finished_jobs(tmp_path: Path) -> None:
    table = tmp_path / "t.csv"
    sweep = _sweep()
    first = run_sweep(sweep, table, InlineExecutor(), progress=False)
    again = run_sweep(sweep, table, InlineExecutor(), resume=True, progress=False)
    assert (first.ran, again.ran, again.skipped) == (3, 0, 3)
    assert again.rows == first.rows


def _square_until_the_third(context: object, params: dict) -> dict:
    if params["x"] == 3:
        raise KeyboardInterrupt  # Ctrl-C in the third job
    return {"square": params["x"] ** 2}


def test_ctrl_c_in_process_keeps_the_rows_of_the_jobs_before_it(tmp_path: Path) -> None:
    """With ``--workers 0`` each job runs as it is submitted: its row is written then, so
    that a Ctrl-C in a later job keeps it (the table held only its header before)."""
    sweep = Sweep("test", {"what": "squares"}, ("x",), ("square",), _square_until_the_third,
                  None, [{"x": x} for x in range(1, 6)], seconds_per_job=1.0)
    table = tmp_path / "t.csv"
    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, table, InlineExecutor(), progress=False)
    rows = read_table(table)
    assert [(r["x"], r["square"], r["status"]) for r in rows] == [("1", "1", "ok"),
                                                                   ("2", "4", "ok")]


@pytest.mark.parametrize("edit", ["foreign", "repeated"])
def test_resume_refuses_a_row_of_another_job_or_a_job_twice(tmp_path: Path, edit: str) -> None:
    """A row the sweep did not write: one of a job it does not have, or a job twice."""
    table = tmp_path / "t.csv"
    sweep = _sweep()
    run_sweep(sweep, table, InlineExecutor(), progress=False)
    header, first, *rest = table.read_text().splitlines()
    extra = "no-such-case" + first[first.index(","):] if edit == "foreign" else first
    table.write_text("\n".join([header, first, *rest, extra]) + "\n")
    words = "is a job this sweep does not have" if edit == "foreign" else "repeats a job"
    with pytest.raises(ResultFileError, match=rf"line 5 {words} \(case, kind, amount = "):
        run_sweep(sweep, table, InlineExecutor(), resume=True, progress=False)


def _child_with_sigint(args: list[str], cwd: Path) -> subprocess.Popen[bytes]:
    def default_sigint() -> None:  # a shell without job control may start us ignoring it
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    return subprocess.Popen(
        [sys.executable, "-m", "rabbit_pin.app.cli", *args], cwd=cwd,
        stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        preexec_fn=default_sigint,
    )


@pytest.mark.slow
@pytest.mark.parametrize("when", ["workers starting", "jobs running"])
def test_ctrl_c_to_the_whole_process_group_stops_it_cleanly(tmp_path: Path, when: str) -> None:
    """A terminal's Ctrl-C reaches the workers too. While they start (importing, before
    their initialiser runs) it killed them with tracebacks of their own and could leave
    the exit waiting forever; with jobs running, the workers were left running."""
    psutil = pytest.importorskip("psutil")
    table = tmp_path / "b.csv"
    args = ["analyze", "basin", "--x", "torso=-0.2:0.2:3", "--y", "torso_rate=-1:1:3",
            "--steps", "3", "--workers", "2", "--table", str(table)]

    def default_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    child = subprocess.Popen([sys.executable, "-m", "rabbit_pin.app.cli", *args], cwd=tmp_path,
                             stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, preexec_fn=default_sigint,
                             start_new_session=True)
    workers: list = []
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline:
            assert child.poll() is None, child.communicate()
            workers = [p for p in psutil.Process(child.pid).children()
                       if "spawn_main" in " ".join(p.cmdline())]
            ready = (len(workers) == 2 if when == "workers starting"
                     else table.exists() and len(table.read_text().splitlines()) >= 2)
            if ready:
                break
            time.sleep(0.01)
        else:
            raise AssertionError(f"never reached: {when}")
        os.killpg(child.pid, signal.SIGINT)  # as a terminal does: the whole group
        sent = time.monotonic()
        _, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            os.killpg(child.pid, signal.SIGKILL)
            child.wait()
    text = err.decode()
    assert child.returncode == 130, text[-2000:]
    assert time.monotonic() - sent < 10
    assert text.splitlines()[-1] == "rabbit-pin: interrupted", text[-2000:]
    assert "Traceback" not in text and "Exception" not in text, text[-2000:]
    psutil.wait_procs(workers, timeout=5)
    assert not [p for p in workers if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.slow
def test_ctrl_c_keeps_a_valid_table_and_resume_completes_it(tmp_path: Path) -> None:
    table = tmp_path / "m.csv"
    args = ["analyze", "mismatch", "--steps", "2", "--workers", "1", "--table", str(table)]
    child = _child_with_sigint(args, tmp_path)
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline:  # wait for two finished rows
            if table.exists() and len(table.read_text().splitlines()) >= 3:
                break
            assert child.poll() is None, child.communicate()
            time.sleep(0.05)
        child.send_signal(signal.SIGINT)
        _, err = child.communicate(timeout=30)
    finally:
        if child.poll() is None:
            child.kill()
    assert child.returncode == 130, err.decode()[-2000:]
    assert b"--resume" in err and b"Traceback" not in err
    partial = read_table(table)
    total = len(default_cases())
    assert 2 <= len(partial) < total
    before = table.read_text()
    done = subprocess.run(
        [sys.executable, "-m", "rabbit_pin.app.cli", *args, "--resume"], cwd=tmp_path,
        capture_output=True, timeout=90, stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stderr.decode()[-2000:]
    out = done.stdout.decode()
    assert f"{total - len(partial)} jobs run, {len(partial)} taken from the table" in out
    after = table.read_text()
    assert after.startswith(before)  # the finished rows are kept as they were
    rows = read_table(table)
    assert len(rows) == total and len({r["case"] for r in rows}) == total


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["speeds", "--speeds", "0.1:0.2:0"], "empty"),
        (["speeds", "--step-times", "1.6:0.6:6"], "inverted"),
        (["push", "--phases", "0.9:0.1:9"], "inverted"),
        (["basin", "--x", "torso=0.2:-0.2:5"], "inverted"),
        (["basin", "--x", "elbow=-1:1:3"], "component"),
        (["basin", "--x", "torso=-0.3:0.3:1000", "--y", "torso_rate=-1:1:1000"],
         "a grid of 1000000 cells; at most 100000 jobs"),
        (["speeds", "--speeds", "0.05:0.3:1000", "--step-times", "0.8:1.6:101"],
         "a grid of 101000 cells"),
        (["speeds", "--step-times", "0.61:0.61:1"], r"the step time 0\.61 s is no whole number "
         r"\(2 to 240\) of the sample time 0\.05 s, .*and the setup's 1\.2 s, such as 0\.01 s$"),
        # one sample time for the whole grid (and the setup's own step time, 1.2 s): one
        # that divides them all is offered, or none is
        (["speeds", "--step-times", "0.8:1.6:4"], r"step time 1\.06667 s is no whole number "
         r".*divides every step time of the grid and the setup's 1\.2 s, such as "
         r"0\.0444444444444 s$"),
        (["speeds", "--step-times", "1:1.0001:2"], r"step time 1\.0001 s is no whole number .*"
         r"in at most 240 samples each \(none divides these\)$"),
        (["mismatch", "--dask", "tcp://127.0.0.1:99999"], "scheduler address"),
        (["mismatch", "--dask", "not an address"], "scheduler address"),
        (["mismatch", "--workers", "-1"], "workers"),
        (["mismatch", "--damping", "nan"], "damping=nan: must be a finite number"),
        (["mismatch", "--damping", "-1"], "damping=-1.0: must be ≥ 0"),
        (["mismatch", "--damping", "0"], "damping=0.0: must be > 0: the joint-damping cases"),
        (["basin", "--x", "torso=-1e9:1e9:2"], "a change of torso is at most π/2 rad"),
        (["basin", "--y", "dq1=-1e6:1e6:2"], "a change of dq1 is at most 2π rad/s"),
        (["basin", "--x", "torso=-1.571:1.571:3"], "a change of torso is at most π/2 rad"),
        (["push", "--tolerance", "1e-12"], "sizes of push in each job, at most 1000"),
        (["basin", "--seed", "3"], "--seed=3: draws nothing without --samples"),
        (["basin", "--steps", "100000"], "--steps=100000: must be at most 200"),
        (["mismatch", "--png", "m.png"], "unrecognized arguments: --png"),  # draws none
        (["gait", "--difference-steps", "0", "1e-5"], "difference_steps"),
        (["gait", "--difference-steps", "1", "10"], "each must be at most 0.01"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: list[str], pattern: str) -> None:
    run_cli("analyze", *args, "--table" if args[0] != "gait" else "--json",
            str(tmp_path / "t.out"), cwd=tmp_path, timeout=10).assert_one_error_line(pattern)


def test_an_unreachable_scheduler_is_an_error_within_ten_seconds(tmp_path: Path) -> None:
    pytest.importorskip("dask.distributed")
    import socket

    with socket.socket() as s:  # a port that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = run_cli("analyze", "mismatch", "--dask", f"tcp://127.0.0.1:{port}", "--table",
                str(tmp_path / "t.csv"), cwd=tmp_path, timeout=15)
    assert r.seconds < 10 and not r.timed_out
    assert r.returncode == 2 and r.stdout == ""
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "no Dask scheduler" in lines[0], r.stderr[-2000:]
    with pytest.raises(ClusterError), open_executor(dask=f"127.0.0.1:{port}"):
        pass
    assert os.path.exists(tmp_path)


def test_the_sample_time_offered_for_a_grid_is_one_every_cell_and_the_setup_take() -> None:
    """The τ that the refusal of a grid offers divides the setup's own step time (its gait
    is built with it) and every step time of the grid: each cell's gait is then valid."""
    import dataclasses
    import re

    from rabbit_pin.app.analysis.ranges import Range
    from rabbit_pin.app.analysis.speeds import cell_gait, check_sample_time
    from rabbit_pin.exceptions import ParameterError
    from rabbit_pin.gait import GaitParameters

    gait, grid = GaitParameters(), Range(0.8, 1.6, 4, "step_times")
    with pytest.raises(ParameterError, match=r"such as \S+ s$") as info:
        check_sample_time(gait, grid)
    found = re.search(r"such as (\S+) s$", str(info.value))
    assert found is not None
    offered = dataclasses.replace(gait, sample_time=float(found.group(1)))  # the setup takes it
    check_sample_time(offered, grid)
    for t in grid.values():
        assert cell_gait(offered, 0.1, t).samples_per_step * offered.sample_time == \
            pytest.approx(t, rel=1e-9)
