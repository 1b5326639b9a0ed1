"""Benchmarks of the simulator and the controller (not installed, not tests).

Run ``python -m benchmarks`` from the repository root (see :mod:`benchmarks.__main__`);
``python -m benchmarks.tolerance`` reproduces the tolerance study of ``docs/simulator.md``.

``python -m`` puts the current folder first on ``sys.path``; from the repository root
that would make ``import rabbit_pin`` find the source folder ``rabbit_pin/``, which is
not the installed package (``sim/``, ``viewer/`` and ``app/`` are mapped into it at
install time). The repository root is therefore taken off ``sys.path`` here, before
anything imports ``rabbit_pin``: the benchmarks measure the installed package.
"""

import sys as _sys
from pathlib import Path as _Path

_ROOT = _Path(__file__).resolve().parent.parent
_sys.path[:] = [p for p in _sys.path if _Path(p or ".").resolve() != _ROOT]
