"""Gaits derived from the robot (issue #11): the paper's dimensionless gait at each size."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import asdict, fields

import pytest

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.info import format_gait
from rabbit_pin.scaling import (
    KEPT_FIELDS,
    REFERENCE_LEG_LENGTH,
    SCALED_FIELDS,
    DimensionlessGait,
    derive_gait,
    scale_factors,
)

PAPER = GaitParameters()


def test_the_derived_gait_of_rabbit_is_the_papers_exactly(biped) -> None:
    derived = derive_gait(biped)
    assert derived.gait == PAPER
    assert asdict(derived.gait) == asdict(PAPER)  # field by field, bit for bit
    assert (derived.length_scale, derived.time_scale) == (1.0, 1.0)
    assert biped.leg_length == REFERENCE_LEG_LENGTH
    assert set(derived.derived) == set(SCALED_FIELDS) and derived.given == ()


def test_paper_literal_values(every_biped) -> None:
    paper = derive_gait(every_biped, paper=True)
    assert paper.gait == PAPER and paper.derived == () and paper.paper
    g = paper.gait
    assert (g.speed, g.step_time, g.sample_time, g.impact_velocity) == (0.132, 1.2, 0.05, -0.07)
    assert g.initial_torso_rate == math.radians(6.0)


def test_every_gait_field_has_a_scaling_decision() -> None:
    """A field added to GaitParameters must be scaled or kept on purpose."""
    names = {f.name for f in fields(GaitParameters)}
    assert set(SCALED_FIELDS) | set(KEPT_FIELDS) == names
    assert not set(SCALED_FIELDS) & set(KEPT_FIELDS)


def test_the_dimensionless_gait_is_the_same_at_every_size(every_biped) -> None:
    ref = DimensionlessGait.of(PAPER, REFERENCE_LEG_LENGTH)
    assert ref.step_length == pytest.approx(0.198)
    assert ref.froude == pytest.approx(0.132**2 / (9.81 * 0.8))
    assert ref.samples_per_step == 24
    got = derive_gait(every_biped).dimensionless
    for f in fields(DimensionlessGait):
        assert getattr(got, f.name) == pytest.approx(getattr(ref, f.name), rel=1e-12), f.name


def test_each_field_scales_with_its_units(every_biped) -> None:
    lam, sigma = scale_factors(every_biped.leg_length)
    assert lam == every_biped.leg_length / 0.8 and sigma == pytest.approx(math.sqrt(lam))
    g = derive_gait(every_biped).gait
    assert g.speed == pytest.approx(0.132 * lam / sigma, rel=1e-14)
    assert g.step_time == pytest.approx(1.2 * sigma, rel=1e-14)
    assert g.sample_time == pytest.approx(0.05 * sigma, rel=1e-14)
    assert g.samples_per_step == 24  # tau scales with t_f
    assert g.impact_velocity == pytest.approx(-0.07 * lam / sigma, rel=1e-14)
    assert g.initial_torso_rate == pytest.approx(math.radians(6.0) / sigma, rel=1e-14)
    assert g.swing_clearance == pytest.approx(0.02 * lam, rel=1e-14)  # clearance ∝ l
    assert g.velocity_bound == pytest.approx(3.0 / sigma, rel=1e-14)
    # angles and ratios are kept
    for name in ("knee_flexion", "swing_knee_bump", "initial_knee_flexion", "mu0", "alpha",
                 "range_margin", "torque_margin", "min_normal_force_ratio"):
        assert getattr(g, name) == getattr(PAPER, name), name
    # the cost weights are per second: the cost of (54) per unit of dimensionless time
    assert g.tracking_weight * sigma == pytest.approx(PAPER.tracking_weight, rel=1e-14)
    assert g.torso_weight * sigma == pytest.approx(PAPER.torso_weight, rel=1e-14)
    assert g.input_weight / sigma**3 == pytest.approx(PAPER.input_weight, rel=1e-14)
    assert g.smoothing_weight / sigma**5 == pytest.approx(PAPER.smoothing_weight, rel=1e-14)
    assert g.terminal_position_weight == PAPER.terminal_position_weight
    assert g.terminal_velocity_weight / sigma**2 == pytest.approx(
        PAPER.terminal_velocity_weight, rel=1e-14
    )
    # the collocation points per hold are kept
    assert g.collocation_points == PAPER.collocation_points


def test_the_cost_weights_scale_time_consistently() -> None:
    """Each transient term w·x² dt of (54), with x of units s^-k (k = 0 for angles, 2 for
    v, 3 for its rate) and dt = σ dt̃, is the reference term times σ^(1 - 2k) / w-scale:
    with the scaled weights every term changes by the same factor (σ^0: the terminal
    weight is kept), so the QP makes the same trade-offs at every size."""
    for name, k in (("tracking_weight", 0), ("torso_weight", 0), ("input_weight", 2),
                    ("smoothing_weight", 3)):
        a, b = SCALED_FIELDS[name]
        assert a == 0 and b + 1 - 2 * k == 0, name  # w σ^b · σ^(-2k) · σ = w
    assert SCALED_FIELDS["terminal_velocity_weight"] == (0, 2)  # W σ² · (ė σ⁻¹)² = W ė²


def test_given_values_override_the_derived_ones(every_biped) -> None:
    derived = derive_gait(every_biped, speed=0.1, sample_time=None, swing_clearance=0.0)
    assert derived.gait.speed == 0.1 and derived.gait.swing_clearance == 0.0
    assert derived.given == ("speed", "swing_clearance")
    assert "speed" not in derived.derived and "sample_time" in derived.derived
    paper = derive_gait(every_biped, paper=True, step_time=2.4)
    assert paper.gait.step_time == 2.4 and paper.gait.sample_time == 0.05


def test_a_step_time_given_alone_keeps_a_whole_number_of_samples(every_biped) -> None:
    # t_f = N·τ (eq. 53): with the step time given and the sample time derived, τ is the
    # derived one where it divides t_f, else t_f over the nearest whole number of them
    tau = derive_gait(every_biped).gait.sample_time
    for step_time in (0.8, 1.0, 1.23, 24 * tau * 1.5):
        gait = derive_gait(every_biped, step_time=step_time).gait
        n = step_time / tau
        expected = tau if abs(n - round(n)) <= 1e-9 * n else step_time / round(n)
        assert gait.step_time == step_time and gait.sample_time == expected
        ratio = gait.step_time / gait.sample_time
        assert abs(ratio - round(ratio)) <= 1e-9 * ratio and round(ratio) == round(n)
    # RABBIT's 0.05 s divides its step times: unchanged, bit for bit
    assert derive_gait(every_biped, step_time=24 * tau).gait.sample_time == tau
    # a sample time given is kept, and must divide the step time
    with pytest.raises(ParameterError, match="must be an integer"):
        derive_gait(every_biped, step_time=1.23, sample_time=0.05)
    # the paper's literal gait keeps its τ = 0.05 s
    with pytest.raises(ParameterError, match="must be an integer"):
        derive_gait(every_biped, paper=True, step_time=1.23)
    # at least two samples a step; a bad step time is the gait's to refuse
    assert derive_gait(every_biped, step_time=0.4 * tau).gait.sample_time == 0.2 * tau
    with pytest.raises(ParameterError, match="step_time"):
        derive_gait(every_biped, step_time=-1.0)


def test_a_step_time_given_alone_on_rabbit_and_heron_by_hand(biped, robot_folder) -> None:
    # written out: RABBIT's 0.05 s divides 0.8 s (16 samples, kept bit for bit); 1.23 s is
    # 24.6 of them, so 25 samples of 0.0492 s. HERON's leg is 0.95 m: its derived tau is
    # 0.05·√(0.95/0.8) = 0.054486 s, and 1.2 s is 22.02 of them: 22 samples of 1.2/22 s.
    from conftest import load_robot_named

    assert derive_gait(biped, step_time=0.8).gait.sample_time == 0.05
    assert derive_gait(biped, step_time=1.23).gait.sample_time == pytest.approx(0.0492,
                                                                                rel=1e-15)
    heron = load_robot_named("heron", robot_folder)
    assert heron.leg_length == pytest.approx(0.95, rel=1e-12)
    assert derive_gait(heron).gait.sample_time == pytest.approx(0.05 * math.sqrt(0.95 / 0.8),
                                                                rel=1e-12)
    gait = derive_gait(heron, step_time=1.2).gait
    assert gait.sample_time == pytest.approx(1.2 / 22, rel=1e-15)
    assert gait.samples_per_step == 22


def test_a_derived_value_out_of_range_says_it_was_derived(biped) -> None:
    # a robot 50 times RABBIT's size: its derived clearance (1 m) is beyond the gait's bound
    huge = dataclasses.replace(biped, legs=tuple(
        dataclasses.replace(leg, femur_length=20.0, tibia_length=20.0) for leg in biped.legs))
    assert huge.leg_length == 40.0
    with pytest.raises(ParameterError, match=r"swing_clearance=1\.0: must lie in \[0, 0\.5\) m "
                       r"\(derived: the paper's gait at a leg of 40 m, 50 times the paper's; give "
                       r"it, derive_gait\(biped, swing_clearance=\.\.\.\)"):
        derive_gait(huge)
    assert derive_gait(huge, swing_clearance=0.4).gait.swing_clearance == 0.4


def test_unknown_or_bad_values_are_refused(biped) -> None:
    with pytest.raises(ParameterError, match="no such gait parameter"):
        derive_gait(biped, sped=0.1)
    with pytest.raises(ParameterError, match="impact_velocity"):
        derive_gait(biped, impact_velocity=0.1)


def test_info_and_the_summary_say_what_was_derived(capsys, tmp_path) -> None:
    from rabbit_pin.app.cli import main

    assert main(["info", "--robot", "bolt"]) == 0
    out = capsys.readouterr().out
    assert "gait: the paper's gait scaled to the leg length 0.4000 m" in out
    assert "speed                        0.0933381 m/s    derived" in out
    assert "mu0                                0.6        kept" in out
    assert "locked joints [rad]: FL_HAA = 0, FR_HAA = 0" in out
    js = tmp_path / "w.json"
    assert main(["walk", "--robot", "bolt", "--steps", "1", "--speed", "0.09", "--json",
                 str(js)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("gait derived from the leg length 0.400 m (the paper's gait at this "
                          "size: 12 fields derived; given: speed)")
    source = json.loads(js.read_text())["gait"]["source"]
    assert source["base"] == "derived" and source["given"] == ["speed"]
    assert "step_time" in source["derived"] and "speed" not in source["derived"]
    assert source["leg_length"] == pytest.approx(0.4)
    # the paper's literal gait on Bolt's 0.4 m legs, walked without the reach check (which
    # refuses it: its step is 0.40 of Bolt's leg); exit status 1 would be a failed walk,
    # whose summary is written all the same
    assert main(["walk", "--robot", "bolt", "--steps", "1", "--gait", "paper",
                 "--no-reach-check", "--json", str(js)]) in (0, 1)
    summary = json.loads(js.read_text())
    assert summary["gait"]["speed"] == 0.132 and summary["gait"]["source"]["base"] == "paper"
    assert "the paper's values" in capsys.readouterr().out


def test_format_gait_marks_each_field(every_biped) -> None:
    text = format_gait(derive_gait(every_biped, mu0=0.8))
    rows = {line.split()[0]: line.split()[-1] for line in text.splitlines()[1:-1]}
    assert set(rows) == {f.name for f in fields(GaitParameters)}
    assert rows["mu0"] == "given" and rows["speed"] == "derived"
    assert rows["knee_flexion"] == "kept"


def test_a_gait_with_every_scaled_field_given_is_not_called_the_papers(biped) -> None:
    """Nothing left to derive is not ``--gait paper``: the header and the kept fields say so."""
    from rabbit_pin.scaling import SCALED_FIELDS

    paper = GaitParameters()
    source = derive_gait(biped, **{name: getattr(paper, name) for name in SCALED_FIELDS})
    assert not source.derived and not source.paper
    text = format_gait(source)
    assert "literal values" not in text.splitlines()[0]
    rows = {line.split()[0]: line.split()[-1] for line in text.splitlines()[1:-1]}
    assert rows["knee_flexion"] == "kept"
