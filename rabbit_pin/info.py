"""A plain-text description of a loaded biped (the ``rabbit-pin info`` report).

Everything is read from the loaded :class:`~rabbit_pin.model.Biped`, so the report shows
what the library will simulate, not what the URDF's comments claim.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
import pinocchio as pin

from .conventions import pinned_configuration
from .model import Biped, body_name
from .scaling import REFERENCE_LEG_LENGTH, DerivedGait
from .validation import require_biped, require_instance


@dataclass(frozen=True)
class BodyInfo:
    """The rigid body moved by one joint (fixed child links merged, as Pinocchio does).

    Attributes
    ----------
    name
        Link name of the body.
    joint
        Name of its parent joint.
    mass
        Mass [kg].
    length
        Distance from its joint to the next joint or the foot [m]; ``None`` for the torso.
    com
        Centre of mass ``(x, z)`` in the parent joint frame [m].
    inertia_yy
        Moment of inertia about the sagittal normal, at the COM [kg·m²].
    """

    name: str
    joint: str
    mass: float
    length: float | None
    com: tuple[float, float]
    inertia_yy: float


def body_infos(biped: Biped) -> list[BodyInfo]:
    """One :class:`BodyInfo` per joint body, in Pinocchio's joint order (torso first)."""
    model = biped.model
    lengths: dict[int, float] = {}
    for leg in biped.legs:
        lengths[leg.hip_joint] = leg.femur_length
        lengths[leg.knee_joint] = leg.tibia_length
    bodies = []
    for j in range(1, model.njoints):
        name = body_name(model, j)
        inertia = model.inertias[j]
        bodies.append(
            BodyInfo(
                name=name,
                joint=model.names[j],
                mass=float(inertia.mass),
                length=lengths.get(j),
                com=(float(inertia.lever[0]), float(inertia.lever[2])),
                inertia_yy=float(inertia.inertia[1, 1]),
            )
        )
    return bodies


def standing_hip_height(biped: Biped) -> float:
    """Hip height with straight legs under an upright torso, a foot on the ground [m]."""
    data = biped.create_data()
    q, _ = pinned_configuration(biped, data, np.zeros(5), stance=0)
    pin.forwardKinematics(biped.model, data, q)
    return float(data.oMi[biped.legs[0].hip_joint].translation[2])


def _sign(value: float) -> str:
    return "+1" if value > 0 else "-1"


def format_info(biped: Biped) -> str:
    """Return the ``rabbit-pin info`` report of ``biped`` (several lines, no trailing newline).

    Parameters
    ----------
    biped
        A loaded biped.

    Returns
    -------
    str
        Name, URDF path and SHA-256, bodies (mass, length, COM in the parent joint frame,
        I_yy about the COM), total mass, effort limits, joint ranges, locked joints, what
        the loader dropped, leg structure and standing hip height.
    """
    biped = require_biped(biped)
    model = biped.model
    bodies = body_infos(biped)
    width = max(len("body"), *(len(b.name) for b in bodies))
    jwidth = max(len("joint"), *(len(b.joint) for b in bodies))
    lines = [
        f"robot: {biped.name}",
        f"urdf: {biped.urdf}",
        f"urdf sha256: {biped.urdf_sha256} (what walk records name the robot by)",
        "bodies (COM in the parent joint frame; I_yy about the COM):",
        f"  {'body':<{width}}  {'joint':<{jwidth}}  mass [kg]  length [m]  "
        "COM x [m]  COM z [m]  I_yy [kg m^2]",
    ]
    for b in bodies:
        length = "-" if b.length is None else f"{b.length:.4f}"
        lines.append(
            f"  {b.name:<{width}}  {b.joint:<{jwidth}}  {b.mass:9.4f}  {length:>10}  "
            f"{b.com[0]:9.4f}  {b.com[1]:9.4f}  {b.inertia_yy:13.4f}"
        )
    lines.append(f"total mass: {biped.total_mass:.4f} kg")
    limits = ", ".join(
        f"{model.names[j]} {lim:g}"
        for leg in biped.legs
        for j, lim in (
            (leg.hip_joint, leg.hip_effort_limit),
            (leg.knee_joint, leg.knee_effort_limit),
        )
    )
    lines.append(f"effort limits [N m]: {limits}")
    ranges = ", ".join(
        f"{model.names[j]} [{model.lowerPositionLimit[model.joints[j].idx_q]:g}, "
        f"{model.upperPositionLimit[model.joints[j].idx_q]:g}]"
        for leg in biped.legs
        for j in (leg.hip_joint, leg.knee_joint)
    )
    lines.append(f"joint ranges [rad]: {ranges}")
    if biped.locked:
        locks = ", ".join(f"{name} = {value:g}" for name, value in biped.locked)
        lines.append(f"locked joints [rad]: {locks}")
    for dropped in biped.dropped:
        lines.append(f"dropped (replaced by the planar base): {dropped}")
    lines.append("legs (sign: +1 if the joint axis is +y in the world frame, -1 if -y):")
    for i, leg in enumerate(biped.legs):
        lines.append(
            f"  leg {i}: hip {leg.name} (sign {_sign(leg.hip_sign)}), "
            f"knee {model.names[leg.knee_joint]} (sign {_sign(leg.knee_sign)}), "
            f"foot frame {leg.foot_frame_name}, "
            f"femur {leg.femur_length:.4f} m, tibia {leg.tibia_length:.4f} m"
        )
    lines.append(f"standing hip height: {standing_hip_height(biped):.4f} m")
    return "\n".join(lines)


#: Units of the gait fields shown by :func:`format_gait` (the weights' are in ``gait``).
_GAIT_UNITS = {
    "speed": "m/s",
    "step_time": "s",
    "sample_time": "s",
    "impact_velocity": "m/s",
    "post_impact_speed": "m/s",
    "initial_torso_rate": "rad/s",
    "swing_clearance": "m",
    "velocity_bound": "rad/s",
    "collocation_spacing": "s",
    "knee_flexion": "rad",
    "swing_knee_bump": "rad",
    "initial_knee_flexion": "rad",
    "range_margin": "rad",
}


def format_gait(source: DerivedGait) -> str:
    """The gait of a robot, field by field, saying which values were derived or given.

    Parameters
    ----------
    source
        A gait from :func:`rabbit_pin.scaling.derive_gait`.

    Returns
    -------
    str
        A header with the leg length and the scales, one line per gait field (value, unit,
        ``derived`` from the size, ``given`` by the caller, ``kept`` (dimensionless) or
        ``paper`` (``paper=True``)) and the dimensionless numbers.
    """
    source = require_instance(source, "source", DerivedGait, "from derive_gait(biped)")
    if not source.paper:
        how = (
            f"the paper's gait scaled to the leg length {source.leg_length:.4f} m (lengths "
            f"x{source.length_scale:.4g}, times x{source.time_scale:.4g} against RABBIT's "
            f"{REFERENCE_LEG_LENGTH} m)"
        )
    else:
        how = "the paper's literal values (--gait paper)"
    lines = [f"gait: {how}:"]
    width = max(len(f.name) for f in fields(source.gait))
    for f in fields(source.gait):
        value = getattr(source.gait, f.name)
        if f.name in source.given:
            status = "given"
        elif f.name in source.derived:
            status = "derived"
        else:
            status = "paper" if source.paper else "kept"
        if value is None:
            shown, status = "-", f"{status} (None: the final state's pendulum sets it)"
        elif isinstance(value, bool):
            shown = str(value)
        else:
            shown = f"{value:.6g}"
        unit = _GAIT_UNITS.get(f.name, "")
        lines.append(f"  {f.name:<{width}}  {shown:>12} {unit:<6} {status}")
    d = source.dimensionless
    lines.append(
        f"dimensionless: step/leg {d.step_length:.4g}, Froude v^2/(g l) {d.froude:.4g}, "
        f"t_f sqrt(g/l) {d.step_time:.4g}, v_p/sqrt(g l) {d.impact_velocity:.4g}, "
        f"q1dot(0) sqrt(l/g) {d.torso_rate:.4g}, N {d.samples_per_step}"
    )
    return "\n".join(lines)
