"""The fast integration path keeps the accuracy: the default walk against a tight reference.

The reference is the same walk integrated by ``scipy.integrate.DOP853`` at
``rtol = atol = 1e-12``, restarted from scratch at every controller sample
(``SimulationOptions(integrator="scipy-dop853")``): an independent stepping
implementation. Both are closed-loop runs of the paper's controller, so they agree only
as well as the controller's QP, fed states that differ by the integration error, lets
them (≈ 5e-11 s and 3e-10 measured, see docs/simulator.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from rabbit_pin import load_biped
from rabbit_pin.app import walk
from rabbit_pin.app.walk import simulation_options
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.gait import GaitParameters

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def walks():
    biped, gait = load_biped(), GaitParameters()
    fast = walk(biped, gait, steps=10)
    reference = walk(
        biped,
        gait,
        steps=10,
        options=simulation_options(gait, tolerance=1e-12, integrator="scipy-dop853"),
    )
    return biped, gait, fast, reference


def test_fast_path_is_the_default(walks):
    _, _, fast, reference = walks
    opts = fast.result.options
    assert opts.integrator == "dop853" and opts.tolerance == 1e-10
    assert reference.result.metadata["integrator"]["name"] == "scipy-dop853"


def test_touchdowns_and_post_impact_states_match_the_reference(walks):
    _, _, fast, reference = walks
    assert fast.succeeded and reference.succeeded
    a, b = fast.result, reference.result
    assert a.n_steps == b.n_steps == 10
    dt = np.max(np.abs(a.touchdowns[:, 0] - b.touchdowns[:, 0]))
    dx = np.max(np.abs(a.touchdowns[:, 2] - b.touchdowns[:, 2]))
    z_fast = np.array([s.z_post_impact for s in a.steps if s.ended_by_impact])
    z_ref = np.array([s.z_post_impact for s in b.steps if s.ended_by_impact])
    dz = np.max(np.abs(z_fast - z_ref))
    ev_a, ev_b = (r.metadata["integrator"]["model_evaluations"] for r in (a, b))
    print(
        f"touchdown times {dt:.1e} s, touchdown x {dx:.1e} m, post-impact Z {dz:.1e}; "
        f"evaluations {ev_a} (fast) vs {ev_b} (reference)"
    )
    assert dt <= 1e-9
    assert dx <= 1e-9
    assert dz <= 1e-8
    assert ev_a < ev_b


def test_fast_walk_is_physical(walks):
    """Feasible torques and contact forces, no foot through the ground, every step done."""
    biped, gait, fast, _ = walks
    res = fast.result
    dyn = BipedDynamics(biped)
    assert res.failure is None and res.metadata["stop_reason"] == "max_steps"
    # torques within the effort limits, at every sample
    assert np.all(np.abs(res.torque) <= biped.effort_limits + 1e-9)
    # the stance foot pushes (λn > 0) inside the friction cone, at every sample
    lam_n, lam_t = res.contact_force[:, 0], res.contact_force[:, 1]
    assert np.all(lam_n > 0)
    assert np.all(np.abs(lam_t) <= gait.mu0 * lam_n)
    # neither foot below the ground (the stance foot exactly on it, the swing foot above)
    for leg in (0, 1):
        heights = np.array([dyn.foot_position(q, leg)[1] for q in res.q])
        assert heights.min() >= -1e-12, leg
    assert res.swing_height.min() >= -1e-12
    # every touchdown at ground level, ahead of the previous stance foot
    assert np.all(np.abs(res.touchdowns[:, 3]) <= 1e-12)
    assert np.all(np.diff(np.r_[res.metadata["initial_foot_x"], res.touchdowns[:, 2]]) > 0)
