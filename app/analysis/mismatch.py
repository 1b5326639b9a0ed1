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
* ``rotor-inertia``: a reflected rotor inertia [kg·m²] on every actuated joint
  (``SimulationOptions.joint_armature``: Pinocchio's ``model.armature`` of the plant, in
  its swing dynamics, impact map and push solve). RABBIT's is ``gear² · J_rotor`` = 50² ×
  3.32e-4 = 0.83 kg·m²; the default cases take 10 %, 25 % and all of it;
* ``joint-damping``: viscous joint friction ``b`` [N·m·s/rad] on every actuated joint
  (``SimulationOptions.joint_damping``: the joint gets ``u − b·q̇``). RABBIT's is not
  published with the paper; the default cases take half, once and twice
  :data:`DEFAULT_DAMPING`.

These two are properties of the plant the simulator models (:func:`case_options`); the
others change a copy of the model (:func:`perturbed_plant`).

Each case walks ``steps`` steps from rest (the plant's own standing pose) and records
whether it walked them all, what failed first and when, the mean speed, the last cycle
error (the change of the post-impact state over the gait's period,
:func:`rabbit_pin.symmetry.cycle_error`: one step, or two when the legs differ) and the peak torque.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import pinocchio as pin

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.model import Biped
from rabbit_pin.sim import SimulationOptions
from rabbit_pin.sim.options import MAX_JOINT_DAMPING
from rabbit_pin.symmetry import cycle_error
from rabbit_pin.validation import require_number

from .setup import Setup, gait_period
from .sweep import Sweep

#: Reflected rotor inertia of RABBIT's actuators: gear ratio and rotor inertia [kg·m²].
GEAR_RATIO = 50.0
ROTOR_INERTIA = 3.32e-4
#: Default viscous friction of the joint-damping cases [N·m·s/rad] (assumed: RABBIT's is
#: not published with the paper), and the factors of the default cases.
DEFAULT_DAMPING = 1.0
DAMPING_FACTORS = (0.5, 1.0, 2.0)
#: Fractions of RABBIT's reflected rotor inertia in the default cases.
ROTOR_FRACTIONS = (0.1, 0.25, 1.0)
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

    ±20 % torso mass, ±2 cm torso COM, ±20 % inertias, ±2 % legs, the rotor inertia at
    :data:`ROTOR_FRACTIONS` of RABBIT's and the joint friction at :data:`DAMPING_FACTORS`
    times ``damping`` [N·m·s/rad].

    Raises
    ------
    ParameterError
        ``damping`` zero, negative, above ``MAX_JOINT_DAMPING / 2`` or not a finite number
        (checked before any walk).
    """
    damping = require_number(damping, "damping", "[N·m·s/rad]")
    if damping < 0.0:
        raise ParameterError("damping", damping, "must be ≥ 0 [N·m·s/rad] (viscous friction)")
    if damping == 0.0:
        factors = ", ".join(f"{f:g}" for f in DAMPING_FACTORS)
        raise ParameterError("damping", damping, f"must be > 0: the joint-damping cases are "
                             f"{factors} times it, at 0 each a copy of the nominal plant")
    top = MAX_JOINT_DAMPING / max(DAMPING_FACTORS)
    if damping > top:
        raise ParameterError("damping", damping, f"must be at most {top:g} N·m·s/rad: the "
                             f"cases take up to {max(DAMPING_FACTORS):g} times it, and a plant's "
                             f"damping is at most {MAX_JOINT_DAMPING:g}")
    cases = [Case("nominal", 0.0)]
    for kind, amount in (("torso-mass", 0.2), ("torso-com-x", 0.02), ("torso-com-z", 0.02),
                         ("inertia", 0.2), ("leg-length", 0.02)):
        cases += [Case(kind, -amount), Case(kind, amount)]
    rotor = GEAR_RATIO**2 * ROTOR_INERTIA
    cases += [Case("rotor-inertia", f * rotor) for f in ROTOR_FRACTIONS]
    cases += [Case("joint-damping", f * float(damping)) for f in DAMPING_FACTORS]
    return tuple(cases)


def case_options(case: Case, options: SimulationOptions) -> SimulationOptions:
    """The simulator options of ``case``: ``options``, with the joint friction or armature.

    Raises
    ------
    ParameterError
        A negative or non-finite amount for those two kinds.
    """
    if case.kind == "joint-damping":
        return dataclasses.replace(options, joint_damping=(case.amount,) * 4)
    if case.kind == "rotor-inertia":
        return dataclasses.replace(options, joint_armature=(case.amount,) * 4)
    return options


def perturbed_plant(nominal: Biped, case: Case) -> Biped:
    """A copy of ``nominal`` with the perturbation ``case`` (module docstring).

    For ``rotor-inertia`` and ``joint-damping`` the model is the nominal one: what they
    change is in the simulator options (:func:`case_options`).

    Raises
    ------
    ParameterError
        An unknown kind.
    """
    model = pin.Model(nominal.model)
    torso = int(model.frames[nominal.torso_frame].parentJoint)
    legs = nominal.legs
    kind, x = case.kind, float(case.amount)
    if kind in ("nominal", "joint-damping", "rotor-inertia"):  # the model is the URDF's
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

    from ..walk import last_steps_speed, time_limit

    setup = context.setup
    nominal = setup.biped()
    case = Case(str(params["kind"]), float(params["amount"]))
    options = case_options(case, setup.simulation_options())
    plant = perturbed_plant(nominal, case)
    controller = ChemoriController(nominal, setup.gait)
    _, q0, v0, stance = standing_start(plant, setup.gait)
    result = simulate(plant, controller, q0, v0, stance, time_limit(setup.gait, context.steps),
                      options, max_steps=context.steps)
    walked = int(result.touchdowns.shape[0])
    speed = last_steps_speed(result.touchdowns)
    posts = [s.z_post_impact for s in result.steps if s.z_post_impact is not None]
    cycle = cycle_error(posts, gait_period(nominal, plant))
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
