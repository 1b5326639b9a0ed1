r"""The final state of a step, chosen through the impact map (eq. 42–52).

``Z1f`` (the pre-impact pose) is given by the gait: torso upright, both knees flexed by
``knee_flexion`` (straight knees make ``A_eq`` singular), both feet on the ground a step
length ``speed · t_f`` apart, the swing foot ahead. ``Z2f`` is the constrained least
squares (52), solved with PIQP:

.. math::

    \hat Z_2^f = \arg\min_{Z_2 \in \mathcal Z} \|A_{eq} Z_2 - b_{eq}\|^2
    \ \text{s.t.}\ A_{ineq} Z_2 \ge 0,

with the rows of ``A_eq`` (eq. 50, with the factor ``K'`` on the ``J2`` rows, see the
notes): torso rate after impact, centre-of-mass ``ẋ`` after (43, see below), hip ``ż``
after, swing foot ``(ż, ẋ)`` before; ``b_eq = (0, v⁺, 0, v_p, 0)``; ``A_ineq`` the vertical
row of (46) and the three friction-cone rows (47).

The post-impact speed target (43)
---------------------------------
Read literally, (43) sets the hip speed after impact to the *mean* speed ``v_r``. The
speed after impact is derived instead from the inverted pendulum of the model's own
centre of mass, and imposed *on the centre of mass*, the point whose motion the pendulum
describes (imposing a centre-of-mass estimate on the hip, as an earlier version did, asks
for a different speed: 0.273 m/s on the hip gave 0.241 m/s on the centre of mass). With
``x₀`` and ``x₁`` the COM positions relative to the stance foot at the start (relabeled
``Z1f``) and the end (``Z1f``) of the step, ``h`` the mean COM height and ``ω = √(g/h)``,
the pendulum ``ẍ = ω²x`` goes from ``x₀`` to ``x₁`` in ``t_f`` when

.. math:: \dot x_0 = \omega\,\frac{x_1 - x_0\cosh\omega t_f}{\sinh\omega t_f},

which for a symmetric step is ``(s/2)·ω·coth(ω t_f / 2)``. ``GaitParameters.post_impact_speed``
overrides it. What the literal reading does is measured in ``docs/design.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .conventions import NZ1, Z_RELABEL, pinned_configuration, z_from_state
from .dynamics import BipedDynamics
from .exceptions import InfeasibleGaitError
from .gait import GaitParameters
from .impact import impact_matrices
from .linear_model import TorsoLinearModel
from .qp import least_squares, solve_qp
from .reference import StepReference

#: Largest hip angle accepted as "small" (eq. 7) [rad].
SMALL_ANGLE_LIMIT = 0.7
_EQ_TOL = 1e-6

_EQ_ROWS = (
    "torso rate after impact = 0 (42)",
    "centre-of-mass horizontal speed after impact = v+ (43)",
    "hip vertical speed after impact = 0 (44)",
    "swing-foot vertical speed before impact = v_p (45)",
    "swing-foot horizontal speed before impact = 0 (45)",
)
_INEQ_ROWS = (
    "old stance foot lifts off after impact (46)",
    "impulse normal component >= 0 (47)",
    "impulse inside the friction cone, mu0*ln + lt >= 0 (47)",
    "impulse inside the friction cone, mu0*ln - lt >= 0 (47)",
)


@dataclass(frozen=True)
class FinalState:
    """The target ``Zf`` of a step and what the impact map makes of it.

    Attributes
    ----------
    z
        ``Zf = (Z1f, Z2f)`` in the labels of the ending step (10,).
    z_post
        Relabeled post-impact state ``Δ(Zf)``: the start of the next step (10,).
    post_impact_speed
        The centre-of-mass speed target ``v⁺`` after the impact, used in ``b_eq`` [m/s].
    residual
        ``A_eq Z2f − b_eq`` (5,).
    A_eq, b_eq, A_ineq
        The matrices of eq. (50).
    impulse
        Impulse ``(λn, λt)`` of the impact from ``Zf`` [N·s].
    step_length
        Distance between the feet at ``Z1f`` [m].
    hip_height
        Height of the hip joints at ``Z1f`` [m].
    """

    z: np.ndarray
    z_post: np.ndarray
    post_impact_speed: float
    residual: np.ndarray
    A_eq: np.ndarray
    b_eq: np.ndarray
    A_ineq: np.ndarray
    impulse: np.ndarray
    step_length: float
    hip_height: float


def _feet_gap(dyn: BipedDynamics, z1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Swing-foot position relative to the stance foot, and its Jacobian in (hip_st, hip_sw)."""
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, z1, 0, 0.0)
    foot = dyn.foot_position(q, 1)
    J = dyn.contact_jacobian(q, 1)  # rows (z, x)
    Jz = J[[1, 0], :] @ K_prime  # rows (x, z) w.r.t. Z1
    return foot, Jz[:, 1:3]


def final_pose(dyn: BipedDynamics, gait: GaitParameters) -> np.ndarray:
    """``Z1f``: upright torso, flexed knees, both feet on the ground a step apart.

    Raises
    ------
    InfeasibleGaitError
        When no such pose exists or it breaks the small-angle assumption (7).
    """
    s = gait.step_length
    L = dyn.biped.leg_length
    kappa = gait.knee_flexion
    if s >= 1.9 * L:
        raise InfeasibleGaitError(
            "the step is beyond the legs' reach with both feet on the ground",
            f"step {s:.3f} m = speed x step_time; at most {1.9 * L:.3f} m (1.9 leg lengths) "
            f"for legs {L:.3f} m long: lower the speed or the step time",
        )
    guess = math.asin(min(0.95, s / (2 * L)))
    z1 = np.array([0.0, guess + kappa / 2, -guess - kappa / 2, kappa, kappa])
    target = np.array([s, 0.0])
    for _ in range(50):
        foot, J = _feet_gap(dyn, z1)
        err = foot - target
        if np.linalg.norm(err) < 1e-13:
            break
        z1[1:3] -= np.linalg.solve(J, err)
    foot, _ = _feet_gap(dyn, z1)
    if not np.all(np.isfinite(z1)) or np.linalg.norm(foot - target) > 1e-10:
        raise InfeasibleGaitError(
            "both feet on the ground a step length apart",
            f"no pose found for step {s:.3f} m with knees at {kappa:.3f} rad",
        )
    if np.max(np.abs(z1[1:3])) > SMALL_ANGLE_LIMIT:
        raise InfeasibleGaitError(
            "small-angle assumption (7) at the final pose",
            f"hip angles {np.round(z1[1:3], 3)} rad exceed {SMALL_ANGLE_LIMIT} rad",
        )
    return z1


def pendulum_post_impact_speed(dyn: BipedDynamics, z1f: np.ndarray, step_time: float) -> float:
    """Post-impact centre-of-mass speed target from its inverted pendulum (module docstring)."""
    biped = dyn.biped
    q_end, _ = pinned_configuration(biped, dyn.data, z1f, 0, 0.0)
    z1_start = (Z_RELABEL @ np.concatenate([z1f, np.zeros(NZ1)]))[:NZ1]
    q_start, _ = pinned_configuration(biped, dyn.data, z1_start, 0, 0.0)
    c0, _ = dyn.com(q_start)
    c1, _ = dyn.com(q_end)
    h = 0.5 * (c0[1] + c1[1])
    omega = math.sqrt(biped.gravity / h)
    x0, x1 = c0[0], c1[0]
    wt = omega * step_time
    return float(omega * (x1 - x0 * math.cosh(wt)) / math.sinh(wt))


def impact_constraints(
    dyn: BipedDynamics, z1f: np.ndarray, gait: GaitParameters, post_impact_speed: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``A_eq``, ``b_eq`` and ``A_ineq`` of eq. (50) at ``Z1f`` (stance leg 0, swing leg 1)."""
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, z1f, 0, 0.0)
    Q = impact_matrices(dyn, q, 0, gait.mu0)
    post = Q.Q1 @ K_prime
    J_hip = dyn.hip_jacobian(q)
    J_com = dyn.com_jacobian(q)
    J2 = dyn.contact_jacobian(q, 1)
    A_eq = np.vstack([post[2], J_com[0] @ post, J_hip[1] @ post, J2 @ K_prime])
    b_eq = np.array([0.0, post_impact_speed, 0.0, gait.impact_velocity, 0.0])
    A_ineq = np.vstack([Q.Q3[0] @ K_prime, Q.Q4 @ K_prime])
    return A_eq, b_eq, A_ineq


def _active_set(G: np.ndarray, bound: float, x: np.ndarray) -> tuple[list[int], list[int]]:
    """Rows of ``G x ≥ 0`` and entries of ``|x| ≤ bound`` active at an interior-point answer.

    An interior-point solver stops a little inside its bounds, so activity is judged
    relative to the solver's accuracy: ``1e-6·‖G_i‖·max(1, ‖x‖)`` for the rows and
    ``1e-5·bound`` for the box.
    """
    scale = max(1.0, float(np.linalg.norm(x)))
    rows = [
        i for i in range(G.shape[0]) if G[i] @ x < 1e-6 * np.linalg.norm(G[i]) * scale
    ]
    box = [i for i in range(x.size) if abs(x[i]) > bound * (1.0 - 1e-5)]
    return rows, box


def _refine_active_set(
    A: np.ndarray, b: np.ndarray, G: np.ndarray, bound: float, x: np.ndarray
) -> np.ndarray:
    """Polish PIQP's solution of (52) on its active set with one exact KKT solve.

    The interior-point solution is accurate to the solver tolerance times the condition
    number of ``AᵀA``; with the active constraints held as equalities the least-squares
    KKT system gives the same point to machine precision. The polish is kept only if it
    stays feasible.
    """
    active_rows, active_box = _active_set(G, bound, x)
    rows = [G[i] for i in active_rows]
    rhs = [0.0] * len(rows)
    for i in active_box:
        e = np.zeros(x.size)
        e[i] = 1.0
        rows.append(e)
        rhs.append(float(np.sign(x[i]) * bound))
    n, m = x.size, len(rows)
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n] = A.T @ A
    if m:
        C = np.array(rows)
        kkt[:n, n:] = C.T
        kkt[n:, :n] = C
    sol = np.linalg.lstsq(kkt, np.concatenate([A.T @ b, rhs]), rcond=None)[0][:n]
    feasible = np.all(G @ sol >= -1e-12) and np.all(np.abs(sol) <= bound + 1e-12)
    return sol if feasible else x


def _final_state_at(
    dyn: BipedDynamics, gait: GaitParameters, z1f: np.ndarray, v_plus: float
) -> FinalState:
    """``Zf`` for the pose ``Z1f`` and the post-impact speed target ``v⁺`` (eq. 50–52)."""
    A_eq, b_eq, A_ineq = impact_constraints(dyn, z1f, gait, v_plus)
    bound = np.full(NZ1, gait.velocity_bound)
    problem = least_squares(
        A_eq, b_eq, G=A_ineq, h_l=np.zeros(A_ineq.shape[0]), x_l=-bound, x_u=bound
    )
    sol = solve_qp(problem, name="final state (52)")
    z2f = _refine_active_set(A_eq, b_eq, A_ineq, gait.velocity_bound, sol.x)
    residual = A_eq @ z2f - b_eq
    if np.max(np.abs(residual)) > _EQ_TOL:
        worst = int(np.argmax(np.abs(residual)))
        rows, box = _active_set(A_ineq, gait.velocity_bound, z2f)
        active = [_INEQ_ROWS[i] for i in rows]
        if box:
            active.append(f"velocity box |Z2f| <= {gait.velocity_bound:.4g} rad/s")
        raise InfeasibleGaitError(
            "the impact conditions (42)-(47) cannot all hold",
            f"'{_EQ_ROWS[worst]}' misses by {residual[worst]:.3g} at v+ = {v_plus:.4g} m/s; "
            "binding: "
            + (", ".join(active) if active else "none found (A_eq may be ill-conditioned)")
            + "; try a lower speed, or another step time, impact velocity or post-impact speed"
            + (" (the box is GaitParameters.velocity_bound, in the Python API)" if box else ""),
        )
    zf = np.concatenate([z1f, z2f])
    q, K_prime = pinned_configuration(dyn.biped, dyn.data, z1f, 0, 0.0)
    Q = impact_matrices(dyn, q, 0, gait.mu0)
    v_minus = K_prime @ z2f
    v_plus_full = Q.Q1 @ v_minus
    z_post = Z_RELABEL @ z_from_state(dyn.biped, q, v_plus_full, 0)
    return FinalState(
        z=zf,
        z_post=z_post,
        post_impact_speed=float(v_plus),
        residual=residual,
        A_eq=A_eq,
        b_eq=b_eq,
        A_ineq=A_ineq,
        impulse=Q.Q2 @ v_minus,
        step_length=gait.step_length,
        hip_height=_hip_height(dyn, q),
    )


def _hip_height(dyn: BipedDynamics, q: np.ndarray) -> float:
    """Height of the hip joint at ``q`` [m] (not the base's, which may sit above it)."""
    pin.forwardKinematics(dyn.biped.model, dyn.data, q)
    return float(dyn.data.oMi[dyn.biped.legs[0].hip_joint].translation[2])


def torso_mismatch(fs: FinalState, gait: GaitParameters, lm: TorsoLinearModel) -> float:
    r"""How far perfect tracking of the step's reference leaves the torso from ``Zf``.

    Under perfect tracking of the reference (the cubic (21) plus the swing-knee bump)
    from ``Δ(Zf)`` to ``Zf``, eqs. (23)–(27) give ``Θ(t_f)``. With ``a > 0`` the torso of
    (20) has the unstable mode ``e^{√a t}``, whose component in ``Θ(t_f) − Θ_f`` is

    .. math:: m = \sqrt{a}\,(q_1(t_f) - q_1^f) + (\dot q_1(t_f) - \dot q_1^f)

    (left eigenvector ``(√a, 1)``); a gait with ``m = 0`` needs no correction of that mode
    by the QP (54). For ``a ≤ 0`` it is ``q_1(t_f) − q_1^f``. [rad/s]
    """
    ref = StepReference.between(fs.z_post, fs.z, gait.step_time, gait.swing_knee_bump)
    theta = ref.torso_end_state(lm.a, lm.L0, lm.L2, lm.c0, fs.z_post[[0, NZ1]])
    dq, dqd = theta[0] - fs.z[0], theta[1] - fs.z[NZ1]
    return float(math.sqrt(lm.a) * dq + dqd) if lm.a > 0 else float(dq)


def torso_consistent_post_impact_speed(
    dyn: BipedDynamics,
    gait: GaitParameters,
    lm: TorsoLinearModel,
    z1f: np.ndarray,
    guess: float,
) -> float:
    """The post-impact speed ``v⁺`` of (43) with :func:`torso_mismatch` zero.

    ``m(v⁺)`` is affine in ``v⁺`` while the active set of (52) does not change, so a few
    secant steps from ``guess`` (the pendulum estimate) find it to rounding.

    Raises
    ------
    InfeasibleGaitError
        When no such speed is found (the impact conditions fail on the way, or the
        secant does not settle in 12 steps).
    """
    def mismatch(v: float) -> float:
        return torso_mismatch(_final_state_at(dyn, gait, z1f, v), gait, lm)

    v0, v1 = guess, 0.95 * guess  # below: a slower target stays inside the velocity box
    m0, m1 = mismatch(v0), mismatch(v1)
    for _ in range(12):
        if m1 == m0:
            break
        v2 = v1 - m1 * (v1 - v0) / (m1 - m0)
        if not (math.isfinite(v2) and v2 > 0.0):
            break
        v0, m0 = v1, m1
        v1, m1 = v2, mismatch(v2)
        if abs(v1 - v0) <= 1e-12 * max(1.0, abs(v1)):
            return float(v1)
    raise InfeasibleGaitError(
        "a post-impact speed that leaves the torso's unstable mode unexcited",
        f"secant from {guess:.4g} m/s ended at {v1:.4g} m/s with mismatch {m1:.3g} rad/s",
    )


def solve_final_state(
    dyn: BipedDynamics, gait: GaitParameters, lm: TorsoLinearModel | None = None
) -> FinalState:
    """Choose ``Zf`` through the impact map (eq. 42–52).

    Parameters
    ----------
    dyn
        Dynamics workspace.
    gait
        Gait parameters; ``post_impact_speed = None`` derives ``v⁺`` by
        :func:`torso_consistent_post_impact_speed`.
    lm
        The linear torso model (20); derived from ``dyn`` if omitted.

    Raises
    ------
    InfeasibleGaitError
        When ``A_eq Z2f = b_eq`` cannot hold under the impact inequalities and the
        velocity box; the message names the binding condition.
    """
    z1f = final_pose(dyn, gait)
    if gait.post_impact_speed is not None:
        v_plus = gait.post_impact_speed
    else:
        v_plus = pendulum_post_impact_speed(dyn, z1f, gait.step_time)
    del lm
    return _final_state_at(dyn, gait, z1f, v_plus)
