"""Visual geometry of the biped: its ``<visual>`` elements and meshes, or default shapes.

:func:`visual_model` returns, in this order of preference:

1. the geometry given with a Pinocchio model (``load_biped(model, geometry=...)``), which
   the loader re-rooted and reduced with the model;
2. the ``<visual>`` elements of the URDF the model was built from (``biped.description``,
   after the loader dropped a massless root), read against ``biped.model``. Links whose
   joints were locked keep their frames, so their visuals are found. Mesh names resolve
   through :func:`mesh_folders`: the URDF's own folder, ``biped.package_dirs``
   (``--package-dir``), ``ROS_PACKAGE_PATH`` and the installed example-robot-data, so that
   ``package://example-robot-data/robots/...`` (Bolt's meshes) is found;
3. for a robot without any visual, default shapes built from the leg lengths: a box for
   the torso, a cylinder per femur and tibia and a sphere per foot, leg 0 in blue and
   leg 1 in red.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from rabbit_pin.exceptions import ViewerError
from rabbit_pin.model import Biped
from rabbit_pin.resources import package_search_path

#: Colours (RGBA) of the default shapes and touchdown markers, per leg index.
LEG_COLORS: tuple[tuple[float, float, float, float], tuple[float, float, float, float]] = (
    (0.15, 0.35, 0.85, 1.0),
    (0.85, 0.2, 0.15, 1.0),
)
TORSO_COLOR = (0.55, 0.55, 0.58, 1.0)
FOOT_COLOR = (0.1, 0.1, 0.1, 1.0)


def mesh_folders(biped: Biped) -> list[Path]:
    """Folders in which the biped's mesh file names (``package://``, relative) are found.

    The URDF's folder, then :func:`rabbit_pin.resources.package_search_path` of
    ``biped.package_dirs`` (those, ``ROS_PACKAGE_PATH``, example-robot-data's ``share``).
    """
    own = [biped.urdf.parent] if biped.description else []
    return package_search_path([*own, *biped.package_dirs])


def visual_model(biped: Biped) -> pin.GeometryModel:
    """Return the visual geometry of the biped, with default shapes if it has none.

    Parameters
    ----------
    biped
        The loaded biped.

    Returns
    -------
    pinocchio.GeometryModel
        Geometry objects attached to the joints of ``biped.model``.

    Raises
    ------
    ViewerError
        Pinocchio cannot read the visual elements (for example a mesh file that is not
        found in :func:`mesh_folders`).
    """
    if biped.geometry is not None:
        geom = biped.geometry.copy()
    elif biped.description:
        folders = mesh_folders(biped)
        try:
            geom = pin.buildGeomFromUrdfString(
                biped.model,
                biped.description,
                pin.GeometryType.VISUAL,
                package_dirs=[str(f) for f in folders],
            )
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad visuals
            where = ", ".join(str(f) for f in folders) or "no folder"
            raise ViewerError(
                f"cannot read the <visual> elements of {biped.urdf} ({' '.join(str(exc).split())}"
                f"); meshes were looked up in: {where}. Give the folder in which its "
                "package:// names resolve with --package-dir DIR (load_biped(..., "
                "package_dirs=[DIR])) or ROS_PACKAGE_PATH, or fix the file names"
            ) from None
    else:
        geom = pin.GeometryModel()
    if geom.ngeoms == 0:
        geom = default_visual_model(biped)
    return geom


def _body_frame(biped: Biped, joint: int) -> int:
    """Id of the body frame moved by ``joint`` (the joint frame if there is none)."""
    model = biped.model
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint == joint and frame.type == pin.FrameType.BODY:
            return fid
    return int(model.getFrameId(model.names[joint]))


def default_visual_model(biped: Biped) -> pin.GeometryModel:
    """Build default shapes for a biped whose URDF has no ``<visual>`` element.

    The torso is a box of height ``0.75 · (femur + tibia)`` above the hip; each femur and
    tibia is a cylinder of its length hanging from its joint; each foot is a sphere.

    Parameters
    ----------
    biped
        The loaded biped.

    Returns
    -------
    pinocchio.GeometryModel
        The default geometry, attached to the joints of ``biped.model``.
    """
    import coal

    geom = pin.GeometryModel()
    leg_length = biped.leg_length
    torso_height = 0.75 * leg_length
    torso_frame = biped.model.frames[biped.torso_frame]
    torso = pin.GeometryObject(
        "default_torso",
        torso_frame.parentJoint,
        biped.torso_frame,
        pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5 * torso_height])),
        coal.Box(0.06, 0.2, torso_height),
    )
    torso.meshColor = np.array(TORSO_COLOR)
    geom.addGeometryObject(torso)
    for i, leg in enumerate(biped.legs):
        for part, joint, length, radius in (
            ("femur", leg.hip_joint, leg.femur_length, 0.03),
            ("tibia", leg.knee_joint, leg.tibia_length, 0.022),
        ):
            # A coal cylinder lies along its local z axis, like the segment at q = 0.
            obj = pin.GeometryObject(
                f"default_leg{i}_{part}",
                joint,
                _body_frame(biped, joint),
                pin.SE3(np.eye(3), np.array([0.0, 0.0, -0.5 * length])),
                coal.Cylinder(radius, length),
            )
            obj.meshColor = np.array(LEG_COLORS[i])
            geom.addGeometryObject(obj)
        foot = biped.model.frames[leg.foot_frame]
        sphere = pin.GeometryObject(
            f"default_leg{i}_foot",
            foot.parentJoint,
            leg.foot_frame,
            foot.placement,
            coal.Sphere(0.025),
        )
        sphere.meshColor = np.array(FOOT_COLOR)
        geom.addGeometryObject(sphere)
    return geom


def leg_colors(biped: Biped, geom: pin.GeometryModel) -> list[tuple[float, float, float, float]]:
    """Colour of each leg: that of the first visual on its femur, else the default.

    Parameters
    ----------
    biped
        The loaded biped.
    geom
        Its visual model.

    Returns
    -------
    list
        One RGBA tuple per leg index.
    """
    colors = []
    for i, leg in enumerate(biped.legs):
        color = LEG_COLORS[i]
        for obj in geom.geometryObjects:
            if obj.parentJoint == leg.hip_joint:
                rgba = np.asarray(obj.meshColor, dtype=float)
                if rgba.shape == (4,):
                    color = (float(rgba[0]), float(rgba[1]), float(rgba[2]), float(rgba[3]))
                break
        colors.append(color)
    return colors
