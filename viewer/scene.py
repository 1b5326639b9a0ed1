"""The Meshcat scene of a walk: robot, ground, hip trace, touchdown markers and camera.

Everything is drawn under the node ``/meshcat/rabbit`` ("the world node"). The camera is
fixed and looks at the sagittal x–z plane from the −y side; with ``follow=True`` the world
node is translated by ``−x_hip(t)`` at each frame so that the robot stays centred while the
ground, the trace and the markers scroll past. Touchdown markers appear at their touchdown
time.

The scene works on any Meshcat visualizer: a live one connected to a server
(:mod:`rabbit_pin.viewer.server`) or the offline recorder of :mod:`rabbit_pin.viewer.html`.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np
import pinocchio as pin

from rabbit_pin.exceptions import ViewerError
from rabbit_pin.model import Biped
from rabbit_pin.validation import require_bool

from .frames import AnimationFrames
from .geometry import leg_colors, visual_model
from .trajectory import CheckedTrajectory

#: Name of the world node under the visualizer root.
WORLD_NODE = "rabbit"
#: Camera distance from the sagittal plane [leg lengths]: 2.4 m for RABBIT's 0.8 m leg.
CAMERA_DISTANCE = 3.0
#: Camera height above the look-at point [leg lengths].
CAMERA_RISE = 0.375
GROUND_RGBA = (0.72, 0.78, 0.72, 1.0)
TRACE_RGB = 0x333333
MARKER_RADIUS = 0.0375  # [leg lengths]
GROUND_THICKNESS = 0.02  # [m]
#: Width of the ground across the sagittal plane [leg lengths].
GROUND_WIDTH = 1.5
#: Largest distance from the origin of a drawn position (hip, touchdown point) [m]. Meshcat
#: sends positions as float32 (1e6 m is still drawn to 0.06 m, and 3.4e38 is infinite);
#: a walk record beyond it is corrupt or diverged, and is refused with a ViewerError.
MAX_POSITION = 1e6


def _rgb_int(rgba: tuple[float, ...]) -> int:
    r, g, b = (int(round(255 * min(max(c, 0.0), 1.0))) for c in rgba[:3])
    return (r << 16) | (g << 8) | b


def check_positions(hip_path: np.ndarray, trajectory: CheckedTrajectory) -> None:
    """Refuse a walk whose drawn positions leave the ``±MAX_POSITION`` box.

    Parameters
    ----------
    hip_path
        ``(T, 3)`` hip positions of the samples [m].
    trajectory
        The checked walk record, for the sample times and the touchdown points.

    Raises
    ------
    ViewerError
        One line naming the first sample (or touchdown) beyond the bound, and what to do.
    """
    what = (
        f"outside the ±{MAX_POSITION:g} m that the viewer draws (viewer.scene.MAX_POSITION): "
        "the record is corrupt or the walk diverged; re-run the walk, or show only"
    )
    far = ~np.all(np.abs(hip_path[:, [0, 2]]) <= MAX_POSITION, axis=1)
    if far.any():
        k = int(np.argmax(far))
        x, z = hip_path[k, 0], hip_path[k, 2]
        raise ViewerError(
            f"walk record: the hip is at (x, z) = ({x:.6g}, {z:.6g}) m at sample {k} "
            f"(t = {trajectory.time[k]:.9g} s), {what} the samples before it"
        )
    touchdowns = trajectory.touchdowns
    far = ~np.all(np.abs(touchdowns[:, 2:4]) <= MAX_POSITION, axis=1)
    if far.any():
        i = int(np.argmax(far))
        t, _, x, z = touchdowns[i]
        raise ViewerError(
            f"walk record: touchdown {i} (t = {t:.9g} s) is at (x, z) = ({x:.6g}, {z:.6g}) m, "
            f"{what} the touchdowns before it"
        )


class WalkScene:
    """Geometry and per-frame node transforms of one walk.

    Parameters
    ----------
    biped
        The loaded biped.
    trajectory
        The checked walk record.
    follow
        Translate the world so that the hip stays at the centre of the view.

    Raises
    ------
    ViewerError
        A hip position or a touchdown point is beyond :data:`MAX_POSITION`
        (:func:`check_positions`).
    """

    def __init__(self, biped: Biped, trajectory: CheckedTrajectory, follow: bool = True) -> None:
        self.biped = biped
        self.trajectory = trajectory
        self.follow = require_bool(follow, "follow")
        self.geom = visual_model(biped)
        self.geom_data = self.geom.createData()
        self.data = biped.model.createData()
        self.robot_node = f"{WORLD_NODE}/robot"
        self.visual_group = f"{self.robot_node}/visuals"
        self.hip_joint = biped.legs[0].hip_joint
        self.hip_path = self._hip_path(trajectory.q)
        check_positions(self.hip_path, trajectory)
        #: Height of the point the camera looks at [m].
        self.look_height = 0.85 * biped.leg_length
        self.leg_colors = leg_colors(biped, self.geom)
        self._shown: dict[str, bool] = {}

    # -- kinematics ---------------------------------------------------------------------

    def _hip_path(self, qs: np.ndarray) -> np.ndarray:
        """Hip positions in the world, one row per configuration [m]."""
        out = np.empty((qs.shape[0], 3))
        for k, q in enumerate(qs):
            pin.forwardKinematics(self.biped.model, self.data, q)
            p = self.data.oMi[self.hip_joint].translation
            out[k] = (p[0], 0.0, p[2])
        return out

    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions of the two feet at ``q``, rows in leg order [m]."""
        pin.forwardKinematics(self.biped.model, self.data, q)
        pin.updateFramePlacements(self.biped.model, self.data)
        return np.array([self.data.oMf[leg.foot_frame].translation for leg in self.biped.legs])

    def world_transform(self, q: np.ndarray) -> np.ndarray:
        """Homogeneous transform of the world node at ``q`` (camera follow)."""
        T = np.eye(4)
        T[2, 3] = -self.look_height
        if self.follow:
            pin.forwardKinematics(self.biped.model, self.data, q)
            T[0, 3] = -float(self.data.oMi[self.hip_joint].translation[0])
        else:
            T[0, 3] = -0.5 * float(self.hip_path[0, 0] + self.hip_path[-1, 0])
        return T

    def node_transforms(self, q: np.ndarray) -> Iterator[tuple[str, np.ndarray]]:
        """Yield ``(node path, 4×4 transform)`` for the world node and every visual.

        Parameters
        ----------
        q
            Configuration [m, rad].

        Yields
        ------
        tuple
            Node path relative to the visualizer root, and its transform in its parent.
        """
        yield WORLD_NODE, self.world_transform(q)
        model = self.biped.model
        pin.forwardKinematics(model, self.data, q)
        pin.updateGeometryPlacements(model, self.data, self.geom, self.geom_data)
        for gid, obj in enumerate(self.geom.geometryObjects):
            T = self.geom_data.oMg[gid].homogeneous @ np.diag(
                np.concatenate([np.asarray(obj.meshScale, dtype=float).ravel(), [1.0]])
            )
            yield f"{self.visual_group}/{obj.name}", T

    def marker_visibility(self, time: float) -> Iterator[tuple[str, bool]]:
        """Yield ``(node path, visible)`` for each touchdown marker at a walk time [s]."""
        for i, row in enumerate(self.trajectory.touchdowns):
            yield f"{WORLD_NODE}/touchdowns/{i}", bool(row[0] <= time + 1e-12)

    # -- drawing ------------------------------------------------------------------------

    def load(self, vis: Any) -> None:
        """Create every object of the scene in a Meshcat visualizer.

        Parameters
        ----------
        vis
            A ``meshcat.Visualizer`` (live or recording).
        """
        import meshcat.geometry as mg
        from pinocchio.visualize import MeshcatVisualizer

        vis[WORLD_NODE].delete()
        self._shown.clear()
        viz = MeshcatVisualizer(self.biped.model, None, self.geom)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName=self.robot_node)

        # Ground: a thin box whose top face is z = 0.
        x = self.hip_path[:, 0]
        x_lo, x_hi = float(x.min()) - 6.0, float(x.max()) + 6.0
        ground = vis[f"{WORLD_NODE}/ground"]
        ground.set_object(
            mg.Box([x_hi - x_lo, GROUND_WIDTH * self.biped.leg_length, GROUND_THICKNESS]),
            mg.MeshLambertMaterial(color=_rgb_int(GROUND_RGBA)),
        )
        T = np.eye(4)
        T[:3, 3] = (0.5 * (x_lo + x_hi), 0.0, -0.5 * GROUND_THICKNESS)
        ground.set_transform(T)

        # Hip trace: a polyline through the hip positions of the samples.
        path = self.hip_path
        if path.shape[0] > 4000:
            path = path[np.linspace(0, path.shape[0] - 1, 4000).astype(int)]
        if path.shape[0] >= 2:
            vis[f"{WORLD_NODE}/hip_trace"].set_object(
                mg.Line(
                    mg.PointsGeometry(path.T.astype(np.float32)),
                    mg.LineBasicMaterial(color=TRACE_RGB, linewidth=2),
                )
            )

        # Touchdown markers, coloured per leg, at the lateral offset of that leg's foot.
        feet0 = self.foot_positions(pin.neutral(self.biped.model))
        for i, (_, leg, fx, fz) in enumerate(self.trajectory.touchdowns):
            leg_i = int(leg)
            node = vis[f"{WORLD_NODE}/touchdowns/{i}"]
            node.set_object(
                mg.Sphere(MARKER_RADIUS * self.biped.leg_length),
                mg.MeshLambertMaterial(color=_rgb_int(self.leg_colors[leg_i])),
            )
            T = np.eye(4)
            T[:3, 3] = (fx, feet0[leg_i, 1], fz)
            node.set_transform(T)

        # Plain page background (meshcat's gradient texture renders black with the three.js
        # it bundles), no default grid and axes, camera on the −y side.
        vis["/Background"].set_property("visible", False)
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        # The camera node "rotated" maps three.js (x, y, z) to the world (x, −z, y).
        vis["/Cameras/default"].set_transform(np.eye(4))
        vis["/Cameras/default/rotated/<object>"].set_property(
            "position",
            [0.0, CAMERA_RISE * self.biped.leg_length, CAMERA_DISTANCE * self.biped.leg_length],
        )

    def show(self, vis: Any, q: np.ndarray, time: float) -> None:
        """Place the robot and the world node in a live visualizer.

        Parameters
        ----------
        vis
            A live ``meshcat.Visualizer``.
        q
            Configuration [m, rad].
        time
            Walk time of this frame [s], for the touchdown markers.
        """
        for path, T in self.node_transforms(q):
            vis[path].set_transform(T)
        for path, visible in self.marker_visibility(time):
            if self._shown.get(path) != visible:  # one request per change, not per frame
                vis[path].set_property("visible", visible)
                self._shown[path] = visible

    def animation(self, vis: Any, frames: AnimationFrames) -> Any:
        """Record the frames as a ``meshcat.animation.Animation``.

        Parameters
        ----------
        vis
            The visualizer whose paths the animation targets.
        frames
            The resampled walk; frame ``k`` becomes animation frame ``k``.

        Returns
        -------
        meshcat.animation.Animation
            Its ``default_framerate`` is ``frames.fps``.
        """
        from meshcat.animation import Animation

        anim = Animation(default_framerate=frames.fps)
        previous: dict[str, bool] = {}
        for k, (t, q) in enumerate(zip(frames.times, frames.q, strict=True)):
            with anim.at_frame(vis, k) as frame:
                for path, T in self.node_transforms(q):
                    frame[path].set_transform(T)
                last = k == len(frames) - 1
                for path, visible in self.marker_visibility(float(t)):
                    # Every clip must span the whole animation: meshcat gives each node its
                    # own clip, and a shorter clip would loop on its own period.
                    if last or previous.get(path) != visible:
                        frame[path].set_property("visible", "boolean", visible)
                        previous[path] = visible
        return anim
