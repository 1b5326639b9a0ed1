"""Entry point of the Meshcat server subprocess, bound to 127.0.0.1 only.

``python -m rabbit_pin.viewer._server_main [--port PORT] [--parent-pid PID]``

meshcat's own ``meshcat.servers.zmqserver`` binds its ZeroMQ socket to 127.0.0.1 but its
web server to every interface (``tornado.web.Application.listen(port)`` with no address).
This entry point reuses meshcat's ``ZMQWebSocketBridge`` and forces the web server onto
127.0.0.1. The ZeroMQ socket takes a free ephemeral port.

It prints ``zmq_url=...`` and ``web_url=...`` on standard output, or ``error=...`` and
exits with status 3 when the requested web port is in use. It stops by itself when its
parent process disappears.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

LOOPBACK = "127.0.0.1"
EXIT_PORT_IN_USE = 3


def _bridge_class() -> Any:
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):  # type: ignore[misc]
        """meshcat's bridge with its web server listening on 127.0.0.1 only."""

        def make_app(self) -> Any:
            app = super().make_app()
            listen = app.listen

            def listen_on_loopback(port: int, **kwargs: Any) -> Any:
                kwargs["address"] = LOOPBACK
                return listen(port, **kwargs)

            app.listen = listen_on_loopback
            return app

    return LoopbackBridge


def main(argv: list[str] | None = None) -> int:
    """Run the server until it is terminated or its parent exits.

    Parameters
    ----------
    argv
        Command-line arguments (``sys.argv[1:]`` by default).

    Returns
    -------
    int
        Exit status.
    """
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", type=int, default=None, help="web port (default: 7000+)")
    parser.add_argument("--parent-pid", type=int, default=None)
    args = parser.parse_args(argv)

    import tornado.ioloop
    import zmq

    bridge_cls = _bridge_class()
    try:
        bridge = bridge_cls(zmq_url=f"tcp://{LOOPBACK}:*", host=LOOPBACK, port=args.port)
    except OSError as exc:
        print(
            f"error=web port {args.port} on {LOOPBACK} is not available ({exc.strerror}): "
            "give another port (port=None takes the first free one from 7000 on), or stop "
            "the program that listens on it (another Meshcat server?)"
        )
        sys.stdout.flush()
        return EXIT_PORT_IN_USE
    bridge.zmq_url = bridge.zmq_socket.getsockopt(zmq.LAST_ENDPOINT).decode("utf-8")
    print(f"zmq_url={bridge.zmq_url}")
    print(f"web_url={bridge.web_url}")
    sys.stdout.flush()
    # Nothing else goes to the pipe the parent stopped reading.
    sys.stdout = sys.stderr

    if args.parent_pid is not None:
        parent = args.parent_pid

        def check_parent() -> None:
            if os.getppid() != parent:
                tornado.ioloop.IOLoop.current().stop()

        tornado.ioloop.PeriodicCallback(check_parent, 500).start()
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
