r"""Gaits derived from the robot: the paper's gait made dimensionless and scaled to a leg.

The paper's section V gait (the defaults of :class:`~rabbit_pin.gait.GaitParameters`) is
RABBIT's, whose leg is ``l_R = 0.8 m``. Another robot walks the *same dimensionless gait*
(dynamic similarity, as a pendulum: the Froude number ``v²/(g l)`` is the same) when every
field is scaled by the robot's leg length ``l`` and gravity ``g``:

.. math::

    \lambda = \frac{l}{l_R}, \qquad
    \sigma = \sqrt{\frac{l/g}{l_R/g_R}} \quad (\text{time scale}),

and a field of units ``m^a s^b`` is multiplied by ``λ^a σ^b``:

================================  ==========  =========================================
field                             ``(a, b)``  kept dimensionless
================================  ==========  =========================================
``speed``, ``impact_velocity``    (1, −1)     ``v/√(g l)`` (Froude ``v²/(g l)``),
                                              ``v_p/√(g l)``
``step_time``, ``sample_time``    (0, 1)      ``t_f √(g/l)``; ``N = t_f/τ``
``initial_torso_rate``,           (0, −1)     ``q̇1(0) √(l/g)``
``velocity_bound``
``swing_clearance``               (1, 0)      clearance / leg length
``collocation_spacing``           (0, 1)      points per hold
``tracking_weight``,              (0, −1)     the cost (54) per unit of dimensionless
``torso_weight``                              time (weights per second, see below)
``input_weight``                  (0, 3)
``smoothing_weight``              (0, 5)
``terminal_velocity_weight``      (0, 2)
================================  ==========  =========================================

The step length ``speed · t_f`` is then ``λ`` times RABBIT's (``s/l`` kept). Angles
(knee flexions, the swing-knee bump, ``range_margin``), ratios (``mu0``, ``alpha``,
``min_normal_force_ratio``, ``torque_margin``) and the terminal position weight [1/rad²]
are dimensionless and kept. ``post_impact_speed`` stays ``None``: the final state derives
it from the robot's own pendulum (:mod:`rabbit_pin.final_state`).

The cost weights. With ``t = σ t̃`` (``t̃`` the time of the reference robot), the cost of
(54), ``∫(w_x e² + w_θ q1² + w_v |v|² + w_j |v̇|²) dt + W_p |e_f|² + W_v |ė_f|²``, is the
reference robot's dimensionless cost when ``w_x, w_θ ∝ σ⁻¹``, ``w_v ∝ σ³``, ``w_j ∝ σ⁵``,
``W_p ∝ 1`` and ``W_v ∝ σ²`` (``v`` is an angular acceleration, ``σ⁻²``; ``v̇`` a jerk,
``σ⁻³``; ``ė`` a rate, ``σ⁻¹``; and ``dt = σ dt̃``), so that the QP makes the same trade-offs
at every size. No gait field is a torque; the mass enters through the robot's effort
limits, which :mod:`rabbit_pin.check` compares with ``m g l``.

For RABBIT (``l = l_R``) every factor is exactly 1 and the derived gait *is* the paper's
(``tests/test_scaling.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Any

from .exceptions import ParameterError
from .gait import GaitParameters
from .model import GRAVITY, Biped
from .validation import require_biped, require_gait, require_number

#: RABBIT's leg length (femur + tibia), the length of the paper's gait [m].
REFERENCE_LEG_LENGTH = 0.8
#: The gravity of the paper's gait [m/s²].
REFERENCE_GRAVITY = GRAVITY

#: Units of each scaled gait field as powers ``(a, b)`` of ``m^a s^b``; a field not listed
#: is dimensionless and kept (``tests/test_scaling.py`` checks that every field is either).
SCALED_FIELDS: dict[str, tuple[int, int]] = {
    "speed": (1, -1),
    "impact_velocity": (1, -1),
    "step_time": (0, 1),
    "sample_time": (0, 1),
    "initial_torso_rate": (0, -1),
    "velocity_bound": (0, -1),
    "swing_clearance": (1, 0),
    "collocation_spacing": (0, 1),
    "tracking_weight": (0, -1),
    "torso_weight": (0, -1),
    "input_weight": (0, 3),
    "smoothing_weight": (0, 5),
    "terminal_velocity_weight": (0, 2),
}
#: Fields kept as they are: angles, ratios, flags, and the terminal position weight.
KEPT_FIELDS: tuple[str, ...] = (
    "post_impact_speed",
    "mu0",
    "alpha",
    "knee_flexion",
    "swing_knee_bump",
    "initial_knee_flexion",
    "terminal_position_weight",
    "min_normal_force_ratio",
    "torque_margin",
    "range_margin",
    "correct_prediction",
    "initial_torso_only",
)


@dataclass(frozen=True)
class DimensionlessGait:
    """The numbers a gait keeps when it is scaled to another leg (module docstring).

    Attributes
    ----------
    step_length
        Step length / leg length ``s/l`` [-].
    froude
        ``v²/(g l)`` [-].
    step_time
        ``t_f √(g/l)`` [-].
    impact_velocity
        ``v_p/√(g l)`` [-].
    torso_rate
        ``q̇1(0) √(l/g)`` [-].
    samples_per_step
        ``N = t_f/τ`` [-].
    """

    step_length: float
    froude: float
    step_time: float
    impact_velocity: float
    torso_rate: float
    samples_per_step: int

    @classmethod
    def of(cls, gait: GaitParameters, leg_length: float, gravity: float = GRAVITY) -> Any:
        """The dimensionless numbers of ``gait`` on a leg of ``leg_length`` [m]."""
        gait = require_gait(gait)
        l_m = require_number(leg_length, "leg_length", "[m]", positive=True)
        g = require_number(gravity, "gravity", "[m/s²]", positive=True)
        return cls(
            step_length=gait.step_length / l_m,
            froude=gait.speed**2 / (g * l_m),
            step_time=gait.step_time * math.sqrt(g / l_m),
            impact_velocity=gait.impact_velocity / math.sqrt(g * l_m),
            torso_rate=gait.initial_torso_rate * math.sqrt(l_m / g),
            samples_per_step=gait.samples_per_step,
        )


@dataclass(frozen=True)
class DerivedGait:
    """A gait for one robot, with what was derived from its size and what was given.

    Attributes
    ----------
    gait
        The gait parameters.
    leg_length
        The robot's leg length ``l`` [m].
    gravity
        Its gravity ``g`` [m/s²].
    length_scale
        ``λ = l / l_R`` [-] (1 for RABBIT; 1 for every field with ``paper=True``).
    time_scale
        ``σ = √((l/g)/(l_R/g_R))`` [-].
    derived
        Names of the fields scaled from the paper's gait (empty with ``paper=True``).
    given
        Names of the fields the caller set (they override the derived values).
    paper
        The paper's literal values were the base (``derive_gait(..., paper=True)``).
    """

    gait: GaitParameters
    leg_length: float
    gravity: float
    length_scale: float
    time_scale: float
    derived: tuple[str, ...]
    given: tuple[str, ...]
    paper: bool = False

    @property
    def dimensionless(self) -> DimensionlessGait:
        """The dimensionless numbers of :attr:`gait` on this leg."""
        return DimensionlessGait.of(self.gait, self.leg_length, self.gravity)

    def summary(self) -> dict[str, Any]:
        """The JSON record of how the gait was made (the walk summary's ``gait.source``)."""
        return {
            "base": "paper" if self.paper else "derived",
            "derived": list(self.derived),
            "given": list(self.given),
            "leg_length": self.leg_length,
            "length_scale": self.length_scale,
            "time_scale": self.time_scale,
        }


def scale_factors(leg_length: float, gravity: float = GRAVITY) -> tuple[float, float]:
    """``(λ, σ)``: the length and time scales from RABBIT's leg to one of ``leg_length``."""
    l_m = require_number(leg_length, "leg_length", "[m]", positive=True)
    g = require_number(gravity, "gravity", "[m/s²]", positive=True)
    length = l_m / REFERENCE_LEG_LENGTH
    return length, math.sqrt(length * (REFERENCE_GRAVITY / g))


def _sample_time_for(step_time: Any, sample_time: float) -> Any:
    """The derived sample time for a given step time: ``t_f/N``, ``N`` an integer.

    The derived ``τ`` itself where it divides ``t_f`` (RABBIT's 0.05 s for 0.8, 1.0 or
    1.5 s); otherwise ``t_f`` over the nearest whole number of such samples (at least 2).
    A step time that is not a finite positive number is left for the gait to refuse.
    """
    try:
        ratio = float(step_time) / sample_time
    except (TypeError, ValueError):
        return sample_time
    if not (math.isfinite(ratio) and ratio > 0.0):
        return sample_time
    n = round(ratio)
    if n >= 2 and abs(ratio - n) <= 1e-9 * ratio:
        return sample_time
    return float(step_time) / max(2, n)


def derive_gait(biped: Biped, *, paper: bool = False, **given: Any) -> DerivedGait:
    """The gait of ``biped``: the paper's dimensionless gait at its size, then ``given``.

    Parameters
    ----------
    biped
        The robot; its leg length and gravity set the scales.
    paper
        Use the paper's literal values (:class:`GaitParameters` defaults: 0.132 m/s,
        1.2 s, τ 0.05 s, v_p −0.07 m/s, 6°/s) instead of scaling them.
    **given
        Gait fields the caller sets, by name (``speed=0.1``); they override the derived
        values. ``None`` means "not given", except for ``post_impact_speed``, whose
        ``None`` is already the default. A ``step_time`` given without ``sample_time``
        keeps ``t_f/τ`` an integer (eq. 53): the derived ``τ`` where it divides the step
        time, else the step time over the nearest whole number of derived samples.

    Returns
    -------
    DerivedGait
        The gait, the scales and which fields were derived or given.

    Raises
    ------
    ParameterError
        An unknown field name, or a value the gait refuses.
    """
    biped = require_biped(biped)
    names = {f.name for f in fields(GaitParameters)}
    unknown = sorted(set(given) - names)
    if unknown:
        raise ParameterError(
            "gait", unknown[0], f"no such gait parameter (the parameters: {sorted(names)})"
        )
    given = {k: v for k, v in given.items() if v is not None}
    reference = GaitParameters()
    length, time = (1.0, 1.0) if paper else scale_factors(biped.leg_length, biped.gravity)
    values: dict[str, Any] = {}
    derived: list[str] = []
    if not paper:
        for name, (a, b) in SCALED_FIELDS.items():
            value = getattr(reference, name)
            if value is None:
                continue
            values[name] = value * length**a * time**b
            if name not in given:
                derived.append(name)
    values.update(given)
    if not paper and "step_time" in given and "sample_time" not in given:
        values["sample_time"] = _sample_time_for(values["step_time"], values["sample_time"])
    try:
        gait = replace(reference, **values)
    except ParameterError as exc:
        field = exc.name  # the gait field refused
        if field not in derived:
            raise
        raise ParameterError(
            field, exc.value, f"{exc.reason} (derived: the paper's gait at a leg of "
            f"{biped.leg_length:.4g} m, {length:.4g} times the paper's; give it, "
            f"derive_gait(biped, {field}=...), or use the paper's literal gait, --gait "
            "paper)"
        ) from None
    return DerivedGait(
        gait=gait,
        leg_length=biped.leg_length,
        gravity=biped.gravity,
        length_scale=length,
        time_scale=time,
        derived=tuple(derived),
        given=tuple(sorted(given)),
        paper=paper,
    )
