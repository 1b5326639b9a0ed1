"""``python -m benchmarks``: the simulator's and the controller's figures, in one run.

Run from the repository root with the project's interpreter::

    python -m benchmarks                    # full run, 5 repeats (a few minutes)
    python -m benchmarks --quick            # one tiny case of each (the smoke test)
    python -m benchmarks --baseline 2bb8994 # the same walk figures on another revision too

Single-threaded: ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` are
set to 1 before numpy is imported, here and in every subprocess. Every figure is the
median over the repeats, with its min and max; a ratio is taken between medians of one
run (but ``update`` in bare ``forwardDynamics`` calls, each repeat's own). It prints a
table and writes JSON (``--json``, default ``benchmarks/results.json``).

* **walk**: the default 10-step walk through ``rabbit_pin.app.walk`` (in a fresh
  subprocess per repeat, after a 1-step warm-up) and through the ``rabbit-pin walk``
  command (wall time of the process, cold start included; as a user runs it, with the
  check before walking that the gait is in reach, and with ``--no-reach-check``, the
  walk alone): real-time factors; the
  simulator's share (``simulate``'s time minus the controller's ``update`` and
  ``torque``); evaluations of the right-hand side and torque law per simulated second;
  the integrator's restarts; ``update`` median and p99 and the torque law per call (the
  controller instance's methods wrapped with timers).
* **rhs**: one swing-dynamics evaluation without the torque law (a constant law) and a
  bare ``pinocchio.forwardDynamics`` on the same state, the floor. Every figure scales
  with the host's speed, which that bare call measures; ``update`` is also given in
  those calls (its median over the bare call's, each repeat's own). On the 2-core
  container it took 163–196 calls while the bare call took 3.0–5.2 µs and ``update``
  0.50–1.0 ms, the most on a busy host; 136 in a repeat whose load changed between the
  walk and the bare call.
* **qp**: the QP (54) instances of a walk, solved as the controller does (PIQP on the
  dual), by PIQP on the primal (reused, polished), by a from-scratch PIQP setup per
  instance and by SLSQP (:mod:`benchmarks.qp`); the routes must agree.
* **horizon**: ``update`` against ``N`` for ``τ`` = 50, 25, 10, 5 ms (:mod:`benchmarks.horizon`).
* ``--baseline REV``: the walk and rhs figures of revision ``REV`` measured in the same
  run, each repeat of it right after the current tree's: ``REV`` is exported with
  ``git archive`` into a temporary folder, installed into a temporary virtualenv (from
  the same package index), measured by ``benchmarks/_probe.py`` run with that
  interpreter, and deleted afterwards.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
import io  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tarfile  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PROBE = Path(__file__).resolve().parent / "_probe.py"
DEFAULT_JSON = ROOT / "benchmarks" / "results.json"
THREADS_ENV = {v: "1" for v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}

#: Walk figures: key, label, unit, scale to the unit.
WALK_FIGURES = (
    ("real_time_factor", "walk via rabbit_pin.app.walk: real-time factor", "×", 1.0),
    ("walk_wall", "walk via rabbit_pin.app.walk: wall time", "s", 1.0),
    ("cli_real_time_factor", "`rabbit-pin walk` command: real-time factor", "×", 1.0),
    ("cli_wall", "`rabbit-pin walk` command: wall time", "s", 1.0),
    ("cli_walk_real_time_factor", "`rabbit-pin walk --no-reach-check`: real-time factor",
     "×", 1.0),
    ("cli_walk_wall", "`rabbit-pin walk --no-reach-check`: wall time", "s", 1.0),
    ("simulator_share", "simulator's share (walk minus update and torque)", "s", 1.0),
    ("rhs_us", "right-hand side, one evaluation (no torque law)", "µs", 1.0),
    ("forward_dynamics_us", "bare pinocchio.forwardDynamics (floor)", "µs", 1.0),
    ("evaluations_per_second", "RHS + torque-law evaluations per simulated s", "1/s", 1.0),
    ("restarts", "integrator restarts in the walk", "", 1.0),
    ("update_median", "controller update: median", "ms", 1e3),
    ("update_p99", "controller update: p99", "ms", 1e3),
    ("update_in_forward_dynamics", "controller update median / bare forwardDynamics", "×",
     1.0),
    ("torque_per_call", "controller torque law: per call", "µs", 1e6),
    ("qp_solve_median", "QP (54) solve in the walk (exact start or PIQP): median", "ms", 1e3),
    ("piqp_median", "PIQP call in the walk: median", "ms", 1e3),
)


@dataclass(frozen=True)
class Config:
    """What one run measures."""

    quick: bool
    repeats: int
    steps: int
    rhs_calls: int
    qp_steps: int
    qp_passes: int
    slsqp_every: int
    taus: tuple[float, ...]
    horizon_samples: int


def config(quick: bool, repeats: int | None) -> Config:
    if quick:
        return Config(True, repeats or 1, 1, 200, 1, 1, 1000, (0.05, 0.025), 2)
    return Config(False, repeats or 5, 10, 2000, 10, 3, 10, (0.05, 0.025, 0.01, 0.005), 4)


# --- subprocesses ------------------------------------------------------------------------
def _env() -> dict[str, str]:
    return {**os.environ, **THREADS_ENV}


def run_probe(python: str, cfg: Config, cwd: Path) -> dict[str, Any]:
    """One repeat of the walk and rhs figures, by ``python`` (its installed rabbit-pin)."""
    cmd = [python, str(PROBE), "--steps", str(cfg.steps), "--rhs-calls", str(cfg.rhs_calls)]
    proc = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"probe failed ({python}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_cli(cli: list[str], cfg: Config, cwd: Path, *extra: str,
            prefix: str = "cli") -> dict[str, Any]:
    """Wall time of ``rabbit-pin walk --steps N [extra]`` as a process, and its simulated time."""
    summary = cwd / "cli-walk.json"
    cmd = [*cli, "walk", "--steps", str(cfg.steps), "--json", str(summary), *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=_env(), capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    simulated = float(json.loads(summary.read_text())["simulated_time"])
    return {f"{prefix}_wall": wall, f"{prefix}_real_time_factor": simulated / wall}


def current_cli() -> list[str]:
    script = Path(sys.executable).parent / "rabbit-pin"
    return [str(script)] if script.exists() else [sys.executable, "-m", "rabbit_pin.app.cli"]


@contextmanager
def baseline_install(rev: str) -> Iterator[tuple[str, list[str], str]]:
    """Export ``rev`` to a temporary folder, install it in a temporary venv; remove both."""
    sha = subprocess.run(
        ["git", "rev-parse", "--verify", f"{rev}^{{commit}}"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.strip()
    tmp = Path(tempfile.mkdtemp(prefix="rabbit-pin-baseline-"))
    try:
        archive = subprocess.run(
            ["git", "archive", "--format=tar", sha], cwd=ROOT, capture_output=True, check=True
        ).stdout
        src = tmp / "src"
        src.mkdir()
        with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
            tar.extractall(src, filter="data")
        venv = tmp / "venv"
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
        python = str(venv / "bin" / "python")
        print(f"baseline {rev} ({sha[:10]}): installing into {venv} ...", flush=True)
        subprocess.run(
            [python, "-m", "pip", "install", "-q", str(src)],
            check=True, capture_output=True, text=True,
        )
        cli = venv / "bin" / "rabbit-pin"
        yield python, ([str(cli)] if cli.exists() else []), sha
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


# --- statistics ----------------------------------------------------------------------------
def summarise(values: list[Any]) -> dict[str, Any]:
    """Median, min and max of the repeats (``None`` when the figure does not exist)."""
    kept = [float(v) for v in values if v is not None]
    if not kept:
        return {"median": None, "min": None, "max": None, "values": []}
    return {"median": statistics.median(kept), "min": min(kept), "max": max(kept), "values": kept}


def _in_forward_dynamics(row: dict[str, Any]) -> dict[str, Any]:
    """``row`` with ``update`` median in bare ``forwardDynamics`` calls of its own repeat."""
    update, fd = row.get("update_median"), row.get("forward_dynamics_us")
    row["update_in_forward_dynamics"] = ratio(None if update is None else 1e6 * update, fd)
    return row


def summarise_walks(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Each walk figure of the repeats ``rows`` (:func:`summarise`), and their statuses.

    A figure that is a ratio of two others (:func:`_in_forward_dynamics`) was taken in each
    repeat: its median is that of the repeats' ratios, not the ratio of two medians.
    """
    out = {key: summarise([r.get(key) for r in rows]) for key, *_ in WALK_FIGURES}
    out["status"] = sorted({str(r.get("status")) for r in rows})
    return out


def measure_walks(cfg: Config, baseline: tuple[str, list[str], str] | None) -> dict[str, Any]:
    """The walk figures, current tree and baseline interleaved repeat by repeat."""
    runs: dict[str, list[dict[str, Any]]] = {"current": [], "baseline": []}
    with tempfile.TemporaryDirectory() as work:
        cwd = Path(work)
        for r in range(cfg.repeats):
            print(f"repeat {r + 1}/{cfg.repeats}: walk (current)", flush=True)
            row = _in_forward_dynamics(run_probe(sys.executable, cfg, cwd))
            row.update(run_cli(current_cli(), cfg, cwd))
            # the walk alone: without the check, before walking, that the gait is in reach
            row.update(run_cli(current_cli(), cfg, cwd, "--no-reach-check", prefix="cli_walk"))
            runs["current"].append(row)
            if baseline is not None:
                python, cli, _ = baseline
                print(f"repeat {r + 1}/{cfg.repeats}: walk (baseline)", flush=True)
                row = _in_forward_dynamics(run_probe(python, cfg, cwd))
                row.update(run_cli(cli, cfg, cwd) if cli else {})
                runs["baseline"].append(row)
    out: dict[str, Any] = {}
    for side, rows in runs.items():
        if rows:
            out[side] = summarise_walks(rows)
    return out


def ratio(a: Any, b: Any) -> float | None:
    return None if a is None or b is None or b == 0 else float(a) / float(b)


# --- the table -------------------------------------------------------------------------------
def _fmt(value: Any, scale: float = 1.0) -> str:
    if value is None:
        return "n/a"
    x = float(value) * scale
    if abs(x) >= 1000:
        return f"{x:.0f}"
    return f"{x:.3g}"


def table(results: dict[str, Any]) -> str:
    walks = results["walk"]
    base = walks.get("baseline")
    head = f"{'figure':52s} {'unit':>4s} {'median':>8s} {'[min – max]':>19s}"
    if base:
        head += f" {'baseline':>9s} {'base/cur':>8s}"
    lines = [f"steps walked: {results['config']['steps']}, repeats: {results['config']['repeats']}",
             head, "-" * len(head)]
    for key, label, unit, scale in WALK_FIGURES:
        cur = walks["current"][key]
        line = (f"{label:52s} {unit:>4s} {_fmt(cur['median'], scale):>8s} "
                f"{'[' + _fmt(cur['min'], scale) + ' – ' + _fmt(cur['max'], scale) + ']':>19s}")
        if base:
            b = base[key]["median"]
            line += f" {_fmt(b, scale):>9s} {_fmt(ratio(b, cur['median'])):>8s}"
        lines.append(line)
    cur_walk = walks["current"]
    rhs, fd = cur_walk["rhs_us"]["median"], cur_walk["forward_dynamics_us"]["median"]
    lines.append(f"right-hand side / forwardDynamics: {_fmt(ratio(rhs, fd))}")
    qp = results["qp"]
    p = summarise(qp["project_per_instance"])
    du = summarise(qp["dual_per_instance"])
    pr = summarise(qp["primal_per_instance"])
    n = summarise(qp["naive_per_instance"])
    s = summarise(qp["slsqp_per_instance"])
    lines += [
        "",
        f"QP (54): {qp['instances']} instances with rows ({qp['n']} unknowns in the first, "
        f"median {qp['rows_median']} rows), time per instance",
        f"  project (exact start, else PIQP dual)   {_fmt(p['median'], 1e3):>8s} ms "
        f"[{_fmt(p['min'], 1e3)} – {_fmt(p['max'], 1e3)}]  (the exact start solved "
        f"{qp['project_exact_starts']} without PIQP)",
        f"  PIQP on the dual + exact step, always   {_fmt(du['median'], 1e3):>8s} ms "
        f"[{_fmt(du['min'], 1e3)} – {_fmt(du['max'], 1e3)}]  "
        f"×{_fmt(ratio(du['median'], p['median']))}  (the same points: ≤ 1e-9)",
        f"  PIQP on the primal, reused + polish     {_fmt(pr['median'], 1e3):>8s} ms "
        f"[{_fmt(pr['min'], 1e3)} – {_fmt(pr['max'], 1e3)}]  "
        f"×{_fmt(ratio(pr['median'], p['median']))}  (max distance "
        f"{qp['primal_max_distance']:.1e}; polish unsettled on {qp['primal_unpolished']}, "
        f"whose PIQP answers are {qp['primal_raw_max_distance']:.1e} away)",
        f"  naive (primal PIQP set up each time)    {_fmt(n['median'], 1e3):>8s} ms "
        f"[{_fmt(n['min'], 1e3)} – {_fmt(n['max'], 1e3)}]  ×{_fmt(ratio(n['median'], p['median']))}"
        f"  (max distance {qp['naive_max_distance']:.1e}; at the controller's PIQP settings "
        f"{qp['naive_controller_settings_max_distance']:.1e})",
        f"  scipy SLSQP (preconditioned)            {_fmt(s['median'], 1e3):>8s} ms "
        f"[{_fmt(s['min'], 1e3)} – {_fmt(s['max'], 1e3)}]  ×{_fmt(ratio(s['median'], p['median']))}"
        f"  ({qp['slsqp_tried']} tried, {qp['slsqp_failed']} fail, max distance "
        f"{_fmt(qp['slsqp_max_distance'])})",
        "",
        "controller update against the horizon (first samples of the first step):",
    ]
    for row in results["horizon"]["rows"]:
        lines.append(
            f"  tau {1e3 * row['tau']:4.0f} ms  N {row['N']:4d}  update median "
            f"{_fmt(row['update_median'], 1e3):>7s} ms [{_fmt(row['update_min'], 1e3)} – "
            f"{_fmt(row['update_max'], 1e3)}] over {row['samples']} samples"
        )
    lines.append(f"  growth exponent (t ∝ N^p): p = {_fmt(results['horizon']['exponent'])}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    summary = (__doc__ or "").split("\n")[0]
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=summary)
    parser.add_argument("--quick", action="store_true", help="one tiny case of each")
    parser.add_argument("--repeats", type=int, default=None, help="repeats (default 5, quick 1)")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, help="where to write the JSON")
    parser.add_argument("--baseline", metavar="REV", help="also measure git revision REV")
    args = parser.parse_args(argv)
    cfg = config(args.quick, args.repeats)

    from benchmarks import horizon, qp  # after the thread pinning

    started = time.perf_counter()
    results: dict[str, Any] = {
        "command": " ".join(["python -m benchmarks", *(sys.argv[1:] if argv is None else argv)]),
        "config": cfg.__dict__ | {"taus": list(cfg.taus)},
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "platform": platform.platform()},
    }
    if args.baseline:
        with baseline_install(args.baseline) as base:
            results["baseline"] = {"rev": args.baseline, "sha": base[2]}
            results["walk"] = measure_walks(cfg, base)
    else:
        results["walk"] = measure_walks(cfg, None)
    print("QP (54): capturing and solving the instances", flush=True)
    results["qp"] = qp.compare(qp.capture(cfg.qp_steps), cfg.qp_passes, cfg.slsqp_every)
    print("controller update against the horizon", flush=True)
    results["horizon"] = horizon.measure(list(cfg.taus), cfg.horizon_samples)
    results["elapsed"] = time.perf_counter() - started
    text = table(results)
    print()
    print(text)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=2) + "\n")
    print(f"\nwritten: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
