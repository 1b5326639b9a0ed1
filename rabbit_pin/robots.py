"""Named robots: a built-in description, and how it is reduced to a planar biped.

``--robot NAME`` (and :func:`load_robot`) picks one. Each :class:`RobotSpec` says where
its URDF is and what the loader must be told (joints to lock, the foot frames); the model,
the controller and the simulator then treat it as any other URDF (no code knows the
names). The robots:

``rabbit``
    RABBIT, the paper's robot (``urdf/rabbit.urdf``).
``heron``
    A five-link biped of this project's design, with RABBIT's structure and other
    proportions (``urdf/heron.urdf``; its parameters are documented in the file).
``bolt``
    ODRI's Bolt as example-robot-data ships it
    (``robots/bolt_description/robots/bolt.urdf`` of the installed package), reduced to
    the sagittal plane: its hip abduction joints ``FL_HAA`` and ``FR_HAA`` locked at 0,
    the planar base, feet ``FL_FOOT`` and ``FR_FOOT``.

Every other URDF shipped with rabbit-pin is a robot too, by its file name without
``.urdf`` (``westervelt_example``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .exceptions import ParameterError, ParameterTypeError, RabbitPinError
from .model import Biped, load_biped, urdf_file_sha256
from .resources import example_robot_data_file, shipped_urdfs, urdf_path


@dataclass(frozen=True)
class RobotSpec:
    """A built-in robot: its URDF and what the loader needs to be told.

    Attributes
    ----------
    name
        The name ``--robot`` takes.
    summary
        One line on what it is.
    urdf
        Finds the URDF file (it may belong to an installed package).
    locked
        Joints locked at load, ``(name, value)`` [rad].
    feet
        Names of the foot frames, or ``None`` to find them by structure.
    """

    name: str
    summary: str
    urdf: Callable[[], Path]
    locked: tuple[tuple[str, float], ...] = ()
    feet: tuple[str, str] | None = None

    def load(
        self,
        *,
        locked: Mapping[str, float] | None = None,
        feet: Sequence[str] | None = None,
        package_dirs: Sequence[str | Path] = (),
    ) -> Biped:
        """Load the robot; ``locked`` adds to (or changes) its locks, ``feet`` replaces its feet."""
        locks, chosen = self.options(locked, feet)
        return load_biped(self.urdf(), locked=locks, feet=chosen, package_dirs=package_dirs)

    def options(
        self, locked: Mapping[str, float] | None = None, feet: Sequence[str] | None = None
    ) -> tuple[dict[str, float] | None, Sequence[str] | None]:
        """The loader's ``locked`` and ``feet``: its own, ``locked`` added, ``feet`` instead."""
        locks = {**dict(self.locked), **dict(locked or {})}
        return locks or None, feet if feet is not None else self.feet


def _shipped(file_name: str) -> Callable[[], Path]:
    return lambda: urdf_path(file_name)


def _example_robot_data(relative: str) -> Callable[[], Path]:
    return lambda: example_robot_data_file(relative)


#: The named robots (module docstring); shipped URDFs are added by :func:`robots`.
NAMED_ROBOTS: tuple[RobotSpec, ...] = (
    RobotSpec(
        "rabbit", "RABBIT, the paper's five-link biped (32 kg, 0.8 m legs)", _shipped("rabbit.urdf")
    ),
    RobotSpec(
        "heron",
        "a five-link biped of this project's design: heavy torso, long thigh (26 kg, 0.95 m)",
        _shipped("heron.urdf"),
    ),
    RobotSpec(
        "bolt",
        "ODRI Bolt from example-robot-data, HAA joints locked: a 1.25 kg biped, 0.4 m legs",
        _example_robot_data("bolt_description/robots/bolt.urdf"),
        locked=(("FL_HAA", 0.0), ("FR_HAA", 0.0)),
        feet=("FL_FOOT", "FR_FOOT"),
    ),
)


def robots() -> dict[str, RobotSpec]:
    """Every robot ``--robot`` accepts, by name: the named ones and the shipped URDFs."""
    found = {spec.name: spec for spec in NAMED_ROBOTS}
    for file_name in shipped_urdfs():  # a named robot's name is its shipped file's stem
        stem = file_name.removesuffix(".urdf")
        if stem not in found:
            found[stem] = RobotSpec(stem, f"the shipped {file_name}", _shipped(file_name))
    return found


def robot_spec(name: str) -> RobotSpec:
    """The robot called ``name``.

    Raises
    ------
    ParameterTypeError
        ``name`` is not a string.
    ParameterError
        No robot has that name (the message lists them).
    """
    known = robots()
    if not isinstance(name, str):
        raise ParameterTypeError("robot", name, f"must be a robot name (str), got "
                                 f"{type(name).__name__}; the robots: {', '.join(known)}")
    if name not in known:
        raise ParameterError("robot", name, f"no such robot; the robots: {', '.join(known)}")
    return known[name]


def load_robot(
    name: str,
    *,
    locked: Mapping[str, float] | None = None,
    feet: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
) -> Biped:
    """Load the named robot (:func:`robot_spec`), reduced as its spec says.

    Raises
    ------
    ParameterError
        An unknown name.
    RabbitPinError
        What :func:`~rabbit_pin.model.load_biped` raises (an uninstalled example-robot-data
        is a :class:`~rabbit_pin.exceptions.URDFError`).
    """
    return robot_spec(name).load(locked=locked, feet=feet, package_dirs=package_dirs)


@dataclass(frozen=True)
class RobotChoice:
    """Which robot to load and how, in a hashable, picklable form.

    What ``--robot``, ``--urdf``, ``--lock``, ``--feet`` and ``--package-dir`` say.

    Attributes
    ----------
    robot
        A built-in robot's name (:func:`robots`), or ``None``.
    urdf
        Path of a URDF, or ``None`` (with ``robot`` also ``None``: the built-in RABBIT).
    locked
        Joints to lock, ``(name, value)`` pairs [rad] (a mapping ``{name: value}`` is taken
        too); with ``robot`` they add to its own.
    feet
        Names of the two foot frames, or ``None`` (the robot's own, or found by structure).
    package_dirs
        Folders in which ``package://`` mesh names resolve.

    The collections are stored as tuples (of ``str`` for the paths), so that the choice
    stays hashable whatever sequence or mapping was given.

    Raises
    ------
    ParameterError
        Both ``robot`` and ``urdf`` are given.
    ParameterTypeError
        ``locked``, ``feet`` or ``package_dirs`` is not a collection of the kind above.
    """

    robot: str | None = None
    urdf: str | None = None
    locked: tuple[tuple[str, float], ...] = ()
    feet: tuple[str, str] | None = None
    package_dirs: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.robot is not None and self.urdf is not None:
            raise ParameterError("--robot", self.robot, "give a URDF or --robot, not both")
        try:
            pairs = self.locked.items() if isinstance(self.locked, Mapping) else self.locked
            locked = tuple((name, value) for name, value in pairs)  # checked by the loader
            # a string of feet is the loader's to refuse; one folder is a folder, as there
            feet = (self.feet if self.feet is None or isinstance(self.feet, str)
                    else tuple(self.feet))
            given = self.package_dirs
            dirs = tuple(os.fspath(d) for d in
                         ((given,) if isinstance(given, (str, os.PathLike)) else given))
        except (TypeError, ValueError):
            raise ParameterTypeError(
                "RobotChoice", self, "wants locked as (name, value) pairs or a mapping, feet "
                "as two names and package_dirs as paths; got other types"
            ) from None
        object.__setattr__(self, "locked", locked)
        object.__setattr__(self, "feet", feet)
        object.__setattr__(self, "package_dirs", dirs)

    def load(self) -> Biped:
        """Load the robot (:func:`load_robot` or :func:`~rabbit_pin.model.load_biped`).

        Raises
        ------
        RabbitPinError
            An unknown name, or what the loader raises.
        """
        locked = dict(self.locked) or None
        if self.robot is not None:
            return load_robot(self.robot, locked=locked, feet=self.feet,
                              package_dirs=self.package_dirs)
        return load_biped(self.urdf, locked=locked, feet=self.feet,
                          package_dirs=self.package_dirs)

    def describe(self) -> dict[str, object]:
        """JSON-ready fields."""
        return {
            "robot": self.robot,
            "urdf": self.urdf,
            "locked": dict(self.locked),
            "feet": None if self.feet is None else list(self.feet),
            "package_dirs": list(self.package_dirs),
        }


def robot_with_sha256(sha256: str) -> RobotSpec | None:
    """The named robot whose URDF file has this SHA-256 (what walk records carry), if any."""
    for spec in robots().values():
        try:
            path = spec.urdf()
        except RabbitPinError:  # an uninstalled package
            continue
        if urdf_file_sha256(path) == sha256:
            return spec
    return None
