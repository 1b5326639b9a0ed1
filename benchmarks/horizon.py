"""How the controller's ``update`` grows with the horizon ``N = step_time / τ``.

For each sample time ``τ`` (``step_time`` 1.2 s, so ``N = 1.2/τ``), a short run of the
first step from rest: the first ``samples`` controller samples, whose QPs have the most
unknowns (``4(N − k)``). The figure is the median ``update`` time per ``N``; the growth
exponent is the slope of ``log t`` against ``log N`` (least squares).
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from rabbit_pin import load_biped
from rabbit_pin.app.walk import simulation_options
from rabbit_pin.controller import ChemoriController
from rabbit_pin.gait import GaitParameters
from rabbit_pin.scenario import standing_start
from rabbit_pin.sim import simulate


def measure(taus: list[float], samples: int) -> dict[str, Any]:
    """Median ``update`` time per horizon, and the fitted exponent."""
    biped = load_biped()
    rows = []
    for tau in taus:
        gait = GaitParameters(sample_time=tau)
        controller = ChemoriController(biped, gait)
        times: list[float] = []
        update = controller.update

        def timed(*args: Any, update: Any = update, times: list[float] = times) -> Any:
            t0 = time.perf_counter()
            result = update(*args)
            times.append(time.perf_counter() - t0)
            return result

        controller.update = timed  # type: ignore[method-assign, assignment]
        _, q0, v0, stance = standing_start(controller.dyn, gait)
        simulate(biped, controller, q0, v0, stance, (samples - 0.5) * tau, simulation_options(gait))
        rows.append(
            {
                "tau": tau,
                "N": gait.samples_per_step,
                "update_median": statistics.median(times),
                "update_min": min(times),
                "update_max": max(times),
                "samples": len(times),
            }
        )
    exponent = None
    if len(rows) >= 2:
        x = np.log([r["N"] for r in rows])
        y = np.log([r["update_median"] for r in rows])
        exponent = float(np.polyfit(x, y, 1)[0])
    if exponent is not None and not math.isfinite(exponent):
        exponent = None
    return {"rows": rows, "exponent": exponent}
