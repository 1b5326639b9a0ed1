"""The documentation matches the code: its Python snippets run, its numbers are the code's."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from rabbit_pin.app import Walk, walk
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.linear_model import linearize_torso

REPO = Path(__file__).resolve().parent.parent


def python_blocks(path: Path) -> list[str]:
    """The fenced ```python blocks of a Markdown file, in order."""
    return re.findall(r"```python\n(.*?)```", path.read_text(encoding="utf-8"), flags=re.S)


def run_snippet(code: str, cwd: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, object]:
    monkeypatch.chdir(cwd)
    namespace: dict[str, object] = {"__name__": "snippet"}
    exec(compile(code, "snippet", "exec"), namespace)
    return namespace


def test_the_simulator_page_snippet_runs(tmp_path, monkeypatch, capsys) -> None:
    code = python_blocks(REPO / "docs" / "simulator.md")[0]
    ns = run_snippet(code, tmp_path, monkeypatch)
    result = ns["result"]
    assert (tmp_path / "walk.npz").is_file() and (tmp_path / "walk.json").is_file()
    assert "scuff" in capsys.readouterr().out  # what the page says it prints
    from rabbit_pin.sim import load_result

    assert load_result(tmp_path / "walk.npz") == result


def test_the_simulator_package_docstring_runs(tmp_path, monkeypatch) -> None:
    """The quick start of ``rabbit_pin.sim``'s docstring, as a doctest."""
    import doctest

    import rabbit_pin.sim
    from rabbit_pin.sim import load_result

    monkeypatch.chdir(tmp_path)
    (test,) = doctest.DocTestFinder(recurse=False).find(rabbit_pin.sim)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    runner.run(test)
    assert (runner.failures, runner.tries) == (0, 9)
    assert load_result(tmp_path / "walk.npz").failure.kind == "scuff"


def test_the_readme_python_api_snippet_runs(tmp_path, monkeypatch, capsys) -> None:
    readme = REPO / "README.md"
    (code,) = [b for b in python_blocks(readme) if "ChemoriController" in b]
    ns = run_snippet(code, tmp_path, monkeypatch)
    out = capsys.readouterr().out
    assert "failure: None" in out and ns["result"].n_steps == 10  # type: ignore[attr-defined]
    assert (tmp_path / "walk.npz").is_file()


def test_the_readme_says_what_walk_returns(biped) -> None:
    text = (REPO / "README.md").read_text(encoding="utf-8")
    assert "returns a `Walk`" in text
    done = walk(biped, steps=1)
    assert isinstance(done, Walk)
    assert done.summary["status"] == "ok" and done.result.n_steps == 1


def test_the_quoted_absolute_angle_coefficient_is_the_codes(biped) -> None:
    """docs quote a' = 6.532 s^-2; it is what the model gives (and eq. (19) gives)."""
    lin = linearize_torso(BipedDynamics(biped))
    e = np.array([1.0, 1.0, 0.0, 0.0])
    a_abs = (lin.a + lin.L0 @ e) / (1.0 + lin.L2 @ e)
    for page in ("design.md", "conventions.md"):
        text = (REPO / "docs" / page).read_text(encoding="utf-8")
        quoted = re.findall(r"a' = (\d+\.\d+) s⁻²", text)
        assert quoted == [f"{a_abs:.3f}"], (page, quoted)
        assert "6.54" not in text


def test_the_robots_page_quotes_the_codes_torso_models() -> None:
    """docs/robots.md: a, a' and the masses of RABBIT, Bolt and HERON are the model's."""
    from rabbit_pin.robots import load_robot

    text = (REPO / "docs" / "robots.md").read_text(encoding="utf-8")
    e = np.array([1.0, 1.0, 0.0, 0.0])
    quoted = {
        "rabbit": ("| `a` (relative angles) [1/s²] | {a:.2f} |", "| `a'` (absolute hip angles, "
                   "eq. 19) [1/s²] | {ap:.3f} |"),
        "bolt": ("| {a:.2f} |\n| `a l / g`", "| {ap:.3f} |\n| `a' l / g`"),
        "heron": ("`a` = {a:.3f} 1/s²", "`a'` = {ap:.3f} 1/s²"),
    }
    for name, patterns in quoted.items():
        biped = load_robot(name)
        lin = linearize_torso(BipedDynamics(biped))
        a_abs = (lin.a + lin.L0 @ e) / (1.0 + lin.L2 @ e)
        for pattern in patterns:
            assert pattern.format(a=lin.a, ap=a_abs) in text, (name, pattern)
    assert "1.254 kg in all" in text and f"{load_robot('bolt').total_mass:.3f}" == "1.254"


def test_the_readme_quotes_the_codes_bounds() -> None:
    """The bounds the README lists are the constants the code checks."""
    from rabbit_pin.app.walk import MAX_STEPS, MAX_WALK_DURATION
    from rabbit_pin.controller import MEMORY_BUDGET
    from rabbit_pin.gait import MAX_SAMPLES_PER_STEP
    from rabbit_pin.model import MAX_URDF_BYTES
    from rabbit_pin.viewer.frames import MAX_FRAMES

    text = " ".join((REPO / "README.md").read_text(encoding="utf-8").split())
    assert f"at most {MAX_SAMPLES_PER_STEP} controller samples per step" in text
    assert f"against a {MEMORY_BUDGET // 2**30} GiB budget" in text
    assert f"{MAX_STEPS} steps and a time limit of {MAX_WALK_DURATION:.0f} s" in text
    assert f"{MAX_FRAMES:,}".replace(",", " ") + " animation frames" in text
    assert f"a URDF of {MAX_URDF_BYTES // 2**20} MiB" in text


def test_the_readme_quotes_the_walks_reach_line(biped) -> None:
    """The reach line of the README's `rabbit-pin walk` output is the code's, to the digit."""
    from rabbit_pin.app.walk import check_reach
    from rabbit_pin.effort import format_reach
    from rabbit_pin.gait import GaitParameters

    line = format_reach(check_reach(biped, GaitParameters()).as_dict())
    assert line in (REPO / "README.md").read_text(encoding="utf-8").splitlines()
