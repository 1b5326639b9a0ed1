"""Live playback of a walk in a local Meshcat server."""

from __future__ import annotations

import time
import webbrowser
from collections.abc import Callable
from typing import Any, Protocol, cast

from rabbit_pin.exceptions import ParameterTypeError, ViewerError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_biped, require_bool

from .frames import DEFAULT_FPS, compute_frames
from .scene import WalkScene
from .server import MeshcatServer, check_port
from .trajectory import WalkTrajectory, check_trajectory


class Clock(Protocol):
    """A time source for playback: a monotonic reading and a way to wait."""

    def now(self) -> float:
        """Seconds on a monotonic scale [s]."""
        ...

    def sleep(self, seconds: float) -> None:
        """Wait ``seconds`` [s]."""
        ...


class WallClock:
    """The process's own clock: :func:`time.perf_counter` and :func:`time.sleep`."""

    def now(self) -> float:
        """:func:`time.perf_counter` [s]."""
        return time.perf_counter()

    def sleep(self, seconds: float) -> None:
        """:func:`time.sleep`."""
        time.sleep(seconds)


def require_callable(value: Any, name: str, what: str) -> Any:
    """Return ``value`` if it can be called; otherwise raise a typed error naming it.

    Raises
    ------
    ParameterTypeError
        ``value`` is not callable (``None``, a string).
    """
    if not callable(value):
        raise ParameterTypeError(
            name, value, f"must be a function {what}, got {type(value).__name__}"
        )
    return value


def check_clock(clock: Any) -> Clock:
    """Return ``clock`` if it has the :class:`Clock` methods ``now()`` and ``sleep(seconds)``.

    Raises
    ------
    ParameterTypeError
        ``clock`` lacks one of them (or has one that cannot be called).
    """
    missing = [m for m in ("now", "sleep") if not callable(getattr(clock, m, None))]
    if missing:
        raise ParameterTypeError(
            "clock", clock,
            "must have the methods now() -> seconds and sleep(seconds) (a viewer.player.Clock),"
            f" or be None for the wall clock; got {type(clock).__name__}, without "
            + " and ".join(f"{m}()" for m in missing),
        )
    return cast(Clock, clock)


def animate(
    biped: Biped,
    result: WalkTrajectory,
    rate: float = 1.0,
    loop: bool = True,
    open_browser: bool = False,
    port: int | None = None,
    fps: float = DEFAULT_FPS,
    follow: bool = True,
    print_fn: Callable[[str], None] = print,
    clock: Clock | None = None,
) -> None:
    """Play a walk in a local Meshcat server until ``KeyboardInterrupt`` (Ctrl-C).

    The server listens on 127.0.0.1 only; its URL is printed. Frames are shown at
    ``fps`` per second of wall-clock time: each pass starts at ``clock.now()``, and frame
    ``k``, which shows walk time ``t0 + k · rate / fps`` (see
    :mod:`rabbit_pin.viewer.frames`), is shown when the clock reads ``start + k / fps``;
    the walk plays at real time × ``rate``. With ``loop=False`` the walk plays once and
    the last frame stays displayed. Whatever happens, the server subprocess is terminated
    before this function returns or raises.

    Parameters
    ----------
    biped
        The loaded biped.
    result
        The walk record (:class:`~rabbit_pin.viewer.trajectory.WalkTrajectory`).
    rate
        Playback factor: 1 is real time, 2 twice as fast.
    loop
        Repeat the walk until interrupted.
    open_browser
        Open the URL in the default web browser.
    port
        Web port, an ``int`` from 1 to 65535; ``None`` takes the first free port from 7000
        on.
    fps
        Display rate [frames/s].
    follow
        Keep the robot centred in the view.
    print_fn
        Where the URL and the stop hint are written: a function of one ``str``.
    clock
        Time source of the playback, with ``now()`` and ``sleep(seconds)``
        (:class:`Clock`); :class:`WallClock` by default (tests give a fake).

    Raises
    ------
    ViewerError
        meshcat is missing, the server cannot start (for example ``port`` is in use), or
        it stops responding.
    ResultFileError
        The walk record is malformed.
    ParameterTypeError
        ``loop``, ``open_browser`` or ``follow`` is not a bool, ``port`` not an integer,
        ``print_fn`` not callable, or ``clock`` lacks ``now()`` or ``sleep()``; checked
        before the server starts.
    ParameterError
        ``rate`` or ``fps`` is not positive, or ``port`` is outside ``[1, 65535]``.
    """
    import zmq

    biped = require_biped(biped)
    loop = require_bool(loop, "loop")
    open_browser = require_bool(open_browser, "open_browser")
    follow = require_bool(follow, "follow")
    port = check_port(port)
    print_fn = require_callable(print_fn, "print_fn", "taking one str, such as print")
    clock = WallClock() if clock is None else check_clock(clock)
    trajectory = check_trajectory(result, biped.nq)
    frames = compute_frames(trajectory, rate=rate, fps=fps)
    scene = WalkScene(biped, trajectory, follow=follow)
    server = MeshcatServer(port=port)
    try:
        server.start()
        vis = server.visualizer()
        scene.load(vis)
        scene.show(vis, frames.q[0], float(frames.times[0]))
        print_fn(f"Meshcat viewer: {server.web_url}  (Ctrl-C to stop)")
        if open_browser:
            webbrowser.open(server.web_url, new=2)
        while True:
            start = clock.now()
            for k in range(len(frames)):
                delay = start + k * frames.period - clock.now()
                if delay > 0.0:
                    clock.sleep(delay)
                scene.show(vis, frames.q[k], float(frames.times[k]))
            if not loop:
                while True:
                    clock.sleep(3600.0)
    except KeyboardInterrupt:
        pass
    except zmq.error.ZMQError as exc:
        raise ViewerError(f"the meshcat server stopped responding ({exc})") from None
    finally:
        server.stop()
