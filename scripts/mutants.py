"""Mutation check: plant plausible bugs one at a time and see whether the tests catch them.

Run from the repository with the test environment (``pip install -e ".[test]"``)::

    python scripts/mutants.py              # every mutation of MUTATIONS and LEAD_MUTATIONS
    python scripts/mutants.py --list       # the list, nothing run
    python scripts/mutants.py --only viewer-frame-late --show   # one, with pytest's output

The working tree is never touched. The repository's files (those git tracks, and the
untracked ones it does not ignore, as they are now) are copied to a scratch folder laid out
as the package installs (``pyproject.toml``'s ``package-dir``: ``sim/`` becomes
``rabbit_pin/sim/`` and so on), and the tests run there with that folder first on
``PYTHONPATH``. The unmutated copy must pass every test file of the list first. Then each
mutation, a ``(file, exact original text, replacement)`` triple whose original must occur
exactly once, is applied alone, its test files run (``pytest -x``, with a time limit) and
the file restored. A mutation is *caught* when its tests fail (or time out), a *survivor*
when they pass. The score is caught/total; the exit status is 0 when it reaches
``--min-score`` (0.95) and 1 otherwise, 2 when a mutation no longer applies.

Each mutation names the test files that exercise what it breaks; keep the list honest:
bugs someone could write (sign flips, off-by-one indices, dropped terms, swapped orders,
wrong defaults), never a change that no test of behaviour could see.
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class Mutation:
    """One planted bug.

    Attributes
    ----------
    name
        Short unique id.
    path
        File, as a repository path (``viewer/player.py``).
    original
        Exact text to replace; it must occur exactly once in the file.
    replacement
        What it becomes.
    tests
        Test files (repository paths) that must catch it.
    what
        The bug, in words.
    """

    name: str
    path: str
    original: str
    replacement: str
    tests: tuple[str, ...]
    what: str


CONVENTIONS = ("tests/test_conventions.py",)
IMPACT = ("tests/test_impact.py",)
FINAL = ("tests/test_final_state.py",)
DYNAMICS = ("tests/test_dynamics.py",)
DISCRETE = ("tests/test_discretization.py",)
REFERENCE = ("tests/test_reference.py",)
DEFAULTS = ("tests/test_defaults.py",)
MODEL = ("tests/test_model.py",)
VIEWER = ("tests/test_viewer.py",)
HARDENING = ("tests/test_hardening.py",)
VALIDATION = ("tests/test_validation.py",)
CLI = ("tests/test_cli_status.py", "tests/test_cli_walk.py")
SUMMARY = ("tests/test_app_summary.py",)
SIM_FAILURES_EARLY = ("tests/test_sim_failures.py",)
BAD_URDF = ("tests/test_bad_urdf.py",)
REFUSALS = ("tests/test_refusals.py",)
RANGES = ("tests/test_joint_ranges.py",)


def _m(name: str, path: str, original: str, replacement: str, tests: tuple[str, ...],
       what: str) -> Mutation:
    return Mutation(name, path, original, replacement, tests, what)


MUTATIONS: tuple[Mutation, ...] = (
    # --- rabbit_pin/conventions.py ----------------------------------------------------------
    _m("relabel-keeps-knees", "rabbit_pin/conventions.py",
       "np.eye(10)[[0, 2, 1, 4, 3, 5, 7, 6, 9, 8]]", "np.eye(10)[[0, 2, 1, 3, 4, 5, 7, 6, 8, 9]]",
       CONVENTIONS, "relabeling swaps the hips but not the knees"),
    _m("pinned-height-sign", "rabbit_pin/conventions.py",
       "    q[1] = -foot[2]\n", "    q[1] = foot[2]\n",
       CONVENTIONS, "K(Z1) puts the base at +foot height: the stance foot below the ground"),
    _m("pinned-base-rate-sign", "rabbit_pin/conventions.py",
       "v[list(BASE_XZ)] = -(J[[0, 2]] @ v)", "v[list(BASE_XZ)] = J[[0, 2]] @ v",
       CONVENTIONS, "the simulator's K'(Z1) Z2 moves the stance foot"),
    _m("leg-swap-hip-sign-dropped", "rabbit_pin/conventions.py",
       "sign[[a.hip_q, b.hip_q]] = a.hip_sign * b.hip_sign",
       "sign[[a.hip_q, b.hip_q]] = 1.0",
       CONVENTIONS, "the leg swap ignores hips about -y"),
    _m("selection-off-by-one", "rabbit_pin/conventions.py",
       "return self.embedding(nv)[:, 1:]", "return self.embedding(nv)[:, :4]",
       CONVENTIONS + DYNAMICS, "tau = S u with S starting at the torso column"),
    _m("joint-range-not-mirrored", "rabbit_pin/conventions.py",
       "lower = np.where(sign > 0, lo, -hi)", "lower = np.where(sign > 0, lo, -lo)",
       CONVENTIONS, "a -y joint's lower stop is its upper stop negated wrongly"),
    _m("paper-knees-swapped", "rabbit_pin/conventions.py",
       "qp = np.array([np.pi - z1[1], z1[3], np.pi - z1[2], z1[4],",
       "qp = np.array([np.pi - z1[1], z1[4], np.pi - z1[2], z1[3],",
       CONVENTIONS, "q41 and q42 swapped in the paper's coordinates"),
    # --- rabbit_pin/impact.py ----------------------------------------------------------------
    _m("impulse-sign", "rabbit_pin/impact.py",
       "Q2 = -np.linalg.solve(W, J2)", "Q2 = np.linalg.solve(W, J2)",
       IMPACT, "Q2 without the minus of (3): the impulse pulls"),
    _m("cone-check-one-side", "rabbit_pin/impact.py",
       "in_friction_cone=bool(np.all(cone >= -tol))",
       "in_friction_cone=bool(np.all(cone[:2] >= -tol))",
       IMPACT, "the impulse's cone test (36) forgets the mu0 ln - lt row"),
    _m("lift-off-horizontal", "rabbit_pin/impact.py",
       "lifts_off=bool(old[0] >= -tol)", "lifts_off=bool(old[1] >= -tol)",
       IMPACT, "lift-off tested on the old stance foot's horizontal velocity"),
    _m("cone-row-sign", "rabbit_pin/impact.py",
       "[[1.0, 0.0], [mu0, 1.0], [mu0, -1.0]]", "[[1.0, 0.0], [mu0, 1.0], [mu0, 1.0]]",
       IMPACT, "one side of the friction cone (33) lost"),
    _m("q3-wrong-foot", "rabbit_pin/impact.py",
       "Q3=J1 @ Q1", "Q3=J2 @ Q1",
       IMPACT + FINAL, "Q3 measures the new stance foot instead of the old one"),
    _m("impact-not-relabeled", "rabbit_pin/impact.py",
       "    return Z_RELABEL @ z_old_labels, res", "    return z_old_labels, res",
       IMPACT, "Delta (4) forgets the relabeling"),
    # --- rabbit_pin/final_state.py -------------------------------------------------------------
    _m("lift-off-row-horizontal", "rabbit_pin/final_state.py",
       "A_ineq = np.vstack([Q.Q3[0] @ K_prime", "A_ineq = np.vstack([Q.Q3[1] @ K_prime",
       FINAL, "the lift-off row (46) is the old foot's horizontal velocity"),
    _m("lift-off-row-impulse", "rabbit_pin/final_state.py",
       "A_ineq = np.vstack([Q.Q3[0] @ K_prime", "A_ineq = np.vstack([Q.Q2[1] @ K_prime",
       FINAL, "the lift-off row (46) is the horizontal impulse"),
    _m("b-eq-swapped", "rabbit_pin/final_state.py",
       "b_eq = np.array([0.0, post_impact_speed, 0.0, gait.impact_velocity, 0.0])",
       "b_eq = np.array([0.0, post_impact_speed, 0.0, 0.0, gait.impact_velocity])",
       FINAL, "v_p asked of the swing foot's horizontal speed"),
    _m("speed-on-hip-not-com", "rabbit_pin/final_state.py",
       "post[2], J_com[0] @ post, J_hip[1] @ post", "post[2], J_hip[0] @ post, J_hip[1] @ post",
       FINAL, "(43) imposed on the hip instead of the centre of mass"),
    _m("pendulum-sign", "rabbit_pin/final_state.py",
       "omega * (x1 - x0 * math.cosh(wt))", "omega * (x1 + x0 * math.cosh(wt))",
       FINAL, "the pendulum's start term with the wrong sign"),
    _m("feet-gap-rows-swapped", "rabbit_pin/final_state.py",
       "Jz = J[[1, 0], :] @ K_prime", "Jz = J[[0, 1], :] @ K_prime",
       FINAL, "Newton's Jacobian for the final pose in (z, x) instead of (x, z)"),
    # --- rabbit_pin/dynamics.py -----------------------------------------------------------------
    _m("contact-rows-swapped", "rabbit_pin/dynamics.py",
       "CONTACT_ROWS = (2, 0)", "CONTACT_ROWS = (0, 2)",
       DYNAMICS, "contact rows (x, z) instead of (normal, tangential)"),
    _m("mass-matrix-diagonal-twice", "rabbit_pin/dynamics.py",
       "return np.triu(M) + np.triu(M, 1).T", "return np.triu(M) + np.triu(M).T",
       DYNAMICS, "symmetrising CRBA's upper triangle adds the diagonal twice"),
    _m("hip-jacobian-row", "rabbit_pin/dynamics.py",
       "J = pin.getJointJacobian(self.model, self.data, hip, _LWA)\n        return J[[0, 2], :]",
       "J = pin.getJointJacobian(self.model, self.data, hip, _LWA)\n        return J[[0, 1], :]",
       DYNAMICS + FINAL, "the hip Jacobian's second row is y, not z"),
    _m("foot-velocity-rows", "rabbit_pin/dynamics.py",
       "fid, _LWA).linear[[0, 2]].copy()", "fid, _LWA).linear[[2, 0]].copy()",
       DYNAMICS, "foot velocity (z, x) where (x, z) is documented"),
    _m("inverse-dynamics-force-sign", "rabbit_pin/dynamics.py",
       "A[:nv, nv : nv + 2] = -J.T", "A[:nv, nv : nv + 2] = J.T",
       DYNAMICS, "the input-output linearisation's contact force with the wrong sign"),
    _m("angular-momentum-lever", "rabbit_pin/dynamics.py",
       "r = c - np.array([point[0], 0.0, point[1]])", "r = np.array([point[0], 0.0, point[1]]) - c",
       DYNAMICS, "the lever arm of the angular momentum reversed"),
    # --- rabbit_pin/discretization.py --------------------------------------------------------
    _m("torso-L0-sign", "rabbit_pin/discretization.py",
       "A[5, 1:5] = -L0", "A[5, 1:5] = L0",
       DISCRETE, "(37) with +L0 Xc"),
    _m("L2-dropped", "rabbit_pin/discretization.py",
       "B[5, :] = L2", "B[5, :] = 0.0",
       DISCRETE, "the L2 v term of (37) dropped"),
    _m("drift-not-propagated", "rabbit_pin/discretization.py",
       "gamma[i + 1] = Ad @ gamma[i] + ddv", "gamma[i + 1] = gamma[i] + ddv",
       DISCRETE, "gamma_i sums the drift without propagating it"),
    _m("stacked-off-by-one", "rabbit_pin/discretization.py",
       "S_z = self.Phi[1 : h + 1]", "S_z = self.Phi[0:h]",
       DISCRETE, "the stacked prediction starts at Z_k instead of Z_k+1"),
    _m("intra-hold-full-tau", "rabbit_pin/discretization.py",
       "zero_order_hold(A, B, si * float(tau), d)", "zero_order_hold(A, B, float(tau), d)",
       DISCRETE + ("tests/test_horizon.py",), "the state inside a hold taken at its end"),
    # --- rabbit_pin/reference.py ---------------------------------------------------------------
    _m("hermite-rates-swapped", "rabbit_pin/reference.py",
       "[-6.0 / T**2, -4.0 / T, 6.0 / T**2, -2.0 / T],",
       "[-6.0 / T**2, -2.0 / T, 6.0 / T**2, -4.0 / T],",
       REFERENCE, "the cubic's end rates swapped in Psi"),
    _m("basis-factorial", "rabbit_pin/reference.py",
       "factorial = (1.0, 1.0, 2.0, 6.0)", "factorial = (1.0, 1.0, 2.0, 3.0)",
       REFERENCE, "s^3/3 instead of s^3/6 in phi"),
    _m("torso-L2-index", "rabbit_pin/reference.py",
       "row = row + np.kron(L2, eye4[m + 2])", "row = row + np.kron(L2, eye4[m + 1])",
       REFERENCE, "(23) takes the velocity coefficient for the acceleration"),
    _m("bump-rate-factor", "rabbit_pin/reference.py",
       "return b * w * np.sin(2.0 * w * t)", "return 2.0 * b * w * np.sin(2.0 * w * t)",
       REFERENCE, "the swing-knee bump's rate twice too large"),
    _m("bump-torso-sign", "rabbit_pin/reference.py",
       "f = c0 - L0[SWING_KNEE] * self._bump(s, 0)",
       "f = c0 + L0[SWING_KNEE] * self._bump(s, 0)",
       REFERENCE, "the bump enters the torso response with the wrong sign"),
    # --- rabbit_pin/gait.py -----------------------------------------------------------------------
    _m("default-step-time", "rabbit_pin/gait.py",
       "step_time: float = 1.2  # [s]", "step_time: float = 1.25  # [s]",
       DEFAULTS, "t_f = 1.25 s instead of the paper's 1.2 s"),
    _m("default-sample-time", "rabbit_pin/gait.py",
       "sample_time: float = 0.05  # [s]", "sample_time: float = 0.04  # [s]",
       DEFAULTS, "tau = 0.04 s instead of 0.05 s"),
    _m("default-impact-velocity", "rabbit_pin/gait.py",
       "impact_velocity: float = -0.07  # [m/s]", "impact_velocity: float = -0.7  # [m/s]",
       DEFAULTS, "v_p ten times too fast"),
    _m("default-torso-rate-degrees", "rabbit_pin/gait.py",
       "initial_torso_rate: float = math.radians(6.0)", "initial_torso_rate: float = 6.0",
       DEFAULTS, "6 deg/s taken as 6 rad/s"),
    _m("samples-truncated", "rabbit_pin/gait.py",
       "return int(round(self.step_time / self.sample_time))",
       "return int(self.step_time / self.sample_time)",
       DEFAULTS, "N = int(1.2 / 0.05) = 23"),
    _m("step-length", "rabbit_pin/gait.py",
       "return self.speed * self.step_time", "return self.speed * self.sample_time",
       DEFAULTS, "the step length from the sample time"),
    _m("impact-velocity-zero-accepted", "rabbit_pin/gait.py",
       "if self.impact_velocity >= 0.0:", "if self.impact_velocity > 0.0:",
       FINAL, "v_p = 0 accepted (the foot does not descend)"),
    # --- rabbit_pin/model.py ----------------------------------------------------------------------
    _m("gravity", "rabbit_pin/model.py",
       "GRAVITY = 9.81", "GRAVITY = 9.80665",
       MODEL, "standard gravity 9.80665 instead of the project's 9.81"),
    _m("femur-to-foot", "rabbit_pin/model.py",
       "femur_length=float(abs(p_hip[2] - p_knee[2]))",
       "femur_length=float(abs(p_hip[2] - p_foot[2]))",
       MODEL, "the femur measured from the hip to the foot"),
    _m("axis-sign-dropped", "rabbit_pin/model.py",
       "return float(np.sign(ang[1]))", "return 1.0",
       MODEL, "every joint taken as about +y"),
    _m("total-mass-without-torso", "rabbit_pin/model.py",
       "total_mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))",
       "total_mass = float(sum(model.inertias[j].mass for j in range(2, model.njoints)))",
       MODEL, "the total mass skips the torso"),
    # --- rabbit_pin/validation.py -------------------------------------------------------------
    _m("bool-is-a-number", "rabbit_pin/validation.py",
       "if _is_bool(value) or not isinstance(value, numbers.Real):",
       "if not isinstance(value, numbers.Real):",
       VALIDATION + HARDENING, "True accepted as the number 1"),
    _m("nan-accepted", "rabbit_pin/validation.py",
       "if not math.isfinite(number):", "if math.isinf(number):",
       VALIDATION, "NaN accepted as a number"),
    _m("positive-accepts-zero", "rabbit_pin/validation.py",
       "if positive and not number > 0.0:", "if positive and not number >= 0.0:",
       VALIDATION + VIEWER, "rate = 0 accepted as positive"),
    _m("integer-accepts-float", "rabbit_pin/validation.py",
       "or not isinstance(value, numbers.Integral):", "or not isinstance(value, numbers.Real):",
       VALIDATION, "steps = 2.0 accepted as an integer"),
    _m("minimum-exclusive", "rabbit_pin/validation.py",
       "if minimum is not None and number < minimum:",
       "if minimum is not None and number <= minimum:",
       VALIDATION + HARDENING, "an integer equal to its minimum refused (steps = 1)"),
    _m("simulate-type-as-value", "sim/simulator.py",
       "        raise SimulationInputTypeError(\n            f\"duration=",
       "        raise SimulationInputError(\n            f\"duration=",
       SIM_FAILURES_EARLY, "simulate(duration='1') not a TypeError"),
    _m("empty-path-accepted", "rabbit_pin/validation.py",
       'if not os.fspath(value) or "\\0" in str(path):',
       'if not str(path) or "\\0" in str(path):',
       VALIDATION, "an empty path accepted (Path('') is '.')"),
    # --- viewer/ ----------------------------------------------------------------------------------
    _m("viewer-frame-late", "viewer/player.py",
       "delay = start + k * frames.period - clock.now()",
       "delay = start + (k + 1) * frames.period - clock.now()",
       VIEWER, "the live player shows frame k at (k+1)/fps"),
    _m("export-frame-late", "viewer/scene.py",
       "with anim.at_frame(vis, k) as frame:", "with anim.at_frame(vis, k + 1) as frame:",
       VIEWER, "the exported animation shows frame k at (k+1)/fps"),
    _m("marker-one-frame-late", "viewer/scene.py",
       "bool(row[0] <= time + 1e-12)", "bool(row[0] < time)",
       VIEWER, "a touchdown marker appears one frame after a touchdown that falls on a frame"),
    _m("marker-late-by-rounding", "viewer/scene.py",
       "bool(row[0] <= time + 1e-12)", "bool(row[0] <= time)",
       VIEWER, "no rounding slack: a marker one frame late when k*rate/fps rounds below"),
    _m("marker-early", "viewer/scene.py",
       "bool(row[0] <= time + 1e-12)", "bool(row[0] <= time + 1e-2)",
       VIEWER, "a touchdown marker shown up to 10 ms before its touchdown"),
    _m("marker-other-leg-colour", "viewer/scene.py",
       "mg.MeshLambertMaterial(color=_rgb_int(self.leg_colors[leg_i]))",
       "mg.MeshLambertMaterial(color=_rgb_int(self.leg_colors[1 - leg_i]))",
       VIEWER, "touchdown markers in the other leg's colour"),
    _m("marker-x-z-swapped", "viewer/scene.py",
       "T[:3, 3] = (fx, feet0[leg_i, 1], fz)", "T[:3, 3] = (fz, feet0[leg_i, 1], fx)",
       VIEWER, "touchdown markers placed at (z, x)"),
    _m("follow-sign", "viewer/scene.py",
       "T[0, 3] = -float(self.data.oMi[self.hip_joint].translation[0])",
       "T[0, 3] = float(self.data.oMi[self.hip_joint].translation[0])",
       VIEWER, "the camera follow shifts the world the wrong way"),
    _m("hip-trace-height", "viewer/scene.py",
       "out[k] = (p[0], 0.0, p[2])", "out[k] = (p[0], 0.0, p[1])",
       VIEWER, "the hip trace drawn at the hip's lateral offset instead of its height"),
    _m("ground-above-zero", "viewer/scene.py",
       "T[:3, 3] = (0.5 * (x_lo + x_hi), 0.0, -0.5 * GROUND_THICKNESS)",
       "T[:3, 3] = (0.5 * (x_lo + x_hi), 0.0, 0.5 * GROUND_THICKNESS)",
       VIEWER, "the ground box's top face 2 cm above z = 0: the feet sink into it"),
    _m("marker-clip-short", "viewer/scene.py",
       "if last or previous.get(path) != visible:", "if previous.get(path) != visible:",
       VIEWER, "a marker's clip ends at its last change and loops on its own period"),
    _m("frame-stance-pre-impact", "viewer/frames.py",
       'side="right") - 1, 0, None)', 'side="left") - 1, 0, None)',
       VIEWER, "a frame on an impact time takes the pre-impact stance leg"),
    _m("repeated-times-refused", "viewer/trajectory.py",
       "if np.any(np.diff(time) < 0.0):", "if np.any(np.diff(time) <= 0.0):",
       VIEWER, "a record with an impact (a repeated time) refused"),
    _m("impact-frame-pre-sample", "viewer/frames.py",
       '    j = np.searchsorted(time, at, side="right") - 1\n',
       '    j = np.searchsorted(time, at, side="left") - 1\n',
       VIEWER, "a frame on an impact time shows the pre-impact sample"),
    _m("frame-count-off-by-one", "viewer/frames.py",
       "return int(np.floor(x * (1.0 + _FLOOR_RTOL) + _FLOOR_RTOL)) + 1",
       "return int(np.floor(x * (1.0 + _FLOOR_RTOL) + _FLOOR_RTOL))",
       VIEWER, "the last frame dropped"),
    _m("export-no-autoplay", "viewer/html.py",
       "vis.set_animation(anim, play=True,", "vis.set_animation(anim, play=False,",
       VIEWER, "the exported page does not play on load"),
    # --- app/ -------------------------------------------------------------------------------------
    _m("cli-torso-rate-unconverted", "app/cli/_base.py",
       "else math.radians(args.torso_rate)", "else args.torso_rate",
       DEFAULTS, "--torso-rate in deg/s passed on as rad/s"),
    _m("cli-ctrl-c-status", "app/cli/_base.py",
       "EXIT_INTERRUPTED = 130", "EXIT_INTERRUPTED = 1",
       CLI, "Ctrl-C reported as a failed walk"),
    _m("cli-exponent-not-a-number", "app/cli/_base.py",
       r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf", r"(?:\d+\.?\d*|\.\d+)|inf",
       HARDENING, "--torso-rate -1e3 read as an option"),
    _m("summary-hip-velocity-vertical", "app/walk.py",
       '"hip_velocity_after_impact": float(hip_v[0])',
       '"hip_velocity_after_impact": float(hip_v[1])',
       SUMMARY, "the summary's hip velocity after impact is its vertical one"),
    _m("mean-speed-time-base", "app/walk.py",
       "/ (t[-1] - t[-1 - k])", "/ (t[-1] - t[-k])",
       SUMMARY, "the mean speed divides k steps' advance by k - 1 steps' time"),
    _m("touchdown-distance", "app/walk.py",
       '"min_step_length": 0.5 * gait.step_length', '"min_step_length": 1.5 * gait.step_length',
       CLI, "a touchdown must be 1.5 steps ahead: every real touchdown is a scuff"),
    # --- what a parser drops, an output over an input (tests/test_refusals.py) ----------------
    _m("range-order-unchecked", "rabbit_pin/model.py",
       "        if lower > upper:", "        if lower > upper + math.inf:",
       BAD_URDF, "a joint range with lower > upper loaded"),
    _m("mimic-ignored", "rabbit_pin/model.py",
       "        if joint in mimics:", "        if joint in ():",
       BAD_URDF + REFUSALS, "a <mimic> coupling dropped without a word"),
    _m("second-inertial-ignored", "rabbit_pin/model.py",
       "        if len(inertials) > 1:", "        if len(inertials) > 2:",
       BAD_URDF, "the second <inertial> of a link dropped"),
    _m("output-over-input", "app/cli/_base.py",
       "            if _same_file(path, source, out.what):", "            if path is source:",
       REFUSALS, "--json over the robot's URDF written"),
    _m("check-skips-the-standing-start", "rabbit_pin/check.py",
       "        standing_start(dyn, gait.gait)  # what the walk",
       "        (dyn, gait.gait)  # what the walk",
       REFUSALS, "check says usable where walk refuses the standing start"),
    _m("push-checked-after-the-fixed-point", "app/cli/analyze.py",
       '    check_scan(args.max_impulse, args.tolerance, names=("--max-impulse", '
       '"--tolerance"))\n',
       "", REFUSALS, "push --tolerance refused only after the fixed point is computed"),
    _m("push-walks-on-past-a-failure", "app/analysis/push.py",
       "            break\n        survived = float(size)",
       "            continue\n        survived = float(size)",
       ("tests/test_analysis_gait.py",), "the push sizes walked on past the first failure"),
    _m("inline-rows-written-at-the-end", "app/analysis/sweep.py",
       "                if future.done():\n", "                if False:\n",
       ("tests/test_analysis_sweep.py",), "--workers 0: a Ctrl-C loses every finished row"),
    _m("basin-walks-any-start", "app/analysis/basin.py",
       "    require_a_start(biped, z, context.stance, options)\n", "",
       ("tests/test_analysis_gait.py",), "a start outside the joint ranges walked"),
    _m("basin-seed-without-samples", "app/analysis/basin.py",
       "        if seed is not None:\n", "        if seed is not None and False:\n",
       ("tests/test_analysis_gait.py",), "--seed without --samples ignored"),
    _m("basin-change-unbounded", "app/analysis/basin.py",
       "        if max(abs(r.start), abs(r.stop)) > bound:",
       "        if max(abs(r.start), abs(r.stop)) > 1e300 * bound:",
       ("tests/test_analysis_sweep.py",), "a change of 1e9 rad taken"),
    _m("mismatch-zero-damping", "app/analysis/mismatch.py",
       "    if damping == 0.0:\n", "    if damping == 0.5:\n",
       ("tests/test_analysis_sweep.py",), "--damping 0: three copies of the nominal case"),
    _m("push-sizes-unbounded", "app/analysis/push.py",
       "    if max_impulse / tolerance > MAX_SIZES:", "    if max_impulse / tolerance > 1e300:",
       ("tests/test_analysis_sweep.py",), "--tolerance 1e-12: a 146 TiB array"),
    _m("difference-step-failure-as-a-gait", "app/analysis/fixed_point.py",
       "    except NoMapAround as exc:", "    except ZeroDivisionError as exc:",
       ("tests/test_analysis_gait.py",), "too large difference steps called an infeasible gait"),
    _m("complex-torque-taken", "sim/swing.py",
       '            if getattr(raw, "dtype", _REAL).kind == "c":',
       '            if getattr(raw, "dtype", _REAL).kind == "z":',
       ("tests/test_sim_failures.py",), "a complex torque run with its imaginary part dropped"),
    _m("nan-foot-x-taken", "sim/initial_state.py",
       "            and math.isfinite(foot_x)):", "            and True):",
       ("tests/test_sim_failures.py",), "pinned_initial_state(foot_x=nan) returns NaN"),
    _m("complex-state-taken", "sim/simulator.py",
       "    if np.iscomplexobj(value):  # NumPy would drop the imaginary part\n",
       "    if False:  # NumPy would drop the imaginary part\n",
       ("tests/test_sim_failures.py",), "a complex q0 run as its real part"),
    _m("numpy-duration-refused", "sim/simulator.py",
       "    if isinstance(duration, (np.integer, np.floating)):  # NumPy's numbers are numbers\n",
       "    if False:  # NumPy's numbers are numbers\n",
       ("tests/test_sim_failures.py",), "duration=np.float32(0.1) refused"),
    _m("damping-unbounded", "sim/options.py",
       "            if max(checked) > top:", "            if max(checked) > top * 1e300:",
       ("tests/test_plant.py",), "a damping of 1e200 taken (then a ZeroDivisionError)"),
    _m("equal-difference-steps", "app/analysis/fixed_point.py",
       "    if h1 == h2:", "    if h1 == h2 and h1 < 0:",
       REFUSALS, "two equal difference steps compared with each other"),
    _m("hip-height-of-the-base", "rabbit_pin/final_state.py",
       "        hip_height=_hip_height(dyn, q),", "        hip_height=float(q[1]),",
       REFUSALS, "the final state's hip height is Bolt's base height"),
    _m("resume-takes-a-foreign-row", "app/analysis/table.py",
       "            if self._keys is not None and key not in self._keys:",
       "            if self._keys is not None and key in ():",
       ("tests/test_analysis_sweep.py",), "--resume keeps a row of a job the sweep lacks"),
    _m("resume-takes-a-job-twice", "app/analysis/table.py",
       "            if key in self.done:", "            if key in ():",
       ("tests/test_analysis_sweep.py",), "--resume keeps a job's row twice"),
    _m("view-forgets-the-recorded-robot", "app/cli/view.py",
       '(biped.urdf, "the robot\'s URDF")', '(args.urdf, "the robot\'s URDF")',
       REFUSALS, "view --html written over the URDF that the record names"),
    # --- limits that make the legs differ, the final pose's ranges, the reach search -------
    _m("symmetry-ignores-limits", "rabbit_pin/symmetry.py",
       "    limits = xc_limits(biped, stance)\n    for i, joint",
       "    limits = xc_limits(biped, 0)\n    for i, joint",
       ("tests/test_symmetry.py",), "legs with different effort limits counted as the same"),
    _m("final-pose-range-one-stance", "rabbit_pin/joint_ranges.py",
       "    for stance in (0, 1):\n        limits = xc_limits(biped, stance)",
       "    for stance in (0,):\n        limits = xc_limits(biped, stance)",
       RANGES, "the final pose's ranges checked with leg 0 in stance only"),
    _m("final-pose-range-no-margin", "rabbit_pin/joint_ranges.py",
       "    margin = gait.range_margin\n", "    margin = 0.0\n",
       RANGES, "the final pose's ranges checked without the rows' range margin"),
    _m("final-pose-not-a-reach-condition", "rabbit_pin/effort.py",
       "    outside = final_pose_outside_ranges(biped, gait, controller.final_state.z[:NZ1])",
       '    outside = ""',
       RANGES, "the reach verdict searches a gait whose final pose is outside the ranges"),
    _m("reach-penalty-in-limit-units", "rabbit_pin/effort.py",
       "            self.unit = max(1.0, at.peak()[0])", "            self.unit = 1.0",
       ("tests/test_effort.py",),
       "a weak robot's search trades the terminal conditions for a lower peak"),
    _m("reach-no-restart", "rabbit_pin/effort.py",
       "    if stalled.feasible() or not other.feasible():",
       "    if True:",
       ("tests/test_effort.py",), "a stalled search is not started again from the other's answer"),
    _m("reach-proof-unchecked", "rabbit_pin/effort.py",
       "    if not at.feasible():\n        return None\n", "",
       ("tests/test_effort.py",),
       "inputs that miss a row (a robot too weak for the gait) taken as a proof of reach"),
    _m("reach-walk-always-searches", "rabbit_pin/effort.py",
       "        found = None if least else inputs_within_rows(ctl, q, v, stance, step=step)",
       "        found = None",
       ("tests/test_cli_walk.py",),
       "the walk's reach check searches every step for its least peaks"),
    _m("reach-proof-over-the-limit", "rabbit_pin/effort.py",
       "    return None if proof.binding(ctl.gait) else proof", "    return proof",
       ("tests/test_effort.py",),
       "a proof whose peak is over the limit by the rows' tolerance refuses a gait in reach"),
    _m("reach-proof-one-lp", "rabbit_pin/effort.py", "PROOF_LPS = 8", "PROOF_LPS = 1",
       ("tests/test_effort.py",), "the proof gives up after one LP (the walk searches more)"),
    _m("reach-one-step-checks-the-cycle", "rabbit_pin/effort.py",
       "    if not cycle or (stop_beyond is not None and first.binding(stop_beyond)):",
       "    if stop_beyond is not None and first.binding(stop_beyond):",
       ("tests/test_cli_walk.py",), "a one-step walk is refused for the cycle's step"),
    _m("reach-joint-other-leg", "rabbit_pin/effort.py",
       "    return xc_joint_names(ctl.biped, stance)[_TORQUES.index(kind)]",
       "    return xc_joint_names(ctl.biped, 1 - stance)[_TORQUES.index(kind)]",
       ("tests/test_effort.py",), "a torque refusal names the other leg's joint"),
    _m("reach-friction-unmet-kept", "rabbit_pin/effort.py",
       "    if unmet_r and not unmet_s and s <= 1.0 - ctl.gait.torque_margin:",
       "    if False:",
       ("tests/test_effort.py",),
       "a friction search that met no input says 'not found' beside inputs that meet its rows"),
    _m("reach-steps-unchecked", "app/walk.py",
       '    one = steps is not None and require_int(steps, "steps", minimum=1) == 1',
       "    one = steps == 1",
       ("tests/test_effort.py",), "check_reach(steps=True) checks the first step only"),
    _m("boom-any-axes", "rabbit_pin/model.py",
       '    if sorted(_planar_axis(j) or "" for _, j in chain) != ["x", "y", "z"]:',
       '    if not chain:',
       ("tests/test_loader.py",), "any three joints between massless links taken as a boom"),
    _m("boom-link-inertia-dropped", "rabbit_pin/model.py",
       "        if child is None or below is None or not _without_inertia(child):",
       "        if child is None or below is None:",
       ("tests/test_loader.py",), "a boom link that turns with the robot dropped with its inertia"),
    _m("boom-axis-loose", "rabbit_pin/model.py",
       "        if np.all(off <= _AXIS_TOL):", "        if np.all(off <= 0.01):",
       ("tests/test_loader.py",), "a boom slide 1.4e-3 off its axis taken as along it"),
    _m("foot-hint-dropped", "rabbit_pin/model.py",
       "    hint = _feet_hint(model, data, hips, hip, knee, foot)", '    hint = ""',
       ("tests/test_loader.py",), "a toe taken as the foot, without the --feet to name instead"),
    _m("degree-ranges-unnoted", "rabbit_pin/model.py",
       "    if wide:\n        name, lo, hi = wide[0]",
       "    if False:\n        name, lo, hi = wide[0]",
       REFUSALS, "ranges written in degrees read as radians without a word"),
    _m("grams-unnoted", "rabbit_pin/model.py",
       "    if total_mass > _GRAMS_MASS:", "    if total_mass > 1e9:",
       REFUSALS, "a robot of 32 000 kg (masses in grams) loaded without a word"),
    _m("model-armature-dropped", "rabbit_pin/model.py",
       "    if np.any(armature != 0.0):", "    if False:",
       ("tests/test_loader.py",), "a model's armature dropped without a word when it is rebuilt"),
    _m("unfinished-step-at-once-dropped", "app/walk.py",
       "(s.duration > 0.0 or result.failure is not None)", "s.duration > 0.0",
       SUMMARY, "a failure at a step's first instant leaves no unfinished step"),
    _m("unfinished-step-dropped", "app/walk.py",
       "    unfinished = next((_step_peaks(s) for s in result.steps[-1:] if not s.ended_by_impact",
       "    unfinished = next((_step_peaks(s) for s in result.steps[-1:] if s.ended_by_impact",
       SUMMARY, "the step a fall cut short is left out of the summary"),
)

#: Mutations of controller.py, rows.py, horizon.py, pinned.py, qp.py and the simulator
#: (sim/). The lead engineer adds them here; they run with the list above.
PINNED = ("tests/test_pinned.py",)
CONTROLLER = ("tests/test_controller.py",)
HOLD_REUSE = ("tests/test_hold_reuse.py",)
WALK = ("tests/test_walk.py",)
QP = ("tests/test_qp.py",)
SLP = ("tests/test_slp.py",)
HORIZON = ("tests/test_horizon.py",)
SIM_FAILURES = ("tests/test_sim_failures.py",)
SIM = ("tests/test_sim.py", "tests/test_sim_failures.py")

LEAD_MUTATIONS: tuple[Mutation, ...] = (
    # --- rabbit_pin/pinned.py -----------------------------------------------------------------
    _m("pinned-weight-dropped", "rabbit_pin/pinned.py",
       "        model.gravity = chain.gravity\n        slider_z",
       "        model.gravity = pin.Motion.Zero()\n        slider_z",
       PINNED, "the batch linearisation leaves out gravity (the weight in λn)"),
    _m("pinned-implicit-sign", "rabbit_pin/pinned.py",
       "q_zv = Kzv[:, R] / -A0[:, R, None]", "q_zv = Kzv[:, R] / A0[:, R, None]",
       PINNED, "the implicit-function derivative of q̈1 in Z and v has the wrong sign"),
    _m("pinned-force-rows-swapped", "rabbit_pin/pinned.py",
       "W[LAM_N, 0] = W[LAM_T, 1] = 1.0", "W[LAM_N, 1] = W[LAM_T, 0] = 1.0",
       PINNED, "(λn, λt) taken from the x and z sliders, not z and x"),
    # --- rabbit_pin/rows.py -------------------------------------------------------------------
    _m("friction-row-sign", "rabbit_pin/rows.py",
       "C[0, LAM_T], C[0, LAM_N] = 1.0, -am", "C[0, LAM_T], C[0, LAM_N] = 1.0, am",
       CONTROLLER, "the friction row λt − αμ0 λn ≤ 0 written with +αμ0 λn"),
    _m("clearance-row-scale", "rabbit_pin/rows.py",
       "G[:, CLEARANCE, :NZ1] = pts.height_z1 / CLEARANCE_SCALE",
       "G[:, CLEARANCE, :NZ1] = pts.height_z1 * CLEARANCE_SCALE",
       CONTROLLER, "the clearance row's gradient scaled the wrong way"),
    # --- rabbit_pin/controller.py -------------------------------------------------------------
    _m("residual-model-sign", "rabbit_pin/controller.py",
       "self._torso_row[1:NZ1] = -lm.L0", "self._torso_row[1:NZ1] = lm.L0",
       CONTROLLER, "the torso residual measured against (20) with L0's sign flipped"),
    _m("hold-residual-offset", "rabbit_pin/controller.py",
       "hold_z0 = hold_z0 + (R @ (r - slope @ v_lin))", "hold_z0 = hold_z0 + (R @ r)",
       CONTROLLER, "the hold's residual correction forgets that its slope in v is counted"),
    _m("start-rows-input", "rabbit_pin/controller.py",
       "zv[:-1, _NX:, 0] = V[1:]", "zv[:-1, _NX:, 0] = V[:-1]",
       CONTROLLER + WALK, "a row at the start of hold j evaluated with the input of hold j−1"),
    _m("tracking-target-shifted", "rabbit_pin/controller.py",
       "target[:, 1:NZ1] = xc_ref[1:]", "target[:, 1:NZ1] = xc_ref[:N]",
       CONTROLLER, "the QP tracks the reference one sample early (the blind spot of issue 13)"),
    _m("later-rows-wrong-block", "rabbit_pin/controller.py",
       "zvs[HA:] = later[fresh - k - 1]",
       "zvs[HA:] = later[fresh - k - 1]; "
       "zvs[HA:, :_NX] = later[np.maximum(fresh - k - 2, 0), :_NX]",
       CONTROLLER, "a later instant's rows linearised at the prediction of the instant before"),
    _m("hold-residual-not-carried", "rabbit_pin/controller.py",
       '+ np.matmul(grad[:, None, :], (hold_zv - points.zv)[:, :, None])[:, 0, 0])',
       '+ 0.0 * np.matmul(grad[:, None, :], (hold_zv - points.zv)[:, :, None])[:, 0, 0])',
       HOLD_REUSE, "a hold kept from the sample before keeps the torso residual of its old points"),
    _m("hold-kept-beyond-tolerance", "rabbit_pin/controller.py",
       "np.abs(hold_zv - known.zv) > _REFRESH_ZV,",
       "np.abs(hold_zv - known.zv) > 3 * _REFRESH_ZV,",
       HOLD_REUSE, "the applied hold's points kept although they moved beyond the tolerance"),
    _m("hold-kept-input-ignored", "rabbit_pin/controller.py",
       "np.abs(hold_zv - known.zv) > _REFRESH_ZV,",
       "np.abs(hold_zv - known.zv)[:, :_NX] > _REFRESH_ZV[:_NX],",
       HOLD_REUSE, "the applied hold's points kept although the input planned for it moved"),
    _m("hold-kept-wrong-bounds", "rabbit_pin/controller.py",
       "return _HoldPoints.of(RowBlock.of_record(self.block.record[index]))",
       "b = RowBlock.of_record(self.block.record[index]); b.lo[0] = b.lo[-1]; "
       "return _HoldPoints.of(b)",
       HOLD_REUSE, "a kept first point given the clearance bound of the hold's end"),
    _m("record-copy-detaches-views", "rabbit_pin/rows.py",
       "return RowBlock.of_record, (self.record,)",
       "return object.__reduce_ex__(self, 2)",
       HOLD_REUSE, "a copied block's arrays no longer views of its record (stale after a store)"),
    _m("hold-known-wrong-end", "rabbit_pin/controller.py",
       "np.concatenate(([A], np.arange(A), [A + 1]))",
       "np.concatenate(([A + 1], np.arange(A), [A + 1]))",
       HOLD_REUSE, "the applied hold's first point taken from the instant at its end"),
    _m("clearance-wrong-half", "rabbit_pin/controller.py",
       "np.where(foot[:, 0] < self._half_step,",
       "np.where(foot[:, 0] > self._half_step,",
       WALK, "the clearance profile held where the foot lands instead of where it swings"),
    _m("no-input-before", "rabbit_pin/controller.py",
       "        plan.v_before = v_k", "        plan.v_before = None",
       CONTROLLER, "the change of input is not penalised against the input applied before"),
    # --- rabbit_pin/horizon.py ----------------------------------------------------------------
    _m("smoothing-sign", "rabbit_pin/horizon.py",
       "c[:_NU] -= self.w_smooth * v_before", "c[:_NU] += self.w_smooth * v_before",
       HORIZON, "the first input is pulled away from the one applied before"),
    # --- rabbit_pin/discretization.py ---------------------------------------------------------
    _m("forced-off-by-one", "rabbit_pin/discretization.py",
       'object.__setattr__(self, "_Psi_rows", self.Psi[1:]',
       'object.__setattr__(self, "_Psi_rows", self.Psi[:-1]',
       DISCRETE, "the inputs' share of Z_{k+1} … Z_N shifted by one sample"),
    _m("free-off-by-one", "rabbit_pin/discretization.py",
       'object.__setattr__(self, "_Phi_rows", self.Phi[1:]',
       'object.__setattr__(self, "_Phi_rows", self.Phi[:-1]',
       DISCRETE, "the free states Z_{k+1} … Z_N shifted by one sample"),
    # --- rabbit_pin/qp.py ---------------------------------------------------------------------
    _m("active-set-sign", "rabbit_pin/qp.py",
       "bad = wa < -tol * (1.0 + float(np.maximum.reduce(np.abs(wa))))",
       "bad = -wa < -tol * (1.0 + float(np.maximum.reduce(np.abs(wa))))",
       QP, "the active-set step keeps multipliers of the wrong sign"),
    _m("dual-linear-sign", "rabbit_pin/qp.py",
       "q=sign * (h - g0[rows])", "q=sign * (h + g0[rows])",
       QP, "the bounds' slacks at the free optimum with its row values negated (the dual's "
       "linear term, and the polish of a primal answer)"),
    _m("dual-infeasible-unmapped", "rabbit_pin/qp.py",
       'if status == "PIQP_DUAL_INFEASIBLE":', 'if status == "PIQP_PRIMAL_INFEASIBLE":',
       QP, "an unbounded dual is not reported as an infeasible QP"),
    _m("exact-start-ignores-multipliers", "rabbit_pin/qp.py",
       "            x = x_u - Yb @ w0\n", "            x = x_u\n",
       QP, "a QP the exact start settles is answered with the unconstrained minimiser"),
    _m("rows-not-rechecked", "rabbit_pin/qp.py",
       "    if not math.isfinite(x_max):\n        return False\n    size",
       "    if True:\n        return math.isfinite(x_max)\n    size",
       QP, "an exact step's answer is not checked against G x: nearly dependent active "
       "rows make an infeasible QP look solved"),
    _m("rows-active-not-exact", "rabbit_pin/qp.py",
       "top = np.where(w > 0.0, allow, np.inf)", "top = np.full(allow.shape, np.inf)",
       QP, "an exact step's active bounds are not checked to hold with equality"),
    _m("rows-tolerance-signed-h", "rabbit_pin/qp.py",
       "h_abs = np.abs(h)", "h_abs = h",
       QP, "the rows' tolerance shrinks for a bound below zero"),
    _m("dual-hessian-unsymmetrised", "rabbit_pin/qp.py",
       "H = (Qb + Qb.T) * (0.5 * sign[:, None] * sign)", "H = Qb * (sign[:, None] * sign)",
       QP, "the dual's Hessian keeps the rounding asymmetry of G P⁻¹ Gᵀ"),
    _m("rows-tolerance-unscaled", "rabbit_pin/qp.py",
       "allow = tol * (b.h_abs + size * max(1.0, x_max))",
       "allow = tol * (1.0 + np.abs(b.h))",
       QP, "the rows' check in the units of h: a row with small coefficients is held "
       "loosely"),
    _m("small-start-sign", "rabbit_pin/qp.py",
       "            bad = [v < limit for v in wa]", "            bad = [-v < limit for v in wa]",
       QP, "the exact start of a few rows keeps multipliers of the wrong sign"),
    _m("small-start-unchecked", "rabbit_pin/qp.py",
       "        if not slack_i >= -allow or (wi > 0.0 and not slack_i <= allow):  # NaN fails",
       "        if False:  # NaN fails",
       QP, "the exact start of a few rows keeps an answer that G x does not meet exactly"),
    _m("small-start-partner-kept", "rabbit_pin/qp.py",
       "            if partner[i] >= 0 and broken[partner[i]]:\n                active[i] = False",
       "            if False:\n                active[i] = False",
       QP, "the exact start of a few rows keeps a bound active when the other bound of its "
       "row breaks"),
    _m("small-start-active-broken", "rabbit_pin/qp.py",
       "broken = [s < f and not a for s, f, a in zip(slack, floor, active, strict=True)]",
       "broken = [s < f for s, f, a in zip(slack, floor, active, strict=True)]",
       QP, "the exact start of a few rows counts an active bound as broken"),
    _m("small-start-active-inexact", "rabbit_pin/qp.py",
       "(wi > 0.0 and not slack_i <= allow)", "False",
       QP, "the exact start of a few rows keeps an answer whose active bounds do not hold "
       "exactly"),
    _m("small-start-tolerance-unscaled", "rabbit_pin/qp.py",
       "        allow = tol * (abs(v) + size[r] * reach)", "        allow = tol * (1.0 + abs(v))",
       QP, "the rows' check of the exact start of a few rows in the units of h"),
    _m("small-start-pivot", "rabbit_pin/qp.py",
       "        p = max(range(c, n), key=lambda r: abs(A[r][c]))", "        p = c",
       QP, "the small solves of the exact start do not pivot"),
    _m("exact-start-off", "rabbit_pin/controller.py",
       "self.exact_start_rounds = EXACT_START_ROUNDS", "self.exact_start_rounds = 0",
       WALK, "the controller never tries the exact start: PIQP solves every QP with rows"),
    # --- rabbit_pin/slp.py --------------------------------------------------------------------
    _m("slp-no-shrink", "rabbit_pin/slp.py",
       "            radius *= 0.25", "            radius *= 1.0",
       SLP, "the trust region never shrinks after a rejected step"),
    _m("slp-conditions-absolute", "rabbit_pin/slp.py",
       "    b_eq = cur.b - cur.A @ cur.x", "    b_eq = cur.b",
       SLP, "the LP's conditions on the step d written as if on x"),
    _m("slp-row-reach-short", "rabbit_pin/slp.py",
       "    reach = np.abs(cur.G) @ box", "    reach = 0.3 * np.abs(cur.G) @ box",
       SLP, "the LP drops rows that can still reach a bound within the trust box"),
    _m("slp-peak-drop-wrong", "rabbit_pin/slp.py",
       "keep = np.abs(f) + spread >= np.max(np.abs(f) - spread)",
       "keep = np.abs(f) >= np.max(np.abs(f) - spread)",
       SLP, "the LP drops peak forms that can still set the peak"),
    # --- sim/ ---------------------------------------------------------------------------------
    _m("sim-torque-at-limit-fails", "sim/events.py",
       "    return _limit_margin(swing, 1.0 + TORQUE_LIMIT_RTOL)",
       "    return _limit_margin(swing, 1.0 - TORQUE_LIMIT_RTOL)",
       SIM_FAILURES, "a torque exactly at its limit (clipped) fails the run: < for <="),
    _m("sim-torque-limit-event", "sim/simulator.py",
       'if i == events.index["torque-limit"]:', 'if i == events.index["torque-at-limit"]:',
       SIM_FAILURES, "a torque beyond its limit is recorded as one at the limit"),
    _m("sim-range-one-side", "sim/events.py",
       "        min(x - lo, hi - x)\n", "        hi - x\n",
       SIM_FAILURES, "the joint-range event watches the upper ends of the ranges only"),
    _m("sim-range-stance-0", "sim/swing.py",
       "ranges = xc_limits(self.biped, lab.stance)", "ranges = xc_limits(self.biped, 0)",
       SIM_FAILURES, "the joint ranges are not relabeled with the stance leg"),
    _m("sim-range-not-at-start", "sim/events.py",
       '        ("joint-range", range_margin(swing, z) if thr.joint_ranges else 1.0),\n', "",
       SIM_FAILURES, "a joint already beyond its range at an interval start is not checked"),
    _m("sim-slip-cone", "sim/events.py",
       "thr.mu0 * lam_n - abs(lam_t),", "thr.mu0 * lam_n - lam_t,",
       SIM, "the slip event watches one side of the friction cone only"),
    _m("sim-torso-ground-unwatched", "sim/events.py",
       "        if thr.torso_ground:\n            events.append(",
       "        if False:\n            events.append(",
       SIM_FAILURES, "a locked chain or tail on the torso goes through the ground unnoticed"),
    _m("sim-torso-frame-rotation-transposed", "rabbit_pin/torso_frames.py",
       "heights = self.positions @ rotation[2] + hip_height",
       "heights = self.positions @ rotation[:, 2] + hip_height",
       SIM_FAILURES, "the torso frames' heights with the pitch of the wrong sign"),
    _m("sim-torso-frame-start-unchecked", "sim/simulator.py",
       "    if height < -options.ground_tolerance:\n        raise SimulationInputError(\n"
       "            f\"initial state puts frame",
       "    if False:\n        raise SimulationInputError(\n"
       "            f\"initial state puts frame",
       SIM_FAILURES, "an initial state with a torso frame in the ground is simulated"),
    _m("clearance-window-ends-dropped", "sim/recorder.py",
       '"min_swing_clearance": _nan_reduce(np.min, np.append(h[mid], ends)),',
       '"min_swing_clearance": _nan_reduce(np.min, h[mid]),',
       WALK, "the smallest clearance read at the samples only: it moves with the output grid"),
    _m("clearance-hermite-rate-term", "sim/recorder.py",
       "+ (s**3 - s**2) * dt * r1)", "+ (s**2 - s**3) * dt * r1)",
       WALK, "the Hermite interpolant of the height at a window end with a wrong rate term"),
    _m("loader-root-hint-floating-missed", "rabbit_pin/model.py",
       '{"JointModelFreeFlyer": "floating", "JointModelPlanar": "planar"}',
       '{"JointModelFreeFlyerX": "floating", "JointModelPlanar": "planar"}',
       BAD_URDF, "a root link kept for its visual is not named as the reason"),
    _m("loader-foot-at-knee-unnamed", "rabbit_pin/model.py",
       "        if at_knee:\n            raise NotAPlanarBipedError(",
       "        if False:\n            raise NotAPlanarBipedError(",
       BAD_URDF, "a foot frame at the knee is reported as a missing foot"),
    _m("bench-zero-repeats", "benchmarks/__main__.py",
       '    if value < 1:\n        raise argparse.ArgumentTypeError(f"{value} is less than 1',
       '    if value < 0:\n        raise argparse.ArgumentTypeError(f"{value} is less than 1',
       ("tests/test_benchmarks.py",), "--repeats 0 accepted (a run of no repeats)"),
    _m("bench-baseline-pythonpath", "benchmarks/__main__.py",
       'env = {k: v for k, v in _env().items() if k != "PYTHONPATH"}', "env = dict(_env())",
       ("tests/test_benchmarks.py",), "the baseline side imports the current tree's code"),
    _m("bench-baseline-import-unchecked", "benchmarks/__main__.py",
       "                check_baseline_import(row, baseline.folder)\n", "                pass\n",
       ("tests/test_benchmarks.py",), "a baseline that measured the wrong code goes unnoticed"),
    _m("viewer-far-position-axis", "viewer/scene.py",
       "far = ~np.all(np.abs(hip_path[:, [0, 2]]) <= MAX_POSITION, axis=1)",
       "far = ~np.all(np.abs(hip_path[:, [0, 1]]) <= MAX_POSITION, axis=1)",
       ("tests/test_viewer.py",), "an absurd hip height is drawn (y checked instead of z)"),
    _m("viewer-screenshot-link-unresolved", "viewer/browser.py",
       'target = _resolved(out, "the screenshot")', "target = out",
       ("tests/test_viewer.py",), "a screenshot through a link can overwrite its own page"),
    _m("viewer-clock-unchecked", "viewer/player.py",
       "clock = WallClock() if clock is None else check_clock(clock)",
       "clock = WallClock() if clock is None else clock",
       ("tests/test_viewer.py",), "a clock without now()/sleep() fails inside the playback"),
    _m("record-folder-not-found", "sim/result.py",
       "    if p.is_dir():\n        raise ResultFileError(",
       "    if False:\n        raise ResultFileError(",
       ("tests/test_records.py",), "a folder given as a walk record is reported as missing"),
    _m("cli-empty-path-accepted", "app/cli/_base.py",
       '    if text == "":\n        raise argparse.ArgumentTypeError(',
       "    if False:\n        raise argparse.ArgumentTypeError(",
       ("tests/test_refusals.py",), "--html '' is read as the current folder"),
    _m("standing-start-torso-frame-unchecked", "rabbit_pin/scenario.py",
       "    if height < -GROUND_TOLERANCE:\n", "    if False:\n",
       SIM_FAILURES, "check calls a robot usable whose locked leg stands in the ground"),
    _m("viewer-html-ids-by-time", "viewer/html.py",
       "        lowered = self._renamed(command.lower())", "        lowered = command.lower()",
       ("tests/test_viewer.py",), "two exports of one walk differ (meshcat's uuid1 ids)"),
    _m("record-non-finite-last-row-refused", "sim/result.py",
       'last = rows["samples"] - int(failure is not None and failure.kind == "non-finite")',
       'last = rows["samples"]',
       SIM_FAILURES, "the record of a walk that failed with a non-finite state cannot be read"),
    _m("record-nan-unchecked", "sim/result.py",
       "    for name in SAMPLED_ARRAYS:\n        finite = np.isfinite(arrays[name][:last])",
       "    for name in ():\n        finite = np.isfinite(arrays[name][:last])",
       ("tests/test_records.py",), "a record with NaN in its states reads as a walk"),
)


# --- the scratch copy ----------------------------------------------------------------------


def package_dirs(repo: Path) -> dict[str, str]:
    """``pyproject.toml``'s ``[tool.setuptools.package-dir]``: package -> repository folder.

    Its ``"name" = "folder"`` lines are read directly (``tomllib`` is Python 3.11+).
    """
    text = (repo / "pyproject.toml").read_text(encoding="utf-8")
    section = re.search(r"^\[tool\.setuptools\.package-dir\]\n(.*?)(?=^\[|\Z)", text,
                        flags=re.M | re.S)
    if section is None:
        return {}
    return dict(re.findall(r'^"([^"]+)"\s*=\s*"([^"]+)"', section.group(1), flags=re.M))


def installed_path(path: str, mapping: dict[str, str]) -> str:
    """A repository path in the installed layout: ``sim/x.py`` -> ``rabbit_pin/sim/x.py``."""
    best = max((folder for folder in mapping.values() if path.startswith(folder + "/")),
               key=len, default=None)
    if best is None:
        return path
    package = next(k for k, v in mapping.items() if v == best)
    return package.replace(".", "/") + path[len(best):]


def repository_files(repo: Path) -> list[str]:
    """Files git tracks, and untracked ones it does not ignore, that exist now."""
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=repo, capture_output=True, check=True,
    ).stdout.decode()
    return sorted({p for p in out.split("\0") if p and (repo / p).is_file()})


def make_scratch(repo: Path, dest: Path) -> dict[str, str]:
    """Copy the repository into ``dest`` in the installed layout; return the package map."""
    mapping = package_dirs(repo)
    for path in repository_files(repo):
        target = dest / installed_path(path, mapping)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(repo / path, target)
    return mapping


class MutationError(Exception):
    """A mutation that no longer applies to the code."""


def check_applies(mutations: tuple[Mutation, ...], repo: Path) -> None:
    """Every original occurs exactly once in its file; raise with all that do not."""
    problems = []
    names = [m.name for m in mutations]
    for name in {n for n in names if names.count(n) > 1}:
        problems.append(f"{name}: the name is used twice")
    for m in mutations:
        path = repo / m.path
        if not path.is_file():
            problems.append(f"{m.name}: no file {m.path}")
            continue
        count = path.read_text(encoding="utf-8").count(m.original)
        if count != 1:
            problems.append(f"{m.name}: {m.path} has {count} occurrences of {m.original!r}")
        if m.original == m.replacement:
            problems.append(f"{m.name}: the replacement is the original")
        for test in m.tests:
            if not (repo / test).is_file():
                problems.append(f"{m.name}: no test file {test}")
    if problems:
        raise MutationError("mutations that no longer apply (update the list in "
                            "scripts/mutants.py):\n  " + "\n  ".join(problems))


# --- running -----------------------------------------------------------------------------


@dataclass(frozen=True)
class Outcome:
    """What the tests said about one run."""

    passed: bool
    timed_out: bool
    seconds: float
    failures: list[str]
    output: str


def run_tests(
    scratch: Path, tests: tuple[str, ...], timeout: float, first_failure: bool
) -> Outcome:
    """Run pytest on ``tests`` in the scratch copy, its own package first on the path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(scratch), env.get("PYTHONPATH")) if p)
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # a mutant and its restored file may share an mtime
    env.setdefault("MPLBACKEND", "Agg")
    cmd = [sys.executable, "-m", "pytest", "-q", "-rfE", "-p", "no:cacheprovider", "-o",
           "console_output_style=classic", *(["-x"] if first_failure else []), *tests]
    start = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=scratch, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        output, _ = proc.communicate(timeout=timeout)
        timed_out = False
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        output, _ = proc.communicate()
        timed_out = True
    failures = [line.split(" - ")[0].split(" ", 1)[1] for line in output.splitlines()
                if line.startswith(("FAILED ", "ERROR "))]
    return Outcome(passed=proc.returncode == 0 and not timed_out, timed_out=timed_out,
                   seconds=time.monotonic() - start, failures=failures, output=output)


def main(argv: list[str] | None = None) -> int:
    """Run the mutation check; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--only", nargs="+", metavar="NAME", help="run these mutations only")
    parser.add_argument("--list", action="store_true", help="print the mutations and stop")
    parser.add_argument("--show", action="store_true", help="print pytest's output of each run")
    parser.add_argument("--timeout", type=float, default=600.0,
                        help="time limit of one pytest run [s] (default 600)")
    parser.add_argument("--min-score", type=float, default=0.95,
                        help="exit status 0 from this fraction caught (default 0.95)")
    args = parser.parse_args(argv)

    mutations = MUTATIONS + LEAD_MUTATIONS
    try:
        check_applies(mutations, REPO)
    except MutationError as exc:
        print(f"mutants: {exc}", file=sys.stderr)
        return 2
    if args.only:
        unknown = sorted(set(args.only) - {m.name for m in mutations})
        if unknown:
            print(f"mutants: no mutation named {', '.join(unknown)}", file=sys.stderr)
            return 2
        mutations = tuple(m for m in mutations if m.name in args.only)
    if args.list:
        for m in mutations:
            print(f"{m.name:32s} {m.path:28s} {m.what}")
        print(f"{len(mutations)} mutations")
        return 0

    with tempfile.TemporaryDirectory(prefix="rabbit-pin-mutants-") as tmp:
        scratch = Path(tmp)
        mapping = make_scratch(REPO, scratch)
        files = tuple(sorted({t for m in mutations for t in m.tests}))
        print(f"scratch copy {scratch}; the unmutated code against {len(files)} test files ...",
              flush=True)
        baseline = run_tests(scratch, files, args.timeout, first_failure=False)
        if not baseline.passed:
            print(baseline.output[-4000:])
            print("mutants: the tests fail without any mutation; fix that first",
                  file=sys.stderr)
            return 2
        print(f"  pass ({baseline.seconds:.0f} s)\n", flush=True)

        caught, survivors = 0, []
        for i, m in enumerate(mutations, 1):
            target = scratch / installed_path(m.path, mapping)
            text = target.read_text(encoding="utf-8")
            target.write_text(text.replace(m.original, m.replacement, 1), encoding="utf-8")
            try:
                outcome = run_tests(scratch, m.tests, args.timeout, first_failure=True)
            finally:
                target.write_text(text, encoding="utf-8")
            if outcome.passed:
                survivors.append(m)
                verdict = "SURVIVED"
            else:
                caught += 1
                verdict = "caught  "
            by = ("time limit" if outcome.timed_out else
                  outcome.failures[0] if outcome.failures else "")
            print(f"[{i:2d}/{len(mutations)}] {verdict} {m.name:32s} "
                  f"{outcome.seconds:5.1f} s  {by}", flush=True)
            if args.show:
                print("    " + "\n    ".join(outcome.output.strip().splitlines()[-40:]) + "\n")

    total = len(mutations)
    score = caught / total if total else 1.0
    print(f"\nscore: {caught}/{total} caught ({100 * score:.1f} %)")
    for m in survivors:
        print(f"  survivor {m.name}: {m.path}: {m.what}")
    return 0 if score >= args.min_score else 1


if __name__ == "__main__":
    sys.exit(main())
