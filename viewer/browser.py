"""Screenshots of an exported HTML page with headless Chromium (no extra Python package).

Chromium runs headless with a fresh profile, no network services and software WebGL
(SwiftShader). ``--virtual-time-budget`` lets the page run for a given amount of
*virtual* time before the screenshot, so the animation has advanced by about that much,
however slow the software renderer is.
"""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

from rabbit_pin.exceptions import ParameterError, ViewerError
from rabbit_pin.validation import require_int, require_number, require_path, resolved_path

#: Largest window side of a screenshot [px]. With the software renderer a 4096 × 4096
#: window took 25 s (measured) and an 8192 × 8192 one did not finish in 90 s; 0 or less
#: is no window (Chromium silently used 500 px).
MAX_WINDOW_SIZE = 4096

#: Executable names tried by :func:`find_chromium`, in order.
CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "chrome")

_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--disable-default-apps",
    "--hide-scrollbars",
    "--mute-audio",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--allow-file-access-from-files",
)


def _resolved(path: Path, what: str) -> Path:
    """``path`` made absolute, its links followed; a link loop is a :class:`ViewerError`."""
    return resolved_path(path, lambda why: ViewerError(f"cannot use {what} {str(path)!r}: {why}"))


def _window_side(value: object, name: str) -> int:
    """``value`` as an ``int`` if it is an integer from 1 to :data:`MAX_WINDOW_SIZE`."""
    side = require_int(value, name)
    if not 1 <= side <= MAX_WINDOW_SIZE:
        raise ParameterError(
            name, value, f"must be from 1 to {MAX_WINDOW_SIZE} [px] (MAX_WINDOW_SIZE), the side "
            "of the browser window",
        )
    return side


def find_chromium() -> str | None:
    """Return the path of a Chromium executable on ``PATH``, or ``None``."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot_html(
    html_path: str | Path,
    png_path: str | Path,
    width: int = 960,
    height: int = 540,
    virtual_time_ms: int = 1000,
    timeout: float = 60.0,
    chromium: str | None = None,
) -> Path:
    """Render an HTML file to a PNG screenshot with headless Chromium.

    Parameters
    ----------
    html_path
        The page (opened as a ``file://`` URL).
    png_path
        The PNG to write, in a folder that exists; not the page itself.
    width, height
        Window size [px], integers from 1 to :data:`MAX_WINDOW_SIZE`.
    virtual_time_ms
        Virtual time the page runs before the screenshot [ms], an integer ``≥ 0``; an
        autoplaying animation has advanced by about this much.
    timeout
        Wall-clock limit for Chromium [s], ``> 0``.
    chromium
        Chromium executable; found on ``PATH`` by default.

    Returns
    -------
    pathlib.Path
        The absolute path of the PNG.

    Raises
    ------
    ParameterTypeError
        A size or ``virtual_time_ms`` is not an integer, ``timeout`` not a number, or a
        path not a path.
    ParameterError
        A size is outside ``[1, MAX_WINDOW_SIZE]``, ``virtual_time_ms`` is negative,
        ``timeout`` is not positive, or ``png_path`` is ``html_path``.
    ViewerError
        No HTML file at ``html_path``, no folder for ``png_path`` (it is not created) or
        it is a folder; Chromium is missing, fails, times out, or writes no screenshot.
    """
    width, height = (_window_side(v, n) for v, n in ((width, "width"), (height, "height")))
    if require_int(virtual_time_ms, "virtual_time_ms") < 0:
        raise ParameterError(
            "virtual_time_ms", virtual_time_ms, "must be ≥ 0 [ms] (the virtual time the page "
            "runs before the screenshot)",
        )
    virtual_time_ms = int(virtual_time_ms)
    timeout = require_number(timeout, "timeout", "[s]", positive=True)
    page = _resolved(require_path(html_path, "html_path"), "the HTML page")
    if not page.is_file():
        raise ViewerError(f"no HTML file at {str(page)!r}")
    out = require_path(png_path, "png_path").expanduser().absolute()
    target = _resolved(out, "the screenshot")
    if target == page:
        raise ParameterError(
            "png_path", png_path, f"is the HTML page to render ({str(page)!r}); writing the "
            "screenshot there would overwrite it: give another file, ending in .png",
        )
    if not target.parent.is_dir():
        raise ViewerError(
            f"cannot write the screenshot {str(out)!r}: no folder {str(target.parent)!r}; "
            "create it first"
        )
    if target.is_dir():
        raise ViewerError(f"cannot write the screenshot {str(out)!r}: it is a folder")
    exe = None if chromium is None else str(require_path(chromium, "chromium"))
    exe = exe or find_chromium()
    if exe is None:
        raise ViewerError(
            "no Chromium executable found on PATH (tried " + ", ".join(CHROMIUM_NAMES) + ")"
        )
    with tempfile.TemporaryDirectory(prefix="rabbit-pin-chromium-") as profile:
        tmp_png = Path(profile) / "screenshot.png"
        args = [
            exe,
            *_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={width},{height}",
            f"--virtual-time-budget={virtual_time_ms}",
            f"--screenshot={tmp_png}",
            page.as_uri(),
        ]
        try:
            proc = subprocess.run(
                args,
                stdin=subprocess.DEVNULL,
                capture_output=True,
                timeout=timeout,
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise ViewerError(
                f"Chromium did not finish within {timeout:g} s (timeout); give a longer "
                "timeout, or a smaller window or virtual_time_ms"
            ) from None
        except OSError as exc:
            raise ViewerError(f"cannot run Chromium {exe!r}: {exc.strerror}") from None
        if proc.returncode != 0 or not tmp_png.is_file():
            tail = proc.stderr.decode("utf-8", "replace").strip().splitlines()[-1:]
            raise ViewerError(
                f"Chromium failed (exit status {proc.returncode}) and wrote no screenshot"
                + (f": {tail[0]}" if tail else "")
            )
        try:
            shutil.copyfile(tmp_png, out)
        except OSError as exc:
            raise ViewerError(f"cannot write the screenshot {str(out)!r}: {exc.strerror}") from None
    return out
