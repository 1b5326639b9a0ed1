"""The legs' sagittal symmetry and the gait's period (rabbit_pin.symmetry)."""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import load_biped
from rabbit_pin.resources import urdf_path
from rabbit_pin.symmetry import LEG_SYMMETRY_TOLERANCE, leg_symmetry

RIGHT_FEMUR_COM = '<origin xyz="0 0 -0.11" rpy="0 0 0"/>\n      <mass value="6.8"/>'


def _rabbit_with_right_femur_com_x(tmp_path, dx: float):
    text = urdf_path().read_text()
    first = text.index(RIGHT_FEMUR_COM)
    second = text.index(RIGHT_FEMUR_COM, first + 1)  # the right leg's femur comes second
    moved = RIGHT_FEMUR_COM.replace('xyz="0 0 -0.11"', f'xyz="{dx:.12f} 0 -0.11"')
    path = tmp_path / "rabbit_asym.urdf"
    path.write_text(text[:second] + moved + text[second + len(RIGHT_FEMUR_COM):])
    return load_biped(path)


def test_copied_legs_are_the_same_and_bolt_s_are_not(every_biped):
    """RABBIT, Westervelt's example, HERON and the scaled RABBITs have copied legs (exactly
    0); Bolt's upper legs have their COM at x = ±1.377e-5 m, 2.754e-5 m apart, 6.885e-5 of
    its 0.4 m leg: its gait repeats every two steps."""
    s = leg_symmetry(every_biped)
    if every_biped.name == "bolt":
        assert s.asymmetry == pytest.approx(2 * 1.377e-5 / 0.4, rel=1e-9)
        assert s.period == 2
        assert "femur centre of mass x" in s.largest
    else:
        assert s.asymmetry == 0.0, s.largest
        assert s.period == 1 and s.largest == ""


def test_a_moved_thigh_com_is_measured_relative_to_the_leg(tmp_path, biped):
    dx = 4e-3  # [m]
    s = leg_symmetry(_rabbit_with_right_femur_com_x(tmp_path, dx))
    assert s.asymmetry == pytest.approx(dx / biped.leg_length, rel=1e-9)
    assert s.period == 2 and "femur centre of mass x" in s.largest


def test_a_difference_below_the_tolerance_keeps_a_one_step_period(tmp_path, biped):
    dx = 0.1 * LEG_SYMMETRY_TOLERANCE * biped.leg_length
    s = leg_symmetry(_rabbit_with_right_femur_com_x(tmp_path, dx))
    assert 0.0 < s.asymmetry <= LEG_SYMMETRY_TOLERANCE
    assert s.period == 1


def test_cycle_error_is_the_two_norm_of_the_change_over_the_period() -> None:
    """One definition for the walk's summary and the analyses' tables (written out here)."""
    from rabbit_pin.symmetry import cycle_error

    states = [np.zeros(10), np.full(10, 3.0), np.r_[3.0, 4.0, np.zeros(8)]]
    assert cycle_error(states, 1) == pytest.approx(np.sqrt(9.0 * 8 + 1.0 + 0.0))
    assert cycle_error(states, 2) == pytest.approx(5.0)
    assert cycle_error(states[:2], 2) is None and cycle_error([], 1) is None


def _right_leg(old: str, new: str, joints=("right_hip", "right_knee")):
    """``old`` replaced by ``new`` in the right leg's joints (:func:`rabbit_with_limits`)."""
    return {joint: (old, new) for joint in joints}


def test_legs_with_different_effort_limits_have_a_two_step_period(rabbit_with_limits):
    """Identical bodies, one leg's motors weaker: the torque rows of the two stance phases
    differ, so the stride is two different maps (difference 1 − 21/150 of the largest)."""
    s = leg_symmetry(rabbit_with_limits(_right_leg('effort="150"', 'effort="21"')))
    assert s.asymmetry == pytest.approx(1.0 - 21.0 / 150.0, rel=1e-12)
    assert s.period == 2 and "effort limit" in s.largest and "21" in s.largest


def test_legs_with_different_joint_ranges_have_a_two_step_period(rabbit_with_limits):
    s = leg_symmetry(rabbit_with_limits(_right_leg('upper="1.5"', 'upper="1.25"',
                                                   joints=("right_knee",))))
    assert s.asymmetry == pytest.approx(0.25, rel=1e-12)  # [rad], scaled by one radian
    assert s.period == 2 and "knee range upper bound" in s.largest


def test_a_walk_with_one_weak_leg_converges_to_its_two_step_cycle(rabbit_with_limits):
    """The right leg's 21 N·m binds in its stance phases (RABBIT's cycle needs 21.7 N·m at
    the hip): consecutive post-impact states stay 8e-5 apart, while the change over the
    two-step period falls to round-off. The summary's cycle error is the latter."""
    from rabbit_pin.app.walk import walk

    b = rabbit_with_limits(_right_leg('effort="150"', 'effort="21"'))
    summary = walk(b, steps=10).summary
    assert summary["status"] == "ok"
    assert summary["cycle"]["period"] == 2
    last = summary["steps"][-1]
    assert last["step_error"] > 1e-5  # the two maps differ
    assert last["cycle_error"] < 1e-9
    peaks = [s["max_abs_torque"] for s in summary["steps"][-2:]]
    # the weak leg's stance steps stay within its limit less the torque margin
    assert min(peaks) <= 21.0 * (1.0 - GaitParameters().torque_margin) + 1e-9 < max(peaks)
