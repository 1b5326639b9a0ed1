"""The applied hold's points keep the linearisation they got as the next hold's and as instants.

At sample ``k`` the controller re-linearises a collocation point of the applied hold only
when the measured state or the planned input has moved it more than ``REFRESH_TOLERANCE``
from where it was linearised at sample ``k−1``. Within that, the rows are first order at
the new point and the torso residual is carried there to first order: the QP's answer is
then off the fresh linearisation's by the square of the move.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from rabbit_pin import controller as C
from rabbit_pin.app.walk import walk
from rabbit_pin.gait import GaitParameters

STEP, SAMPLE = 1, 10


@pytest.fixture(scope="module")
def mid_step(biped):
    """A controller, its plan just before the update at (STEP, SAMPLE), and the state there."""
    caught: dict[str, tuple] = {}
    update = C.ChemoriController.update

    def catching(self, k, t, q, v, stance):
        if self._step == STEP and k == SAMPLE and not caught:
            caught["at"] = (self, copy.deepcopy(self._plan), self._z(q, v, stance))
        return update(self, k, t, q, v, stance)

    mp = pytest.MonkeyPatch()
    mp.setattr(C.ChemoriController, "update", catching)
    try:
        walk(biped, GaitParameters(), steps=STEP + 1)
    finally:
        mp.undo()
    return caught["at"]


def _solve(ctl, plan, z, known="kept"):
    """``_solve_sample`` at SAMPLE from a copy of ``plan``; returns ``(x, residual, fresh
    points)``. ``known``: the hold's points linearised before, as the controller keeps them
    (``"kept"``), given (a function of the plan) or none (``None``)."""
    mp = pytest.MonkeyPatch()
    if known is None:
        mp.setattr(C.ChemoriController, "_hold_known", lambda self, p, k: None)
    elif known != "kept":
        mp.setattr(C.ChemoriController, "_hold_known", lambda self, p, k: known(p))
    try:
        p = copy.deepcopy(plan)
        before = ctl.stats.hold_points
        x = ctl._solve_sample(SAMPLE, z, p)
        return x, p.residual[SAMPLE], ctl.stats.hold_points - before
    finally:
        mp.undo()


def _direction():
    """Half of REFRESH_TOLERANCE in every entry of Z, alternating in sign."""
    signs = np.where(np.arange(10) % 2 == 0, 1.0, -1.0)
    return 0.45 * signs * C._REFRESH_ZV[:10]


def _fresh_points(ctl, plan, z):
    """The applied hold's points linearised at its states from ``z`` (the first pass's)."""
    caught = {}
    rows = C.ChemoriController._rows

    def catching(self, k, index, z_, base, v_lin, hold_zv, points, plan_, ahead):
        caught.setdefault("at", (hold_zv.copy(), copy.deepcopy(points)))
        return rows(self, k, index, z_, base, v_lin, hold_zv, points, plan_, ahead)

    mp = pytest.MonkeyPatch()
    mp.setattr(C.ChemoriController, "_rows", catching)
    try:
        _solve(ctl, plan, z, None)
    finally:
        mp.undo()
    return caught["at"]


def test_the_walk_finds_the_hold_linearised_at_the_previous_sample(mid_step):
    ctl, plan, z = mid_step
    known = ctl._hold_known(copy.deepcopy(plan), SAMPLE)
    assert known is not None
    assert known.zv.shape == (ctl.fractions.size, 14)
    # its ends are the instants k and k+1 as stored (rows, residual and all), its interior
    # the next hold's points of sample k-1
    inst = plan.instants
    for end, i in ((0, SAMPLE), (-1, SAMPLE + 1)):
        np.testing.assert_array_equal(known.zv[end], inst.zv[i])
        np.testing.assert_array_equal(known.block.G[end], inst.G[i])
        np.testing.assert_array_equal(known.block.a[end], inst.a[i])
        np.testing.assert_array_equal(known.block.lo[end], inst.lo[i])
        np.testing.assert_array_equal(known.qdd1_zv[end], inst.qdd1_zv[i])
        assert known.qdd1[end] == inst.qdd1[i]
    # the interior points with the input planned for the hold, as its first instant
    assert (known.zv[1:-1, 10:] == known.zv[0, 10:]).all()
    assert ctl._hold_known(copy.deepcopy(plan), SAMPLE + 1) is None  # not that hold's
    # they are the applied hold's points: each within the tolerance of the hold's state
    # and input from the measured state, with the bounds a fresh linearisation gives there
    hold_zv, fresh = _fresh_points(ctl, plan, z)
    assert np.all(np.abs(known.zv - hold_zv) <= C._REFRESH_ZV)
    assert np.abs(known.zv - hold_zv).max() > 0
    np.testing.assert_array_equal(known.block.lo, fresh.block.lo)
    np.testing.assert_array_equal(known.block.hi, fresh.block.hi)
    # so none is linearised anew
    assert _solve(ctl, plan, z)[2] == 0


def test_a_hold_linearised_nearby_is_off_by_the_square_of_the_move(mid_step):
    """Rows and residual linearised at the hold's states from ``Z``, used at ``Z + εd``."""
    ctl, plan, z = mid_step
    _, at_z = _fresh_points(ctl, plan, z)  # the hold linearised at the states from z
    d = _direction()
    dx, dr = [], []
    for eps in (1.0, 0.5, 0.25, 0.125):
        x_old, r_old, fresh = _solve(ctl, plan, z + eps * d, lambda p: copy.deepcopy(at_z))
        assert fresh == 0  # every point within the tolerance: none linearised anew
        x_new, r_new, _ = _solve(ctl, plan, z + eps * d, None)
        dx.append(np.abs(x_old - x_new).max())
        dr.append(abs(r_old - r_new))
    assert dx[0] > 0 and dr[0] > 0
    # halving the move divides the difference by four (first order would give two)
    np.testing.assert_allclose(np.divide(dx[:-1], dx[1:]), 4.0, rtol=0.02)
    np.testing.assert_allclose(np.divide(dr[:-1], dr[1:]), 4.0, rtol=0.02)


def test_a_hold_moved_beyond_the_tolerance_is_linearised_anew(mid_step):
    ctl, plan, z = mid_step
    C_ = ctl.fractions.size
    zz = z + 2.5 * _direction()  # every hold point moves beyond REFRESH_TOLERANCE
    x_kept, r_kept, fresh = _solve(ctl, plan, zz)
    x_anew, r_anew, all_fresh = _solve(ctl, plan, zz, None)
    assert fresh == all_fresh == C_
    # then nothing of the old linearisation is left: the answer is the fresh one's exactly
    np.testing.assert_array_equal(x_kept, x_anew)
    assert r_kept == r_anew


def test_a_hold_whose_planned_input_moved_beyond_the_tolerance_is_linearised_anew(mid_step):
    ctl, plan, z = mid_step
    moved = copy.deepcopy(plan)
    assert moved.V is not None
    moved.V[1] += 2.5 * C.REFRESH_TOLERANCE[2]  # the input planned for hold k, every entry
    x_kept, r_kept, fresh = _solve(ctl, moved, z)
    x_anew, r_anew, _ = _solve(ctl, moved, z, None)
    assert fresh == ctl.fractions.size
    np.testing.assert_array_equal(x_kept, x_anew)
    assert r_kept == r_anew


@pytest.mark.parametrize("how", ["deepcopy", "pickle"])
def test_a_copied_plan_keeps_its_rows_views_of_their_records(mid_step, how):
    """Each point's data is one record row; a copy must keep the arrays views of it, or a
    point replaced in the record (``_replaced``, ``_Instants.store``) would leave them stale."""
    import pickle

    _, plan, _ = mid_step
    p = copy.deepcopy(plan) if how == "deepcopy" else pickle.loads(pickle.dumps(plan))
    inst, known = p.instants, p.ahead[1]
    inst.rows.record[SAMPLE] = 7.0
    known.block.record[0] = 3.0
    for arr in (inst.zv, inst.a, inst.G, inst.lo, inst.hi, inst.qdd1_zv):
        assert np.all(arr[SAMPLE] == 7.0)
    assert inst.qdd1[SAMPLE] == 7.0
    for arr in (known.zv, known.qdd1_zv, known.block.a, known.block.G, known.block.lo):
        assert np.all(arr[0] == 3.0)
    # and the original is untouched
    assert not np.any(plan.instants.zv[SAMPLE] == 7.0)
