"""Render ``docs/img/viewer.png``: the exported HTML walk, screenshotted by headless Chromium.

Usage::

    python scripts/viewer_screenshot.py [--out docs/img/viewer.png] [--time-ms 1400]

It exports the scripted kinematic walk of :mod:`rabbit_pin.viewer.demo` with
:func:`rabbit_pin.viewer.export_html` and renders it with
:func:`rabbit_pin.viewer.screenshot_html`, the same code as ``tests/test_viewer_browser.py``.
Needs ``chromium`` on ``PATH``.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

from rabbit_pin import viewer
from rabbit_pin.app.walk import walk as run_walk
from rabbit_pin.exceptions import RabbitPinError
from rabbit_pin.gait import GaitParameters
from rabbit_pin.model import load_biped

REPO = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    """Write the screenshot and return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "img" / "viewer.png")
    parser.add_argument("--time-ms", type=int, default=3000, help="virtual time before the shot")
    parser.add_argument("--width", type=int, default=960)
    parser.add_argument("--height", type=int, default=540)
    parser.add_argument("--urdf", type=Path, default=None, help="robot URDF (built-in RABBIT)")
    args = parser.parse_args(argv)
    try:
        biped = load_biped(args.urdf)
        walk = run_walk(biped, GaitParameters(), steps=4).result  # the real walk
        with tempfile.TemporaryDirectory(prefix="rabbit-pin-shot-") as tmp:
            html = viewer.export_html(biped, walk, Path(tmp) / "walk.html")
            png = viewer.screenshot_html(
                html,
                args.out,
                width=args.width,
                height=args.height,
                virtual_time_ms=args.time_ms,
            )
    except RabbitPinError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(png)
    return 0


if __name__ == "__main__":
    sys.exit(main())
