"""Import ``rabbit_pin.sim``, ``.app`` and ``.viewer`` from a source checkout's root.

``pyproject.toml`` installs the folders ``sim/``, ``app/``, ``viewer/`` and ``urdf/``
beside ``rabbit_pin/`` as its subpackages. Python started in the checkout's root imports the
``rabbit_pin/`` folder there, before any installed copy, and would not find them:
:class:`CheckoutFinder`, appended to ``sys.meta_path`` (consulted after every finder
already there), maps exactly those four names to those folders.
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
from collections.abc import Sequence
from types import ModuleType

#: The folders beside ``rabbit_pin/`` that install as its subpackages (``pyproject.toml``).
SUBPACKAGES = ("sim", "app", "viewer", "urdf")


class CheckoutFinder(importlib.abc.MetaPathFinder):
    """Finds ``rabbit_pin.<name>`` in ``<root>/<name>/`` for the names of :data:`SUBPACKAGES`."""

    def __init__(self, root: str) -> None:
        self.root = root
        self._folders = {f"rabbit_pin.{name}": os.path.join(root, name) for name in SUBPACKAGES}

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> importlib.machinery.ModuleSpec | None:
        folder = self._folders.get(fullname)
        if folder is None:
            return None
        return importlib.util.spec_from_file_location(
            fullname, os.path.join(folder, "__init__.py"), submodule_search_locations=[folder]
        )

    @classmethod
    def install(cls, root: str) -> None:
        """Append a finder for ``root`` to ``sys.meta_path`` (once)."""
        if not any(isinstance(f, cls) and f.root == root for f in sys.meta_path):
            sys.meta_path.append(cls(root))
