"""The robot check (``rabbit-pin check``): is a description a usable planar biped, and why not.

:func:`check_robot` reads the description twice, as the issue asks:

1. **as written**, with yourdfpy (the human-readable inspector): links with their masses,
   joints with their types, parents and children, axes and limits. This listing is given
   even when the strict loader refuses the file, so that the user sees what is there;
2. **strictly**, with :func:`rabbit_pin.model.load_biped` (Pinocchio): the structure (two
   hip–knee–foot legs about ±y), the masses and inertias, the effort limits. Its refusal
   is the verdict's reason, word for word (a missing knee, a wrong axis, a bad mass, three
   legs, a foot frame that is not on a shank ...).

For a robot that loads, it adds what the controller will make of it: the linear torso
model of eq. (20) (``a``, ``L0``, ``L2``, :func:`~rabbit_pin.linear_model.linearize_torso`),
the gait derived from the robot's size (:func:`~rabbit_pin.scaling.derive_gait`) and
whether its final-state problem (52) is feasible
(:func:`~rabbit_pin.final_state.solve_final_state`), with the binding condition if not,
and the reach check (:func:`~rabbit_pin.effort.gait_reach`, ``least=True``): the least
peak torque and friction ratio that the controller's inputs achieve for the first step
from rest and a step of the cycle, under every other row (the joint ranges among them).
Its verdict is that of the reach check ``rabbit-pin walk`` runs before it walks, which
searches only a step for which it finds no inputs that meet every row.

The robot is *usable* when it loads, the final state of its derived gait exists (or of the
paper's literal gait, with ``paper=True``) and that gait is within its reach: what
``rabbit-pin walk`` of two or more steps would walk rather than refuse (one step checks
the first step only).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .dynamics import BipedDynamics
from .effort import TERMINAL_REFUSAL, Reach, format_reach, reach_verdict
from .exceptions import InfeasibleGaitError, NoSolutionFound, ParameterError, RabbitPinError
from .final_state import FinalState, solve_final_state
from .info import format_gait, format_info
from .linear_model import TorsoLinearModel, linearize_torso
from .model import Biped, load_biped, read_urdf
from .resources import urdf_path
from .robots import robot_spec
from .scaling import REFERENCE_LEG_LENGTH, DerivedGait, derive_gait
from .scenario import standing_start
from .validation import require_path

#: RABBIT's effort limits over its ``m g l`` (150 N·m / (32 kg · 9.81 m/s² · 0.8 m)):
#: the torques of a dynamically similar gait scale as ``m g l``.
REFERENCE_EFFORT_RATIO = 150.0 / (32.0 * 9.81 * REFERENCE_LEG_LENGTH)


@dataclass(frozen=True)
class RobotCheck:
    """What :func:`check_robot` found.

    Attributes
    ----------
    source
        What was checked: the URDF path, or ``robot NAME (path)``.
    inspection
        The description as written (yourdfpy), several lines; ``""`` if it cannot be read.
    biped
        The loaded robot, or ``None`` when the loader refused it.
    problem
        Why it is not a usable planar biped (the loader's message, or the final state's),
        ``None`` when it is.
    problem_kind
        The exception type of :attr:`problem` (for example ``NotAPlanarBipedError``).
    linear_model
        ``a``, ``L0``, ``L2`` of eq. (20), when it loads.
    gait
        Its derived gait, when it loads.
    final_state
        The final state of that gait, when (52) is feasible.
    reach
        The least peaks of its steps (:class:`~rabbit_pin.effort.Reach`), when searched.
    reach_skipped
        Whether the reach check was left out (``reach=False``): the verdict then does not
        say whether ``walk`` would refuse the gait.
    """

    source: str
    inspection: str
    biped: Biped | None
    problem: str | None
    problem_kind: str | None
    linear_model: TorsoLinearModel | None = None
    gait: DerivedGait | None = None
    final_state: FinalState | None = None
    reach: Reach | None = None
    reach_skipped: bool = False

    @property
    def usable(self) -> bool:
        """It loads as a planar biped and its gait has a final state (and is within reach)."""
        return self.problem is None


def _inspection(robot: Any) -> str:
    """The links and joints of a yourdfpy URDF, as written."""
    links = robot.robot.links
    joints = robot.robot.joints
    lines = [f"as written (yourdfpy): robot {robot.robot.name!r}, {len(links)} links, "
             f"{len(joints)} joints"]
    lines.append("  links (mass [kg]; '-' without <inertial>):")
    for link in links:
        mass = "-" if link.inertial is None else f"{link.inertial.mass:.6g}"
        visuals = f", {len(link.visuals)} visual(s)" if link.visuals else ""
        lines.append(f"    {link.name}: {mass}{visuals}")
    lines.append("  joints (type, parent -> child, axis, range [rad or m], effort):")
    for j in joints:
        moving = j.type not in ("fixed", "floating")
        axis = " axis (" + ", ".join(f"{a:g}" for a in j.axis) + ")" if moving else ""
        limit = ""
        if j.limit is not None and moving:
            lo = "-" if j.limit.lower is None else f"{j.limit.lower:g}"
            hi = "-" if j.limit.upper is None else f"{j.limit.upper:g}"
            effort = "-" if j.limit.effort is None else f"{j.limit.effort:g}"
            limit = f" range [{lo}, {hi}] effort {effort}"
        lines.append(f"    {j.name}: {j.type}, {j.parent} -> {j.child}{axis}{limit}")
    return "\n".join(lines)


def check_robot(
    urdf: str | Path | Biped | None = None,
    *,
    robot: str | None = None,
    locked: Mapping[str, float] | None = None,
    feet: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    paper: bool = False,
    reach: bool = True,
) -> RobotCheck:
    """Check that a description is a usable planar biped, and say exactly why not.

    Parameters
    ----------
    urdf
        The URDF to check (``None`` with no ``robot``: the built-in RABBIT), or a robot
        already loaded (:func:`~rabbit_pin.model.load_biped`, a URDF's or a Pinocchio
        model's), checked as it is: then no ``robot``, ``locked``, ``feet`` or
        ``package_dirs``, which its loading has applied.
    robot
        Or a named robot (:mod:`rabbit_pin.robots`); its locks and feet are used, and
        ``locked`` / ``feet`` add to or replace them.
    locked, feet, package_dirs
        As for :func:`~rabbit_pin.model.load_biped`.
    paper
        Check the paper's literal gait instead of the one derived from the robot's size.
    reach
        Also run the reach check, with the least peaks (1.5–2.5 s for RABBIT); ``False``:
        usable once the final state exists.

    Returns
    -------
    RobotCheck
        The verdict and everything found. Only a wrong type of argument or an unknown robot
        name raises; every problem of the description is in the verdict.

    Raises
    ------
    ParameterTypeError
        ``urdf`` is neither a path nor a :class:`~rabbit_pin.model.Biped`.
    ParameterError
        ``urdf`` and ``robot`` both given, an unknown robot, ``urdf`` empty or XML text
        (:func:`~rabbit_pin.validation.require_path`), or loading options with a loaded
        robot.
    """
    if isinstance(urdf, Biped):
        options = {"robot": robot, "locked": locked, "feet": feet,
                   "package_dirs": package_dirs}
        given = [name for name, value in options.items() if value]
        if given:
            raise ParameterError(given[0], options[given[0]], "applies to a URDF or a robot "
                                 "name; a loaded Biped is checked as it was loaded")
        loaded = urdf
        try:
            inspection = _inspection(read_urdf(loaded.urdf)) if loaded.description else ""
        except RabbitPinError:
            inspection = ""
        source = (f"loaded biped {loaded.name} ({loaded.urdf})" if loaded.description
                  else f"loaded biped {loaded.name} (a Pinocchio model given in code)")
        return _check_loaded(source, inspection, loaded, paper, reach)
    if robot is not None:
        if urdf is not None:
            raise ParameterError("robot", robot, "give a URDF or a robot name, not both")
        spec = robot_spec(robot)
        locked, feet = spec.options(locked, feet)
        try:
            path = spec.urdf()
        except RabbitPinError as exc:
            return RobotCheck(f"robot {robot}", "", None, str(exc), type(exc).__name__)
        source = f"robot {robot} ({path})"
    else:
        path = require_path(urdf, "urdf") if urdf is not None else urdf_path()
        source = str(path)
    try:
        inspection = _inspection(read_urdf(path))
    except RabbitPinError:
        inspection = ""  # the loader says why, below
    try:
        biped = load_biped(path, locked=locked, feet=feet, package_dirs=package_dirs)
    except RabbitPinError as exc:
        return RobotCheck(source, inspection, None, str(exc), type(exc).__name__)
    return _check_loaded(source, inspection, biped, paper, reach)


def _check_loaded(source: str, inspection: str, biped: Biped, paper: bool,
                  reach: bool) -> RobotCheck:
    """:func:`check_robot` from the loaded robot on: its gait, final state and reach."""
    dyn = BipedDynamics(biped)
    lm = linearize_torso(dyn)
    try:
        gait = derive_gait(biped, paper=paper)
    except RabbitPinError as exc:  # a size the gait's bounds do not allow
        return RobotCheck(source, inspection, biped, f"no gait can be derived for it: {exc}",
                          type(exc).__name__, lm)
    try:
        fs = solve_final_state(dyn, gait.gait, lm)
    except (InfeasibleGaitError, NoSolutionFound) as exc:
        return RobotCheck(
            source, inspection, biped, f"its {'paper' if paper else 'derived'} gait has no "
            f"final state: {exc}",
            type(exc).__name__, lm, gait,
        )
    try:
        standing_start(dyn, gait.gait)  # what the walk starts from, reach check or not
    except InfeasibleGaitError as exc:
        return RobotCheck(source, inspection, biped, f"its {'paper' if paper else 'derived'} "
                          f"gait cannot be walked: {exc}", type(exc).__name__, lm, gait, fs)
    if not reach:
        return RobotCheck(source, inspection, biped, None, None, lm, gait, fs,
                          reach_skipped=True)
    try:
        found, why = reach_verdict(biped, gait.gait, least=True)  # the margins, searched
    except RabbitPinError as exc:  # a size too large for the controller
        return RobotCheck(source, inspection, biped, f"its {'paper' if paper else 'derived'} "
                          f"gait cannot be walked: {exc}", type(exc).__name__, lm, gait, fs)
    if why:
        verdict = (f": {TERMINAL_REFUSAL}" if found is not None and found.terminal_only(gait.gait)
                   else " is beyond the robot")
        return RobotCheck(
            source, inspection, biped, f"its {'paper' if paper else 'derived'} gait{verdict} "
            f"({why})", InfeasibleGaitError.__name__, lm, gait, fs, found,
        )
    return RobotCheck(source, inspection, biped, None, None, lm, gait, fs, found)


def _vector(x: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.4g}" for v in x) + ")"


def format_check(report: RobotCheck, notes: Sequence[str] = ()) -> str:
    """The ``rabbit-pin check`` report: what was found, ``notes``, then the verdict (last line)."""
    lines = [f"checking {report.source}"]
    if report.inspection:
        lines.append(report.inspection)
    if report.biped is not None:
        biped = report.biped
        lines.append("as loaded (Pinocchio):")
        lines.append(format_info(biped))
        mgl = biped.total_mass * biped.gravity * biped.leg_length
        ratio = float(np.min(biped.effort_limits)) / mgl
        lines.append(
            f"torque scale m g l = {mgl:.4g} N m; smallest effort limit / (m g l) = "
            f"{ratio:.3g} (RABBIT {REFERENCE_EFFORT_RATIO:.3g}; a similar gait needs torques "
            "in proportion to m g l)"
        )
    if report.linear_model is not None:
        lm = report.linear_model
        growth = f"time constant 1/sqrt(a) = {1.0 / math.sqrt(lm.a):.4g} s" if lm.a > 0 else (
            "not unstable"
        )
        lines.append(
            f"linear torso model (20): a = {lm.a:.6g} 1/s^2 ({growth}), L0 = {_vector(lm.L0)} "
            f"1/s^2, L2 = {_vector(lm.L2)}, c0 = {lm.c0 + 0.0:.4g} rad/s^2 at upright"
        )
    if report.gait is not None:
        lines.append(format_gait(report.gait))
    if report.final_state is not None:
        fs = report.final_state
        lines.append(
            f"final state (52): feasible; step length {fs.step_length:.4f} m, hip height "
            f"{fs.hip_height:.4f} m, post-impact speed {fs.post_impact_speed:.4f} m/s, "
            f"impulse (ln, lt) = {_vector(fs.impulse)} N s, residual "
            f"{float(np.linalg.norm(fs.residual)):.2g}"
        )
    if report.reach is not None and report.usable:
        lines.append(format_reach(report.reach.as_dict()))
    if report.reach_skipped:
        lines.append("reach check: skipped; whether the gait's final pose is inside the joint "
                     "ranges and its torques and friction are within the robot's reach was "
                     "not searched (rabbit-pin walk searches it)")
    lines.extend(notes)
    if report.usable:
        lines.append("verdict: usable planar biped")
    else:
        lines.append(f"verdict: NOT usable ({report.problem_kind}): {report.problem}")
    return "\n".join(lines)
