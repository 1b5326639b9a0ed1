"""Export a walk as one self-contained, offline HTML file.

No Meshcat server is started. A :class:`RecordingWindow` takes the place of meshcat's
ZeroMQ window: it keeps the scene tree exactly as meshcat's server does
(``meshcat.servers.zmqserver.ZMQWebSocketBridge.handle_zmq``) and, for
``Visualizer.static_html()``, writes the page the server would: the viewer's
``main.min.js`` inlined, followed by every drawing command as an inline base64 ``data:``
URL (the animation command last, after the objects it moves). The page references no
external URL.

Autoplay: meshcat's ``set_animation`` command carries ``options.play``; the browser-side
``Animator.load`` starts playing as soon as that command is handled, so the static page
plays on load without any extra script. ``loop=True`` sets ``repetitions`` to infinity
(``THREE.LoopRepeat``).
"""

from __future__ import annotations

import re
import uuid
from pathlib import Path
from typing import Any

from rabbit_pin.exceptions import ViewerError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_biped, require_bool, require_path

from ._meshcat import import_meshcat
from .frames import DEFAULT_FPS, compute_frames
from .scene import WalkScene
from .trajectory import WalkTrajectory, check_trajectory

_PAGE = """<!DOCTYPE html>
<html>
  <head><meta charset="utf-8"><title>{title}</title></head>
  <body>
    <div id="meshcat-pane"></div>
    <script>
{mainminjs}
    </script>
    <script>
      var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
{commands}
    </script>
    <style>
      body {{ margin: 0; }}
      #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
    </style>
  </body>
</html>
"""

#: ``src``/``href`` attributes (or CSS ``url(...)``) that point outside the file.
EXTERNAL_URL = re.compile(
    r"""(?:\b(?:src|href)\s*=\s*["']?\s*|url\(\s*["']?)(?:https?:)?//""", re.IGNORECASE
)


#: A UUID as meshcat writes its objects', geometries' and materials' ids (``uuid1``).
_UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")


class RecordingWindow:
    """Stand-in for ``meshcat.visualizer.ViewerWindow`` that records the scene offline.

    meshcat names every object, geometry and material by a ``uuid1`` (the time and the
    host): the page would differ from one export to the next. Each id is renamed, in the
    order it is first sent, to a UUID built from that rank, so that the same walk exports
    to the same bytes.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""
        self._ids: dict[str, str] = {}

    def _renamed(self, value: Any) -> Any:
        """``value`` with every UUID string in it renamed by rank (nested dicts, lists)."""
        if isinstance(value, str):
            if _UUID.fullmatch(value):
                return self._ids.setdefault(value, str(uuid.UUID(int=len(self._ids) + 1)))
            return value
        if isinstance(value, dict):
            return {k: self._renamed(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return type(value)(self._renamed(v) for v in value)
        return value

    def send(self, command: Any) -> None:
        """Apply one meshcat command to the scene tree, as the server does."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        lowered = self._renamed(command.lower())
        kind = lowered["type"]
        path = [p for p in lowered["path"].split("/") if p]
        data = umsgpack.packb(lowered)
        if kind == "set_transform":
            find_node(self.tree, path).transform = data
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = data
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(data)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = data
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
        else:  # pragma: no cover - only the commands above are sent by the viewer
            raise ViewerError(f"the offline recorder cannot handle meshcat command {kind!r}")

    def get_scene(self, title: str = "rabbit-pin walk") -> str:
        """Return the self-contained HTML page of the recorded scene."""
        from meshcat.servers.tree import walk
        from meshcat.servers.zmqserver import VIEWER_ROOT, create_command

        commands = []
        for node in walk(self.tree):
            if node.object is not None:
                commands.append(create_command(node.object))
            for p in node.properties:
                commands.append(create_command(p))
            if node.transform is not None:
                commands.append(create_command(node.transform))
        # The animation goes last, once every object it targets has been created.
        for node in walk(self.tree):
            if node.animation is not None:
                commands.append(create_command(node.animation))
        js = (Path(VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")
        return _PAGE.format(
            title=title, mainminjs=js.replace("</script", "<\\/script"), commands="".join(commands)
        )


def walk_html(
    biped: Biped,
    result: WalkTrajectory,
    rate: float = 1.0,
    loop: bool = True,
    fps: float = DEFAULT_FPS,
    follow: bool = True,
) -> str:
    """Return the self-contained HTML page that plays a walk.

    Parameters
    ----------
    biped
        The loaded biped.
    result
        The walk record (:class:`~rabbit_pin.viewer.trajectory.WalkTrajectory`).
    rate
        Playback factor: 1 is real time, 2 twice as fast.
    loop
        Repeat the animation forever; otherwise play it once and hold the last frame.
    fps
        Display rate of the animation [frames/s].
    follow
        Keep the robot centred in the view.

    Returns
    -------
    str
        The HTML text.

    Raises
    ------
    ParameterTypeError
        ``loop`` or ``follow`` is not a bool (``"no"`` and ``None`` are not).
    ParameterError
        ``rate`` or ``fps`` is not positive.
    ViewerError
        meshcat is not installed, or a drawn position is beyond
        :data:`~rabbit_pin.viewer.scene.MAX_POSITION`.
    ResultFileError
        The walk record is malformed.
    """
    biped = require_biped(biped)
    loop = require_bool(loop, "loop")
    follow = require_bool(follow, "follow")
    meshcat = import_meshcat()
    trajectory = check_trajectory(result, biped.nq)
    frames = compute_frames(trajectory, rate=rate, fps=fps)
    vis = meshcat.Visualizer(window=RecordingWindow())
    scene = WalkScene(biped, trajectory, follow=follow)
    scene.load(vis)
    scene.show(vis, frames.q[0], float(frames.times[0]))
    anim = scene.animation(vis, frames)
    vis.set_animation(anim, play=True, repetitions=float("inf") if loop else 1)
    html: str = vis.static_html()
    return html


def export_html(
    biped: Biped,
    result: WalkTrajectory,
    path: str | Path,
    rate: float = 1.0,
    loop: bool = True,
    fps: float = DEFAULT_FPS,
    follow: bool = True,
) -> Path:
    """Write the walk as one self-contained HTML file that plays offline, on load.

    Parameters
    ----------
    biped
        The loaded biped.
    result
        The walk record (:class:`~rabbit_pin.viewer.trajectory.WalkTrajectory`).
    path
        Output file.
    rate
        Playback factor: 1 is real time, 2 twice as fast.
    loop
        Repeat the animation forever.
    fps
        Display rate of the animation [frames/s].
    follow
        Keep the robot centred in the view.

    Returns
    -------
    pathlib.Path
        The absolute path written.

    Raises
    ------
    ViewerError
        The file cannot be written, meshcat is not installed, or a drawn position is
        beyond :data:`~rabbit_pin.viewer.scene.MAX_POSITION`.
    ResultFileError
        The walk record is malformed.
    ParameterTypeError
        ``path`` is not a path, or ``loop`` or ``follow`` is not a bool.
    ParameterError
        ``rate`` or ``fps`` is not positive.
    """
    out = require_path(path, "path").expanduser().absolute()
    html = walk_html(biped, result, rate=rate, loop=loop, fps=fps, follow=follow)
    try:
        out.write_text(html, encoding="utf-8")
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise ViewerError(f"cannot write the HTML file {str(out)!r}: {reason}") from None
    return out


def external_urls(html: str) -> list[str]:
    """Return the ``src``/``href``/``url()`` references of a page that leave the file.

    XML namespace strings (``xmlns="http://www.w3.org/..."``) and URLs that only appear
    in script text are not references and are not reported.

    Parameters
    ----------
    html
        The page.

    Returns
    -------
    list of str
        Up to 80 characters of context for each external reference.
    """
    return [html[m.start() : m.start() + 80] for m in EXTERNAL_URL.finditer(html)]
