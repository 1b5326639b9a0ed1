"""The paper's section V scenario is the default, pinned: ``GaitParameters()``, the walk that
``rabbit-pin walk`` runs without options, and what ``rabbit-pin walk --help`` says.

The numbers are the paper's (Chemori, section V): ``t_f = 1.2 s``, ``τ = 0.05 s`` (so
``N = 24``), ``v_p = −0.07 m/s``, a mean speed of 0.132 m/s (its ``v_r = −0.132 m/s`` with
the x axis against the walk) and ``(q1, q̇1)₀ = (0, 6°/s)``.
"""

from __future__ import annotations

import importlib
import math

import pytest

from rabbit_pin.app.cli import main
from rabbit_pin.gait import GaitParameters


def test_gait_defaults_are_the_papers() -> None:
    gait = GaitParameters()
    assert gait.step_time == 1.2  # [s]
    assert gait.sample_time == 0.05  # [s]
    assert gait.samples_per_step == 24
    assert gait.impact_velocity == -0.07  # [m/s]
    assert gait.speed == 0.132  # [m/s]
    assert gait.initial_torso_rate == math.radians(6.0)  # [rad/s]
    assert gait.post_impact_speed is None  # derived (docs/design.md), not the mean speed
    assert gait.step_length == pytest.approx(0.132 * 1.2, rel=1e-15)  # [m]


class _Walked(Exception):
    """Raised by the stand-in walk: the gait and steps the command line asked for."""


def test_walk_without_options_walks_the_default_gait(monkeypatch: pytest.MonkeyPatch) -> None:
    """``rabbit-pin walk`` walks 10 steps of exactly ``GaitParameters()`` (bit for bit)."""

    def fake_walk(biped, gait, steps):
        raise _Walked(gait, steps)

    # the module (the package's attribute ``walk`` is the function of the same name)
    monkeypatch.setattr(importlib.import_module("rabbit_pin.app.walk"), "walk", fake_walk)
    for argv in (["walk"], ["walk", "--torso-rate", "6"]):
        with pytest.raises(_Walked) as walked:
            main(argv)
        source, steps = walked.value.args
        # the gait derived for RABBIT is the paper's exactly (rabbit_pin.scaling)
        assert source.gait == GaitParameters(), argv
        assert steps == 10


def test_walk_help_shows_the_defaults(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.setenv("COLUMNS", "200")  # argparse wraps help at the terminal width
    assert main(["walk", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for shown in (
        "--steps STEPS steps to walk (default 10)",
        "--speed SPEED mean speed [m/s] (default: scaled to the robot; 0.132 for RABBIT)",
        "--step-time STEP_TIME t_f [s] (default: scaled to the robot; 1.2 for RABBIT; "
        "alone, with the derived gait, it moves tau to keep a whole number of samples",
        "--sample-time SAMPLE_TIME tau [s] (default: scaled to the robot; 0.05 for RABBIT: "
        "24 samples per step;",
        "--impact-velocity IMPACT_VELOCITY v_p < 0 [m/s] (default: scaled to the robot; "
        "-0.07 for RABBIT)",
        "--torso-rate TORSO_RATE initial torso rate q1dot(0) [deg/s] (default: scaled to "
        "the robot; 6 for RABBIT)",
    ):
        assert shown in text, (shown, text)
