"""The hybrid simulator of planar bipeds: swing phases, impacts, relabeling, failures.

Quick start: hold the initial joint angles with a PD law (``tests/test_docs.py`` runs it)

>>> from rabbit_pin import load_biped
>>> from rabbit_pin.sim import PDPosture, pinned_initial_state, simulate
>>> biped = load_biped()
>>> z0 = [0.0, -0.1, -0.3, 0.2, 0.6, 0.0, 0.5, 0.0, 0.0, 0.0]  # Z = (q1, Xc, q̇1, Ẋc)
>>> q0, v0 = pinned_initial_state(biped, z0, stance=0)
>>> controller = PDPosture(biped, z0[1:5])  # kp 300, kd 30
>>> result = simulate(biped, controller, q0, v0, stance=0, duration=12.0)
>>> result.failure.kind, round(result.failure.time, 3)
('scuff', 0.596)
>>> result.save("walk.npz")  # load_result("walk.npz") reads it back, bit for bit

See ``docs/simulator.md``.
"""

from __future__ import annotations

from rabbit_pin.exceptions import IntegrationError

from .controller import Controller
from .controllers import CubicPosture, PDPosture, ZeroTorque
from .failure import FAILURE_KINDS, Failure
from .initial_state import pinned_initial_state
from .options import NOMINAL_STEP_LENGTH, RANGE_POLICIES, TORQUE_POLICIES, SimulationOptions
from .result import StepRecord, WalkResult, load_result
from .simulator import simulate

__all__ = [
    "FAILURE_KINDS",
    "NOMINAL_STEP_LENGTH",
    "RANGE_POLICIES",
    "TORQUE_POLICIES",
    "Controller",
    "CubicPosture",
    "Failure",
    "IntegrationError",
    "PDPosture",
    "SimulationOptions",
    "StepRecord",
    "WalkResult",
    "ZeroTorque",
    "load_result",
    "pinned_initial_state",
    "simulate",
]
