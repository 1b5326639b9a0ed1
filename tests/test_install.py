"""``pip install .`` in a fresh virtual environment installs one name, ``rabbit_pin``.

The repository's folders ``sim/``, ``viewer/`` and ``app/`` install as ``rabbit_pin.sim``,
``rabbit_pin.viewer`` and ``rabbit_pin.app`` (``pyproject.toml``). This test builds and
installs a copy of the source tree into a new virtual environment, outside the source tree
and with a temporary folder as the working directory (so that nothing is imported from
the checkout), and checks that no top-level ``sim``, ``viewer``, ``app`` or
``rabbit_pin_cli`` exists there while the documented imports and the console script work.
It installs the dependencies too (from the configured package index), about 30-60 s.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import venv
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
#: What is not part of the source (caches, environments, build output).
IGNORED = (".git", ".venv", "build", "dist", "*.egg-info", "__pycache__", ".pytest_cache",
           ".mypy_cache", ".ruff_cache", "out")

PROBE = r"""
import importlib.metadata, importlib.util, json
clashes = [n for n in ("sim", "viewer", "app", "rabbit_pin_cli") if importlib.util.find_spec(n)]
from rabbit_pin.sim import simulate
from rabbit_pin import viewer
from rabbit_pin.app import walk
import rabbit_pin
files = importlib.metadata.distribution("rabbit-pin").files or []
top = sorted({f.parts[0] for f in files if f.suffix == ".py"})
print(json.dumps({"clashes": clashes, "top": top, "package": rabbit_pin.__file__}))
"""


@pytest.mark.slow
def test_pip_install_in_a_fresh_venv_installs_one_name(tmp_path: Path) -> None:
    source = tmp_path / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(*IGNORED))
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    work = tmp_path / "elsewhere"
    work.mkdir()

    def run(*args: str, timeout: float) -> subprocess.CompletedProcess[str]:
        return subprocess.run(args, cwd=work, env=env, capture_output=True, text=True,
                              timeout=timeout, check=False)

    install = run(str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check",
                  str(source), timeout=110)
    assert install.returncode == 0, install.stderr[-3000:]

    sim = run(str(python), "-c", "import sim", timeout=30)
    assert sim.returncode != 0 and "No module named 'sim'" in sim.stderr, sim.stderr

    probe = run(str(python), "-c", PROBE, timeout=60)
    assert probe.returncode == 0, probe.stderr[-3000:]
    found = json.loads(probe.stdout)
    assert found["clashes"] == []
    assert found["top"] == ["rabbit_pin"]
    assert Path(found["package"]).is_relative_to(env_dir), found["package"]

    info = run(str(env_dir / "bin" / "rabbit-pin"), "info", timeout=60)
    assert info.returncode == 0 and "total mass: 32.0000 kg" in info.stdout, info.stderr

    # started in the checkout's root, Python imports its rabbit_pin/ folder before the
    # installed package: the documented imports still work (sim/ and app/ found beside it)
    in_root = subprocess.run(
        [str(python), "-c", "from rabbit_pin.sim import simulate\nfrom rabbit_pin.app import walk"
         "\nfrom rabbit_pin import viewer\nimport rabbit_pin.urdf\nimport rabbit_pin.sim as s"
         "\nprint(s.__file__)"],
        cwd=source, env=env, capture_output=True, text=True, timeout=60, check=False)
    assert in_root.returncode == 0, in_root.stderr[-3000:]
    assert Path(in_root.stdout.strip()) == source / "sim" / "__init__.py"
