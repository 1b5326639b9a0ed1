"""Assets shipped inside the package, and those of installed packages it uses.

An installed rabbit-pin (wheel or editable) carries the top-level ``urdf/`` folder as the
package ``rabbit_pin.urdf``. When the library is imported straight from a source checkout
(no install), the same folder is found next to the package, relative to this file.

example-robot-data (a dependency) is found through its installed distribution, and with it
the folder in which ``package://`` mesh names resolve (:func:`package_search_path`).
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from importlib import metadata, resources
from pathlib import Path

#: File name of the built-in RABBIT description.
RABBIT_URDF = "rabbit.urdf"


def urdf_folder() -> Path:
    """Folder of the shipped URDF files."""
    try:
        return Path(str(resources.files("rabbit_pin.urdf"))).resolve()
    except ModuleNotFoundError:
        return (Path(__file__).resolve().parent.parent / "urdf").resolve()


def urdf_path(name: str = RABBIT_URDF) -> Path:
    """Return the path of a URDF shipped with rabbit-pin.

    Parameters
    ----------
    name
        File name inside the package's ``urdf`` folder.

    Returns
    -------
    Path
        An absolute path; the same from an editable install or a wheel.
    """
    return urdf_folder() / name


def shipped_urdfs() -> list[str]:
    """List the URDF files shipped with the package."""
    return sorted(p.name for p in urdf_folder().iterdir() if p.name.endswith(".urdf"))


#: The distribution that ships example-robot-data's URDFs and meshes (a cmeel package).
EXAMPLE_ROBOT_DATA = "example-robot-data"


def example_robot_data_share() -> Path | None:
    """The ``share`` folder of the installed example-robot-data, or ``None``.

    Found through the installed distribution's own file list (``cmeel.prefix/share``
    beside its ``site-packages`` entry), never a fixed absolute path. It is the folder in
    which ``package://example-robot-data/robots/...`` resolves.
    """
    try:
        dist = metadata.distribution(EXAMPLE_ROBOT_DATA)
    except metadata.PackageNotFoundError:
        return None
    share = Path(str(dist.locate_file("cmeel.prefix/share"))).resolve()
    return share if (share / EXAMPLE_ROBOT_DATA).is_dir() else None


def example_robot_data_file(relative: str) -> Path:
    """Path of a file of example-robot-data, relative to its ``robots`` folder.

    Raises
    ------
    URDFError
        example-robot-data is not installed, or has no such file.
    """
    from .exceptions import URDFError

    share = example_robot_data_share()
    if share is None:
        raise URDFError(
            f"example-robot-data:robots/{relative}",
            f"example-robot-data is not installed (pip install {EXAMPLE_ROBOT_DATA})",
        )
    path = share / EXAMPLE_ROBOT_DATA / "robots" / relative
    if not path.is_file():
        raise URDFError(str(path), "the installed example-robot-data has no such file")
    return path


def package_search_path(extra: Iterable[str | Path] = ()) -> list[Path]:
    """Folders in which a ``package://NAME/...`` file name is looked up, in order.

    ``extra`` first (``--package-dir``), then each entry of ``ROS_PACKAGE_PATH``, then the
    installed example-robot-data's ``share`` folder. Only existing folders are kept.
    """
    folders = [Path(p) for p in extra]
    folders += [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    share = example_robot_data_share()
    if share is not None:
        folders.append(share)
    seen: list[Path] = []
    for folder in folders:
        folder = folder.expanduser().resolve()
        if folder.is_dir() and folder not in seen:
            seen.append(folder)
    return seen
