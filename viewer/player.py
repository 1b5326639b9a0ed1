"""Live playback of a walk in a local Meshcat server."""

from __future__ import annotations

import time
import webbrowser
from collections.abc import Callable
from typing import Protocol

from rabbit_pin.exceptions import ViewerError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_biped

from .frames import DEFAULT_FPS, compute_frames
from .scene import WalkScene
from .server import MeshcatServer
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
        Web port; ``None`` takes the first free port from 7000 on.
    fps
        Display rate [frames/s].
    follow
        Keep the robot centred in the view.
    print_fn
        Where the URL and the stop hint are written.
    clock
        Time source of the playback; :class:`WallClock` by default (tests give a fake).

    Raises
    ------
    ViewerError
        meshcat is missing, the server cannot start (for example ``port`` is in use), or
        it stops responding.
    ResultFileError
        The walk record is malformed.
    ParameterError
        ``rate`` or ``fps`` is not positive.
    """
    import zmq

    biped = require_biped(biped)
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
        clock = WallClock() if clock is None else clock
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
