"""Model mismatch: the controller built from the nominal robot, the plant a perturbed copy.

The plant is the nominal robot's Pinocchio model, copied and changed (the URDF text is
not touched; every perturbation is generic, by the structure :func:`rabbit_pin.load_biped`
found):

* ``torso-mass``: the torso's mass × ``1 + f`` (its centre of mass and its rotational
  inertia about it unchanged);
* ``torso-com-x``/``torso-com-z``: the torso's centre of mass moved by ``d`` along the
  torso frame's x (forward when upright) or z (up) [m];
* ``inertia``: every body's rotational inertia about its centre of mass × ``1 + f``;
* ``leg-length``: both legs' femur and tibia × ``1 + f``: the knee joint placement, the
  foot frame placement and the femur's and tibia's centres of mass scaled about their
  proximal joint (masses and rotational inertias unchanged);
* ``rotor-inertia``: the reflected rotor inertia ``gear² · J_rotor`` (RABBIT: 50² ×
  3.32e-4 = 0.83 kg·m²) on every actuated joint, as Pinocchio's ``model.armature``,
  which its CRBA — and so the simulator's swing dynamics and impact map — adds to the
  mass matrix;
* ``joint-damping``: unmodelled viscous joint friction ``b`` [N·m·s/rad] on every actuated
  joint. The simulator has no joint friction yet: the case runs when
  ``SimulationOptions`` has a ``joint_damping`` field (the interface asked of the
  simulator) and is reported ``unsupported`` otherwise.

Each case walks ``steps`` steps from rest (the plant's own standing pose) and records
whether it walked them all, what failed first and when, the mean speed, the last cycle
error and the peak torque.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.model import Biped
from rabbit_pin.sim import SimulationOptions

from .setup import Setup
from .sweep import Sweep

#: Reflected rotor inertia of RABBIT's actuators: gear ratio and rotor inertia [kg·m²].
GEAR_RATIO = 50.0
ROTOR_INERTIA = 3.32e-4
#: Default viscous friction of the joint-damping case [N·m·s/rad] (assumed: RABBIT's is
#: not published with the paper).
DEFAULT_DAMPING = 1.0
#: Steps each case walks.
DEFAULT_STEPS = 20
RESULT_COLUMNS = (
    "walks", "steps_walked", "failure", "failure_step", "failure_time", "mean_speed",
    "cycle_error", "max_abs_torque",
)


@dataclass(frozen=True)
class Case:
    """One plant perturbation: a kind (module docstring) and its amount."""

    kind: str
    amount: float

    @property
    def name(self) -> str:
        """E.g. ``torso-mass+0.2``."""
        return f"{self.kind}{self.amount:+g}"


KINDS = ("torso-mass", "torso-com-x", "torso-com-z", "inertia", "leg-length",
         "rotor-inertia", "joint-damping")


def default_cases(damping: float = DEFAULT_DAMPING) -> tuple[Case, ...]:
    """The default cases: the nominal plant and every kind of the module docstring.

    ±20 % torso mass, ±2 cm torso COM, ±20 % inertias, ±2 % legs, the rotor inertia and
    the joint friction ``damping`` [N·m·s/rad].
    """
    cases = [Case("nominal", 0.0)]
    for kind, amount in (("torso-mass", 0.2), ("torso-com-x", 0.02), ("torso-com-z", 0.02),
                         ("inertia", 0.2), ("leg-length", 0.02)):
        cases += [Case(kind, -amount), Case(kind, amount)]
    cases += [Case("rotor-inertia", GEAR_RATIO**2 * ROTOR_INERTIA),
              Case("joint-damping", float(damping))]
    return tuple(cases)


def damping_supported() -> bool:
    """Whether the simulator models joint friction (``SimulationOptions.joint_damping``)."""
    return "joint_damping" in {f.name for f in dataclasses.fields(SimulationOptions)}


def perturbed_plant(nominal: Biped, case: Case) -> Biped:
    """A copy of ``nominal`` with the perturbation ``case`` (module docstring).

    Raises
    ------
    ParameterError
        An unknown kind.
    """
    model = pin.Model(nominal.model)
    torso = int(model.frames[nominal.torso_frame].parentJoint)
    legs = nominal.legs
    kind, x = case.kind, float(case.amount)
    if kind in ("nominal", "joint-damping"):
        pass
    elif kind == "torso-mass":
        body = model.inertias[torso]
        model.inertias[torso] = pin.Inertia(body.mass * (1 + x), body.lever, body.inertia)
    elif kind in ("torso-com-x", "torso-com-z"):
        body = model.inertias[torso]
        lever = body.lever.copy()
        lever[0 if kind.endswith("x") else 2] += x
        model.inertias[torso] = pin.Inertia(body.mass, lever, body.inertia)
    elif kind == "inertia":
        for j in range(1, model.njoints):
            body = model.inertias[j]
            model.inertias[j] = pin.Inertia(body.mass, body.lever, body.inertia * (1 + x))
    elif kind == "leg-length":
        new_legs = []
        for leg in legs:
            for joint in (leg.hip_joint, leg.knee_joint):
                body = model.inertias[joint]
                model.inertias[joint] = pin.Inertia(body.mass, body.lever * (1 + x), body.inertia)
            knee = model.jointPlacements[leg.knee_joint]
            model.jointPlacements[leg.knee_joint] = pin.SE3(knee.rotation,
                                                            knee.translation * (1 + x))
            foot = model.frames[leg.foot_frame]
            foot.placement = pin.SE3(foot.placement.rotation, foot.placement.translation * (1 + x))
            model.frames[leg.foot_frame] = foot
            new_legs.append(dataclasses.replace(
                leg, femur_length=leg.femur_length * (1 + x),
                tibia_length=leg.tibia_length * (1 + x)))
        legs = (new_legs[0], new_legs[1])
    elif kind == "rotor-inertia":
        armature = np.array(model.armature)
        for leg in legs:
            armature[[leg.hip_v, leg.knee_v]] = x
        model.armature = armature
    else:
        raise ParameterError("case", case.name, f"the kind must be one of {', '.join(KINDS)}")
    total = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    return dataclasses.replace(nominal, name=f"{nominal.name} ({case.name})", model=model,
                               legs=legs, total_mass=total)


@dataclass(frozen=True)
class MismatchContext:
    """What every mismatch job needs (picklable)."""

    setup: Setup
    steps: int


def run_case(context: MismatchContext, params: Mapping[str, Any]) -> dict[str, Any]:
    """Walk one perturbed plant from rest under the nominal controller (a job)."""
    from rabbit_pin.controller import ChemoriController
    from rabbit_pin.scenario import standing_start
    from rabbit_pin.sim import simulate

    from ..walk import MEAN_SPEED_STEPS, time_limit

    setup = context.setup
    nominal = setup.biped()
    case = Case(str(params["kind"]), float(params["amount"]))
    options = setup.simulation_options()
    if case.kind == "joint-damping":
        if not damping_supported():
            return {"status": "unsupported",
                    "message": "the simulator has no joint friction yet "
                               "(SimulationOptions.joint_damping)"}
        options = dataclasses.replace(options, joint_damping=(case.amount,) * 4)  # type: ignore[call-arg]
    plant = perturbed_plant(nominal, case)
    controller = ChemoriController(nominal, setup.gait)
    _, q0, v0, stance = standing_start(plant, setup.gait)
    result = simulate(plant, controller, q0, v0, stance, time_limit(setup.gait, context.steps),
                      options, max_steps=context.steps)
    td = result.touchdowns
    walked = int(td.shape[0])
    speed = None
    if walked >= 2:
        k = min(MEAN_SPEED_STEPS, walked - 1)
        speed = float((td[-1, 2] - td[-1 - k, 2]) / (td[-1, 0] - td[-1 - k, 0]))
    posts = [s.z_post_impact for s in result.steps if s.z_post_impact is not None]
    cycle = float(np.max(np.abs(posts[-1] - posts[-2]))) if len(posts) >= 2 else None
    failure = result.failure
    return {
        "walks": failure is None and walked == context.steps,
        "steps_walked": walked,
        "failure": failure.kind if failure is not None else "",
        "failure_step": failure.step if failure is not None else None,
        "failure_time": failure.time if failure is not None else None,
        "mean_speed": speed,
        "cycle_error": cycle,
        "max_abs_torque": max((s.max_abs_torque for s in result.steps), default=None),
        "message": failure.message if failure is not None else "",
    }


def mismatch_sweep(
    setup: Setup, cases: tuple[Case, ...] | None = None, steps: int = DEFAULT_STEPS
) -> Sweep:
    """The mismatch sweep: one job per case (module docstring).

    Raises
    ------
    ParameterError
        An unknown kind or a bad number of steps.
    """
    from rabbit_pin.validation import require_int

    steps = require_int(steps, "steps", minimum=1, maximum=1000)
    cases = default_cases() if cases is None else cases
    for c in cases:
        if c.kind not in (*KINDS, "nominal"):
            raise ParameterError("case", c.name, f"the kind must be one of {', '.join(KINDS)}")
    jobs = [{"case": c.name, "kind": c.kind, "amount": c.amount} for c in cases]
    definition = {"setup": setup.describe(), "cases": [c.name for c in cases], "steps": steps}
    return Sweep("mismatch", definition, ("case", "kind", "amount"), RESULT_COLUMNS, run_case,
                 MismatchContext(setup, steps), jobs, seconds_per_job=0.13 * steps)
