"""Gait parameters of the discrete-time controller, with units, checked on construction.

The defaults are the paper's section V scenario: ``t_f = 1.2 s``, ``τ = 0.05 s``
(``N = 24``), ``v_p = −0.07 m/s`` and a mean speed of 0.132 m/s forward (the paper's
``v_r = −0.132 m/s``, whose x axis points against the walk).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from .exceptions import ParameterError
from .validation import require_bool, require_int, require_number

_INTEGER_TOL = 1e-9

#: Largest number of controller samples per step ``N = t_f / τ`` accepted.
#:
#: The QP (54) keeps at most ``4·24`` unknowns whatever ``N`` (move blocking beyond 24
#: samples, :class:`rabbit_pin.horizon.Segments`), and the controller keeps, per sample,
#: its Hessian and the blocked prediction ``∂Z/∂x`` (10n × 4s): memory grows as ``N²``
#: (:meth:`rabbit_pin.horizon.HorizonCost.estimated_bytes`: 1.7 MiB at ``N = 24``, 202 MiB at
#: the bound), within the controller's 1 GiB budget. At the bound, 240 (τ = 5 ms at
#: t_f = 1.2 s, ten times the paper's rate), the controller builds in about 0.4 s, and the
#: longest walk's record (600 s) stays within ``MAX_RECORD_SAMPLES``.
MAX_SAMPLES_PER_STEP = 240


def whole_samples(ratio: float) -> bool:
    """Whether ``t_f/τ = ratio`` is a whole number of samples a gait takes: 2 … 240 (eq. 53).

    Whole within ``1e-9`` relative (a step time and a sample time typed to 12 digits);
    the bound is :data:`MAX_SAMPLES_PER_STEP`.
    """
    return (ratio < MAX_SAMPLES_PER_STEP + 0.5
            and abs(ratio - round(ratio)) <= _INTEGER_TOL * max(1.0, ratio)
            and round(ratio) >= 2)
#: The largest initial torso rate a gait may ask for [rad/s]: a turn a second.
MAX_INITIAL_TORSO_RATE = 2.0 * math.pi


@dataclass(frozen=True)
class GaitParameters:
    r"""Everything the controller and the walk-from-rest scenario need.

    Attributes
    ----------
    speed
        Mean forward walking speed [m/s]; the step length is ``speed · step_time``.
    step_time
        Step duration ``t_f`` [s].
    sample_time
        Controller sample time ``τ`` [s]; ``step_time / sample_time`` must be an integer.
    impact_velocity
        Swing-foot vertical velocity just before impact ``v_p`` [m/s], negative (eq. 45).
    post_impact_speed
        Centre-of-mass horizontal speed just after the impact [m/s] (eq. 43, imposed on
        the centre of mass). ``None`` derives it from the inverted-pendulum orbital energy
        (see :mod:`rabbit_pin.final_state`).
    mu0
        Ground friction coefficient [-] (unpublished for RABBIT; FROST uses 0.6).
    alpha
        Friction safety margin ``α ∈ (0, 1)`` of eq. (48) [-].
    knee_flexion
        Flexion of both knees at impact [rad]; straight knees make ``A_eq`` singular.
    swing_knee_bump
        Extra swing-knee flexion at mid-step added to the cubic reference [rad].
    swing_clearance
        Mid-step swing-foot height enforced (linearised) in the QP, with the profile
        ``c·sin²(πt/t_f)`` [m]; the paper is silent on clearance. 0 disables it.
    velocity_bound
        Bound of the box ``𝒵`` on ``Z2f`` in eq. (52) [rad/s].
    initial_knee_flexion
        Knee flexion of the standing start, both feet under the hip [rad].
    initial_torso_rate
        Initial torso rate ``q̇1(0)`` [rad/s]: the paper's "(q1, q̇1)₀ = (0, 6°)" read as
        ``q1 = 0`` and ``q̇1 = 6°/s``, starting from rest otherwise. At most
        :data:`MAX_INITIAL_TORSO_RATE` (2π rad/s) in magnitude.
    initial_torso_only
        How "from rest otherwise" is read. ``True``: the legs are still and only the torso
        turns (the hip joints turn at ``−q̇1``; the hip does not move). ``False``: every
        joint is still (``Ẋc = 0``), so the whole robot pivots about the stance foot at
        ``q̇1`` and the hip moves at about ``0.8 m × q̇1``.
    tracking_weight, torso_weight, input_weight, smoothing_weight
        Weights of the transient cost of the QP (54), per second of the step, so that the
        cost does not change with the sample time ``τ``:

        .. math:: \int \big( w_x \|X_c - X_c^{ref}\|^2 + w_\theta q_1^2
                  + w_v \|v - v^{ref}\|^2 + w_j \|\dot v\|^2 \big)\,dt,

        sampled as ``τ·w`` per sample for the first three and ``w_j/τ`` on the change of
        input between consecutive samples (the first input is compared with the one
        applied in the hold before): tracking of the cubic reference [1/(rad²·s)], torso
        angle [1/(rad²·s)], ``v − v_ref`` [s³/rad²], smoothness [s⁵/rad²]. The last keeps
        the start and the end of every horizon smooth.
    terminal_position_weight, terminal_velocity_weight
        Weights of the soft terminal error on ``Z1`` [1/rad²] and ``Z2`` [s²/rad²].
    min_normal_force_ratio
        ``λ_min / (m g)``: the stance foot's normal force is kept above ``λ_min`` all
        through every hold [-], > 0.
    torque_margin
        Fraction of each URDF effort limit that the QP keeps free [-]: its rows ask
        ``|u_i| ≤ (1 − margin)·limit_i`` at the collocation points, so that the plant stays
        within the limit between them.
    range_margin
        Distance kept from every URDF joint stop by the QP's rows [rad]; it covers the
        excursion of ``Xc`` between collocation points (``|v|·Δt²/8``).
    correct_prediction
        ``True``: the prediction of (54) adds, hold by hold, the torso acceleration that
        the model's own nonlinear pinned dynamics has along the plan beyond the linear
        model (20) (a known drift, refreshed at every sample). ``False``: the paper's
        linear model alone.
    collocation_spacing
        Largest spacing of the points inside the hold being applied at which every
        constraint is enforced [s]; the hold of length ``τ`` gets ``⌈τ/spacing⌉ + 1``
        (its two ends when ``spacing ≥ τ``).
    """

    speed: float = 0.132  # [m/s]
    step_time: float = 1.2  # [s]
    sample_time: float = 0.05  # [s]
    impact_velocity: float = -0.07  # [m/s]
    post_impact_speed: float | None = None  # [m/s]
    mu0: float = 0.6  # [-]
    alpha: float = 0.8  # [-]
    knee_flexion: float = 0.2  # [rad]
    swing_knee_bump: float = 0.25  # [rad]
    swing_clearance: float = 0.02  # [m]
    velocity_bound: float = 3.0  # [rad/s]
    initial_knee_flexion: float = 0.1  # [rad]
    initial_torso_rate: float = math.radians(6.0)  # [rad/s]
    initial_torso_only: bool = True
    tracking_weight: float = 60.0  # [1/(rad²·s)]
    torso_weight: float = 2000.0  # [1/(rad²·s)]
    input_weight: float = 0.02  # [s³/rad²]
    terminal_position_weight: float = 1e7  # [1/rad²]
    terminal_velocity_weight: float = 1e6  # [s²/rad²]
    smoothing_weight: float = 0.01  # [s⁵/rad²]
    min_normal_force_ratio: float = 0.2  # [-] λ_min / (m g)
    torque_margin: float = 0.02  # [-]
    range_margin: float = 2e-3  # [rad]
    collocation_spacing: float = 0.0125  # [s]
    correct_prediction: bool = True

    def __post_init__(self) -> None:
        # every numeric field: a finite real (NumPy scalars too, never a bool), kept as float
        for f in fields(self):
            kind = str(f.type).replace(" ", "")
            value = getattr(self, f.name)
            if kind in ("float", "float|None"):
                if value is None and kind == "float|None":
                    continue
                object.__setattr__(self, f.name, require_number(value, f.name))
            elif kind == "int":
                object.__setattr__(self, f.name, require_int(value, f.name))
            elif kind == "bool":
                object.__setattr__(self, f.name, require_bool(value, f.name))
        positive = (
            "speed",
            "step_time",
            "sample_time",
            "mu0",
            "velocity_bound",
            "tracking_weight",
            "torso_weight",
            "input_weight",
            "terminal_position_weight",
            "terminal_velocity_weight",
        )
        for name in positive:
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), "must be > 0")
        ratio = self.step_time / self.sample_time
        if not ratio < MAX_SAMPLES_PER_STEP + 0.5:
            raise ParameterError(
                "step_time/sample_time",
                ratio,
                f"at most {MAX_SAMPLES_PER_STEP} controller samples per step (the controller's "
                f"memory grows as N²); use a sample_time of at least "
                f"{self.step_time / MAX_SAMPLES_PER_STEP:.4g} s for step_time {self.step_time:g} s",
            )
        if not whole_samples(ratio):  # (within MAX_SAMPLES_PER_STEP: checked above)
            near = sorted({min(max(2, N), MAX_SAMPLES_PER_STEP)
                           for N in (math.floor(ratio), math.ceil(ratio))})
            raise ParameterError(
                "step_time/sample_time",
                float(f"{ratio:.12g}"),
                "must be an integer of at least 2 (t_f = N·τ, eq. 53); for step_time "
                f"{self.step_time:g} s use a sample_time of "
                + " or ".join(f"{self.step_time / N:.12g} s" for N in near)
                + f" (N = {' or '.join(str(N) for N in near)})",
            )
        if self.impact_velocity >= 0.0:
            raise ParameterError(
                "impact_velocity", self.impact_velocity, "v_p must be < 0 (the foot descends)"
            )
        if not 0.0 < self.alpha < 1.0:
            raise ParameterError("alpha", self.alpha, "the margin α must lie in (0, 1)")
        if self.post_impact_speed is not None and self.post_impact_speed <= 0.0:
            raise ParameterError("post_impact_speed", self.post_impact_speed, "must be > 0")
        if not abs(self.initial_torso_rate) <= MAX_INITIAL_TORSO_RATE:
            raise ParameterError(
                "initial_torso_rate", self.initial_torso_rate,
                f"{math.degrees(self.initial_torso_rate):.4g}°/s; |q̇1(0)| must be at most "
                f"{MAX_INITIAL_TORSO_RATE:.4g} rad/s (360°/s): faster, the torso passes the "
                "45° fall limit within 0.125 s",
            )
        for name in ("knee_flexion", "initial_knee_flexion"):
            if not 0.0 < getattr(self, name) < math.pi / 2:
                raise ParameterError(name, getattr(self, name), "must lie in (0, π/2) rad")
        if not 0.0 <= self.swing_clearance < 0.5:
            raise ParameterError("swing_clearance", self.swing_clearance, "must lie in [0, 0.5) m")
        if not 0.0 <= self.swing_knee_bump < math.pi / 2:
            raise ParameterError("swing_knee_bump", self.swing_knee_bump, "must lie in [0, π/2)")
        if self.smoothing_weight < 0.0:
            raise ParameterError("smoothing_weight", self.smoothing_weight, "must be >= 0")
        if not 0.0 < self.min_normal_force_ratio < 1.0:
            raise ParameterError(
                "min_normal_force_ratio", self.min_normal_force_ratio,
                "λ_min/(m g) must lie in (0, 1): the foot must push, and less than the weight",
            )
        if not 0.0 <= self.torque_margin < 0.5:
            raise ParameterError("torque_margin", self.torque_margin, "must lie in [0, 0.5)")
        if not 0.0 <= self.range_margin < 0.1:
            raise ParameterError("range_margin", self.range_margin, "must lie in [0, 0.1) rad")
        if not self.collocation_spacing > 0.0:
            raise ParameterError("collocation_spacing", self.collocation_spacing, "must be > 0")

    @property
    def samples_per_step(self) -> int:
        """``N = t_f / τ``."""
        return int(round(self.step_time / self.sample_time))

    @property
    def collocation_points(self) -> int:
        """Points of the applied hold at which the constraints are enforced, ends included."""
        return int(math.ceil(self.sample_time / self.collocation_spacing - 1e-9)) + 1

    @property
    def step_length(self) -> float:
        """``speed · t_f`` [m]."""
        return self.speed * self.step_time
