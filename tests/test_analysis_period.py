"""The analyses on any robot: ``--robot``, the gait's period, Bolt's period-2 return map.

Bolt's two legs are not exact mirror images (:mod:`rabbit_pin.symmetry`), so its gait
repeats every two steps: the analyses use the return map of two steps, and compare a walk
with the point of the cycle it should be at.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import numpy as np
import pytest
from bounded import run_cli

from rabbit_pin.app.analysis import (
    Case,
    InlineExecutor,
    Setup,
    StepMap,
    mismatch_sweep,
    run_sweep,
)
from rabbit_pin.app.analysis.basin import BasinContext, cycle_states, run_start
from rabbit_pin.app.analysis.fixed_point import NEWTON_TOLERANCE
from rabbit_pin.app.analysis.stepmap import walk_from
from rabbit_pin.controller import ChemoriController
from rabbit_pin.exceptions import ResultFileError
from rabbit_pin.robots import RobotChoice
from rabbit_pin.scaling import derive_gait
from rabbit_pin.symmetry import leg_symmetry

BOLT = RobotChoice(robot="bolt")


@pytest.fixture(scope="module")
def bolt_setup() -> Setup:
    return Setup(BOLT)


@pytest.fixture(scope="module")
def bolt_gait(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """``rabbit-pin analyze gait --robot bolt --json`` (about 10 s on two workers)."""
    folder = tmp_path_factory.mktemp("bolt")
    out = folder / "gait.json"
    r = run_cli("analyze", "gait", "--robot", "bolt", "--workers", "2", "--json", str(out),
                cwd=folder, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "return map of 2 steps" in r.stdout
    return json.loads(out.read_text())


def _eigenvalues(entries: list[dict]) -> np.ndarray:
    return np.array([complex(e["real"], e["imag"]) for e in entries])


def test_the_period_is_the_walks(bolt_setup: Setup) -> None:
    """RABBIT's legs are copies (period 1); Bolt's differ by 6.9e-5 (period 2)."""
    assert Setup().period == 1 == leg_symmetry(Setup().biped()).period
    assert bolt_setup.period == 2 == leg_symmetry(bolt_setup.biped()).period
    assert bolt_setup.gait == derive_gait(bolt_setup.biped()).gait  # the walk's gait
    assert Setup().gait == derive_gait(Setup().biped()).gait


def test_bolts_fixed_point_reproduces_itself_after_two_steps(bolt_setup: Setup,
                                                              bolt_gait: dict) -> None:
    """Two steps of one walk (one controller) from Z* come back to Z*; one step does not."""
    assert bolt_gait["period"] == 2
    biped, gait = bolt_setup.biped(), bolt_setup.gait
    z, stance = np.array(bolt_gait["fixed_point"]), bolt_gait["stance"]
    result = walk_from(biped, ChemoriController(biped, gait), z, stance, 2,
                       bolt_setup.simulation_options())
    assert result.failure is None and len(result.steps) == 2
    assert np.max(np.abs(result.steps[1].z_post_impact - z)) <= 1e-9
    # the legs differ: after one step the state is elsewhere, far above the map's noise
    one = StepMap(biped, gait, bolt_setup.simulation_options(), stance=stance)(z)
    assert one.z is not None and np.max(np.abs(one.z - z)) > 1e3 * NEWTON_TOLERANCE
    # per-step figures are the averages over the two steps
    assert bolt_gait["step_time"] == pytest.approx(np.mean(bolt_gait["step_times"]), rel=1e-12)
    assert bolt_gait["mean_speed"] == pytest.approx(
        bolt_gait["step_length"] / bolt_gait["step_time"], rel=1e-12)


def test_bolts_cycle_is_stable_and_its_eigenvalues_do_not_depend_on_the_step(
        bolt_gait: dict) -> None:
    """Spectral radius below 1; the eigenvalues at h and 10h agree within 1e-3."""
    h1, h2 = bolt_gait["difference_steps"]
    assert h2 == pytest.approx(10 * h1)
    e1, e2 = (_eigenvalues(bolt_gait[k]) for k in ("eigenvalues", "eigenvalues_second_step"))
    assert e1.size == e2.size == bolt_gait["manifold_dimension"] == 9
    assert bolt_gait["spectral_radius"] == pytest.approx(np.max(np.abs(e1)), rel=1e-12)
    assert bolt_gait["spectral_radius"] < 1.0
    assert bolt_gait["eigenvalue_change"] <= 1e-3
    assert np.max(np.abs(e1 - e2)) == pytest.approx(bolt_gait["eigenvalue_change"], rel=1e-9)


def test_the_basin_compares_a_walk_with_the_cycles_point_of_its_phase(
        bolt_setup: Setup, bolt_gait: dict) -> None:
    """From Z*, an odd number of steps ends at the cycle's other point, not at Z*."""
    z, stance = np.array(bolt_gait["fixed_point"]), bolt_gait["stance"]
    cycle = cycle_states(bolt_setup, z, stance)
    assert len(cycle) == 2 and np.array_equal(cycle[0], z)
    assert np.max(np.abs(cycle[1] - z)) > 1e3 * NEWTON_TOLERANCE
    states = tuple(tuple(float(c) for c in s) for s in cycle)
    for steps in (2, 3):
        context = BasinContext(bolt_setup, states, stance, ("torso", "torso_rate"), steps,
                               1e-6)
        row = run_start(context, {"sample": 0, "torso": 0.0, "torso_rate": 0.0})
        assert row["converged"] and row["distance"] <= 1e-9, (steps, row)


def test_a_setup_names_its_robot_through_pickle_and_the_sidecar(
        bolt_setup: Setup, tmp_path: Path) -> None:
    """A worker gets the same robot; ``--resume`` refuses the table of another robot."""
    again = pickle.loads(pickle.dumps(bolt_setup))
    assert again == bolt_setup and hash(again.robot) == hash(BOLT)
    assert again.biped() is bolt_setup.biped()  # loaded once per process
    described = bolt_setup.describe()
    assert described["choice"]["robot"] == "bolt" and described["period"] == 2
    assert described["locked"] == {"FL_HAA": 0.0, "FR_HAA": 0.0}
    table = tmp_path / "m.csv"
    cases = (Case("nominal", 0.0),)
    first = run_sweep(mismatch_sweep(bolt_setup, cases, steps=3), table, InlineExecutor(),
                      progress=False)
    assert first.ran == 1 and first.rows[0]["walks"] == "true"
    assert first.rows[0]["cycle_error"] != ""  # over two steps: walked 3 > period
    resumed = run_sweep(mismatch_sweep(again, cases, steps=3), table, InlineExecutor(),
                        resume=True, progress=False)
    assert resumed.ran == 0 and resumed.skipped == 1
    with pytest.raises(ResultFileError):
        run_sweep(mismatch_sweep(Setup(), cases, steps=3), table, InlineExecutor(),
                  resume=True, progress=False)


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["gait", "--robot", "nope"], "no such robot"),
        (["basin", "--robot", "nope"], "no such robot"),
        (["mismatch", "--robot", "bolt", "--urdf", "x.urdf"], "not both"),
        (["push", "--robot", "bolt", "--lock", "FL_HAA"], "--lock"),
        (["speeds", "--robot", "bolt", "--feet", "FL_FOOT"], "--feet"),
    ],
)
def test_a_bad_robot_is_one_line_and_exit_2(tmp_path: Path, args: list[str],
                                            pattern: str) -> None:
    run_cli("analyze", *args, "--table" if args[0] != "gait" else "--json",
            str(tmp_path / "t.out"), cwd=tmp_path, timeout=20).assert_one_error_line(pattern)


def test_difference_steps_that_disagree_are_reported(tmp_path: Path) -> None:
    """HERON's step map is smooth at h = 1e-6 but not at 1e-5 (the dominant eigenvalue
    −3.04e-2 against −1.58e-2): the command says so, and the JSON's ``eigenvalues_agree``
    follows the change against EIGENVALUE_AGREEMENT; at 1e-7 and 1e-6 they agree."""
    from rabbit_pin.app.analysis.fixed_point import EIGENVALUE_AGREEMENT

    verdicts = {}
    for steps in (("1e-6", "1e-5"), ("1e-7", "1e-6")):
        out = tmp_path / f"heron_{steps[1]}.json"
        r = run_cli("analyze", "gait", "--robot", "heron", "--workers", "2",
                    "--difference-steps", *steps, "--json", str(out), cwd=tmp_path, timeout=120)
        assert r.returncode == 0, r.stderr[-2000:]
        doc = json.loads(out.read_text())
        assert doc["eigenvalues_agree"] == (doc["eigenvalue_change"] <= EIGENVALUE_AGREEMENT)
        assert ("warning: the two difference steps disagree" in r.stdout) != doc[
            "eigenvalues_agree"]
        verdicts[steps] = doc["eigenvalues_agree"]
    assert verdicts == {("1e-6", "1e-5"): False, ("1e-7", "1e-6"): True}
