"""One repeat of the walk figures, for whichever rabbit-pin this interpreter imports.

Run by ``python -m benchmarks`` as a subprocess, with the project's interpreter (the
current tree) or with a temporary virtualenv's (a baseline revision). It uses only the
installed package and the standard library, adapts to the older layout (before commit
2bb8994 the simulator was the top-level ``sim`` and the walk ``rabbit_pin_cli.walk.walk``)
and reports ``null`` for a figure that does not exist in that revision. It prints one JSON
object on its last line, with ``module_file``, the file of the ``rabbit_pin`` it imported.

Usage: ``python benchmarks/_probe.py --steps 10 --rhs-calls 2000``
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

_pc = time.perf_counter


def _first_module(*names: str) -> Any:
    for name in names:
        try:
            return importlib.import_module(name)
        except ImportError:
            continue
    return None


def _timed(record: list[float], fun: Any) -> Any:
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        t0 = _pc()
        try:
            return fun(*args, **kwargs)
        finally:
            record.append(_pc() - t0)

    return wrapper


def _p99(values: list[float]) -> float:
    return float(np.percentile(values, 99)) if values else float("nan")


def measure_walk(steps: int) -> dict[str, Any]:
    """The default walk via the application's ``walk``, with the controller's methods timed."""
    from rabbit_pin import load_biped
    from rabbit_pin.controller import ChemoriController
    from rabbit_pin.gait import GaitParameters

    walk_module = _first_module("rabbit_pin.app.walk", "rabbit_pin_cli.walk")
    simulator = _first_module("rabbit_pin.sim.simulator", "sim.simulator")
    times: dict[str, list[float]] = {"update": [], "torque": [], "qp": [], "piqp": [],
                                     "simulate": []}
    restarts = [0]
    original_init = ChemoriController.__init__

    def init(self: Any, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        self.update = _timed(times["update"], self.update)
        # the simulator calls torque_z (the law on Z) when a controller has it, else torque
        if hasattr(self, "torque_z"):
            self.torque_z = _timed(times["torque"], self.torque_z)
        else:
            self.torque = _timed(times["torque"], self.torque)
        # the whole QP (54) solve (PIQP and the exact step), and PIQP's own calls; a
        # baseline without _solve_problem called the workspace's solve for the QP itself
        if hasattr(self, "_solve_problem"):
            self._solve_problem = _timed(times["qp"], self._solve_problem)
        else:
            self.workspace.solve = _timed(times["qp"], self.workspace.solve)
        for name in ("solve", "solve_nonnegative"):
            if hasattr(self.workspace, name) and not (name == "solve" and not hasattr(
                    self, "_solve_problem")):
                setattr(self.workspace, name,
                        _timed(times["piqp"], getattr(self.workspace, name)))

    ChemoriController.__init__ = init  # type: ignore[method-assign]
    original_simulate = walk_module.simulate
    walk_module.simulate = _timed(times["simulate"], original_simulate)
    solve_ivp = getattr(simulator, "solve_ivp", None)
    if solve_ivp is not None:  # before the own integrator: one solve_ivp call per restart

        def counted(*args: Any, **kwargs: Any) -> Any:
            restarts[0] += 1
            return solve_ivp(*args, **kwargs)

        simulator.solve_ivp = counted
    try:
        biped, gait = load_biped(), GaitParameters()
        walk_module.walk(biped, gait, steps=1)  # warm-up: first-call costs, not the walk's
        for record in times.values():
            record.clear()
        restarts[0] = 0
        t0 = _pc()
        w = walk_module.walk(biped, gait, steps=steps)
        wall = _pc() - t0
    finally:
        ChemoriController.__init__ = original_init  # type: ignore[method-assign]
        walk_module.simulate = original_simulate
        if solve_ivp is not None:
            simulator.solve_ivp = solve_ivp
    res = w.result
    simulated = float(res.time[-1])
    integrator = res.metadata.get("integrator")
    n_restarts = integrator["restarts"] if integrator else (restarts[0] or None)
    sim_wall = sum(times["simulate"])
    controller = sum(times["update"]) + sum(times["torque"])
    return {
        "status": w.summary.get("status"),
        "steps": int(res.touchdowns.shape[0]),
        "simulated_time": simulated,
        "walk_wall": wall,
        "real_time_factor": simulated / wall,
        "simulate_wall": sim_wall,
        "simulator_share": sim_wall - controller,
        "update_median": statistics.median(times["update"]),
        "update_p99": _p99(times["update"]),
        "update_calls": len(times["update"]),
        "torque_per_call": sum(times["torque"]) / len(times["torque"]),
        "torque_calls": len(times["torque"]),
        "evaluations_per_second": len(times["torque"]) / simulated,
        "restarts": n_restarts,
        "qp_solve_median": statistics.median(times["qp"]) if times["qp"] else None,
        "piqp_median": statistics.median(times["piqp"]) if times["piqp"] else None,
        "_state": (res.z[len(res.time) // 2].tolist(), int(res.stance_leg[len(res.time) // 2])),
    }


def measure_rhs(z: list[float], stance: int, calls: int) -> dict[str, Any]:
    """One swing-dynamics evaluation (constant torque law) and a bare forwardDynamics call."""
    import pinocchio as pin

    from rabbit_pin import load_biped

    swing = _first_module("rabbit_pin.sim.swing", "sim.swing")
    if swing is None or not hasattr(swing, "PinnedSwingModel"):
        return {"rhs_us": None, "forward_dynamics_us": None}
    biped = load_biped()
    model = swing.PinnedSwingModel(biped)
    model.set_phase(stance, 0.0)
    u = np.array([10.0, -5.0, 20.0, 3.0])
    model.set_torque_law(lambda t, q, v, s: u, "benchmark", saturate=False)
    state = np.array(z, dtype=float)
    model.evaluate(0.0, state)
    rhs = []
    for r in range(7):
        t0 = _pc()
        for i in range(calls):
            model.evaluate(1e-9 * (r * calls + i + 1), state)  # a new t: not the cache
        rhs.append((_pc() - t0) / calls)
    m, data = biped.model, biped.create_data()
    q, v = np.array(model.q), np.array(model.v)
    foot = biped.legs[stance].foot_frame
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    J = pin.computeFrameJacobian(m, data, q, foot, lwa)[[2, 0]].copy()
    pin.forwardKinematics(m, data, q, v, np.zeros(m.nv))
    drift = pin.getFrameClassicalAcceleration(m, data, foot, lwa).linear[[2, 0]].copy()
    tau = np.zeros(m.nv)
    tau[3:] = u
    fd = []
    for _ in range(7):
        t0 = _pc()
        for _ in range(calls):
            pin.forwardDynamics(m, data, q, v, tau, J, drift)
        fd.append((_pc() - t0) / calls)
    return {
        "rhs_us": 1e6 * statistics.median(rhs),
        "forward_dynamics_us": 1e6 * statistics.median(fd),
    }


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not an integer >= 1")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=_positive_int, default=10)
    parser.add_argument("--rhs-calls", type=_positive_int, default=2000)
    args = parser.parse_args()
    import rabbit_pin

    # which rabbit_pin this interpreter imports: python -m benchmarks checks that a
    # baseline's is the baseline's snapshot, not the current tree
    module_file = str(rabbit_pin.__file__)
    out = measure_walk(args.steps)
    out["module_file"] = module_file
    z, stance = out.pop("_state")
    out.update(measure_rhs(z, stance, args.rhs_calls))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
