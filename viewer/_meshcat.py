"""Lazy import of the optional ``meshcat`` dependency."""

from __future__ import annotations

from types import ModuleType

from rabbit_pin.exceptions import ViewerError

INSTALL_HINT = "pip install 'rabbit-pin[viewer]' (from a clone: pip install '.[viewer]')"


def import_meshcat() -> ModuleType:
    """Import and return ``meshcat``, or raise a :class:`ViewerError` with the install line.

    Returns
    -------
    module
        The ``meshcat`` package.

    Raises
    ------
    ViewerError
        meshcat (or one of its dependencies) is not installed.
    """
    try:
        import meshcat
        import meshcat.animation  # noqa: F401
        import meshcat.geometry  # noqa: F401
        import meshcat.servers.zmqserver  # noqa: F401
    except ImportError as exc:
        raise ViewerError(
            f"the viewer needs meshcat ({exc}); install it with {INSTALL_HINT}"
        ) from None
    return meshcat
