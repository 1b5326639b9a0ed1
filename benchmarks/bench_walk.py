"""Wall-clock benchmark of the default walk and of the per-sample QP (not a test).

Run: ``python benchmarks/bench_walk.py``. Prints the wall time of a 10-step walk from rest,
the QP solves and their total time, and the simulator's right-hand-side cost.
"""

from __future__ import annotations

import time

import numpy as np

from rabbit_pin import load_biped
from rabbit_pin.app.walk import walk
from rabbit_pin.gait import GaitParameters


def main() -> None:
    biped = load_biped()
    runs = []
    for _ in range(3):
        t0 = time.perf_counter()
        w = walk(biped, GaitParameters(), steps=10)
        runs.append(time.perf_counter() - t0)
    stats = w.controller.stats
    print(f"10-step walk: best {min(runs):.3f} s wall, median {np.median(runs):.3f} s")
    print(
        f"QP (54): {stats.solves} solves, {stats.iterations} iterations, "
        f"{stats.solve_time:.3f} s in PIQP ({1e3 * stats.solve_time / stats.solves:.2f} ms/solve)"
    )
    print(f"simulated {w.summary['simulated_time']:.3f} s, status {w.summary['status']}")


if __name__ == "__main__":
    main()
