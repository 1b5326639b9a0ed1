"""Unit tests of the analysis layer: ranges, the table, addresses, the manifold, plants."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.app.analysis import (
    Case,
    PostImpactChart,
    ResultTable,
    case_options,
    check_dask_address,
    impact_map_rank,
    parse_named_range,
    parse_range,
    perturbed_plant,
    read_table,
)
from rabbit_pin.app.analysis.basin import start_outcome
from rabbit_pin.app.analysis.executors import InlineExecutor
from rabbit_pin.app.analysis.fixed_point import evaluate_many
from rabbit_pin.app.analysis.manifold import TORSO_DIRECTIONS
from rabbit_pin.app.analysis.sweep import batches
from rabbit_pin.app.analysis.table import format_value
from rabbit_pin.conventions import pinned_configuration
from rabbit_pin.dynamics import BipedDynamics, constrained_dynamics
from rabbit_pin.exceptions import ParameterError, ResultFileError
from rabbit_pin.sim import pinned_initial_state

#: A post-impact state of the default RABBIT gait (stance 0), to 9 digits.
Z_STAR = np.array([4.42747615e-05, -1.99686114e-01, -3.27507795e-04, 1.99931217e-01,
                   1.99925081e-01, 5.91220954e-04, 1.12858987e-03, 1.02425050e-01,
                   7.83977780e-01, 5.76635156e-01])


# --- ranges --------------------------------------------------------------------------------
def test_range_values_include_both_ends() -> None:
    assert parse_range("-0.2:0.2:5", "x").values().tolist() == [-0.2, -0.1, 0.0, 0.1, 0.2]
    assert parse_range("0.3", "x").values().tolist() == [0.3]
    name, r = parse_named_range("torso_rate=-1:1:3", "--y")
    assert name == "torso_rate" and r.values().tolist() == [-1.0, 0.0, 1.0]


@pytest.mark.parametrize(
    ("text", "words"),
    [("0.1:0.2:0", "empty"), ("0.2:0.2:3", "empty"), ("0.3:0.1:4", "inverted"),
     ("0.1:0.2", "START:STOP:COUNT"), ("a:b:c", "START:STOP:COUNT"),
     ("0.1:0.2:2.5", "integer"), ("0:1:100000", "at most"), ("0.1:0.2:1", "start = stop"),
     ("nan:1:3", "finite"), ("-inf:1:3", "finite")],
)
def test_bad_ranges_are_parameter_errors(text: str, words: str) -> None:
    with pytest.raises(ParameterError, match=words):
        parse_range(text, "--speeds")


def test_named_range_needs_a_name() -> None:
    with pytest.raises(ParameterError, match="NAME="):
        parse_named_range("-1:1:3", "--x")


# --- addresses -----------------------------------------------------------------------------
def test_dask_addresses() -> None:
    assert check_dask_address("local") == "local"
    assert check_dask_address("127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert check_dask_address("tls://sched.example:8786") == "tls://sched.example:8786"
    for bad in ("", "tcp://", "host", "tcp://host:0", "tcp://host:70000", "http://h:1",
                "a b:1", "tcp://h:1/x"):
        with pytest.raises(ParameterError, match="scheduler address"):
            check_dask_address(bad)


# --- table ---------------------------------------------------------------------------------
def test_values_read_back_bit_for_bit() -> None:
    for x in (0.1, 1 / 3, -2.5e-300, 1e300, np.float64(np.pi)):
        assert float(format_value(x)) == float(x)
    assert (format_value(True), format_value(None), format_value(math.nan)) == ("true", "", "nan")


def test_table_resume_keeps_rows_and_drops_a_cut_line(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    sweep = {"analysis": "x", "definition": {"a": 1}}
    with ResultTable(path, ("k", "v"), 1, sweep) as t:
        t.write([{"k": 1, "v": 0.5}, {"k": 2, "v": 1 / 3}])
    with open(path, "a") as f:
        f.write("3,0.2")  # an interrupted write: no newline
    with ResultTable(path, ("k", "v"), 1, sweep, resume=True) as t:
        assert set(t.done) == {("1",), ("2",)}
        t.write([{"k": 3, "v": 0.25}])
    rows = read_table(path)
    assert [r["k"] for r in rows] == ["1", "2", "3"]
    assert float(rows[1]["v"]) == 1 / 3
    assert json.loads((tmp_path / "t.csv.json").read_text()) == sweep


def test_table_refuses_another_sweep(tmp_path: Path) -> None:
    path = tmp_path / "t.csv"
    ResultTable(path, ("k", "v"), 1, {"definition": {"a": 1}}).close()
    with pytest.raises(ResultFileError, match="another sweep .*definition"):
        ResultTable(path, ("k", "v"), 1, {"definition": {"a": 2}}, resume=True)
    (tmp_path / "t.csv.json").unlink()
    with pytest.raises(ResultFileError, match="sidecar"):
        ResultTable(path, ("k", "v"), 1, {"definition": {"a": 1}}, resume=True)


def test_batches_carry_a_tenth_of_a_second() -> None:
    jobs = [{"i": i} for i in range(10)]
    assert [len(b) for b in batches(jobs, 0.03)] == [4, 4, 2]
    assert [len(b) for b in batches(jobs, 2.0)] == [1] * 10


# --- manifold ------------------------------------------------------------------------------
def test_chart_projects_onto_the_ground(biped) -> None:
    chart = PostImpactChart(biped, 0, Z_STAR)
    z = chart.project(Z_STAR)
    assert abs(chart.height(z[:5])) < 1e-13
    p = chart.coordinates(z)
    moved = chart.embed(p + 1e-3)
    assert abs(chart.height(moved[:5])) < 1e-13
    np.testing.assert_array_equal(moved[chart.free], p + 1e-3)
    knee = chart.perturb(z, {"knee_sw": 0.05})
    assert knee[4] == z[4] + 0.05 and abs(chart.height(knee[:5])) < 1e-13


def test_torso_perturbation_keeps_the_legs_still(biped) -> None:
    dyn = BipedDynamics(biped)
    z = PostImpactChart(biped, 0, Z_STAR).project(Z_STAR)
    moved = PostImpactChart(biped, 0, z).perturb(z, {"torso": 0.1, "torso_rate": 0.5})
    q0, v0 = pinned_initial_state(biped, z, 0)
    q1, v1 = pinned_initial_state(biped, moved, 0)
    for leg in (0, 1):
        np.testing.assert_allclose(dyn.foot_position(q1, leg), dyn.foot_position(q0, leg),
                                   atol=1e-14)
    assert set(TORSO_DIRECTIONS) == {"torso", "torso_rate"}
    np.testing.assert_allclose(v1[:2], v0[:2], atol=1e-14)  # the hip does not move


def test_post_impact_manifold_has_dimension_nine(biped, dyn) -> None:
    chart = PostImpactChart(biped, 0, Z_STAR)
    z_pre = chart.project(Z_STAR)  # both feet on the ground: a point of the guard
    rank, sv = impact_map_rank(biped, z_pre, 0, 0.6)
    assert rank == 9 and sv.shape == (9,)


# --- plants --------------------------------------------------------------------------------
def test_perturbed_plants(biped) -> None:
    torso = biped.model.frames[biped.torso_frame].parentJoint
    heavy = perturbed_plant(biped, Case("torso-mass", 0.2))
    assert heavy.model.inertias[torso].mass == pytest.approx(1.2 * biped.model.inertias[torso].mass)
    assert heavy.total_mass == pytest.approx(biped.total_mass + 0.2 * 12.0)
    assert biped.model.inertias[torso].mass == 12.0  # the nominal is untouched
    com = perturbed_plant(biped, Case("torso-com-x", 0.02))
    np.testing.assert_allclose(com.model.inertias[torso].lever - biped.model.inertias[torso].lever,
                               [0.02, 0, 0])
    long = perturbed_plant(biped, Case("leg-length", 0.02))
    z1 = np.zeros(5)
    for b, scale in ((biped, 1.0), (long, 1.02)):
        q, _ = pinned_configuration(b, b.create_data(), z1, 0)
        assert b.leg_length == pytest.approx(0.8 * scale)
        assert -q[1] == pytest.approx(-0.8 * scale)  # the base 0.8·scale above the foot


def test_rotor_inertia_enters_the_plant_dynamics(biped) -> None:
    from rabbit_pin.sim import SimulationOptions
    from rabbit_pin.sim.simulator import plant as simulated_plant

    case = Case("rotor-inertia", 0.83)
    options = case_options(case, SimulationOptions())
    assert options.joint_armature == (0.83,) * 4 and options.joint_damping == (0.0,) * 4
    damping = case_options(Case("joint-damping", 1.5), SimulationOptions())
    assert damping.joint_damping == (1.5,) * 4 and damping.joint_armature == (0.0,) * 4
    plant = simulated_plant(perturbed_plant(biped, case), options)
    rng = np.random.default_rng(3)
    q, v = pinned_initial_state(plant, 0.3 * rng.standard_normal(10), 0)
    tau = np.r_[0, 0, 0, rng.standard_normal(4)]
    J = BipedDynamics(plant).contact_jacobian(q, 0)
    data = plant.create_data()
    drift = BipedDynamics(plant).contact_drift(q, v, 0)
    a = constrained_dynamics(plant.model, data, q, v, tau, J, drift)
    M = pin.crba(biped.model, biped.create_data(), q)
    M = np.triu(M) + np.triu(M, 1).T + np.diag(np.r_[0, 0, 0, [0.83] * 4])
    h = pin.nonLinearEffects(biped.model, biped.create_data(), q, v)
    K = np.block([[M, J.T], [J, np.zeros((2, 2))]])
    expected = np.linalg.solve(K, np.r_[tau - h, -drift])[:7]
    np.testing.assert_allclose(a[0], expected, atol=1e-9)


def test_friction_and_rotor_inertia_cases_run_in_the_simulator() -> None:
    """Both walk through the simulator's plant options (no 'unsupported' any more)."""
    from rabbit_pin.app.analysis import Setup
    from rabbit_pin.app.analysis.mismatch import MismatchContext, run_case

    context = MismatchContext(Setup(), steps=2)
    nominal = run_case(context, {"kind": "nominal", "amount": 0.0})
    rubbing = run_case(context, {"kind": "joint-damping", "amount": 0.5})
    assert nominal["walks"] and rubbing["walks"] and rubbing["steps_walked"] == 2
    assert rubbing["max_abs_torque"] > nominal["max_abs_torque"]  # the motors overcome it
    heavy = run_case(context, {"kind": "rotor-inertia", "amount": 0.83})  # RABBIT's
    assert not heavy["walks"] and heavy["failure_step"] == 0 and heavy["failure"], heavy


class _CountingMap:
    """Stands in for a StepMap: counts its own evaluations, as StepMap.__call__ does."""

    evaluations = 0

    def next_state(self, z: np.ndarray) -> np.ndarray:
        self.evaluations += 1
        return 2.0 * z


@pytest.mark.parametrize("executor", [None, InlineExecutor()], ids=["here", "inline"])
def test_evaluations_are_counted_once_whatever_runs_them(executor) -> None:
    """``step_map_evaluations``: an executor in this process evaluates on the map itself."""
    step_map = _CountingMap()
    states = [np.full(3, float(i)) for i in range(5)]
    out = evaluate_many(step_map, states, executor)  # type: ignore[arg-type]
    assert [float(z[0]) for z in out] == [0.0, 2.0, 4.0, 6.0, 8.0]
    assert step_map.evaluations == 5


def test_a_start_that_walks_without_converging_is_not_labelled_ok() -> None:
    row = {"converged": "false", "failure": "", "status": "ok"}
    assert start_outcome(row) == "not converged"
    assert start_outcome({**row, "failure": "scuff"}) == "scuff"
    assert start_outcome({**row, "status": "error"}) == "error"
    assert start_outcome({**row, "converged": "true"}) == "converged"
