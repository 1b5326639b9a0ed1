"""A local Meshcat server subprocess, bound to 127.0.0.1, with a guaranteed shutdown.

Use it as a context manager::

    with MeshcatServer(port=None) as server:
        vis = server.visualizer()
        ...

Leaving the block (normally, on an exception or on ``KeyboardInterrupt``) terminates the
subprocess and waits for it. The subprocess also stops by itself if this process dies.
"""

from __future__ import annotations

import contextlib
import io
import os
import queue
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import rabbit_pin
from rabbit_pin.exceptions import ParameterError, ViewerError
from rabbit_pin.validation import require_int

from ._meshcat import import_meshcat

#: Time allowed for the server to print its URLs [s].
START_TIMEOUT = 30.0
#: Time allowed for one request to the server [s].
REQUEST_TIMEOUT = 10.0
#: Time allowed for the server to exit after SIGTERM before it is killed [s].
STOP_TIMEOUT = 5.0
#: Range of an explicit web port (``port=None`` takes the first free one from FIRST_PORT on).
MIN_PORT, MAX_PORT = 1, 65535
#: First port tried by meshcat when no port is given.
FIRST_PORT = 7000


def _reader(stream: IO[bytes], lines: queue.Queue[str | None]) -> None:
    for raw in iter(stream.readline, b""):
        lines.put(raw.decode("utf-8", "replace").strip())
    lines.put(None)


def check_port(port: Any) -> int | None:
    """Return ``port`` as an ``int`` if it is ``None`` or a TCP port number; otherwise raise.

    Parameters
    ----------
    port
        ``None`` (the first free port from :data:`FIRST_PORT` on) or an integer in
        ``[1, 65535]``; a ``bool``, a float or a string is not a port.

    Raises
    ------
    ParameterTypeError
        ``port`` is not an integer (``True``, ``7.5``, ``"7000"``).
    ParameterError
        ``port`` is outside ``[1, 65535]``.
    """
    if port is None:
        return None
    number = require_int(port, "port")
    if not MIN_PORT <= number <= MAX_PORT:
        raise ParameterError(
            "port", port, f"must be a TCP port from {MIN_PORT} to {MAX_PORT}, or None for the "
            f"first free port from {FIRST_PORT} on",
        )
    return number


class MeshcatServer:
    """Start and own a Meshcat server subprocess listening on 127.0.0.1 only.

    Parameters
    ----------
    port
        Web port, an ``int`` from 1 to 65535 (:func:`check_port`). ``None`` takes the
        first free port from 7000 on. An explicit port that is in use makes :meth:`start`
        raise :class:`~rabbit_pin.exceptions.ViewerError`.

    Raises
    ------
    ParameterTypeError
        ``port`` is not an integer (a ``bool``, a float, a string).
    ParameterError
        ``port`` is outside ``[1, 65535]``.
    """

    def __init__(self, port: int | None = None) -> None:
        self.requested_port = check_port(port)
        self.process: subprocess.Popen[bytes] | None = None
        self.zmq_url = ""
        self.web_url = ""
        self._stderr: IO[bytes] | None = None
        self._visualizers: list[Any] = []

    # -- lifecycle ----------------------------------------------------------------------

    def start(self) -> MeshcatServer:
        """Start the subprocess and wait for its URLs.

        Returns
        -------
        MeshcatServer
            ``self``, started.

        Raises
        ------
        ViewerError
            meshcat is missing, the port is in use, or the server did not start in time.
        """
        import_meshcat()
        if self.process is not None:
            return self
        args = [
            sys.executable, "-u", "-m", "rabbit_pin.viewer._server_main",
            "--parent-pid", str(os.getpid()),
        ]
        if self.requested_port is not None:
            args += ["--port", str(self.requested_port)]
        env = dict(os.environ)
        # the folder that ``rabbit_pin`` is imported from, for a child started from a checkout
        package_parent = str(Path(rabbit_pin.__file__).resolve().parent.parent)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (package_parent, env.get("PYTHONPATH")) if p)
        self._stderr = tempfile.TemporaryFile()
        # A new session: Ctrl-C in the terminal reaches this process only, which then
        # stops the server in order.
        self.process = subprocess.Popen(
            args,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=self._stderr,
            env=env,
            start_new_session=True,
        )
        try:
            self._wait_for_urls()
        except BaseException:
            self.stop()
            raise
        return self

    def _wait_for_urls(self) -> None:
        assert self.process is not None and self.process.stdout is not None
        lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(
            target=_reader, args=(self.process.stdout, lines), daemon=True, name="meshcat-stdout"
        ).start()
        deadline = time.monotonic() + START_TIMEOUT
        while not (self.zmq_url and self.web_url):
            try:
                line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise ViewerError(
                    f"the meshcat server did not start within {START_TIMEOUT:.0f} s"
                ) from None
            if line is None:
                raise ViewerError(f"the meshcat server exited at start: {self._stderr_tail()}")
            if line.startswith("error="):
                raise ViewerError(line[len("error=") :])
            if line.startswith("zmq_url="):
                self.zmq_url = line[len("zmq_url=") :]
            elif line.startswith("web_url="):
                self.web_url = line[len("web_url=") :]

    def _stderr_tail(self) -> str:
        if self._stderr is None:
            return "(no output)"
        with contextlib.suppress(OSError, ValueError):
            self._stderr.seek(0)
            text = self._stderr.read().decode("utf-8", "replace").strip()
            if text:
                return text.splitlines()[-1]
        return "(no output)"

    @property
    def running(self) -> bool:
        """Whether the subprocess is alive."""
        return self.process is not None and self.process.poll() is None

    @property
    def pid(self) -> int | None:
        """Process id of the server subprocess, if started."""
        return None if self.process is None else self.process.pid

    def stop(self) -> None:
        """Close the client sockets, terminate the subprocess and wait for it to exit."""
        for vis in self._visualizers:
            with contextlib.suppress(Exception):
                vis.window.zmq_socket.close(linger=0)
        self._visualizers.clear()
        proc, self.process = self.process, None
        if proc is not None:
            if proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=STOP_TIMEOUT)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            if proc.stdout is not None:
                proc.stdout.close()
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.stop()

    # -- client -------------------------------------------------------------------------

    def visualizer(self) -> Any:
        """Return a ``meshcat.Visualizer`` connected to this server.

        Requests time out after :data:`REQUEST_TIMEOUT` seconds instead of blocking.
        """
        if not self.running:
            raise ViewerError("the meshcat server is not running")
        meshcat = import_meshcat()
        import zmq

        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL itself
            vis = meshcat.Visualizer(zmq_url=self.zmq_url)
        sock = vis.window.zmq_socket
        sock.setsockopt(zmq.RCVTIMEO, int(REQUEST_TIMEOUT * 1000))
        sock.setsockopt(zmq.SNDTIMEO, int(REQUEST_TIMEOUT * 1000))
        sock.setsockopt(zmq.LINGER, 0)
        self._visualizers.append(vis)
        return vis
