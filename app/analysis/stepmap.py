r"""The closed-loop step-to-step map ``P(Z⁺) → Z⁺`` and walks from a post-impact state.

One evaluation of :class:`StepMap` simulates one step of the plant from a post-impact
state, under a *fresh* :class:`~rabbit_pin.controller.ChemoriController` started at step
index 1 (:class:`~.adapters.MidWalkController`), and returns the next post-impact state in
the new stance leg's labels. A fresh controller makes every evaluation a function of its
input alone: no solver warm start, no plan and no counter carries over from one call to
the next, so the map is the same on any worker in any order.

The plant and the controller's model are separate (:attr:`StepMap.plant`,
:attr:`StepMap.model`): the controller is always built from the nominal robot, the plant
may be a perturbed copy (the ``plant`` argument; :mod:`.mismatch` walks from rest
instead, with :func:`rabbit_pin.sim.simulate`).

With identical legs (RABBIT, the shipped examples) the map does not depend on which leg
is in stance, and its fixed point is a period-one gait. When the legs differ (Bolt's are not
exact mirror images, :mod:`rabbit_pin.symmetry`) the two steps of a stride are two maps and
the gait repeats every two steps: the return map is ``P₂ = P(stance 1) ∘ P(stance 0)``.
``StepMap(..., period=p)`` is that map, ``p`` steps with alternating stance legs, each
under its own fresh controller, back to the stance leg it started on.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rabbit_pin.controller import ChemoriController
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import Biped
from rabbit_pin.sim import Failure, SimulationOptions, WalkResult, pinned_initial_state, simulate
from rabbit_pin.validation import require_int

from ..walk import time_limit
from .adapters import MidWalkController


@dataclass(frozen=True)
class StepOutcome:
    """One evaluation of the step map.

    Attributes
    ----------
    z
        The next post-impact state (10,) in the new stance leg's labels [rad, rad/s], or
        ``None`` when the step failed.
    duration
        Time from the start to the touchdown (or to the failure) [s].
    step_length
        How far ahead of the stance foot the swing foot touched down [m] (NaN on failure).
    failure
        The simulator's failure record, or ``None``.
    z_pre
        The pre-impact state (10,) in the old stance leg's labels, or ``None``.
    parts
        For a map of several steps (``StepMap(period=p)``), the outcome of each step in
        order (up to the one that failed); empty for one step.
    """

    z: np.ndarray | None
    duration: float
    step_length: float
    failure: Failure | None
    z_pre: np.ndarray | None = None
    parts: tuple[StepOutcome, ...] = ()

    @property
    def steps(self) -> tuple[StepOutcome, ...]:
        """The single steps: :attr:`parts`, or this outcome alone."""
        return self.parts if self.parts else (self,)


def walk_from(
    plant: Biped,
    controller: ChemoriController,
    z: np.ndarray,
    stance: int,
    steps: int,
    options: SimulationOptions,
) -> WalkResult:
    """Simulate ``steps`` steps of ``plant`` from the post-impact state ``z``.

    Parameters
    ----------
    plant
        The simulated robot.
    controller
        A fresh controller (built from the nominal robot); it is started at step index 1.
    z
        Post-impact state (10,) in the labels of ``stance``; the swing foot on or above
        the ground.
    stance
        True index of the stance leg.
    steps
        Number of touchdowns to simulate.
    options
        Simulator options.

    Returns
    -------
    WalkResult
        The simulator's record (``result.failure`` tells whether it walked them all).
    """
    gait = controller.gait
    q0, v0 = pinned_initial_state(plant, z, stance)
    duration = time_limit(gait, steps)  # as a walk from rest is given
    return simulate(
        plant, MidWalkController(controller), q0, v0, stance, duration, options, max_steps=steps
    )


class StepMap:
    """``P``: one closed-loop step from a post-impact state, or ``period`` of them.

    Parameters
    ----------
    model
        The robot the controller is built from (the nominal one).
    gait
        Gait parameters.
    options
        Simulator options.
    plant
        The simulated robot; ``model`` by default.
    stance
        True index of the stance leg of the (first) step (0 or 1).
    period
        Steps per evaluation (module docstring): 1, or 2, the period of a gait whose legs
        differ (:attr:`~.setup.Setup.period`), for its return map.
    """

    def __init__(
        self,
        model: Biped,
        gait: GaitParameters,
        options: SimulationOptions,
        plant: Biped | None = None,
        stance: int = 0,
        period: int = 1,
    ) -> None:
        self.model = model
        self.gait = gait
        self.options = options
        self.plant = model if plant is None else plant
        self.stance = int(stance)
        self.period = require_int(period, "period", minimum=1, maximum=2)
        #: Number of evaluations so far.
        self.evaluations = 0

    def controller(self) -> ChemoriController:
        """A fresh controller of the nominal robot."""
        return ChemoriController(self.model, self.gait)

    def __call__(self, z: np.ndarray) -> StepOutcome:
        """Simulate :attr:`period` steps from ``z`` (10,) and return the outcome."""
        self.evaluations += 1
        if self.period == 1:
            return self._step(z, self.stance)
        parts: list[StepOutcome] = []
        for k in range(self.period):
            out = self._step(z, (self.stance + k) % 2)
            parts.append(out)
            if out.z is None:
                break
            z = out.z
        last = parts[-1]
        duration = float(sum(p.duration for p in parts))
        length = float(sum(p.step_length for p in parts))
        return StepOutcome(last.z, duration, length, last.failure, last.z_pre, tuple(parts))

    def _step(self, z: np.ndarray, stance: int) -> StepOutcome:
        """One step from ``z`` with ``stance`` in stance."""
        result = walk_from(self.plant, self.controller(), z, stance, 1, self.options)
        if result.failure is not None or not result.steps or result.touchdowns.shape[0] < 1:
            duration = result.steps[-1].duration if result.steps else 0.0
            return StepOutcome(None, float(duration), float("nan"), result.failure)
        step = result.steps[0]
        assert step.z_post_impact is not None and step.z_pre_impact is not None
        foot_x0 = float(result.metadata["initial_foot_x"])
        length = float(result.touchdowns[0, 2]) - foot_x0
        return StepOutcome(
            step.z_post_impact.copy(), float(step.duration), length, None, step.z_pre_impact.copy()
        )

    def next_state(self, z: np.ndarray) -> np.ndarray:
        """``P(z)``; NaN (10,) when the step fails."""
        out = self(z)
        return out.z if out.z is not None else np.full(z.shape, np.nan)


__all__ = ["StepMap", "StepOutcome", "walk_from"]
