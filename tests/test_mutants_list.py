"""The mutation list of ``scripts/mutants.py`` applies to today's code.

Every mutation's original text must occur exactly once in its file, or the script stops
(and the mutation score means nothing): a change to the code that moves such a line must
update the list in the same commit. This runs the script's own check, without mutating.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _mutants_module():
    spec = importlib.util.spec_from_file_location("rabbit_pin_mutants", REPO / "scripts" /
                                                  "mutants.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses need the module registered
    spec.loader.exec_module(module)
    return module


def test_every_mutation_applies_exactly_once() -> None:
    mutants = _mutants_module()
    every = tuple(mutants.MUTATIONS) + tuple(mutants.LEAD_MUTATIONS)
    assert len(every) >= 90
    mutants.check_applies(every, REPO)  # raises, naming each one that does not apply
    for m in every:  # and each names test files that exist
        assert m.tests and all((REPO / t.split("::")[0]).is_file() for t in m.tests), m.name
