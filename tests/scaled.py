"""RABBIT scaled uniformly: the URDF of a geometrically similar robot, made from rabbit.urdf.

``scaled_rabbit(s, effort)`` multiplies every length (joint and inertial origins, visual
sizes) by ``s``, every mass by ``s³`` (same density), every inertia by ``s⁵`` and every
effort limit by ``effort``. Dynamic similarity (same Froude number) asks the torques to
scale as ``m g l ∝ s⁴``: ``effort = s**4`` keeps RABBIT's torque margin. Tests import it as
``from scaled import scaled_rabbit`` (pytest puts ``tests/`` on the path).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

from rabbit_pin.resources import urdf_path

_LENGTHS = {
    ("origin", "xyz"),
    ("box", "size"),
    ("cylinder", "radius"),
    ("cylinder", "length"),
    ("sphere", "radius"),
}
_INERTIAS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _times(raw: str, factor: float) -> str:
    return " ".join(repr(float(x) * factor) for x in raw.split())


def scaled_rabbit(scale: float, effort: float = 1.0, name: str | None = None) -> str:
    """The text of rabbit.urdf scaled by ``scale`` (lengths) with efforts times ``effort``."""
    root = ET.fromstring(urdf_path().read_text(encoding="utf-8"))
    root.set("name", name or f"rabbit_x{scale:g}")
    for element in root.iter():
        for attribute in list(element.attrib):
            if (element.tag, attribute) in _LENGTHS:
                element.set(attribute, _times(element.get(attribute, ""), scale))
        if element.tag == "mass":
            element.set("value", _times(element.get("value", ""), scale**3))
        if element.tag == "inertia":
            for attribute in _INERTIAS:
                element.set(attribute, _times(element.get(attribute, ""), scale**5))
        if element.tag == "limit" and "effort" in element.attrib:
            element.set("effort", _times(element.get("effort", ""), effort))
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode")
