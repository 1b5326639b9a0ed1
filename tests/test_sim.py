"""Hybrid simulator: swing-phase physics, accuracy, impacts, records, determinism."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from rabbit_pin import BipedDynamics, labeling, load_biped, pinned_configuration
from rabbit_pin.conventions import paper_coordinates, z_from_state
from rabbit_pin.exceptions import ResultFileError
from rabbit_pin.sim import (
    CubicPosture,
    PDPosture,
    SimulationOptions,
    WalkResult,
    ZeroTorque,
    load_result,
    pinned_initial_state,
    simulate,
)
from rabbit_pin.sim.integrator import DOP853Stepper
from rabbit_pin.sim.result import SAMPLED_ARRAYS
from rabbit_pin.sim.swing import PinnedSwingModel

# Passive collapse from a perturbed upright pose: torso leaning 0.05 rad forward, stance
# knee bent 0.2 rad, swing shank folded up (knee 2.8 rad, the foot 0.78 m up, by the hip).
# The fold is needed for the passive robot to *fall* rather than scuff: with zero torque the
# swing shank is a free pendulum, and from a modest flexion (knee 0.3-1.5 rad, the foot 2 cm
# to 0.39 m up) it swings down through the vertical and its foot hits the ground behind the
# stance foot within 0.16-0.31 s, before the hip has dropped to 0.6 leg lengths (checked by
# test_passive_near_upright_pose_scuffs). From a fold of 2.0 rad on, the foot stays up.
PASSIVE_Z = np.array([0.05, -0.1, 0.0, 0.2, 2.8, 0.0, 0.0, 0.0, 0.0, 0.0])
# Near upright with the swing foot just clear (5.7 cm): the passive swing foot scuffs.
NEAR_UPRIGHT_Z = np.array([0.05, 0.0, 0.0, 0.05, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
# Scripted step: from mid-stance (swing foot 3 cm up, hip moving forward) to a stepping
# posture with the swing foot 0.2 m ahead of the stance foot (cubic over 0.5 s).
STEP_START = np.array([-0.1, -0.3, 0.2, 0.6])
STEP_END = np.array([-0.1 + 0.12, -0.1 - 0.12, 0.2, 0.2])
STEP_Z = np.r_[0.0, STEP_START, 0.0, 0.5, 0.0, 0.0, 0.0]


@pytest.fixture(scope="module")
def biped():
    return load_biped()


@pytest.fixture(scope="module")
def dyn(biped):
    return BipedDynamics(biped)


def stepping_controller(biped, hold=False):
    return PDPosture(biped, CubicPosture(STEP_START, STEP_END, 0.5), kp=300.0, kd=30.0, hold=hold)


def run_step(biped, tolerance=1e-10, hold=False, max_steps=1, stance=0, controller=None):
    q0, v0 = pinned_initial_state(biped, STEP_Z, stance=stance)
    return simulate(
        biped,
        stepping_controller(biped, hold) if controller is None else controller,
        q0,
        v0,
        stance,
        2.0,
        options=SimulationOptions(tolerance=tolerance),
        max_steps=max_steps,
    )


#: Records keep torques in joint order (hip₀, knee₀, hip₁, knee₁) with the URDF's signs;
#: Xc order is (hip_st, hip_sw, knee_st, knee_sw) about +y (docs/conventions.md). RABBIT's
#: four joints turn about +y (urdf/rabbit.urdf), so Xc is a choice of columns.
XC_COLUMNS = {0: [0, 2, 1, 3], 1: [2, 0, 3, 1]}


def xc_torque(biped, torque, stance):
    """Recorded joint-order torques (T, 4) in Xc order, written out from the conventions."""
    assert all(leg.hip_sign == leg.knee_sign == 1 for leg in biped.legs)  # RABBIT: +y axes
    return np.asarray(torque)[:, XC_COLUMNS[stance]]


@pytest.fixture(scope="module")
def passive(biped):
    # the fold (2.8 rad) is beyond RABBIT's knee range: the bare dynamics, ranges ignored
    q0, v0 = pinned_initial_state(biped, PASSIVE_Z, stance=0, foot_x=0.3)
    return simulate(biped, ZeroTorque(), q0, v0, 0, 5.0, SimulationOptions(range_policy="ignore"))


@pytest.fixture(scope="module")
def stepped(biped):
    return run_step(biped)


@pytest.fixture(scope="module")
def stepped_1(biped):
    """The same scripted step with leg 1 as the initial stance leg."""
    return run_step(biped, stance=1)


# --- the minimal-coordinate right-hand side -------------------------------------------------
@pytest.mark.parametrize("stance", [0, 1])
def test_pinned_model_matches_library_dynamics(biped, dyn, stance):
    """The fast path of rabbit_pin.sim.swing against pinned_configuration + swing_dynamics.

    50 seeded random states per stance: configurations around the walking postures,
    velocities up to a few rad/s and torques up to the effort limits. Each quantity agrees
    to 1e-12 relative to its own size (the ∞-norm of the reference vector).
    """
    rng = np.random.default_rng(7 + stance)
    swing = PinnedSwingModel(biped)
    data = biped.create_data()
    lab = labeling(biped, stance)
    worst = dict.fromkeys(("q", "v", "zdd", "lam"), 0.0)
    for _ in range(50):
        z = np.r_[
            rng.normal(scale=[0.2, 0.3, 0.3, 0.3, 0.3]),
            rng.normal(scale=[1.0, 2.0, 2.0, 3.0, 3.0]),
        ]
        u = rng.uniform(-1, 1, size=4) * swing.limits
        foot_x = float(rng.uniform(-1, 1))
        swing.set_phase(stance, foot_x)
        swing.set_torque_law(lambda t, q, v, s, u=u: u, "const", saturate=False)
        swing.evaluate(0.0, z)
        q, K = pinned_configuration(biped, data, z[:5], stance, foot_x)
        v = K @ z[5:]
        ref = dyn.swing_dynamics(q, v, u, stance)
        pairs = {
            "q": (swing.q, q),
            "v": (swing.v, v),
            "zdd": (swing.zdd, lab.sign * ref.a[lab.v_index]),
            "lam": (swing.lam, ref.lam),
        }
        for name, (fast, slow) in pairs.items():
            rel = np.max(np.abs(fast - slow)) / np.max(np.abs(slow))
            worst[name] = max(worst[name], rel)
        np.testing.assert_allclose(dyn.foot_position(swing.q, stance), [foot_x, 0], atol=1e-12)
        np.testing.assert_allclose(dyn.foot_velocity(swing.q, swing.v, stance), 0, atol=1e-12)
    print(
        f"stance {stance}: worst relative differences "
        + ", ".join(f"{k} {v:.1e}" for k, v in worst.items())
    )
    assert all(v <= 1e-12 for v in worst.values()), worst


# --- passive dynamics -----------------------------------------------------------------------
def test_passive_swing_conserves_energy(passive, dyn):
    energy = np.array([dyn.total_energy(q, v) for q, v in zip(passive.q, passive.v, strict=True)])
    drift = np.max(np.abs(energy - energy[0])) / abs(energy[0])
    print(f"passive: relative energy drift {drift:.2e} over {passive.time[-1]:.3f} s")
    assert drift <= 1e-8
    assert passive.n_steps == 0


def test_passive_stance_foot_does_not_drift(passive, dyn):
    feet = np.array([dyn.foot_position(q, 0) for q in passive.q])
    vels = np.array([dyn.foot_velocity(q, v, 0) for q, v in zip(passive.q, passive.v, strict=True)])
    assert np.max(np.abs(feet - [0.3, 0.0])) <= 1e-12
    assert np.max(np.abs(vels)) <= 1e-12


def _hip_heights(biped, qs):
    """Height of the hip joint (leg 0's; both share the point) by forward kinematics."""
    model = biped.model
    data = model.createData()
    out = []
    for q in qs:
        pin.forwardKinematics(model, data, q)
        out.append(data.oMi[biped.legs[0].hip_joint].translation[2])
    return np.array(out)


def test_passive_near_upright_pose_scuffs(biped, dyn):
    """Why PASSIVE_Z folds the swing knee: from near upright the passive swing foot scuffs."""
    q0, v0 = pinned_initial_state(biped, NEAR_UPRIGHT_Z, stance=0)
    assert 0.05 < dyn.foot_position(q0, 1)[1] < 0.06
    res = simulate(biped, ZeroTorque(), q0, v0, 0, 5.0)
    f = res.failure
    assert f is not None and f.kind == "scuff", f
    print(f"near upright: scuff at t = {f.time:.4f} s: {f.message}")
    assert 0.15 < f.time < 0.25
    assert np.min(_hip_heights(biped, res.q)) > 0.6 * biped.leg_length  # not fallen yet
    energy = np.array([dyn.total_energy(q, v) for q, v in zip(res.q, res.v, strict=True)])
    assert np.max(np.abs(energy - energy[0])) / abs(energy[0]) <= 1e-8


def test_passive_robot_falls(passive, biped, dyn):
    f = passive.failure
    assert f is not None and f.kind == "fall", f
    print(f"passive fall at t = {f.time:.4f} s: {f.message}")
    assert 0.3 < f.time < 3.0
    assert f.message.startswith("hip height 0.48000000")
    assert "fell to the fall threshold" in f.message
    # The hip is at the threshold at the event (measured by Pinocchio's kinematics).
    hip = _hip_heights(biped, passive.q[-1:])[0]
    assert hip == pytest.approx(0.6 * biped.leg_length, abs=1e-9)
    # λn ≥ 0 throughout, so the centre of mass falls no faster than in free fall.
    com_z = np.array([dyn.com(q)[0][1] for q in passive.q])
    free_fall = com_z[0] - 0.5 * biped.gravity * passive.time**2
    assert np.all(com_z >= free_fall - 1e-12)
    assert np.all(passive.contact_force[:, 0] >= -1e-9)


# --- accuracy -------------------------------------------------------------------------------
def test_scripted_step_touches_down(stepped, dyn):
    assert stepped.failure is None
    assert stepped.n_steps == 1
    t_td, leg, x, z = stepped.touchdowns[0]
    print(f"touchdown of leg {leg:.0f} at t = {t_td:.6f} s, x = {x:.4f} m, z = {z:.1e} m")
    assert leg == 1
    assert x > SimulationOptions().min_step_length
    # Located at the true contact z = 0, not at the arming band ±ground_tolerance.
    assert abs(z) <= 1e-12
    assert abs(dyn.foot_position(stepped.steps[0].q_pre, 1)[1]) <= 1e-12
    assert stepped.steps[0].min_swing_clearance > 0.005


def test_touchdown_time_is_the_true_zero_crossing(biped, stepped):
    """Reference: one DOP853 run at rtol = atol = 1e-13 through the whole swing (the PD law
    with a continuous reference has a continuous torque, so restarts change nothing), and
    Brent's method on the swing-foot height of its dense output."""
    t_td = stepped.touchdowns[0, 0]
    ctrl = stepping_controller(biped)
    ctrl.start_step(0, 0.0, None, None, 0)
    swing = PinnedSwingModel(biped)
    swing.set_phase(0, 0.0)
    swing.set_torque_law(lambda t, q, v, s: ctrl.torque(t, q, v, s, None), "pd", saturate=False)
    sol = solve_ivp(
        swing.rhs,
        (0.0, t_td + 0.01),
        STEP_Z,
        method="DOP853",
        rtol=1e-13,
        atol=1e-13,
        dense_output=True,
    )

    def height(t):
        swing.evaluate(t, sol.sol(t))
        return float(swing.swing_foot[1])

    assert height(t_td - 0.005) > 0 > height(t_td + 0.005)
    t_ref = brentq(height, t_td - 0.005, t_td + 0.005, xtol=1e-16, rtol=4 * np.finfo(float).eps)
    swing.evaluate(t_ref, sol.sol(t_ref))
    z_dot = float(BipedDynamics(biped).foot_velocity(swing.q, swing.v, 1)[1])
    dt = abs(t_td - t_ref)
    print(
        f"touchdown {t_td:.15f} s, reference {t_ref:.15f} s: |Δt| = {dt:.1e} s "
        f"(ż = {z_dot:.3f} m/s: a −1 nm level would be {1e-9 / abs(z_dot):.1e} s late)"
    )
    assert dt <= 1e-9
    # the recorded pre-impact sample is at the crossing
    i = np.flatnonzero(stepped.time == t_td)[0]
    assert abs(stepped.swing_height[i]) <= 1e-12


def test_halving_tolerance_changes_little(biped, stepped):
    half = run_step(biped, tolerance=0.5e-10)
    assert half.n_steps == 1
    dt = abs(half.touchdowns[0, 0] - stepped.touchdowns[0, 0])
    dz = np.max(np.abs(half.steps[0].z_post_impact - stepped.steps[0].z_post_impact))
    print(f"halving tolerance: touchdown time changes {dt:.2e} s, post-impact Z {dz:.2e}")
    assert dt <= 1e-8
    assert dz <= 1e-7


# --- impacts --------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["stepped", "stepped_1"])
def test_impact_physics_inside_simulator(which, request, biped, dyn):
    res: WalkResult = request.getfixturevalue(which)
    assert res.failure is None and res.n_steps == 1
    s = res.steps[0]
    t_td, leg, x, z = res.touchdowns[0]
    new = int(leg)
    assert new == 1 - s.stance_leg
    assert np.max(np.abs(dyn.foot_velocity(s.q_pre, s.v_post, new))) <= 1e-12
    point = np.array([x, z])
    L_pre = dyn.angular_momentum_about(s.q_pre, s.v_pre, point)
    L_post = dyn.angular_momentum_about(s.q_pre, s.v_post, point)
    print(f"{which}: L⁻ = {L_pre:.6f} kg·m²/s, |L⁺ − L⁻| = {abs(L_post - L_pre):.1e}")
    assert abs(L_post - L_pre) <= 1e-10  # [kg·m²/s], absolute
    assert dyn.kinetic_energy(s.q_pre, s.v_post) <= dyn.kinetic_energy(s.q_pre, s.v_pre)
    assert s.impulse[0] > 0
    assert abs(s.impulse[1]) <= 0.6 * s.impulse[0]


def test_stance_1_mirrors_stance_0(stepped, stepped_1):
    """The labels are stance-relative: the same Z gives the same motion with legs swapped."""
    assert stepped_1.steps[0].stance_leg == 1 and stepped_1.touchdowns[0, 1] == 0
    np.testing.assert_allclose(
        stepped_1.touchdowns[0, [0, 2]], stepped.touchdowns[0, [0, 2]], rtol=0, atol=1e-9
    )
    np.testing.assert_allclose(
        stepped_1.steps[0].z_post_impact, stepped.steps[0].z_post_impact, rtol=0, atol=1e-7
    )


def test_impact_relabels(stepped, biped):
    s = stepped.steps[0]
    assert s.stance_leg == 0
    # Z⁺ written out from q and v⁺ (docs/conventions.md): leg 1 is the new stance leg, so
    # Z = (θ, hip₁, hip₀, knee₁, knee₀, and their rates); RABBIT's axes are all +y
    q, v = s.q_pre, s.v_post
    order = [2, 5, 3, 6, 4]  # θ, hip_st = hip₁, hip_sw = hip₀, knee_st = knee₁, knee_sw
    np.testing.assert_allclose(s.z_post_impact, np.concatenate([q[order], v[order]]),
                               rtol=0, atol=1e-15)
    # Pre and post samples at the same time; the stance leg flips there.
    t_td = stepped.touchdowns[0, 0]
    (i,) = np.nonzero(stepped.time == t_td)[0][:1]
    assert stepped.time[i + 1] == t_td
    assert stepped.stance_leg[i] == 0 and stepped.stance_leg[i + 1] == 1
    np.testing.assert_array_equal(stepped.z[i], s.z_pre_impact)
    np.testing.assert_array_equal(stepped.z[i + 1], s.z_post_impact)
    np.testing.assert_array_equal(stepped.q[i], s.q_pre)
    np.testing.assert_array_equal(stepped.v[i], s.v_pre)
    # The true Pinocchio state is continuous: the new stance foot touched down at z = 0, so
    # re-pinning it there moves q by roundoff only.
    np.testing.assert_allclose(stepped.q[i + 1], stepped.q[i], rtol=0, atol=1e-12)
    np.testing.assert_allclose(stepped.v[i + 1], s.v_post, atol=1e-12)


# --- sampling and records -------------------------------------------------------------------
def test_output_grid(stepped):
    t = stepped.time
    h = SimulationOptions().output_step
    tau = stepped.metadata["sample_time"]
    assert t[0] == 0.0
    assert np.all(np.diff(t) >= 0)
    # Equal neighbours: the impact (the stance leg flips), and every controller sample
    # (same state, old command then new command).
    (pairs,) = np.nonzero(np.diff(t) == 0)
    flips = stepped.stance_leg[pairs] != stepped.stance_leg[pairs + 1]
    assert np.count_nonzero(flips) == stepped.n_steps
    samples = pairs[~flips]
    n_samples = int(np.ceil(stepped.touchdowns[0, 0] / tau)) - 1
    assert t[samples].tolist() == [k * tau for k in range(1, n_samples + 1)]
    np.testing.assert_array_equal(stepped.z[samples], stepped.z[samples + 1])
    grid = np.arange(0, stepped.touchdowns[0, 0], h)
    assert np.all(np.isin(np.round(grid / h), np.round(t / h)))
    for name, trailing in SAMPLED_ARRAYS.items():
        assert getattr(stepped, name).shape == (t.size, *trailing), name
    assert stepped.stance_leg.dtype.kind == "i"
    assert stepped.touchdowns.shape == (1, 4)


@pytest.mark.parametrize("which", ["stepped", "stepped_1"])
def test_recorded_coordinates_are_the_conventions(which, request, biped):
    """The recorder derives paper coordinates over all rows at once; they are those of
    rabbit_pin.conventions.paper_coordinates, bit for bit, on every row (both stance legs,
    across the impact), and its Z is z_from_state of its q and v. (Its joint-order
    torques are checked against the commands applied in
    test_held_command_restarts_integration.)"""
    res: WalkResult = request.getfixturevalue(which)
    data = biped.create_data()
    for i in range(res.time.size):
        stance = int(res.stance_leg[i])
        pq, pv = paper_coordinates(biped, data, res.q[i], res.v[i], stance)
        np.testing.assert_array_equal(res.paper_q[i], pq)
        np.testing.assert_array_equal(res.paper_v[i], pv)
        np.testing.assert_array_equal(res.z[i], z_from_state(biped, res.q[i], res.v[i], stance))
    assert set(res.stance_leg.tolist()) == {0, 1}


def test_controller_samples_at_step_start_plus_k_tau(biped):
    class Spy(PDPosture):
        def __init__(self, *a, **k):
            super().__init__(*a, **k)
            self.calls: list[tuple[int, float]] = []
            self.starts: list[float] = []

        def start_step(self, step, t, q, v, stance):
            self.starts.append(t)
            super().start_step(step, t, q, v, stance)

        def update(self, k, t, q, v, stance):
            self.calls.append((k, t))
            return super().update(k, t, q, v, stance)

    ctrl = Spy(biped, CubicPosture(STEP_START, STEP_END, 0.5), kp=300.0, kd=30.0, hold=True)
    q0, v0 = pinned_initial_state(biped, STEP_Z, 0)
    res = simulate(biped, ctrl, q0, v0, 0, 2.0, max_steps=1)
    assert res.n_steps == 1
    assert ctrl.starts == [0.0, res.touchdowns[0, 0]]
    first = [t for k, t in ctrl.calls[:-1]]
    assert first == [k * ctrl.sample_time for k in range(len(first))]
    assert ctrl.calls[-1] == (0, res.touchdowns[0, 0])


def test_step_record_statistics(stepped):
    s = stepped.steps[0]
    assert s.index == 0 and s.stance_leg == 0 and s.start_time == 0.0
    assert s.duration == stepped.touchdowns[0, 0]
    np.testing.assert_array_equal(s.z_post_impact_start, STEP_Z)
    rows = stepped.time <= s.duration
    rows[np.nonzero(stepped.time == s.duration)[0][-1]] = False  # drop the post-impact sample
    lam = stepped.contact_force[rows]
    assert s.min_normal_force == pytest.approx(lam[:, 0].min(), rel=1e-15)
    assert s.max_friction_ratio == pytest.approx(np.max(np.abs(lam[:, 1]) / lam[:, 0]), rel=1e-15)
    assert s.max_abs_torque == pytest.approx(np.abs(stepped.torque[rows]).max(), rel=1e-15)
    assert not s.torque_saturated
    assert s.ended_by_impact


def test_summary_and_json(stepped, tmp_path):
    summary = stepped.summary()
    assert summary["succeeded"] and summary["n_steps"] == 1
    assert summary["stop_reason"] == "max_steps"
    assert summary["step_lengths"][0] == pytest.approx(stepped.touchdowns[0, 2])
    path = tmp_path / "walk.json"
    stepped.write_json(path)
    assert json.loads(path.read_text()) == summary


# --- files ----------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["stepped", "passive"])
def test_save_load_round_trip(which, request, tmp_path):
    result: WalkResult = request.getfixturevalue(which)
    path = tmp_path / "walk.npz"
    result.save(path)
    loaded = load_result(path)
    for name in (*SAMPLED_ARRAYS, "touchdowns"):
        a, b = getattr(result, name), getattr(loaded, name)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    assert loaded.steps == result.steps
    assert loaded.failure == result.failure
    assert loaded.metadata == result.metadata
    assert loaded.options == result.options  # the passive run's range_policy too
    assert loaded == result


def test_a_record_from_before_the_range_check_says_it_ran_without_it(stepped, tmp_path):
    # records saved before joint ranges were checked have no range_policy in their options
    assert stepped.options.range_policy == "fail"
    path = tmp_path / "walk.npz"
    stepped.save(path)
    old = load_result(path)
    del old.metadata["options"]["range_policy"]
    assert old.options.range_policy == "ignore"
    assert dataclasses.replace(old.options, range_policy="fail") == stepped.options


def test_load_rejects_foreign_and_missing_files(tmp_path):
    with pytest.raises(ResultFileError, match="not found"):
        load_result(tmp_path / "missing.npz")
    text = tmp_path / "text.npz"
    text.write_text("hello")
    with pytest.raises(ResultFileError, match="not a rabbit-pin walk record"):
        load_result(text)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(ResultFileError, match="not a rabbit-pin walk record"):
        load_result(other)
    for exc_path in (text, other):
        with pytest.raises(ResultFileError) as info:
            load_result(exc_path)
        assert "\n" not in str(info.value)


# --- determinism ----------------------------------------------------------------------------
def test_runs_are_bit_identical(biped, stepped):
    again = run_step(biped)
    assert again == stepped
    for name in SAMPLED_ARRAYS:
        assert getattr(again, name).tobytes() == getattr(stepped, name).tobytes()


def test_held_command_restarts_integration(biped, monkeypatch):
    """A held command: the torque jumps exactly at t_step + k·τ, by exactly the command's
    jump, and is the (continuous) law of the held command in between; the integration is
    restarted at every sample, and both sides of every jump are recorded."""
    spans, restarts = [], []
    real_restart, real_advance = DOP853Stepper.restart, DOP853Stepper.advance

    def restart(self, t, y):
        restarts.append(float(t))
        return real_restart(self, t, y)

    def advance(self, t_end):
        ok = real_advance(self, t_end)
        spans.append((self.t_old, self.t))  # one accepted step
        return ok

    monkeypatch.setattr(DOP853Stepper, "restart", restart)
    monkeypatch.setattr(DOP853Stepper, "advance", advance)
    ctrl = stepping_controller(biped, hold=True)
    res = run_step(biped, max_steps=2, controller=ctrl)
    # The second step (re-starting the same posture script from the post-impact state)
    # puts its swing foot down too close to the stance foot.
    assert res.n_steps == 1
    assert res.failure.kind == "scuff" and res.failure.step == 1, res.failure
    tau = ctrl.sample_time
    starts = [0.0, res.touchdowns[0, 0]]
    ends = [res.touchdowns[0, 0], res.failure.time]
    jumps = 0
    for step, (t0, t_end) in enumerate(zip(starts, ends, strict=True)):
        stance = res.steps[step].stance_leg
        n = int(np.ceil((t_end - t0) / tau))
        t_k = [t0 + k * tau for k in range(n + 1)]  # t_k[n] is past the end of the step
        assert t_k[-2] < t_end < t_k[-1]
        # no integration step crosses a sample; every sample ends a step, restarts the
        # integrator and starts the next step
        for a, b in spans:
            if t0 <= a < t_end:
                assert not any(a < tk < b for tk in t_k), (a, b)
        for tk in t_k[1:-1]:
            assert any(a == tk for a, _ in spans) and any(b == tk for _, b in spans), tk
            assert tk in restarts, tk
        rows = np.flatnonzero((res.time >= t0) & (res.time <= t_end) & (res.stance_leg == stance))
        u = xc_torque(biped, res.torque[rows], stance)
        z, t = res.z[rows], res.time[rows]
        # row that starts interval k: the second of the two rows at t_k (k ≥ 1)
        first = [0] + [int(np.flatnonzero(t == tk)[1]) for tk in t_k[1:-1]] + [len(t)]
        for k in range(n):
            if k > 0:
                i = first[k]
                assert t[i - 1] == t[i] == t_k[k] and np.count_nonzero(t == t_k[k]) == 2
                np.testing.assert_array_equal(z[i], z[i - 1])  # the state is continuous
                ref_new, rate_new = ctrl.reference(t_k[k] - t0)
                ref_old, rate_old = ctrl.reference(t_k[k - 1] - t0)
                expected = ctrl.kp * (ref_new - ref_old) + ctrl.kd * (rate_new - rate_old)
                assert np.max(np.abs(expected)) > 1.0  # N·m: a real jump
                np.testing.assert_allclose(u[i] - u[i - 1], expected, rtol=0, atol=1e-9)
                jumps += 1
            # from its start sample to its end sample: the held law on the recorded state
            inside = slice(first[k], first[k + 1])
            assert t[inside][0] == t_k[k] and t[inside][-1] == min(t_k[k + 1], t_end)
            ref, rate = ctrl.reference(t_k[k] - t0)
            law = ctrl.kp * (ref - z[inside, 1:5]) + ctrl.kd * (rate - z[inside, 6:10])
            np.testing.assert_allclose(u[inside], law, rtol=0, atol=1e-9)
    assert jumps == 9  # 5 samples in the first step, 4 in the second (off the output grid)
    # the step statistics include the samples right after each jump
    for s in res.steps:
        rows = (res.time >= s.start_time) & (res.time <= s.start_time + s.duration)
        rows &= res.stance_leg == s.stance_leg
        assert s.max_abs_torque == np.max(np.abs(res.torque[rows]))
