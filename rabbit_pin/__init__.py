"""rabbit-pin: Chemori's discrete-time walking controller for planar bipeds, on Pinocchio.

The library flows one way: :mod:`~rabbit_pin.model` (URDF → :class:`Biped`) →
:mod:`~rabbit_pin.conventions` → :mod:`~rabbit_pin.dynamics` / :mod:`~rabbit_pin.impact`
→ the controller. It never imports ``sim`` or ``viewer``.
"""

from __future__ import annotations

import os as _os

# Every matrix here is small (at most a few hundred rows): BLAS threads only add latency,
# and on a busy machine a 100 x 100 solve took 90 ms with two OpenBLAS threads against
# 80 us with one. Pin them to one thread unless the user has chosen (set the variables
# before importing numpy to override; processes, not threads, parallelise the sweeps).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")

from .conventions import Z_RELABEL, labeling, pinned_configuration, state_from_z, z_from_state
from .dynamics import BipedDynamics
from .exceptions import RabbitPinError
from .impact import apply_impact, impact_matrices
from .model import Biped, Leg, load_biped
from .resources import urdf_path

__version__ = "0.1.0"

__all__ = [
    "Biped",
    "BipedDynamics",
    "Leg",
    "RabbitPinError",
    "Z_RELABEL",
    "__version__",
    "apply_impact",
    "impact_matrices",
    "labeling",
    "load_biped",
    "pinned_configuration",
    "state_from_z",
    "urdf_path",
    "z_from_state",
]
