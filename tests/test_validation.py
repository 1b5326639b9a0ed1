"""The argument checkers of ``rabbit_pin.validation``, rule by rule (its module docstring).

A number is a finite real (Python's or NumPy's), never a bool; an integer is an ``int`` or
a NumPy integer, never a bool or a float; a path is a non-empty ``str`` or ``os.PathLike``
without NUL. A wrong type is a ``ParameterTypeError`` (also a ``TypeError``), a wrong value
a ``ParameterError`` (also a ``ValueError``); both name the argument.
"""

from __future__ import annotations

import math
from pathlib import Path, PurePosixPath

import numpy as np
import pytest

from rabbit_pin.exceptions import ParameterError, ParameterTypeError
from rabbit_pin.validation import require_bool, require_int, require_number, require_path


def refused(check, value, error: type[ParameterError], **kwargs) -> ParameterError:
    with pytest.raises(error) as info:
        check(value, "x", **kwargs)
    assert info.value.name == "x"
    assert type(info.value) is error  # a wrong value is not reported as a wrong type
    return info.value


@pytest.mark.parametrize("value", [3, 0.132, np.float32(0.5), np.int64(-2), np.float64(1e300)])
def test_numbers(value) -> None:
    got = require_number(value, "x")
    assert type(got) is float and got == float(value)


@pytest.mark.parametrize("value", [True, False, np.bool_(True), "1.2", None, [1.0], 1j])
def test_not_numbers(value) -> None:
    refused(require_number, value, ParameterTypeError)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float64("nan"), 10**400])
def test_numbers_that_are_not_finite(value) -> None:
    refused(require_number, value, ParameterError)


def test_positive_numbers() -> None:
    assert require_number(5e-324, "x", positive=True) == 5e-324  # the smallest double > 0
    for value in (0.0, -0.0, 0, -1e-300):
        refused(require_number, value, ParameterError, positive=True)
    assert require_number(0.0, "x") == 0.0  # zero is a number when positivity is not asked


def test_integers_and_their_bounds() -> None:
    assert require_int(np.int64(7), "x") == 7 and type(require_int(np.int64(7), "x")) is int
    assert require_int(1, "x", minimum=1, maximum=1) == 1  # both bounds inclusive
    refused(require_int, 0, ParameterError, minimum=1)
    refused(require_int, 3, ParameterError, maximum=2)
    for value in (True, 2.0, np.float64(2.0), "2"):
        refused(require_int, value, ParameterTypeError)


def test_bools() -> None:
    assert require_bool(np.bool_(False), "x") is False and require_bool(True, "x") is True
    for value in (1, 0, "True", None):
        refused(require_bool, value, ParameterTypeError)


def test_paths() -> None:
    assert require_path("walk.npz", "x") == Path("walk.npz")
    assert require_path(PurePosixPath("a/b.html"), "x") == Path("a/b.html")
    for value in ("", "walk\0.npz"):
        refused(require_path, value, ParameterError)
    for value in (7, b"walk.npz", None):
        refused(require_path, value, ParameterTypeError)


def test_the_initial_torso_rate_is_bounded_by_a_turn_a_second(capsys) -> None:
    from rabbit_pin.app.cli import main
    from rabbit_pin.gait import GaitParameters

    assert GaitParameters(initial_torso_rate=-2.0 * math.pi).initial_torso_rate == -2 * math.pi
    for rate in (2.0 * math.pi * (1 + 1e-12), -7.0, 1.7e306):
        with pytest.raises(ParameterError, match=r"initial_torso_rate=.*at most 6.283 rad/s"):
            GaitParameters(initial_torso_rate=rate)
    # the command: one line and exit 2, before anything is computed (it was a traceback)
    assert main(["walk", "--torso-rate", "5000", "--steps", "1"]) == 2
    err = capsys.readouterr().err
    # refused in °/s, the unit of --torso-rate
    assert err.count("\n") == 1 and err.startswith("rabbit-pin: error: --torso-rate=5000.0: "
                                                    "must be at most 360°/s")


def test_resolved_path_follows_links_and_refuses_a_loop_with_the_callers_error(tmp_path):
    from pathlib import Path

    from rabbit_pin.exceptions import ViewerError
    from rabbit_pin.validation import resolved_path

    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to("real")
    got = resolved_path(Path(tmp_path / "link" / "page.html"), ViewerError)
    assert got == (tmp_path / "real" / "page.html").resolve() and got.is_absolute()
    (tmp_path / "loop").symlink_to("loop")
    with pytest.raises(ViewerError, match="loop"):
        resolved_path(tmp_path / "loop", lambda why: ViewerError(f"no: {why}"))
