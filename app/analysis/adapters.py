"""Controller adapters that start Chemori's controller in the middle of a walk.

:class:`~rabbit_pin.controller.ChemoriController` treats step 0 as a start *from rest*:
its first input is compared with zero (``plan.v_before``), the robot having been held
still. A step that starts after an impact has no such term. Measured on the default RABBIT
gait, a step started from a mid-walk post-impact state as step 0 lands 1.5e-4 away from
the walk's next post-impact state; started as step 1 it lands 1e-13 away. So the step map,
the basin and the pushes start the controller at step index 1 through
:class:`MidWalkController`.

:class:`ResumedController` continues a controller's current step in a new simulator run
(its sample ``k`` is the controller's ``k + sample_offset``): a walk split at a sample
instant into two runs, with anything done to the state in between. It is the independent
reference of the simulator's own pushes at a sample instant (``tests/test_pushes.py``).
"""

from __future__ import annotations

import numpy as np

from rabbit_pin.controller import ChemoriController


class MidWalkController:
    """A controller whose steps are numbered from ``first_step`` (default 1), not 0.

    It follows the simulator's :class:`~rabbit_pin.sim.controller.Controller` protocol and
    forwards every call, adding ``first_step`` to the step index of ``start_step``.

    Parameters
    ----------
    inner
        The controller (a fresh one: its plan is made from the first state it is given).
    first_step
        The index the simulator's step 0 has for ``inner``; 1 or more reads the start as
        a post-impact state of a walk under way.
    """

    def __init__(self, inner: ChemoriController, first_step: int = 1) -> None:
        self.inner = inner
        self.first_step = int(first_step)
        self.sample_time = inner.sample_time

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Plan the step; step ``step`` of the run is step ``step + first_step`` of the walk."""
        self.inner.start_step(step + self.first_step, t, q, v, stance)

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """The inner controller's sampled update."""
        return self.inner.update(k, t, q, v, stance)

    def torque(
        self, t: float, q: np.ndarray, v: np.ndarray, stance: int, command: np.ndarray
    ) -> np.ndarray:
        """The inner controller's torque law."""
        return self.inner.torque(t, q, v, stance, command)


class ResumedController(MidWalkController):
    """A controller that goes on with the step it was in when a previous run stopped.

    The new run's first ``start_step`` (its step 0) is ignored: the plan made before is
    kept, and the run's samples ``k = 0, 1, …`` of that step are the controller's
    ``k + sample_offset``. Later steps are planned as usual, numbered on from
    ``first_step``. The run must start at a sample instant of the interrupted step.

    Parameters
    ----------
    inner
        The controller, in the middle of a step.
    sample_offset
        The sample of that step at which the new run starts.
    first_step
        The walk's index of the interrupted step.
    """

    def __init__(self, inner: ChemoriController, sample_offset: int, first_step: int) -> None:
        super().__init__(inner, first_step)
        self.sample_offset = int(sample_offset)

    def start_step(self, step: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> None:
        """Keep the plan at the run's step 0; plan later steps."""
        if step > 0:
            self.sample_offset = 0
            super().start_step(step, t, q, v, stance)

    def update(self, k: int, t: float, q: np.ndarray, v: np.ndarray, stance: int) -> np.ndarray:
        """The inner update at the controller's sample ``k + sample_offset``."""
        return self.inner.update(k + self.sample_offset, t, q, v, stance)
