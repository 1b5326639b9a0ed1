"""Meshcat viewer of rabbit-pin walks (optional extra: ``pip install 'rabbit-pin[viewer]'``).

The viewer reads walk records (:class:`WalkTrajectory`) and never the other way round:
nothing in ``rabbit_pin`` imports it. Importing this package does not import meshcat;
the functions that need it raise :class:`~rabbit_pin.exceptions.ViewerError` with the
install line when it is missing.

Public API
----------
:func:`animate`
    Play a walk live in a local Meshcat server (127.0.0.1 only) until Ctrl-C.
:func:`export_html`
    Write one self-contained HTML file that plays the walk offline, on load.
:func:`animation_frames`
    The frame times and configurations of the animation (pure NumPy).
:func:`screenshot_html`
    Render an HTML file to PNG with headless Chromium.
:func:`check_drawable`
    Check, before a walk, that its robot can be drawn (meshcat installed, meshes found).
:func:`finite_prefix`
    A record up to its last finite configuration (a walk that failed as non-finite).
:mod:`demo`
    ``viewer.demo.scripted_walk(biped)``: a scripted kinematic walk, to try the viewer.
"""

from __future__ import annotations

from rabbit_pin.model import Biped

from . import demo  # numpy and pinocchio only, already imported: viewer.demo.scripted_walk
from .browser import find_chromium, screenshot_html
from .frames import DEFAULT_FPS, MAX_FRAMES, AnimationFrames, frame_count, sample_configurations
from .html import export_html, external_urls, walk_html
from .player import animate
from .server import MeshcatServer
from .trajectory import CheckedTrajectory, WalkTrajectory, check_trajectory, finite_prefix

__all__ = [
    "DEFAULT_FPS",
    "MAX_FRAMES",
    "AnimationFrames",
    "CheckedTrajectory",
    "MeshcatServer",
    "WalkTrajectory",
    "animate",
    "animation_frames",
    "check_drawable",
    "check_trajectory",
    "demo",
    "export_html",
    "external_urls",
    "find_chromium",
    "finite_prefix",
    "frame_count",
    "sample_configurations",
    "screenshot_html",
    "walk_html",
]


def animation_frames(
    result: WalkTrajectory, rate: float = 1.0, fps: float = DEFAULT_FPS, nq: int = 7
) -> AnimationFrames:
    """Compute the frame times and configurations of the animation of a walk.

    Frame ``k`` is displayed ``k / fps`` seconds after the start and shows the walk at
    ``t0 + k · rate / fps``; there are ``floor(duration · fps / rate) + 1`` frames. ``q`` is
    interpolated linearly between samples and takes the post-impact sample at a repeated
    time (see :mod:`rabbit_pin.viewer.frames`).

    Parameters
    ----------
    result
        The walk record.
    rate
        Playback factor: 1 is real time, 2 twice as fast.
    fps
        Display rate [frames/s].
    nq
        Configuration size of the model (7 for the planar biped).

    Returns
    -------
    AnimationFrames
        ``times`` [s], ``q`` and ``stance_leg``, one row per frame.
    """
    from .frames import compute_frames

    return compute_frames(check_trajectory(result, nq), rate=rate, fps=fps)


def check_drawable(biped: Biped) -> None:
    """Check that ``biped`` can be drawn: meshcat is installed and its visuals are readable.

    Call it before an expensive walk that will be shown, so that a missing mesh file is
    reported at once rather than after the walk.

    Parameters
    ----------
    biped
        The loaded biped.

    Raises
    ------
    ViewerError
        meshcat is missing, or a ``<visual>`` element cannot be read (a missing mesh).
    """
    from rabbit_pin.validation import require_biped

    from ._meshcat import import_meshcat
    from .geometry import visual_model

    import_meshcat()
    visual_model(require_biped(biped))
