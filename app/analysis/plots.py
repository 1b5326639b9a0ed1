"""The PNG figures of the sweeps, drawn from their tables (rows as text, as in the CSV)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

from rabbit_pin.exceptions import ResultFileError

from ..walk import CONVERGED_CYCLE_ERROR

Rows = Sequence[dict[str, str]]


def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def _pyplot():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> Path:  # type: ignore[no-untyped-def]
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise ResultFileError(f"cannot write the figure {str(path)!r}: {exc}") from None
    finally:
        _pyplot().close(fig)
    return Path(path)


def basin_png(rows: Rows, x: str, y: str, path: Path, title: str = "") -> Path:
    """Map of the starts: converged (filled) or the failure kind (marker colour)."""
    from .basin import is_rate, start_outcome

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.6, 5.0))
    groups: dict[str, list[tuple[float, float]]] = {}
    for r in rows:
        label = start_outcome(r)
        groups.setdefault(label, []).append((_number(r[x]), _number(r[y])))
    for label, pts in sorted(groups.items(), key=lambda kv: kv[0] != "converged"):
        xs, ys = zip(*pts, strict=True)
        marker = "o" if label == "converged" else "x"
        ax.scatter(xs, ys, marker=marker, s=40, label=f"{label} ({len(pts)})")
    ax.set_xlabel(f"change of {x} from Z* [{'rad/s' if is_rate(x) else 'rad'}]")
    ax.set_ylabel(f"change of {y} from Z* [{'rad/s' if is_rate(y) else 'rad'}]")
    ax.grid(True, alpha=0.3)
    # beside the map, where it hides no start
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)
    ax.set_title(title or "basin of attraction")
    fig.tight_layout()
    return _save(fig, path)


def push_png(rows: Rows, path: Path, title: str = "") -> Path:
    """Largest impulse survived against the phase of the step, forward and backward.

    A push that fails at the push, whatever its size, is a grey open triangle on the zero
    line, pointing the push's way.
    """
    from .push import AT_PUSH

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    for direction, sign in (("forward", 1.0), ("backward", -1.0)):
        pts = sorted((_number(r["phase"]), sign * _number(r["largest_survived"]))
                     for r in rows if r["direction"] == direction and r["status"] == "ok"
                     and r["failure"] not in AT_PUSH)
        if pts:
            xs, ys = zip(*pts, strict=True)
            ax.plot(xs, ys, "o-", label=direction)
    for direction, marker, offset in (("forward", "^", 0.15), ("backward", "v", -0.15)):
        at_push = [_number(r["phase"]) for r in rows
                   if r["direction"] == direction and r["failure"] in AT_PUSH]
        if at_push:  # just off the zero line, on the side of its direction
            ax.plot(at_push, [offset] * len(at_push), marker, color="0.4", ls="none",
                    mfc="none", label=f"{direction}: fails at the push, any size")
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set_xlabel("phase of the step [-]")
    ax.set_ylabel("largest impulse survived [N s] (+ forward)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(title or "pushes on the torso")
    fig.tight_layout()
    return _save(fig, path)


def speeds_png(rows: Rows, path: Path, value: str = "cost_of_transport",
               title: str = "") -> Path:
    """Heat map of ``value`` over speed × step time; failed cells show their failure."""
    plt = _pyplot()
    import numpy as np

    speeds = sorted({_number(r["speed"]) for r in rows})
    times = sorted({_number(r["step_time"]) for r in rows})
    grid = np.full((len(times), len(speeds)), np.nan)
    fig, ax = plt.subplots(figsize=(7.0, 4.8))
    for r in rows:
        i, j = times.index(_number(r["step_time"])), speeds.index(_number(r["speed"]))
        if r["walks"] == "true":
            grid[i, j] = _number(r[value])
            error = _number(r["cycle_error"])
            if not error < CONVERGED_CYCLE_ERROR:  # not reached, or not measured (NaN)
                ax.text(j, i, "cycle ?" if math.isnan(error) else "no cycle", ha="center",
                        va="center", fontsize=6,
                        bbox={"facecolor": "w", "alpha": 0.7, "linewidth": 0})
        else:
            ax.text(j, i, (r["failure"] or r["status"])[:8], ha="center", va="center",
                    fontsize=6)
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, ax=ax, label=value)
    ax.set_xticks(range(len(speeds)), [f"{s:.3g}" for s in speeds])
    ax.set_yticks(range(len(times)), [f"{t:.3g}" for t in times])
    ax.set_xlabel("commanded speed [m/s]")
    ax.set_ylabel("step time [s]")
    ax.set_title(title or f"{value} of the cells that walk ('no cycle': cycle error "
                 f"≥ {CONVERGED_CYCLE_ERROR:g}; 'cycle ?': not measured)")
    fig.tight_layout()
    return _save(fig, path)
