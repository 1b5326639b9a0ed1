"""One checker per idea: the argument checks of every public entry point.

Each checker takes the value and the argument's name and either returns the value in its
canonical type or raises a :class:`~rabbit_pin.exceptions.ParameterError` whose message
names the argument, what it got and what it wants: :class:`ParameterTypeError` (also a
``TypeError``) for a wrong type, :class:`ParameterError` (also a ``ValueError``) for a
wrong value.

The rules:

* a *number* is a finite real: ``int``, ``float`` and NumPy's integer and floating
  scalars (``np.float32(0.132)`` is a number). ``bool`` and ``np.bool_`` are not numbers,
  although Python lets ``True`` take part in arithmetic;
* an *integer* is an ``int`` or a NumPy integer scalar, never a ``bool`` and never a
  float, even one with an integral value;
* a *path* is a ``str`` or an ``os.PathLike``.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from .exceptions import ParameterError, ParameterTypeError

if TYPE_CHECKING:  # the checkers of the library's own types import them lazily
    from .gait import GaitParameters
    from .model import Biped

T = TypeVar("T")


def _type_name(value: Any) -> str:
    return type(value).__name__


def _is_bool(value: Any) -> bool:
    return isinstance(value, (bool, np.bool_))


def require_number(value: Any, name: str, unit: str = "", *, positive: bool = False) -> float:
    """Return ``value`` as a ``float`` if it is a finite real number (and ``> 0``).

    Parameters
    ----------
    value
        What the caller passed.
    name
        The argument's name, for the message.
    unit
        Its unit, for the message (for example ``"[m/s]"``).
    positive
        Also require ``value > 0``.

    Returns
    -------
    float
        ``float(value)``.

    Raises
    ------
    ParameterTypeError
        ``value`` is not a real number, or is a ``bool``.
    ParameterError
        ``value`` is NaN or infinite, or not positive when ``positive`` is set.
    """
    wants = f"a finite number{' > 0' if positive else ''}{' ' + unit if unit else ''}"
    if _is_bool(value) or not isinstance(value, numbers.Real):
        raise ParameterTypeError(name, value, f"must be {wants}, got {_type_name(value)}")
    try:
        number = float(value)
    except (OverflowError, ValueError):
        number = math.inf
    if not math.isfinite(number):
        raise ParameterError(name, value, f"must be {wants}")
    if positive and not number > 0.0:
        raise ParameterError(name, value, f"must be {wants}")
    return number


def require_numbers(
    value: Any, name: str, size: int, unit: str = "", *, nonnegative: bool = False
) -> tuple[float, ...]:
    """Return ``value`` as a tuple of ``size`` floats if it is a sequence of finite numbers.

    Each entry is checked by :func:`require_number` as ``name[i]``.

    Parameters
    ----------
    value
        A list, tuple or 1-D NumPy array.
    name
        The argument's name, for the message.
    size
        How many numbers it must hold.
    unit
        Their unit, for the message.
    nonnegative
        Also require every entry ``≥ 0``.

    Raises
    ------
    ParameterTypeError
        Not a sequence (a string, a number), or an entry that is not a number.
    ParameterError
        Another length, an entry that is not finite, or a negative one with
        ``nonnegative``.
    """
    wants = f"{size} finite numbers{' ≥ 0' if nonnegative else ''}{' ' + unit if unit else ''}"
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise ParameterTypeError(name, value, f"must be {wants}, got {_type_name(value)}")
    if len(value) != size:
        raise ParameterError(name, value, f"must be {wants}, got {len(value)}")
    numbers = tuple(require_number(x, f"{name}[{i}]", unit) for i, x in enumerate(value))
    if nonnegative and any(x < 0.0 for x in numbers):
        i = next(i for i, x in enumerate(numbers) if x < 0.0)
        raise ParameterError(f"{name}[{i}]", numbers[i], f"must be ≥ 0{' ' + unit if unit else ''}")
    return numbers


def require_bool(value: Any, name: str) -> bool:
    """Return ``value`` as a ``bool`` if it is one (Python's or NumPy's); a number is not.

    Raises
    ------
    ParameterTypeError
        If it is anything else.
    """
    if not _is_bool(value):
        raise ParameterTypeError(name, value, f"must be True or False, got {_type_name(value)}")
    return bool(value)


def require_int(
    value: Any, name: str, *, minimum: int | None = None, maximum: int | None = None
) -> int:
    """Return ``value`` as an ``int`` if it is an integer within ``[minimum, maximum]``.

    Parameters
    ----------
    value
        What the caller passed.
    name
        The argument's name, for the message.
    minimum, maximum
        Inclusive bounds; ``None`` for none.

    Returns
    -------
    int
        ``int(value)``.

    Raises
    ------
    ParameterTypeError
        ``value`` is not an ``int`` or a NumPy integer (a ``bool`` or a float is not).
    ParameterError
        ``value`` is out of the bounds.
    """
    if _is_bool(value) or not isinstance(value, numbers.Integral):
        raise ParameterTypeError(name, value, f"must be an integer, got {_type_name(value)}")
    number = int(value)
    if minimum is not None and number < minimum:
        raise ParameterError(name, value, f"must be at least {minimum}")
    if maximum is not None and number > maximum:
        raise ParameterError(name, value, f"must be at most {maximum}")
    return number


def require_instance(value: Any, name: str, cls: type[T], hint: str = "") -> T:
    """Return ``value`` if it is an instance of ``cls``; otherwise raise.

    Parameters
    ----------
    value
        What the caller passed.
    name
        The argument's name, for the message.
    cls
        The wanted type.
    hint
        How to make one (for example ``"from rabbit_pin.load_biped()"``).

    Raises
    ------
    ParameterTypeError
        ``value`` is not a ``cls``.
    """
    if not isinstance(value, cls):
        how = f" ({hint})" if hint else ""
        raise ParameterTypeError(
            name, value, f"must be a {cls.__name__}{how}, got {_type_name(value)}"
        )
    return value


def require_biped(value: Any, name: str = "biped") -> Biped:
    """Return ``value`` if it is a :class:`~rabbit_pin.model.Biped`; otherwise raise.

    Raises
    ------
    ParameterTypeError
        It is something else (a path, a string, a dict).
    """
    from .model import Biped

    return require_instance(value, name, Biped, "from rabbit_pin.load_biped(urdf)")


def require_gait(value: Any, name: str = "gait") -> GaitParameters:
    """Return ``value`` if it is a :class:`~rabbit_pin.gait.GaitParameters`; otherwise raise.

    Raises
    ------
    ParameterTypeError
        It is something else (for example a ``dict``: use ``GaitParameters(**values)``).
    """
    from .gait import GaitParameters

    return require_instance(value, name, GaitParameters, "GaitParameters(**values)")


def resolved_path(path: Path, refuse: Callable[[str], Exception]) -> Path:
    """``path`` made absolute, its links followed (``~`` expanded).

    A link loop or an unreadable component raises ``refuse(reason)``: each caller's own
    error type and message (a viewer's, a result file's).
    """
    try:
        return path.expanduser().resolve()
    except (OSError, RuntimeError) as exc:  # Python < 3.13 raises RuntimeError on a loop
        raise refuse(str(exc)) from None


def require_path(value: Any, name: str) -> Path:
    """Return ``value`` as a :class:`~pathlib.Path` if it is a ``str`` or ``os.PathLike``.

    Raises
    ------
    ParameterTypeError
        It is something else (a number, a list, bytes).
    ParameterError
        It is empty, holds a NUL character, or is XML text (it starts with ``<``).
    """
    if isinstance(value, (str, os.PathLike)):
        path = Path(value)
        # the text as given: Path("") is Path("."), so str(path) is never empty
        if not os.fspath(value) or "\0" in str(path):
            raise ParameterError(name, value, "must be a non-empty path without NUL characters")
        if isinstance(value, str) and value.lstrip().startswith("<"):
            raise ParameterError(name, value, "is XML text, not a path: write it to a file "
                                 "and give the file's path")
        return path
    raise ParameterTypeError(
        name, value, f"must be a path (str or os.PathLike), got {_type_name(value)}"
    )
