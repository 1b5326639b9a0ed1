"""``python -m benchmarks.tolerance``: tolerance against accuracy and evaluations.

Two studies of the default walk (``docs/simulator.md`` quotes their output):

* **closed loop**: the 10-step walk under the paper's controller, for each integrator and
  tolerance, against a reference at 1e-13 (``scipy.integrate.DOP853``). The controller
  feeds the measured state back through its QP, so two runs agree only as well as the QP
  lets them, whatever the integrator;
* **open loop, step by step**: the integration error alone. The commands of one walk are
  recorded, and each of its 10 steps is integrated again from the same post-impact state
  with the recorded commands replayed (the same continuous torque law in between), so
  that only the integrator differs. The touchdown times and post-impact states are
  compared with the same replay at 1e-13.

Single-threaded (BLAS threads pinned to 1). ``--quick`` runs two tolerances.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"  # before numpy is imported

import argparse  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402

from rabbit_pin import load_biped  # noqa: E402
from rabbit_pin.app.walk import simulation_options  # noqa: E402
from rabbit_pin.controller import ChemoriController  # noqa: E402
from rabbit_pin.dynamics import BipedDynamics  # noqa: E402
from rabbit_pin.gait import GaitParameters  # noqa: E402
from rabbit_pin.scenario import standing_start  # noqa: E402
from rabbit_pin.sim import WalkResult, pinned_initial_state, simulate  # noqa: E402
from rabbit_pin.sim.options import INTEGRATORS  # noqa: E402

TOLERANCES = (1e-4, 1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12)
REFERENCE = ("scipy-dop853", 1e-13)
STEPS = 10


class Recording:
    """The paper's controller, with every held command recorded by (step, sample)."""

    def __init__(self, controller: ChemoriController) -> None:
        self.controller = controller
        self.sample_time = controller.sample_time
        self.commands: dict[tuple[int, int], np.ndarray] = {}
        self._step = 0

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        self._step = step
        self.controller.start_step(step, t, q, v, stance)

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        command = self.controller.update(k, t, q, v, stance)
        self.commands[(self._step, k)] = np.array(command, copy=True)
        return command

    def torque(self, *args: Any) -> np.ndarray:
        return self.controller.torque(*args)


class Replay:
    """The recorded commands of one step, with the controller's torque law."""

    def __init__(self, controller: ChemoriController, commands: dict, step: int) -> None:
        self.controller = controller
        self.sample_time = controller.sample_time
        self.commands = commands
        self.step = step

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Nothing: the commands are recorded."""

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        return np.array(self.commands[(self.step, k)], copy=True)

    def torque(self, *args: Any) -> np.ndarray:
        return self.controller.torque(*args)


def _walk(integrator: str, tol: float, controller: Any = None) -> WalkResult:
    biped, gait = load_biped(), GaitParameters()
    ctrl = ChemoriController(biped, gait) if controller is None else controller
    _, q0, v0, stance = standing_start(BipedDynamics(biped), gait)
    opts = simulation_options(gait, tolerance=tol, integrator=integrator)
    return simulate(biped, ctrl, q0, v0, stance, STEPS * gait.step_time * 1.5 + 1, opts, STEPS)


def _post_impact(result: WalkResult) -> np.ndarray:
    return np.array([s.z_post_impact for s in result.steps if s.ended_by_impact])


def _row(name: str, tol: float, dt: float, dz: float, evaluations: int, seconds: float) -> str:
    return (f"{name:13s} {tol:7.0e}  touchdown Δt {dt:8.1e} s  post-impact ΔZ {dz:8.1e}  "
            f"evaluations {evaluations:6d} ({evaluations / seconds:4.0f}/s)")


def closed_loop(tolerances: tuple[float, ...]) -> list[str]:
    """The walk at each tolerance against the reference walk."""
    ref = _walk(*REFERENCE)
    out = [f"closed loop, reference {REFERENCE[0]} at {REFERENCE[1]:g}:"]
    for integrator in INTEGRATORS:
        for tol in tolerances:
            r = _walk(integrator, tol)
            dt = float(np.max(np.abs(r.touchdowns[:, 0] - ref.touchdowns[:, 0])))
            dz = float(np.max(np.abs(_post_impact(r) - _post_impact(ref))))
            ev = r.metadata["integrator"]["model_evaluations"]
            out.append(_row(integrator, tol, dt, dz, ev, float(r.time[-1])))
    return out


def open_loop(tolerances: tuple[float, ...]) -> list[str]:
    """Each step of one walk integrated again with its recorded commands."""
    biped, gait = load_biped(), GaitParameters()
    recording = Recording(ChemoriController(biped, gait))
    walked = _walk("dop853", 1e-10, recording)
    starts = []
    for i, step in enumerate(walked.steps[:STEPS]):
        if i == 0:
            q, v = walked.q[0], walked.v[0]
        else:
            foot_x = float(walked.touchdowns[i - 1, 2])
            q, v = pinned_initial_state(biped, step.z_post_impact_start, step.stance_leg, foot_x)
        starts.append((q, v, step.stance_leg))
    law = ChemoriController(biped, gait)

    def replay(integrator: str, tol: float) -> tuple[np.ndarray, np.ndarray, int, float]:
        times, states, evaluations, simulated = [], [], 0, 0.0
        opts = simulation_options(gait, tolerance=tol, integrator=integrator)
        for i, (q, v, stance) in enumerate(starts):
            r = simulate(biped, Replay(law, recording.commands, i), q, v, stance, 1.5, opts, 1)
            if r.n_steps != 1:
                raise AssertionError(f"step {i} replayed at {tol:g}: {r.failure}")
            times.append(r.touchdowns[0, 0])
            states.append(r.steps[0].z_post_impact)
            evaluations += r.metadata["integrator"]["model_evaluations"]
            simulated += float(r.time[-1])
        return np.array(times), np.array(states), evaluations, simulated

    ref_t, ref_z, _, _ = replay(*REFERENCE)
    own_t, own_z, _, _ = replay("dop853", REFERENCE[1])
    out = [
        f"open loop (recorded commands, step by step), reference {REFERENCE[0]} at "
        f"{REFERENCE[1]:g}; dop853 at {REFERENCE[1]:g} differs from it by "
        f"Δt {np.max(np.abs(own_t - ref_t)):.1e} s, ΔZ {np.max(np.abs(own_z - ref_z)):.1e}:"
    ]
    for integrator in INTEGRATORS:
        for tol in tolerances:
            t, z, ev, simulated = replay(integrator, tol)
            dt, dz = float(np.max(np.abs(t - ref_t))), float(np.max(np.abs(z - ref_z)))
            out.append(_row(integrator, tol, dt, dz, ev, simulated))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.tolerance", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="two tolerances only")
    args = parser.parse_args(argv)
    tolerances = (1e-6, 1e-10) if args.quick else TOLERANCES
    for line in [*open_loop(tolerances), "", *closed_loop(tolerances)]:
        print(line, flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
