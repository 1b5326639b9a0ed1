"""The legs' sagittal symmetry and the gait's period (rabbit_pin.symmetry)."""

from __future__ import annotations

import numpy as np
import pytest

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
