"""rabbit-pin: Chemori's discrete-time walking controller for planar bipeds, on Pinocchio.

The library flows one way: :mod:`~rabbit_pin.model` (URDF → :class:`Biped`) →
:mod:`~rabbit_pin.conventions` → :mod:`~rabbit_pin.dynamics` / :mod:`~rabbit_pin.impact`
→ the controller. It never imports ``sim`` or ``viewer``.
"""

from __future__ import annotations

import importlib as _importlib
import os as _os
import sys as _sys
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

# Every matrix here is small (at most a few hundred rows): BLAS threads only add latency,
# and on a busy machine a 100 x 100 solve took 90 ms with two OpenBLAS threads against
# 80 us with one. Pin them to one thread unless the user has chosen (set the variables to
# override; processes, not threads, parallelise the sweeps). One thread also makes the
# results independent of the machine's core count: a threaded BLAS splits its sums
# differently, and the walks then differ in the last digits (1e-13 on a mean speed).
_BLAS_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
_chosen = any(_var in _os.environ for _var in _BLAS_VARIABLES)
for _var in _BLAS_VARIABLES:
    _os.environ.setdefault(_var, "1")
if not _chosen and "numpy" in _sys.modules:
    # numpy came first (imported by the user, pytest or dask.distributed): its BLAS has
    # read the variables already, so its thread pool is limited at run time instead
    from threadpoolctl import threadpool_limits as _threadpool_limits

    _threadpool_limits(1, user_api="blas")

# Started in a source checkout's root, Python finds this folder before the installed
# package, and the subpackages pyproject.toml maps into it from beside it (sim/, app/,
# viewer/, urdf/) would not be found: a finder consulted after every other one (an
# editable install's own finder, or an installed package, answers first) maps them there.
_root = _os.path.dirname(_os.path.dirname(_os.path.abspath(__file__)))
if (_os.path.isfile(_os.path.join(_root, "pyproject.toml"))
        and _os.path.isfile(_os.path.join(_root, "sim", "simulator.py"))
        and not _os.path.isdir(_os.path.join(_root, "rabbit_pin", "sim"))):
    from ._checkout import CheckoutFinder as _CheckoutFinder

    _CheckoutFinder.install(_root)

# The public names load on first use (PEP 562), so that ``import rabbit_pin`` and the
# ``rabbit-pin`` command's first lines (rabbit_pin._entry) import nothing heavy: a Ctrl-C
# during Pinocchio's import is then the command's to report, not a traceback's.
_EXPORTS = {
    "Z_RELABEL": "conventions",
    "labeling": "conventions",
    "pinned_configuration": "conventions",
    "state_from_z": "conventions",
    "z_from_state": "conventions",
    "BipedDynamics": "dynamics",
    "RabbitPinError": "exceptions",
    "apply_impact": "impact",
    "impact_matrices": "impact",
    "Biped": "model",
    "Leg": "model",
    "load_biped": "model",
    "urdf_path": "resources",
}

#: The submodules ``import rabbit_pin`` used to load (attributes on first use).
_SUBMODULES = frozenset(_EXPORTS.values())

if _TYPE_CHECKING:
    from .conventions import Z_RELABEL, labeling, pinned_configuration, state_from_z, z_from_state
    from .dynamics import BipedDynamics
    from .exceptions import RabbitPinError
    from .impact import apply_impact, impact_matrices
    from .model import Biped, Leg, load_biped
    from .resources import urdf_path


def __getattr__(name: str) -> _Any:
    module = _EXPORTS.get(name)
    if module is not None:
        value = getattr(_importlib.import_module(f".{module}", __name__), name)
        globals()[name] = value  # the next lookup is a plain attribute
        return value
    if name in _SUBMODULES:  # rabbit_pin.model after a bare ``import rabbit_pin``, as before
        return _importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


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
