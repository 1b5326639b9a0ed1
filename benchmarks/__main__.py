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
  interpreter, and deleted afterwards. The baseline's processes run without the
  caller's ``PYTHONPATH`` (which could point at the current tree), and each baseline
  repeat checks that the ``rabbit_pin`` it imported is the one in that temporary folder.
  ``base/cur`` is the baseline's median over the current tree's: above 1 the current
  tree takes less time (or has the smaller count), except on the real-time-factor rows,
  where higher is better and below 1 means the current tree is faster.

The options are checked before anything is measured: ``--repeats`` an integer ≥ 1,
``--baseline`` a commit of this git checkout, ``--json`` a file (not a folder) whose
folder exists or can be created and written to. A bad one is one line on stderr and
exit status 2; a JSON file that still cannot be written at the end is one line and exit
status 1, the results then saved to a temporary file whose name the line gives.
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
from typing import Any, NoReturn  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
PROBE = Path(__file__).resolve().parent / "_probe.py"
DEFAULT_JSON = ROOT / "benchmarks" / "results.json"
PROG = "python -m benchmarks"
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
    """The run's sizes; ``repeats`` ``None`` is the default (5, or 1 with ``quick``)."""
    if repeats is not None and repeats < 1:
        raise ValueError(f"repeats must be an integer >= 1, not {repeats}")
    if quick:
        return Config(True, 1 if repeats is None else repeats, 1, 200, 1, 1, 1000,
                      (0.05, 0.025), 2)
    return Config(False, 5 if repeats is None else repeats, 10, 2000, 10, 3, 10,
                  (0.05, 0.025, 0.01, 0.005), 4)


# --- the command line ------------------------------------------------------------------------
class Parser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:
        """``python -m benchmarks: error: <message> (see '... --help')`` and exit 2."""
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def positive_int(text: str) -> int:
    """An option's integer value, at least 1 (argparse ``type``)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not an integer: give a whole number >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is less than 1: give a whole number >= 1")
    return value


def resolve_revision(rev: str, repo: Path = ROOT) -> str:
    """The full commit id that ``rev`` names in the git checkout ``repo``.

    Raises ``ValueError`` with a one-line message when ``repo`` is not the top of a git
    checkout (git missing, no ``.git``, or ``repo`` inside another project's checkout) or
    when ``rev`` names no commit there.
    """
    def git(*cmd: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(["git", *cmd], cwd=repo, capture_output=True, text=True)

    try:
        top = git("rev-parse", "--show-toplevel")
    except OSError as exc:
        raise ValueError(f"--baseline needs git, which cannot be run here ({exc})") from None
    why = None
    if top.returncode != 0:
        why = (top.stderr.strip().splitlines() or ["git rev-parse failed"])[0]
        why = why.removeprefix("fatal: ")
    elif Path(top.stdout.strip()).resolve() != repo.resolve():
        why = f"it is inside the checkout {top.stdout.strip()}"
    if why is not None:
        raise ValueError(
            f"{repo} is not a git checkout ({why}): --baseline takes a revision of the "
            "repository's history; run from a git clone of rabbit-pin")
    sha = None
    if rev and not rev.startswith("-"):  # an option to git, not a revision
        proc = git("rev-parse", "--verify", "--quiet", f"{rev}^{{commit}}")
        sha = proc.stdout.strip() if proc.returncode == 0 else None
    if not sha:
        raise ValueError(f"no git revision {rev!r} in {repo}: give a commit, tag or branch")
    return sha


def check_output(path: Path) -> Path:
    """``path`` as the JSON to write: not a folder, its folder created and writable.

    Raises ``ValueError`` with a one-line message otherwise; creates the missing folders.
    """
    if path.is_dir():
        raise ValueError(f"--json {path} is a folder: give a file name, "
                         f"e.g. --json {path / 'results.json'}")
    folder = path.parent
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    if not existing.is_dir():
        raise ValueError(f"--json {path}: {existing} is a file, not a folder: "
                         "give a file in a folder you can write to")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if path.exists():
            with path.open("a"):  # writable, and left as it is (nothing appended)
                pass
        else:
            with tempfile.NamedTemporaryFile(dir=folder, prefix=".benchmarks-", suffix=".tmp"):
                pass
    except OSError as exc:
        where = exc.filename or folder
        raise ValueError(f"--json {path}: cannot write there ({exc.strerror or exc}: "
                         f"{where}): give a file in a folder you can write to") from None
    return path


@dataclass(frozen=True)
class Arguments:
    """The command line, checked: what to measure and where to write it."""

    cfg: Config
    json: Path
    baseline: str | None
    baseline_sha: str | None


def parse_arguments(argv: list[str] | None = None) -> Arguments:
    """The checked command line; a bad option exits with one line and status 2."""
    summary = (__doc__ or "").split("\n")[0]
    parser = Parser(prog=PROG, description=summary)
    parser.add_argument("--quick", action="store_true", help="one tiny case of each")
    parser.add_argument("--repeats", type=positive_int, default=None, metavar="N",
                        help="repeats, an integer >= 1 (default 5, quick 1)")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON, metavar="FILE",
                        help="where to write the JSON (default benchmarks/results.json)")
    parser.add_argument("--baseline", metavar="REV",
                        help="also measure git revision REV (a commit, tag or branch)")
    args = parser.parse_args(argv)
    sha = None
    try:
        cfg = config(args.quick, args.repeats)
        if args.baseline is not None:
            sha = resolve_revision(args.baseline)
        out = check_output(args.json)
    except ValueError as exc:
        parser.error(str(exc))
    return Arguments(cfg, out, args.baseline, sha)


def write_results(path: Path, results: dict[str, Any]) -> int:
    """Write the JSON; 0, or 1 with one line on stderr (and a temporary copy) if it fails."""
    text = json.dumps(results, indent=2) + "\n"
    try:
        path.write_text(text)
    except OSError as exc:
        try:
            fd, spare = tempfile.mkstemp(prefix="benchmarks-results-", suffix=".json")
            with os.fdopen(fd, "w") as f:
                f.write(text)
            saved = f"saved to {spare} instead"
        except OSError:
            saved = "not saved (the table above has the figures)"
        print(f"{PROG}: error: cannot write --json {path} ({exc.strerror or exc}); "
              f"the results are {saved}", file=sys.stderr)
        return 1
    print(f"\nwritten: {path}")
    return 0


# --- subprocesses ------------------------------------------------------------------------
def _env() -> dict[str, str]:
    return {**os.environ, **THREADS_ENV}


def baseline_env() -> dict[str, str]:
    """The environment of the baseline's processes: the caller's, without ``PYTHONPATH``.

    An inherited ``PYTHONPATH`` (``PYTHONPATH=/path/to/rabbit-pin``, to run the benchmarks
    from another folder) is searched before the baseline virtualenv's site-packages: the
    "baseline" would import the current tree. The virtualenv has everything the baseline
    needs; user site-packages are left out too.
    """
    env = {k: v for k, v in _env().items() if k != "PYTHONPATH"}
    env["PYTHONNOUSERSITE"] = "1"
    return env


@dataclass(frozen=True)
class Baseline:
    """A baseline revision installed: its interpreter, its command, its commit, its folder."""

    python: str
    cli: list[str]
    sha: str
    folder: Path


class WrongBaseline(RuntimeError):
    """The baseline's processes did not import the baseline's code."""


def check_baseline_import(row: dict[str, Any], folder: Path) -> None:
    """Raise :class:`WrongBaseline` unless the probe ``row`` imported ``rabbit_pin`` from
    ``folder`` (the baseline's temporary snapshot and virtualenv).
    """
    module = row.get("module_file")
    inside = module is not None and Path(module).resolve().is_relative_to(folder.resolve())
    if not inside:
        raise WrongBaseline(
            f"the baseline probe imported rabbit_pin from {module}, not from the baseline's "
            f"snapshot in {folder}: the comparison would measure the wrong code")


def run_probe(python: str, cfg: Config, cwd: Path,
              env: dict[str, str] | None = None) -> dict[str, Any]:
    """One repeat of the walk and rhs figures, by ``python`` (its installed rabbit-pin)."""
    cmd = [python, str(PROBE), "--steps", str(cfg.steps), "--rhs-calls", str(cfg.rhs_calls)]
    proc = subprocess.run(cmd, cwd=cwd, env=_env() if env is None else env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"probe failed ({python}):\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def run_cli(cli: list[str], cfg: Config, cwd: Path, *extra: str,
            prefix: str = "cli", env: dict[str, str] | None = None) -> dict[str, Any]:
    """Wall time of ``rabbit-pin walk --steps N [extra]`` as a process, and its simulated time."""
    summary = cwd / "cli-walk.json"
    cmd = [*cli, "walk", "--steps", str(cfg.steps), "--json", str(summary), *extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, env=_env() if env is None else env,
                          capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    simulated = float(json.loads(summary.read_text())["simulated_time"])
    return {f"{prefix}_wall": wall, f"{prefix}_real_time_factor": simulated / wall}


def current_cli() -> list[str]:
    script = Path(sys.executable).parent / "rabbit-pin"
    return [str(script)] if script.exists() else [sys.executable, "-m", "rabbit_pin.app.cli"]


@contextmanager
def baseline_install(rev: str, sha: str) -> Iterator[Baseline]:
    """Export commit ``sha`` (named ``rev``) to a temporary folder, install it in a
    temporary venv (without the caller's ``PYTHONPATH``: :func:`baseline_env`); remove both.
    """
    env = baseline_env()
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
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, env=env)
        python = str(venv / "bin" / "python")
        print(f"baseline {rev} ({sha[:10]}): installing into {venv} ...", flush=True)
        subprocess.run(
            [python, "-m", "pip", "install", "-q", str(src)],
            check=True, capture_output=True, text=True, env=env,
        )
        cli = venv / "bin" / "rabbit-pin"
        yield Baseline(python, [str(cli)] if cli.exists() else [], sha, tmp)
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
    out: dict[str, Any] = {key: summarise([r.get(key) for r in rows]) for key, *_ in WALK_FIGURES}
    out["status"] = sorted({str(r.get("status")) for r in rows})
    out["module_file"] = sorted({str(r["module_file"]) for r in rows if r.get("module_file")})
    return out


def measure_walks(cfg: Config, baseline: Baseline | None) -> dict[str, Any]:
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
                env = baseline_env()
                print(f"repeat {r + 1}/{cfg.repeats}: walk (baseline)", flush=True)
                row = run_probe(baseline.python, cfg, cwd, env)
                check_baseline_import(row, baseline.folder)
                row = _in_forward_dynamics(row)
                row.update(run_cli(baseline.cli, cfg, cwd, env=env) if baseline.cli else {})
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
    """Check the options, measure, print the table, write the JSON; the exit status."""
    args = parse_arguments(argv)  # before anything is measured
    cfg = args.cfg

    from benchmarks import horizon, qp  # after the thread pinning

    started = time.perf_counter()
    results: dict[str, Any] = {
        "command": " ".join(["python -m benchmarks", *(sys.argv[1:] if argv is None else argv)]),
        "config": cfg.__dict__ | {"taus": list(cfg.taus)},
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "platform": platform.platform()},
    }
    if args.baseline is not None and args.baseline_sha is not None:
        with baseline_install(args.baseline, args.baseline_sha) as base:
            results["baseline"] = {"rev": args.baseline, "sha": base.sha}
            try:
                results["walk"] = measure_walks(cfg, base)
            except WrongBaseline as exc:
                print(f"{PROG}: error: {exc}", file=sys.stderr)
                return 1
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
    return write_results(args.json, results)


if __name__ == "__main__":
    raise SystemExit(main())
