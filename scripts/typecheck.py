"""Run mypy on the package as it installs (``rabbit_pin`` with ``sim/``, ``viewer/``, ``app/``).

The benchmark suite (``benchmarks/``) is checked with it.

The repository keeps ``sim/``, ``viewer/`` and ``app/`` as top-level folders and
``pyproject.toml`` installs them as ``rabbit_pin.sim``, ``rabbit_pin.viewer`` and
``rabbit_pin.app`` (package-dir mapping). mypy cannot follow that mapping, so this script
builds the installed layout from symlinks in a temporary folder and checks it there; error
locations are reported as paths of the repository.

Run: ``python scripts/typecheck.py`` (exit status of mypy).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: Installed sub-package -> repository folder (as in pyproject.toml).
MAPPED = {"sim": "sim", "viewer": "viewer", "app": "app"}


def main() -> int:
    """Type-check the staged package; return mypy's exit status."""
    with tempfile.TemporaryDirectory() as tmp:
        pkg = Path(tmp) / "rabbit_pin"
        pkg.mkdir()
        for path in (REPO / "rabbit_pin").glob("*.py"):
            (pkg / path.name).symlink_to(path)
        for name, folder in MAPPED.items():
            (pkg / name).symlink_to(REPO / folder, target_is_directory=True)
        # the benchmark suite too (it imports the package as installed)
        (Path(tmp) / "benchmarks").symlink_to(REPO / "benchmarks", target_is_directory=True)
        cmd = [sys.executable, "-m", "mypy", "--config-file", str(REPO / "pyproject.toml"),
               "-p", "rabbit_pin", "-p", "benchmarks"]
        proc = subprocess.run(cmd, cwd=tmp, capture_output=True, text=True,
                              env={**os.environ, "MYPYPATH": tmp})
        out = proc.stdout.replace(f"rabbit_pin{os.sep}", "")
        for name, folder in MAPPED.items():
            out = out.replace(f"{name}{os.sep}", f"{folder}{os.sep}")
        sys.stdout.write(out)
        sys.stderr.write(proc.stderr)
        return proc.returncode


if __name__ == "__main__":
    sys.exit(main())
