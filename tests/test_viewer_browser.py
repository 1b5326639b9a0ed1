"""The exported HTML in a real headless Chromium: the robot is drawn and the walk plays."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from rabbit_pin import viewer
from rabbit_pin.model import load_biped
from rabbit_pin.viewer.demo import scripted_walk

pytest.importorskip("meshcat")
image = pytest.importorskip("matplotlib.image")

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        shutil.which("chromium") is None,
        reason="headless Chromium not installed (apt-get install chromium)",
    ),
]

WIDTH, HEIGHT = 800, 450  # [px]


def _masks(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = (b > 0.55) & (r < 0.4) & (g < 0.6)  # leg 0 (URDF "left_blue")
    red = (r > 0.55) & (g < 0.4) & (b < 0.4)  # leg 1 (URDF "right_red")
    return blue, red


def test_exported_walk_draws_and_plays(tmp_path: Path) -> None:
    biped = load_biped()
    walk = scripted_walk(biped, n_steps=4, step_period=0.5)
    html = viewer.export_html(biped, walk, tmp_path / "walk.html")
    chromium = shutil.which("chromium")
    shots = []
    for name, ms in (("start", 300), ("later", 1400)):
        png = viewer.screenshot_html(
            html,
            tmp_path / f"{name}.png",
            width=WIDTH,
            height=HEIGHT,
            virtual_time_ms=ms,
            timeout=40.0,
            chromium=chromium,
        )
        rgb = np.asarray(image.imread(png))[..., :3].astype(float)
        assert rgb.shape == (HEIGHT, WIDTH, 3)
        shots.append(rgb)

    for name, rgb in zip(("start", "later"), shots, strict=True):
        # Plain white background in the upper-left corner (away from the controls).
        np.testing.assert_allclose(rgb[:20, :20], 1.0, atol=0.02, err_msg=f"{name}: background")
        # The robot is centred: both leg colours appear in the middle of the view, and
        # nowhere near the left and right edges.
        blue, red = _masks(rgb)
        rows, cols = slice(HEIGHT // 5, 4 * HEIGHT // 5), slice(WIDTH // 3, 2 * WIDTH // 3)
        assert blue[rows, cols].sum() > 100, f"{name}: leg 0 (blue) not drawn at the centre"
        assert red[rows, cols].sum() > 100, f"{name}: leg 1 (red) not drawn at the centre"
        legs = blue | red
        assert legs[:, : WIDTH // 5].sum() < 20 and legs[:, -WIDTH // 5 :].sum() < 20

    # The animation has advanced: the legs moved between the two screenshots.
    changed = np.abs(shots[0] - shots[1]).max(axis=2) > 0.2
    assert changed.sum() > 500, f"only {changed.sum()} pixels changed"
    b0, r0 = _masks(shots[0])
    b1, r1 = _masks(shots[1])
    assert (b0 ^ b1).sum() > 100 or (r0 ^ r1).sum() > 100


def _mesh_grey(rgb: np.ndarray) -> np.ndarray:
    """Bolt's meshes: neutral grey (URDF rgba 0.8 0.8 0.8), lit; not the white page, not
    the green-grey ground, not the dark hip trace."""
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    neutral = (np.abs(r - g) < 0.02) & (np.abs(g - b) < 0.02)
    return neutral & (r > 0.45) & (r < 0.97)


def test_bolt_is_drawn_with_its_meshes(tmp_path: Path) -> None:
    """Bolt (example-robot-data, HAA locked) exported with its STL meshes: grey mesh
    pixels where the robot is, in the middle of the view, and none at the sides."""
    from rabbit_pin.robots import load_robot

    bolt = load_robot("bolt")
    walk = scripted_walk(bolt, n_steps=4, step_period=0.5)
    html = viewer.export_html(bolt, walk, tmp_path / "bolt.html")
    png = viewer.screenshot_html(html, tmp_path / "bolt.png", width=WIDTH, height=HEIGHT,
                                 virtual_time_ms=300, timeout=40.0,
                                 chromium=shutil.which("chromium"))
    rgb = np.asarray(image.imread(png))[..., :3].astype(float)
    np.testing.assert_allclose(rgb[:20, :20], 1.0, atol=0.02, err_msg="background")
    grey = _mesh_grey(rgb)
    rows, cols = slice(HEIGHT // 5, 4 * HEIGHT // 5), slice(WIDTH // 3, 2 * WIDTH // 3)
    assert grey[rows, cols].sum() > 300, f"{grey[rows, cols].sum()} mesh pixels at the centre"
    # above the far edge of the ground (whose antialiased line is grey too), nothing grey at
    # the sides: the robot is drawn once, in the middle
    above = slice(HEIGHT // 5, 3 * HEIGHT // 5)
    assert grey[above, : WIDTH // 5].sum() < 20 and grey[above, -WIDTH // 5 :].sum() < 20
