"""One code path for every robot (issue #11): no robot's name anywhere in the code of the
model, the controller or the simulator, and no comparison of a robot's name.

The names may appear in docstrings and comments (where they explain), in the catalogue of
named robots (``rabbit_pin/robots.py``), in the shipped-file names (``resources.py``) and
in the reports (``info.py``, ``check.py``), but in no identifier or string of the code
that models, controls or simulates a robot.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
#: Not model, control or simulation: the catalogue and the reports.
ALLOWED = {"robots.py", "resources.py", "info.py", "check.py"}
FILES = sorted(
    [p for p in (REPO / "rabbit_pin").glob("*.py") if p.name not in ALLOWED]
    + list((REPO / "sim").glob("*.py"))
)
#: Robot names, and the names of their joints and frames that only one robot has.
NAMES = re.compile(
    r"(?<![a-z_])(rabbit|bolt|heron|westervelt|atlas|FL_|FR_|HAA|HFE|KFE|left_|right_)(?![a-z])",
    re.IGNORECASE,
)


def _docstrings(tree: ast.AST) -> set[int]:
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    return ids


def _code_words(path: Path) -> list[tuple[int, str]]:
    """Identifiers and non-docstring strings of a file, with their line numbers."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docs = _docstrings(tree)
    words: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            words.append((node.lineno, node.value))
        elif isinstance(node, ast.Name):
            words.append((node.lineno, node.id))
        elif isinstance(node, ast.Attribute):
            words.append((node.lineno, node.attr))
        elif isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            words.append((node.lineno, node.name))
        elif isinstance(node, ast.alias):
            words.append((node.lineno, node.name))
    return words


def test_the_files_are_the_model_controller_and_simulator() -> None:
    names = {p.name for p in FILES}
    assert {"model.py", "controller.py", "pinned.py", "scaling.py", "simulator.py"} <= names


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_robot_name_in_the_code(path: Path) -> None:
    found = []
    for line, word in _code_words(path):
        cleaned = re.sub(r"rabbit[-_]pin", "", word, flags=re.IGNORECASE)
        if NAMES.search(cleaned):
            found.append((line, word))
    assert not found, f"{path.name}: robot names in code: {found}"


def _name_comparisons(path: Path) -> list[str]:
    """``x.name == ...``, ``x.urdf != ...``, ``robot in (...)``: tests of who the robot is."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Compare):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.Attribute) and side.attr in (
                    "name", "urdf", "torso_name", "foot_frame_name"
                ):
                    found.append(f"{node.lineno}: .{side.attr}")
                if isinstance(side, ast.Name) and side.id in ("robot", "robot_name"):
                    found.append(f"{node.lineno}: {side.id}")
    return found


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_no_comparison_of_the_robot(path: Path) -> None:
    assert _name_comparisons(path) == []


def test_the_checks_find_a_planted_special_case(tmp_path: Path) -> None:
    planted = tmp_path / "planted.py"
    planted.write_text(
        '"""RABBIT in a docstring is fine."""\nif biped.name == "bolt":\n    k = 2\n'
    )
    assert [w for _, w in _code_words(planted) if NAMES.search(w)] == ["bolt"]
    assert _name_comparisons(planted) == ["2: .name"]
