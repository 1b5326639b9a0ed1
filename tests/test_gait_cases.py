"""The walks of the controller issue: RABBIT with one setting changed at a time.

Each walks 20 steps from rest, and its dense record (every integrator output point, not
the per-step summary) is checked against the bounds the controller enforces along every
hold: ``|λt|/λn ≤ αμ0 + 1e-3``, ``λn ≥ λ_min − 1e-3·m·g``, ``|u| ≤`` the URDF limits and
every joint inside its URDF range; the swing foot never below the ground. Where the gait
has a cycle, the cycle error is below 1e-6 by step 8 and the mean speed within 2 % of the
gait's. Nothing is softened, no fallback is taken and no torque is clipped.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rabbit_pin.app.walk import walk
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped, load_biped
from rabbit_pin.resources import urdf_path

STEPS = 20
#: The torso's inertial block in urdf/rabbit.urdf, edited by the URDF cases.
TORSO = '<origin xyz="0 0 0.24" rpy="0 0 0"/>\n      <mass value="12.0"/>'
TORSO_INERTIA = ('<mass value="12.0"/>\n      <inertia ixx="1.33" ixy="0" ixz="0" iyy="1.33" '
                 'iyz="0" izz="0.10"/>')

#: name -> (gait fields, URDF edit (old, new) or None)
CASES: dict[str, tuple[dict[str, float], tuple[str, str] | None]] = {
    "torso-rate-20": ({"initial_torso_rate": math.radians(-20.0)}, None),
    "torso-rate-10": ({"initial_torso_rate": math.radians(-10.0)}, None),
    "torso-rate0": ({"initial_torso_rate": 0.0}, None),
    "torso-rate+6": ({}, None),
    "torso-rate+20": ({"initial_torso_rate": math.radians(20.0)}, None),
    "step-time0.8": ({"step_time": 0.8}, None),
    "step-time1.0": ({"step_time": 1.0}, None),
    "step-time1.5": ({"step_time": 1.5}, None),
    "speed0.05": ({"speed": 0.05}, None),
    "speed0.10": ({"speed": 0.10}, None),
    "sample-time0.02": ({"sample_time": 0.02}, None),
    "sample-time0.1": ({"sample_time": 0.1}, None),
    "torso-com+2cm": ({}, (TORSO, TORSO.replace('xyz="0 0 0.24"', 'xyz="0.02 0 0.24"'))),
    "torso-com-2cm": ({}, (TORSO, TORSO.replace('xyz="0 0 0.24"', 'xyz="-0.02 0 0.24"'))),
    "torso+20%": ({}, (TORSO_INERTIA, '<mass value="14.4"/>\n      <inertia ixx="1.596" '
                                      'ixy="0" ixz="0" iyy="1.596" iyz="0" izz="0.12"/>')),
}


def _robot(edit: tuple[str, str] | None, folder: Path, name: str) -> Biped:
    if edit is None:
        return load_biped()
    text = urdf_path().read_text()
    old, new = edit
    assert text.count(old) == 1, f"the URDF edit of {name} no longer applies"
    path = folder / f"{name}.urdf"
    path.write_text(text.replace(old, new))
    return load_biped(path)


def check_dense_record(w, gait: GaitParameters, biped: Biped) -> None:
    """The bounds of the controller issue on every recorded point of the walk."""
    r = w.result
    mg = biped.total_mass * biped.gravity
    lam = r.contact_force
    assert np.all(np.isfinite(lam)), "every recorded point has a stance foot"
    ratio = np.abs(lam[:, 1]) / lam[:, 0]
    assert ratio.max() <= gait.alpha * gait.mu0 + 1e-3, ratio.max()
    assert lam[:, 0].min() >= gait.min_normal_force_ratio * mg - 1e-3 * mg, lam[:, 0].min()
    assert np.all(np.abs(r.torque) <= biped.effort_limits), np.abs(r.torque).max(axis=0)
    model = biped.model
    joints = slice(3, model.nq)  # after the planar base (x, z, pitch)
    lower, upper = model.lowerPositionLimit[joints], model.upperPositionLimit[joints]
    q = r.q[:, joints]
    assert np.all(q >= lower) and np.all(q <= upper), (
        np.min(q - lower, axis=0), np.min(upper - q, axis=0))
    assert r.swing_height.min() >= -r.options.ground_tolerance * (1 + 1e-6)


@pytest.mark.parametrize("name", list(CASES))
def test_the_case_walks_20_steps_inside_every_bound(name: str, tmp_path: Path) -> None:
    fields, edit = CASES[name]
    biped = _robot(edit, tmp_path, name)
    gait = GaitParameters(**fields)
    w = walk(biped, gait, steps=STEPS)
    s = w.summary
    assert s["status"] == "ok", s["failure"]
    assert len(s["steps"]) == STEPS
    stats = w.controller.stats
    assert stats.softened == 0 and stats.fallbacks == 0 and stats.saturations == 0, stats
    check_dense_record(w, gait, biped)
    errors = [st["cycle_error"] for st in s["steps"]]
    assert max(errors[8:]) < 1e-6, errors
    assert s["mean_speed"] == pytest.approx(gait.speed, rel=0.02)
