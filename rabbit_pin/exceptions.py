"""The single exception tree of rabbit-pin.

Every error raised on purpose by ``rabbit_pin``, ``sim`` or ``viewer`` derives from
:class:`RabbitPinError`. The command-line interface turns any of them into a one-line
message and exit status 2. Exceptions carry the data that caused them.
"""

from __future__ import annotations

import reprlib
from typing import Any

_REPR = reprlib.Repr()
_REPR.maxstring = 60
_REPR.maxother = 60


def short_repr(value: Any) -> str:
    """``repr(value)`` cut to about 60 characters, so that a message stays one short line."""
    return _REPR.repr(value)


class RabbitPinError(Exception):
    """Root of every error raised on purpose by rabbit-pin."""


# --- model ------------------------------------------------------------------------------


class ModelError(RabbitPinError):
    """The robot description cannot be used."""


class URDFError(ModelError):
    """A URDF file is missing, malformed, unsafe or rejected by a parser.

    Parameters
    ----------
    path
        The file that was being read.
    reason
        What was wrong, and what to do about it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"URDF {path!r}: {reason}")


class NotAPlanarBipedError(ModelError):
    """The kinematic tree is not a planar five-link, four-joint biped."""


class InertialParameterError(ModelError):
    """A mass or inertia is not a finite number, not positive, or physically absurd.

    Parameters
    ----------
    link
        Name of the offending link, or ``None`` when the model as a whole is at fault
        (an ill-conditioned mass matrix).
    reason
        What was wrong with it.
    """

    def __init__(self, link: str | None, reason: str) -> None:
        self.link = link
        self.reason = reason
        super().__init__(f"link {link!r}: {reason}" if link is not None else reason)


# --- parameters and states ----------------------------------------------------------------


class ParameterError(RabbitPinError, ValueError):
    """A parameter is out of its valid range.

    Parameters
    ----------
    name
        The parameter's name.
    value
        The value it was given.
    reason
        The rule it breaks.
    """

    def __init__(self, name: str, value: Any, reason: str) -> None:
        self.name = name
        self.value = value
        self.reason = reason
        super().__init__(f"{name}={short_repr(value)}: {reason}")


class ParameterTypeError(ParameterError, TypeError):
    """An argument has the wrong type (a string where a number is wanted, ``True`` as a speed).

    Raised by the checkers of :mod:`rabbit_pin.validation`; the message names the argument,
    what it got and what it wants.
    """


class StateError(RabbitPinError, ValueError):
    """A state vector has the wrong shape, is not finite, or violates a contact."""


# --- optimisation ------------------------------------------------------------------------


class ProblemError(RabbitPinError, ValueError):
    """A quadratic program was built with inconsistent shapes or values."""


class NoSolutionFound(RabbitPinError):
    """A quadratic program was not solved.

    Parameters
    ----------
    problem
        Short name of the problem (for example ``"final-state (52)"``).
    status
        The solver status, as text.
    detail
        What this means for the caller.
    """

    def __init__(self, problem: str, status: str, detail: str = "") -> None:
        self.problem = problem
        self.status = status
        self.detail = detail
        msg = f"{problem}: no solution ({status})"
        super().__init__(f"{msg}; {detail}" if detail else msg)


class InfeasibleGaitError(RabbitPinError):
    """The requested gait cannot be realised: a named physical condition fails.

    Parameters
    ----------
    condition
        The violated condition, in words (for example ``"friction cone of the impulse"``).
    detail
        Numbers that show by how much.
    """

    def __init__(self, condition: str, detail: str) -> None:
        self.condition = condition
        self.detail = detail
        super().__init__(f"infeasible gait: {condition} ({detail})")


# --- simulation and files ----------------------------------------------------------------


class SimulationInputError(RabbitPinError, ValueError):
    """The simulator was given an invalid initial state, duration, tolerance or controller."""


class SimulationInputTypeError(SimulationInputError, TypeError):
    """The simulator was given an argument of the wrong type (a string as a duration)."""


class IntegrationError(RabbitPinError):
    """The integrator stopped although the state and its derivative were finite.

    This is not an outcome of the walk, so it is raised rather than returned as a
    :class:`rabbit_pin.sim.failure.Failure` (whose ``"non-finite"`` kind is kept for states
    that really are not finite). For the smooth swing-phase dynamics of
    ``rabbit_pin.sim.swing`` it means that the torque law is not smooth in ``(t, q, v)``
    inside a sample interval (it must be a pure, smooth function of its arguments and the
    held command, see ``rabbit_pin.sim.controller``), or that the motion diverges.

    Parameters
    ----------
    t
        Time of the last evaluation of the right-hand side [s].
    step
        Index of the step during which it happened.
    message
        What the integrator reported, with the numbers at ``t``.
    """

    def __init__(self, t: float, step: int, message: str) -> None:
        self.t = t
        self.step = step
        super().__init__(message)


class ControllerOutputError(RabbitPinError):
    """A controller returned a command of the wrong shape or a non-finite value."""


class ResultFileError(RabbitPinError):
    """A file is missing, unreadable, or not a rabbit-pin walk record."""


class RobotMismatchError(ResultFileError):
    """A walk record is not of the robot that would be drawn or used with it.

    Parameters
    ----------
    recorded_path, recorded_sha256
        The URDF the record names, and the SHA-256 of its text when the walk was run.
    given_path, given_sha256
        The URDF found or given now, and the SHA-256 of its text (``None`` if missing).
    reason
        What is wrong and what to do.
    """

    def __init__(
        self,
        recorded_path: str,
        recorded_sha256: str,
        given_path: str,
        given_sha256: str | None,
        reason: str,
    ) -> None:
        self.recorded_path = recorded_path
        self.recorded_sha256 = recorded_sha256
        self.given_path = given_path
        self.given_sha256 = given_sha256
        super().__init__(reason)


class ClusterError(RabbitPinError):
    """A compute cluster for a sweep could not be reached or started (``--dask ADDRESS``)."""


class ViewerError(RabbitPinError):
    """The Meshcat viewer could not be started or an export could not be written."""
