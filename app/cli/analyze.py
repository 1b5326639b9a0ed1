"""``rabbit-pin analyze``: the gait analyses, a thin shell over :mod:`rabbit_pin.app.analysis`.

``analyze gait`` (the fixed point and its eigenvalues), ``basin``, ``mismatch``, ``push``
and ``speeds``. Every input is checked, and the executor opened (a Dask scheduler must
answer), before any walk is computed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from rabbit_pin.exceptions import ParameterError, ResultFileError

from ._base import (
    Output,
    Subcommand,
    add_gait_arguments,
    add_robot_arguments,
    check_outputs,
    gait_from,
    path_argument,
    robot_choice,
)

DEFAULT_WORKERS = 2


def _common(p: argparse.ArgumentParser, sweep: bool = True, figure: bool = True) -> None:
    add_robot_arguments(p)
    add_gait_arguments(p)
    p.add_argument("--workers", type=int, default=DEFAULT_WORKERS,
                   help=f"local worker processes (default {DEFAULT_WORKERS}; 0: this process)")
    p.add_argument("--dask", metavar="ADDRESS", default=None,
                   help="run on a Dask cluster: 'local' (a LocalCluster of --workers workers) "
                        "or a scheduler address tcp://HOST:PORT")
    if sweep:
        p.add_argument("--table", type=path_argument, metavar="FILE.csv", default=None,
                       help="result table, one row per job (default analysis-NAME.csv)")
        if figure:
            p.add_argument("--png", type=path_argument, metavar="FILE.png", default=None,
                           help="figure (default: the table's name with .png)")
        p.add_argument("--resume", action="store_true",
                       help="keep the finished rows of the table and run only the others")


def _add_arguments(p: argparse.ArgumentParser) -> None:
    from ..analysis import basin, mismatch, push, speeds

    sub = p.add_subparsers(dest="analysis", metavar="ANALYSIS", required=True)
    g = sub.add_parser("gait", help="fixed point of the step map, Jacobian, eigenvalues")
    _common(g, sweep=False)
    g.add_argument("--difference-steps", type=float, nargs=2, default=(1e-6, 1e-5),
                   metavar=("H1", "H2"), help="two central-difference steps [rad, rad/s] "
                        "(default 1e-6 1e-5, each at most 1e-2)")
    g.add_argument("--noise", action="store_true", help="also measure the map's noise floor")
    g.add_argument("--json", type=path_argument, metavar="FILE", help="write the results as JSON")

    b = sub.add_parser("basin", help="which perturbed starts converge to the gait")
    _common(b)
    b.add_argument("--x", default="torso=-0.2:0.2:9", metavar="NAME=START:STOP:COUNT",
                   help="first component and its range of changes from Z* (default "
                        "torso=-0.2:0.2:9 [rad]; an angle's within ±π/2 rad, a rate's "
                        "within ±2π rad/s)")
    b.add_argument("--y", default="torso_rate=-1.5:1.5:9", metavar="NAME=START:STOP:COUNT",
                   help="second component (default torso_rate=-1.5:1.5:9 [rad/s])")
    b.add_argument("--samples", type=int, default=None,
                   help="seeded uniform draws in the ranges instead of the grid")
    b.add_argument("--seed", type=int, default=None,
                   help="seed of the --samples draws (default 0)")
    b.add_argument("--steps", type=int, default=basin.DEFAULT_STEPS,
                   help=f"steps walked from each start (default %(default)d, at most "
                        f"{basin.MAX_STEPS})")

    m = sub.add_parser("mismatch", help="nominal controller, perturbed plant")
    _common(m, figure=False)  # a table, no figure
    m.add_argument("--steps", type=int, default=mismatch.DEFAULT_STEPS,
                   help="steps walked from rest by each plant (default %(default)d)")
    m.add_argument("--damping", type=float, default=mismatch.DEFAULT_DAMPING,
                   help="viscous joint friction of the joint-damping case [N m s/rad]")

    u = sub.add_parser("push", help="largest impulse on the torso survived, sizes walked up")
    _common(u)
    u.add_argument("--phases", default=str(push.DEFAULT_PHASES),
                   metavar="START:STOP:COUNT", help="phases of the step (default 0.1:0.9:9)")
    u.add_argument("--max-impulse", type=float, default=push.DEFAULT_MAX_IMPULSE,
                   help="largest size walked [N s] (default %(default)g)")
    u.add_argument("--tolerance", type=float, default=push.DEFAULT_TOLERANCE,
                   help="step between the sizes walked [N s] (default %(default)g; at "
                        f"most {push.MAX_SIZES} sizes up to --max-impulse)")
    u.add_argument("--steps-after", type=int, default=push.DEFAULT_STEPS_AFTER,
                   help="touchdowns after the push that make it survived "
                        "(default %(default)d)")

    s = sub.add_parser("speeds", help="map of speed x step time")
    _common(s)
    s.add_argument("--speeds", default=str(speeds.DEFAULT_SPEEDS), metavar="START:STOP:COUNT",
                   help="commanded speeds [m/s] (default %(default)s)")
    s.add_argument("--step-times", default=str(speeds.DEFAULT_STEP_TIMES),
                   metavar="START:STOP:COUNT", help="step times [s] (default %(default)s)")
    s.add_argument("--steps", type=int, default=speeds.DEFAULT_STEPS,
                   help="steps walked from rest in each cell (default %(default)d)")
    s.add_argument("--eigenvalues", action="store_true",
                   help="also the spectral radius of every cell that walks (slow)")
    p.set_defaults(_analysis_run={"gait": _gait, "basin": _basin, "mismatch": _mismatch,
                                  "push": _push, "speeds": _speeds})


# --- shared -------------------------------------------------------------------------------
def _setup(args: argparse.Namespace) -> Any:
    """The robot and gait the options name: the gait ``rabbit-pin walk`` would walk."""
    from ..analysis.setup import Setup, load_cached

    choice = robot_choice(args, resolve=True)
    biped = load_cached(choice)  # a bad robot is reported before any work
    return Setup(choice, gait_from(args, biped).gait)


def _inputs(setup: Any) -> tuple[tuple[Path | None, str], ...]:
    """The files an analysis reads, that no output may overwrite: the robot's URDF."""
    return ((setup.biped().urdf, "the robot's URDF"),)


def _table_path(args: argparse.Namespace) -> Path:
    """``--table``, or ``analysis-NAME.csv``."""
    return Path(args.table or f"analysis-{args.analysis}.csv")


def _table(args: argparse.Namespace, setup: Any, *figure: Output) -> Path:
    """The result table's path, checked with its sidecar and ``figure`` (:func:`_outputs`)."""
    from ..analysis.table import sidecar_of

    table = _table_path(args)
    check_outputs((Output(table, "table", "--table"),
                   Output(sidecar_of(table), "table's sidecar", "--table", given=table),
                   *figure), _inputs(setup))
    return table


def _outputs(args: argparse.Namespace, setup: Any) -> tuple[Path, Path]:
    """The table's path and the figure's: writable, and no two of them one file."""
    table = _table_path(args)
    if args.png is not None:
        png, figure = args.png, Output(args.png, "figure", "--png")
    else:  # the table's name with .png
        png = table.with_suffix(".png")
        figure = Output(png, "figure", "--table", given=table)
    if png.suffix.lower() != ".png":
        raise ParameterError("--png", str(png), "must name a .png file (the figure is a PNG)")
    return _table(args, setup, figure), png


def _check_executor(args: argparse.Namespace) -> None:
    from ..analysis.executors import check_dask_address, check_workers

    check_workers(args.workers)
    if args.dask is not None:
        check_dask_address(args.dask)


def _sweep(args: argparse.Namespace, make: Any, table: Path) -> Any:
    """Open the executor, build the sweep (``make()``, may compute the fixed point), run it."""
    from ..analysis.executors import open_executor
    from ..analysis.sweep import run_sweep

    with open_executor(args.workers, args.dask) as executor:
        sweep = make()
        try:
            report = run_sweep(sweep, table, executor, resume=args.resume)
        except KeyboardInterrupt:
            print(f"{table}: the finished rows are kept; run again with --resume to finish",
                  file=sys.stderr)
            raise
    print(f"{report.ran} jobs run, {report.skipped} taken from the table; wrote {table}")
    return sweep, report


def _fixed_point(setup: Any) -> tuple[Any, int, Any]:
    from ..analysis.fixed_point import periodic_state

    return periodic_state(setup.biped(), setup.gait, setup.simulation_options())


#: The unit of each column the tables on stdout may show (none for words and counts).
_UNITS = {
    "phase": "-", "push_time": "s", "largest_survived": "N s", "smallest_failed": "N s",
    "speed": "m/s", "step_time": "s", "mean_speed": "m/s", "cycle_error": "rad, rad/s",
    "max_abs_torque": "N m", "max_friction_ratio": "-", "cost_of_transport": "-",
    "spectral_radius": "-",
}


def _print_rows(rows: list[dict[str, str]], columns: tuple[str, ...]) -> None:
    """The rows as a table on stdout, each column's unit under its name."""
    def cell(text: str) -> str:
        try:
            return f"{float(text):.4g}"
        except ValueError:
            return text

    units = [f"[{_UNITS[c]}]" if _UNITS.get(c) else "" for c in columns]
    table = [list(columns), units] + [[cell(r.get(c, "")) for c in columns] for r in rows]
    widths = [max(len(row[i]) for row in table) for i in range(len(columns))]
    for row in table:
        print("  ".join(t.rjust(w) for t, w in zip(row, widths, strict=True)))


# --- the analyses -------------------------------------------------------------------------
def _gait(args: argparse.Namespace) -> int:
    import numpy as np

    from ..analysis.executors import open_executor
    from ..analysis.fixed_point import EIGENVALUE_AGREEMENT, analyze_gait

    _check_executor(args)
    setup = _setup(args)
    check_outputs((Output(args.json, "JSON", "--json"),), _inputs(setup))
    biped = setup.biped()
    with open_executor(args.workers, args.dask) as executor:
        a = analyze_gait(biped, setup.gait, difference_steps=tuple(args.difference_steps),
                         noise=args.noise, executor=executor)
    steps = ("1 step" if a.period == 1
             else f"{a.period} steps (the legs differ in their bodies or their limits)")
    print(f"robot {biped.name}: return map of {steps}, from stance leg {a.stance}")
    print(f"fixed point Z* = {' '.join(f'{x:.9g}' for x in a.fixed_point)}")
    print(f"residual |P(Z*) - Z*| = {a.residual:.3e}   step time {a.step_time:.6f} s   "
          f"mean speed {a.mean_speed:.6f} m/s")
    print(f"post-impact manifold: dimension {a.manifold_dimension} (rank of the impact map "
          f"on the guard; chart solves Z[{a.chart_dependent}])")
    h1, h2 = a.difference_steps
    print(f"eigenvalues of DP (h = {h1:g} | h = {h2:g}):")
    for e1, e2 in zip(*a.eigenvalues, strict=True):
        print(f"  {e1.real:+.6e} {e1.imag:+.6e}j   |λ| = {abs(e1):.6e}   |  "
              f"{e2.real:+.6e} {e2.imag:+.6e}j")
    print(f"largest eigenvalue change between the steps: {a.eigenvalue_change:.2e}")
    lost = len(a.chart_free) - a.manifold_dimension
    if lost > 0:  # the image of P is thinner than the chart: DP is singular there
        least = np.sort(np.abs(a.eigenvalues[0]))[:lost]
        small = ", ".join(f"{x:.2e}" for x in np.sort(a.impact_singular_values)[:lost])
        print(f"note: the impact map has rank {a.manifold_dimension} here, below the chart's "
              f"{len(a.chart_free)} coordinates (least singular value(s) {small}): {lost} "
              f"eigenvalue(s) of DP vanish in exact arithmetic (the least |λ| here: "
              f"{', '.join(f'{x:.1e}' for x in least)}; the eigenvalues' change between the "
              f"difference steps: {a.eigenvalue_change:.1e})")
    if not a.eigenvalues_agree:
        print(f"warning: the two difference steps disagree by more than "
              f"{EIGENVALUE_AGREEMENT:g}: the step map is not smooth at h = {h2:g}; "
              f"try smaller steps, e.g. --difference-steps {h1 / 10:g} {h1:g}")
    if a.noise is not None:
        print(f"noise floor of the step map: {a.noise.floor:.2e}")
    verdict = "stable" if a.stable else "UNSTABLE"
    print(f"spectral radius {a.spectral_radius:.6e}: {verdict}")
    if args.json is not None:
        try:
            args.json.write_text(json.dumps(a.to_dict(), indent=2) + "\n")
        except OSError as exc:
            raise ResultFileError(f"cannot write {str(args.json)!r}: {exc}") from None
    return 0


def _basin(args: argparse.Namespace) -> int:
    from ..analysis.basin import basin_sweep, check_basin, converged_fraction, start_outcome
    from ..analysis.plots import basin_png
    from ..analysis.ranges import parse_named_range

    _check_executor(args)
    x, y = parse_named_range(args.x, "--x"), parse_named_range(args.y, "--y")
    # names, ranges, draws and steps are reported before any work
    check_basin(x, y, samples=args.samples, seed=args.seed, steps=args.steps,
                names=("--x", "--y", "--samples", "--seed", "--steps"))
    setup = _setup(args)
    table, png = _outputs(args, setup)

    def make() -> Any:
        z, stance, outcome = _fixed_point(setup)
        return basin_sweep(setup, z, stance, x, y, samples=args.samples, seed=args.seed,
                           steps=args.steps, outcome=outcome)

    _, report = _sweep(args, make, table)
    walked = [r for r in report.rows if r["status"] == "ok"]
    errors = len(report.rows) - len(walked)  # starts not walked: see their message
    kinds: dict[str, int] = {}
    for r in walked:
        if r["converged"] != "true":
            kinds[start_outcome(r)] = kinds.get(start_outcome(r), 0) + 1
    line = (f"converged: {len(walked) - sum(kinds.values())} of {len(walked)} starts walked "
            f"({100 * converged_fraction(walked):.1f} %)") if walked else "no start walked"
    if errors:
        line += f", {errors} not walked (rows with status error: see their message)"
    print(line + "; not converged: "
          + (", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) or "none"))
    print(f"wrote {basin_png(report.rows, x[0], y[0], png)}")
    return 0


def _mismatch(args: argparse.Namespace) -> int:
    from ..analysis.mismatch import default_cases, mismatch_sweep

    _check_executor(args)
    setup = _setup(args)
    table = _table(args, setup)
    cases = default_cases(args.damping)
    _, report = _sweep(args, lambda: mismatch_sweep(setup, cases, args.steps), table)
    _print_rows(report.rows, ("case", "status", "walks", "steps_walked", "failure",
                              "failure_step", "mean_speed", "cycle_error", "max_abs_torque"))
    return 0


def _push(args: argparse.Namespace) -> int:
    from ..analysis.plots import push_png
    from ..analysis.push import check_scan, push_sweep
    from ..analysis.ranges import parse_range

    _check_executor(args)
    phases = parse_range(args.phases, "--phases")
    check_scan(args.max_impulse, args.tolerance, names=("--max-impulse", "--tolerance"))
    setup = _setup(args)
    table, png = _outputs(args, setup)

    def make() -> Any:
        z, stance, out = _fixed_point(setup)
        return push_sweep(setup, z, stance, out.steps[0].duration, phases,
                          max_impulse=args.max_impulse,
                          tolerance=args.tolerance, steps_after=args.steps_after)

    _, report = _sweep(args, make, table)
    _print_rows(report.rows, ("phase", "direction", "push_time", "largest_survived",
                              "smallest_failed", "failure"))
    print(f"wrote {push_png(report.rows, png)}")
    return 0


def _speeds(args: argparse.Namespace) -> int:
    from ..analysis.plots import speeds_png
    from ..analysis.ranges import parse_range, require_cells
    from ..analysis.speeds import speeds_sweep

    _check_executor(args)
    for given, flag in ((args.speed, "--speed"), (args.step_time, "--step-time")):
        if given is not None:
            raise ParameterError(flag, given, "is set by the map's grid: give --speeds and "
                                 "--step-times instead")
    speeds = parse_range(args.speeds, "--speeds")
    times = parse_range(args.step_times, "--step-times")
    require_cells("--speeds, --step-times", speeds, times)
    setup = _setup(args)
    table, png = _outputs(args, setup)
    sweep = speeds_sweep(setup, speeds, times, steps=args.steps, eigenvalues=args.eigenvalues)
    _, report = _sweep(args, lambda: sweep, table)
    _print_rows(report.rows, ("speed", "step_time", "status", "walks", "failure", "mean_speed",
                              "max_abs_torque", "max_friction_ratio", "cycle_error",
                              "cost_of_transport", "spectral_radius"))
    print(f"wrote {speeds_png(report.rows, png)}")
    return 0


def _run(args: argparse.Namespace) -> int:
    return int(args._analysis_run[args.analysis](args))


COMMAND = Subcommand(_add_arguments, _run, "gait analyses: fixed point, basin, mismatch, "
                     "pushes, speed maps")
