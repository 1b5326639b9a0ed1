"""Ranges of a sweep's parameters: ``START:STOP:COUNT``, checked before any work.

``"-0.2:0.2:9"`` is nine evenly spaced values from −0.2 to 0.2, both included; ``"0.1"``
is the one value 0.1 (as is ``"0.1:0.1:1"``). A range is *empty* when its count is below 1
and *inverted* when its start is above its stop; both are errors, as is a count of 1 with
two different ends, a count above :data:`MAX_COUNT` and a bound that is not a finite number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rabbit_pin.exceptions import ParameterError
from rabbit_pin.validation import require_int, require_number

#: Most values of one range.
MAX_COUNT = 1000
#: Most jobs of one sweep (a grid's cells, or seeded samples).
MAX_JOBS = 100_000


def require_cells(what: str, *ranges: Range) -> int:
    """The number of cells of the grid of ``ranges``; at most :data:`MAX_JOBS`.

    Raises
    ------
    ParameterError
        More cells than :data:`MAX_JOBS` (each a walk: checked before any work).
    """
    cells = math.prod(r.count for r in ranges)
    if cells > MAX_JOBS:
        raise ParameterError(what, " x ".join(str(r.count) for r in ranges),
                             f"a grid of {cells} cells; at most {MAX_JOBS} jobs per sweep")
    return cells


@dataclass(frozen=True)
class Range:
    """``count`` evenly spaced values from ``start`` to ``stop``, both included.

    Raises
    ------
    ParameterError, ParameterTypeError
        Empty, inverted, too long, or not finite (module docstring).
    """

    start: float
    stop: float
    count: int
    name: str = "range"

    def __post_init__(self) -> None:
        start = require_number(self.start, f"{self.name} start")
        stop = require_number(self.stop, f"{self.name} stop")
        count = require_int(self.count, f"{self.name} count")
        text = f"{start:g}:{stop:g}:{count}"
        if count < 1:
            raise ParameterError(self.name, text, "the range is empty: its count must be ≥ 1")
        if count > MAX_COUNT:
            raise ParameterError(self.name, text, f"at most {MAX_COUNT} values")
        if start > stop:
            raise ParameterError(self.name, text, "the range is inverted: start > stop")
        if count == 1 and start != stop:
            raise ParameterError(self.name, text, "one value needs start = stop")
        if count > 1 and start == stop:
            raise ParameterError(self.name, text, "the range is empty: start = stop")
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "stop", stop)
        object.__setattr__(self, "count", count)

    def values(self) -> np.ndarray:
        """The values, ``linspace(start, stop, count)`` rounded to 12 significant digits.

        The rounding makes ``0.1`` of ``-0.2:0.2:5`` the float ``0.1`` (not
        ``0.10000000000000003``), so that the tables' keys read as written.
        """
        return np.array([float(f"{x:.12g}") for x in np.linspace(self.start, self.stop,
                                                                 self.count)])

    def __str__(self) -> str:
        return f"{self.start!r}:{self.stop!r}:{self.count}"


def parse_range(text: str, name: str) -> Range:
    """Read ``START:STOP:COUNT`` (or one number) as a :class:`Range`.

    Raises
    ------
    ParameterError
        A malformed, empty or inverted range.
    """
    parts = str(text).split(":")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        raise ParameterError(name, text, "must be START:STOP:COUNT or one number") from None
    if len(parts) == 1:
        return Range(numbers[0], numbers[0], 1, name)
    if len(parts) != 3 or not numbers[2].is_integer() or not math.isfinite(numbers[2]):
        raise ParameterError(name, text, "must be START:STOP:COUNT with an integer COUNT")
    return Range(numbers[0], numbers[1], int(numbers[2]), name)


def parse_named_range(text: str, name: str) -> tuple[str, Range]:
    """Read ``COMPONENT=START:STOP:COUNT``.

    Raises
    ------
    ParameterError
        No ``=``, or a bad range.
    """
    component, sep, rest = str(text).partition("=")
    if not sep or not component:
        raise ParameterError(name, text, "must be NAME=START:STOP:COUNT")
    return component, parse_range(rest, f"{name} {component}")
