"""Benchmarks of the simulator and the controller (not installed, not tests).

Run ``python -m benchmarks`` from the repository root (see :mod:`benchmarks.__main__`);
``python -m benchmarks.tolerance`` reproduces the tolerance study of ``docs/simulator.md``.
"""
