"""Loading a planar biped from a URDF (or a Pinocchio model) with its structure identified.

The URDF holds the fixed kinematic tree only. :func:`load_biped` adds the planar floating
base (x, z, pitch) as a composite root joint ``PX · PZ · RY`` and identifies the two legs
by structure: the base carries exactly two chains of two revolute joints about the
sagittal normal (±y), each ending in a foot frame. Names are not used to find the legs.

Real-world descriptions carry more than that; the loader reduces them to the same
structure, so that everything downstream (the pinned chain, the simulator, the
controller) sees one kind of model:

* **zero-mass links** (foot frames, sensor links on fixed joints) are merged into the body
  they hang from, as Pinocchio's URDF parser does; only the *moving* bodies (the torso and
  the four leg segments, with everything fixed to them) must have mass;
* **extra joints** are locked at given values (``locked={"FL_HAA": 0.0}``) with Pinocchio's
  ``buildReducedModel``; the locked bodies merge into their parents;
* **the feet** can be named (``feet=("FL_FOOT", "FR_FOOT")``) when the frame farthest from
  the knee is not the foot, or two frames are equally far;
* **a floating base** is replaced by the planar one: in a URDF, a massless root link
  (``world``) joined to the robot by a ``floating``, ``planar`` or ``fixed`` joint is
  dropped, so that the robot's own base link becomes the root, and so is a planar base
  made of joints (a boom: prismatic x, prismatic z and revolute y joints between massless
  links); in a Pinocchio model, a multi-dof root joint (a free-flyer) is locked at its
  neutral configuration;
* a **Pinocchio model** built in code (with its visual geometry) is accepted in place of a
  URDF; a fixed-base model gets the planar root joint through ``pin.appendModel``.

The returned :class:`Biped` is an immutable description. Pinocchio ``Data`` (scratch
space) lives in the workspaces of :mod:`rabbit_pin.dynamics`.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import re
import signal
import sys
import tempfile
import threading
import xml.etree.ElementTree as ET
import xml.parsers.expat
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .exceptions import (
    InertialParameterError,
    NotAPlanarBipedError,
    ParameterError,
    ParameterTypeError,
    URDFError,
)
from .resources import urdf_path
from .validation import require_instance, require_number, require_path

#: Standard gravity used by every model [m/s²].
GRAVITY = 9.81

#: Largest URDF file read [bytes]: 10 MiB. The largest of the 69 URDFs of
#: example-robot-data (tiago_dual) is 0.2 MB; the size is checked before the file is read.
MAX_URDF_BYTES = 10 * 2**20
#: Deepest element nesting accepted. A URDF nests robot > link > visual > geometry > mesh
#: (5); extension elements add a few. urdfdom's parser (TinyXML2) stops at 500.
MAX_XML_DEPTH = 64
#: Range of the mass of any one body [kg]. Outside it the URDF is in the wrong units (or
#: absurd): a walking robot's link weighs neither a milligram nor a thousand tonnes.
BODY_MASS_RANGE = (1e-6, 1e6)
#: Largest condition number of the joint-space mass matrix at ``q = 0`` (floating base
#: included). An acceleration solved with it loses ``log10(cond)`` of the 16 digits of a
#: double; at 1e8 half are left, the least that the simulator's tolerance (1e-10 on the
#: state) and the controller need. RABBIT's is 2.7e2, the Westervelt example's 1.1e2.
MAX_MASS_MATRIX_CONDITION = 1e8

#: Name of the planar root joint ``PX · PZ · RY`` given to a Pinocchio model built in code
#: (a URDF's root joint has Pinocchio's name, ``root_joint``; a locked free-flyer keeps
#: that name as a fixed frame).
PLANAR_BASE = "planar_base"
#: URDF joint types that join a dropped massless root link (``world``) to the robot.
_ROOT_JOINT_TYPES = ("floating", "planar", "fixed")

#: How far a joint axis may be from ±y (each component, world frame) [-]: π rounded to 9
#: digits in an ``rpy`` (3.14159265) tilts an axis by 3.6e-9 rad and is accepted, to 5
#: digits (3.1416, 7.3e-6 rad) it is refused; at the bound a 0.4 m shank leaves the
#: sagittal plane by 0.4 µm.
_AXIS_TOL = 1e-6
_STRAIGHT_TOL = 1e-6
#: How far the two legs' femur (and tibia) lengths may differ for leg relabeling [m].
LEG_LENGTH_TOL = 1e-9
_REFUSED_DECLARATION = (
    "contains a DOCTYPE or ENTITY declaration; XML entity expansion is refused, "
    "remove the declaration"
)
#: The numeric attributes that urdfdom parses inside <link> and <joint>: (tag, attribute)
#: -> number of values.
_NUMERIC_ATTRIBUTES: dict[tuple[str, str], int] = {
    **{("origin", a): 3 for a in ("xyz", "rpy")},
    ("axis", "xyz"): 3,
    ("mass", "value"): 1,
    **{("inertia", a): 1 for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    **{("limit", a): 1 for a in ("lower", "upper", "effort", "velocity")},
    **{("dynamics", a): 1 for a in ("damping", "friction")},
    **{
        ("safety_controller", a): 1
        for a in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")
    },
    **{("calibration", a): 1 for a in ("rising", "falling")},
    **{("mimic", a): 1 for a in ("multiplier", "offset")},
    ("box", "size"): 3,
    **{("cylinder", a): 1 for a in ("radius", "length")},
    ("sphere", "radius"): 1,
    ("mesh", "scale"): 3,
    ("color", "rgba"): 4,
}


@dataclass(frozen=True)
class Leg:
    """One leg of the biped, found by structure.

    Attributes
    ----------
    name
        Name of the hip joint (used only for display).
    hip_joint, knee_joint
        Pinocchio joint ids.
    hip_q, knee_q
        Indices of the joint angles in ``q`` [rad].
    hip_v, knee_v
        Indices of the joint rates in ``v`` [rad/s].
    hip_sign, knee_sign
        +1 when the URDF axis is +y in the world, −1 when it is −y. Convention angles are
        angles about +y: ``angle = sign · q[index]``.
    foot_frame
        Pinocchio frame id of the point foot.
    foot_frame_name
        Its name.
    femur_length, tibia_length
        Hip–knee and knee–foot distances [m].
    hip_effort_limit, knee_effort_limit
        URDF effort limits [N·m].
    """

    name: str
    hip_joint: int
    knee_joint: int
    hip_q: int
    knee_q: int
    hip_v: int
    knee_v: int
    hip_sign: float
    knee_sign: float
    foot_frame: int
    foot_frame_name: str
    femur_length: float
    tibia_length: float
    hip_effort_limit: float
    knee_effort_limit: float


@dataclass(frozen=True)
class Biped:
    """Immutable description of a planar five-link, four-actuator biped.

    Attributes
    ----------
    name
        Robot name from the URDF.
    urdf
        Absolute path of the URDF it was loaded from; for a Pinocchio model given in code,
        the placeholder ``<pinocchio model NAME>`` (no file).
    model
        The Pinocchio model, root joint ``PX · PZ · RY`` (``nq = nv = 7``). Treat it as
        read-only.
    legs
        The two legs, in Pinocchio's joint order.
    torso_frame
        Frame id of the torso (base) body.
    torso_name
        Its link name.
    total_mass
        Sum of all link masses [kg].
    gravity
        Gravity magnitude [m/s²], along −z.
    urdf_sha256
        SHA-256 (hex) of the URDF file's bytes as they were read: the identity of the robot
        that walk records carry (see :func:`rabbit_pin.sim.result.load_record_robot`). For
        a model given in code, the SHA-256 of its numbers (:func:`model_sha256`).
    locked
        The joints locked at load, ``(name, value)`` in the order given [rad or m].
    dropped
        What the loader removed to reach the planar structure: the massless root links
        and their joints (a URDF's ``world`` and floating joint), or the root joint of a
        model given in code.
    package_dirs
        Folders in which ``package://`` mesh names of the URDF are looked up (the
        viewer adds example-robot-data's and ``ROS_PACKAGE_PATH``).
    description
        The URDF text the model was built from (after dropping a massless root), so that
        the viewer reads the same ``<visual>`` elements; ``""`` for a model given in code.
    geometry
        The visual geometry given with a Pinocchio model (re-rooted and reduced with it),
        or ``None``: the viewer then reads :attr:`description`.
    """

    name: str
    urdf: Path
    model: pin.Model
    legs: tuple[Leg, Leg]
    torso_frame: int
    torso_name: str
    total_mass: float
    gravity: float = GRAVITY
    urdf_sha256: str = ""
    locked: tuple[tuple[str, float], ...] = ()
    dropped: tuple[str, ...] = ()
    package_dirs: tuple[Path, ...] = ()
    description: str = field(default="", repr=False)
    geometry: pin.GeometryModel | None = field(default=None, repr=False, compare=False)

    @property
    def nq(self) -> int:
        """Number of configuration coordinates (7)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity coordinates (7)."""
        return int(self.model.nv)

    @property
    def effort_limits(self) -> np.ndarray:
        """Effort limits in joint order ``(hip₀, knee₀, hip₁, knee₁)`` [N·m]."""
        a, b = self.legs
        return np.array(
            [a.hip_effort_limit, a.knee_effort_limit, b.hip_effort_limit, b.knee_effort_limit]
        )

    @property
    def leg_length(self) -> float:
        """Femur plus tibia length [m]."""
        return self.legs[0].femur_length + self.legs[0].tibia_length

    def create_data(self) -> pin.Data:
        """Return fresh Pinocchio scratch space for this model."""
        return self.model.createData()


@dataclass(frozen=True)
class _URDFText:
    """A URDF file read with its checks passed: the text, its hash and its element tree."""

    text: str
    sha256: str
    root: ET.Element


class _Refused(Exception):
    """Raised inside the expat handlers to stop the parse."""


def _check_xml(text: str) -> None:
    """Parse once with expat, refusing a DOCTYPE or ENTITY declaration and deep nesting.

    Comments, CDATA and processing instructions are not declarations: a comment that says
    ``<!DOCTYPE robot>`` is text. The parse stops at the first declaration, before any
    entity is defined or expanded.
    """
    parser = xml.parsers.expat.ParserCreate()
    depth = [0]

    def declaration(*_: Any) -> None:
        raise _Refused(_REFUSED_DECLARATION)

    def start(*_: Any) -> None:
        depth[0] += 1
        if depth[0] > MAX_XML_DEPTH:
            raise _Refused(
                f"elements are nested more than {MAX_XML_DEPTH} deep (line "
                f"{parser.CurrentLineNumber}); a URDF needs about 5 levels"
            )

    def end(*_: Any) -> None:
        depth[0] -= 1

    parser.StartDoctypeDeclHandler = declaration
    parser.EntityDeclHandler = declaration
    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.Parse(text, True)


def _read_safely(path: Path) -> _URDFText:
    try:
        found = path.exists()
    except OSError as exc:  # a name too long for the file system, for example
        raise URDFError(str(path)[:80], f"cannot be read ({exc.strerror or exc})") from None
    if not found:
        raise URDFError(str(path), "file not found; give the path of an existing .urdf file")
    if not path.is_file():
        raise URDFError(str(path), "not a regular file")
    try:
        size = path.stat().st_size
        if size > MAX_URDF_BYTES:
            raise URDFError(str(path), _too_big(size))
        with open(path, "rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError as exc:
        raise URDFError(str(path), f"cannot be read ({exc.strerror or exc})") from None
    if len(data) > MAX_URDF_BYTES:  # it grew since the size was checked
        raise URDFError(str(path), _too_big(len(data)))
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise URDFError(str(path), f"cannot be read as UTF-8 text ({exc})") from None
    try:
        _check_xml(text)
        root = ET.fromstring(text)
    except _Refused as exc:
        raise URDFError(str(path), str(exc)) from None
    except (ET.ParseError, xml.parsers.expat.ExpatError) as exc:
        raise URDFError(str(path), f"malformed XML ({exc})") from None
    if root.tag != "robot":
        raise URDFError(str(path), f"root element is <{root.tag}>, a URDF needs <robot>")
    _check_numbers(path, root)
    _check_elements(path, root)
    return _URDFText(text=text, sha256=hashlib.sha256(data).hexdigest(), root=root)


def _too_big(size: int) -> str:
    return (
        f"the file has {size} bytes, more than the {MAX_URDF_BYTES} (10 MiB) a URDF may have; "
        "remove what the robot does not need (comments, unused links)"
    )


def _check_numbers(path: Path, root: ET.Element) -> None:
    """Every numeric attribute of the links and joints is the right count of finite numbers.

    This is checked before any other parser sees the file: urdfdom prints its own errors
    for a bad number (several lines on the process's stderr) and may go on without it.
    """
    for kind in ("link", "joint"):
        for owner in root.iter(kind):
            for element in owner.iter():
                for attribute, raw in element.attrib.items():
                    count = _NUMERIC_ATTRIBUTES.get((element.tag, attribute))
                    if count is None:
                        continue
                    try:
                        values = [float(x) for x in raw.split()]
                    except ValueError:
                        values = []
                    if len(values) == count and all(math.isfinite(x) for x in values):
                        continue
                    name = owner.get("name", "?")
                    wants = "a finite number" if count == 1 else f"{count} finite numbers"
                    what = f"<{element.tag} {attribute}={raw[:40]!r}> must be {wants}"
                    if element.tag in ("mass", "inertia"):
                        raise InertialParameterError(name, what)
                    raise URDFError(str(path), f"{kind} {name!r}: {what}")


#: The ``<limit>`` attributes that are magnitudes (never negative), and what they bound.
_LIMIT_MAGNITUDES = {
    "effort": "torque (N·m; N for a prismatic joint)",
    "velocity": "speed (rad/s; m/s for a prismatic joint)",
}


def _check_elements(path: Path, root: ET.Element) -> None:
    """The links' and joints' elements say what the model will do, or the file is refused.

    Parsers drop what they do not model without a word: the second ``<inertial>`` of a link,
    a ``<mass>`` left out of an ``<inertial>`` (yourdfpy reads ``None``, urdfdom 0 kg). A
    ``<mimic>`` coupling is refused by :func:`_check_mimic` once the locked joints
    are known. A joint range whose lower end is above its upper one would be
    refused only later, as a standing start outside the range.
    """
    for link in root.findall("link"):
        name = link.get("name", "?")
        inertials = link.findall("inertial")
        if len(inertials) > 1:
            raise URDFError(str(path), f"link {name!r} has {len(inertials)} <inertial> "
                            "elements; a link has at most one: merge them into one")
        if inertials and inertials[0].find("mass") is None:
            raise InertialParameterError(
                name, "its <inertial> has no <mass value=...>; give the link's mass [kg]"
            )
    for joint in root.findall("joint"):
        name, kind = joint.get("name", "?"), joint.get("type", "?")
        limit = joint.find("limit")
        if limit is None or kind not in ("revolute", "prismatic"):
            continue
        # the URDF's defaults, 0 for a missing end (the numbers are checked above)
        lower, upper = float(limit.get("lower", 0.0)), float(limit.get("upper", 0.0))
        if lower > upper:
            raise URDFError(
                str(path), f"joint {name!r}: <limit lower={lower:g} upper={upper:g}> has its "
                "lower end above its upper one (a missing end is 0); give lower <= upper",
            )
        for attribute, what in _LIMIT_MAGNITUDES.items():
            value = float(limit.get(attribute, 0.0))
            if value < 0.0:
                raise URDFError(
                    str(path), f"joint {name!r}: <limit {attribute}={value:g}> is negative; "
                    f"give the joint's largest {what}, a positive number",
                )


@contextmanager
def _python_logs_captured(name: str) -> Iterator[list[str]]:
    """Collect what the logger ``name`` says while the block runs, instead of printing it."""
    logger = logging.getLogger(name)
    messages: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    handler = _Collect()
    saved = logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = saved


def _import_yourdfpy() -> Any:
    """``import yourdfpy``, with a Ctrl-C that comes meanwhile raised after it.

    Its import of trimesh catches ``BaseException`` around optional imports, so a
    ``KeyboardInterrupt`` raised inside it was swallowed and the program ran on. In the
    main thread, with Python's own SIGINT handler in place, a handler that only notes the
    signal stands in while it imports, and ``KeyboardInterrupt`` is raised after it.
    """
    if ("yourdfpy" in sys.modules or threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        import yourdfpy

        return yourdfpy
    came: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, frame: came.append(signum))
    try:
        import yourdfpy
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if came:
        raise KeyboardInterrupt
    return yourdfpy


def _parse_with_yourdfpy(path: Path, text: str) -> Any:
    import io

    yourdfpy = _import_yourdfpy()

    # yourdfpy logs what lxml says; its messages are not passed on (the loader's own
    # checks speak for the file), and a rejection carries the last of them
    with _python_logs_captured("yourdfpy") as logged:
        try:
            # bytes, not str: lxml refuses str input that carries an encoding declaration
            return yourdfpy.URDF.load(
                io.BytesIO(text.encode("utf-8")),
                build_scene_graph=False,
                load_meshes=False,
                mesh_dir=str(path.parent),
            )
        except Exception as exc:  # yourdfpy raises many types; all mean "rejected"
            said = f"; {logged[-1]}" if logged else ""
            raise URDFError(
                str(path), f"rejected by yourdfpy ({type(exc).__name__}: {exc}{said})"
            ) from None


def symmetric_eigenvalues(matrix: np.ndarray) -> np.ndarray:
    """Eigenvalues (ascending) of the symmetric part of ``matrix``; NaN if it is not finite.

    The matrix is scaled by its largest entry first, so that entries near the largest
    double (1e308) neither overflow nor stop LAPACK.
    """
    a = np.asarray(matrix, dtype=float)
    scale = float(np.max(np.abs(a))) if a.size else 0.0
    if not math.isfinite(scale):
        return np.full(a.shape[0], np.nan)
    if scale == 0.0:
        return np.zeros(a.shape[0])
    b = a / scale
    with np.errstate(over="ignore"):  # an eigenvalue beyond 1.8e308 is inf, and refused
        return np.linalg.eigvalsh(0.5 * (b + b.T)) * scale


#: What a link with mass and a zero (or negative) inertia is told.
_NEEDS_IYY = (
    "a link with mass needs a positive-definite inertia, and I_yy > 0 above all (the "
    "planar dynamics turn each body about y): give its <inertia> ixx, iyy, izz > 0 (a thin "
    "rod of mass m and length l has I = m l^2 / 12 about its middle)"
)


def _check_link_inertials(robot: Any) -> None:
    """Every link's declared inertial is physically possible.

    A mass of 0 is allowed (a foot frame, a sensor link): Pinocchio merges such a link into
    the body it is fixed to, and :func:`_check_bodies` then asks every *moving* body for
    mass. A link with mass needs a positive-definite inertia; a massless one a finite,
    positive-semidefinite one (what it adds to its body).
    """
    for link in robot.robot.links:
        inertial = link.inertial
        if inertial is None:
            continue
        if inertial.mass is None or not np.isfinite(inertial.mass) or inertial.mass < 0.0:
            raise InertialParameterError(
                link.name, f"mass {inertial.mass} kg; a mass must be positive (or 0 for a "
                "massless link fixed to a body)"
            )
        inertia = np.asarray(inertial.inertia, dtype=float)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise InertialParameterError(link.name, "inertia tensor is missing or not finite")
        eig = symmetric_eigenvalues(inertia)
        if inertial.mass > 0.0 and not np.all(eig > 0.0):
            raise InertialParameterError(
                link.name,
                f"inertia tensor is not positive definite (eigenvalues {np.round(eig, 6)}); "
                + _NEEDS_IYY,
            )
        if inertial.mass == 0.0 and not np.all(eig >= -1e-12 * max(1.0, abs(eig).max())):
            raise InertialParameterError(
                link.name,
                f"massless link with a negative inertia (eigenvalues {np.round(eig, 6)})",
            )


def _check_mimic(robot: Any, model: pin.Model) -> None:
    """Refuse a ``<mimic>`` coupling on a joint that ``model`` moves.

    Pinocchio would move the joint on its own. ``robot`` is the yourdfpy reading; a joint
    locked away (``model`` lacks it) may mimic another.
    """
    mimics = {j.name: j.mimic.joint for j in robot.robot.joints if j.mimic is not None}
    for joint in model.names:
        if joint in mimics:
            raise NotAPlanarBipedError(
                f"joint {joint!r} mimics joint {mimics[joint]!r} (<mimic>), a coupling the "
                "planar-biped model does not have: remove the <mimic> element to make the "
                "joint independent, or lock the joint"
            )


def _note_joint_friction(model: pin.Model) -> None:
    """One line on stderr for joints with damping or dry friction: they are not simulated.

    The URDF's ``<dynamics damping friction>`` (Pinocchio's ``model.damping`` and
    ``model.friction``) are read but not used: the simulated joints are frictionless, so
    that a walk is not taken for one with them.
    """
    lossy = []
    for j in range(2, model.njoints):  # joint 1 is the planar root
        i = model.joints[j].idx_v
        damping, friction = float(model.damping[i]), float(model.friction[i])
        if damping or friction:
            lossy.append(f"{model.names[j]} (damping {damping:g} N m s/rad, friction "
                         f"{friction:g} N m)")
    if lossy:
        sys.stderr.write(
            "note: the joint damping and friction of " + ", ".join(lossy) + " are not "
            "modelled: the simulated joints are frictionless ('rabbit-pin analyze mismatch "
            "--damping' simulates a damped plant)\n"
        )


#: A revolute range is said to look like degrees when it is wider than a turn and reaches
#: beyond two turns [rad]: ``[0, 115]`` does, Bolt's placeholder ``[-10, 10]`` rad
#: (1.6 turns) does not.
_DEGREES_REACH = 4.0 * math.pi


def _note_degree_ranges(model: pin.Model) -> None:
    """One line on stderr for joint ranges that look like degrees (URDF uses radians).

    A range wider than a full turn (2π rad) that reaches beyond two turns
    (:data:`_DEGREES_REACH`), such as ``[0, 115]``, was most likely written in degrees: it is
    read in radians, and then never binds.
    """
    wide = []
    for j in range(2, model.njoints):  # joint 1 is the planar root
        jm = model.joints[j]
        if jm.nq != 1 or jm.nv != 1:
            continue
        lo = float(model.lowerPositionLimit[jm.idx_q])
        hi = float(model.upperPositionLimit[jm.idx_q])
        if hi - lo > 2.0 * math.pi and max(abs(lo), abs(hi)) > _DEGREES_REACH:
            wide.append((str(model.names[j]), lo, hi))
    if wide:
        name, lo, hi = wide[0]
        sys.stderr.write(
            "note: the ranges of " + ", ".join(f"{n} [{a:g}, {b:g}]" for n, a, b in wide)
            + " rad are wider than a full turn: they look like degrees (URDF uses radians: "
            f"[{lo:g}, {hi:g}] degrees is [{math.radians(lo):.4g}, {math.radians(hi):.4g}] "
            "rad); as read, they never bind\n"
        )


#: A robot heavier than this [kg] is said to look as if its masses were in grams: no
#: walking machine weighs ten tonnes, and RABBIT's 32 kg in grams is 32 000.
_GRAMS_MASS = 1e4


def _note_heavy(total_mass: float) -> None:
    """One line on stderr for a robot heavier than :data:`_GRAMS_MASS` (URDF uses kg)."""
    if total_mass > _GRAMS_MASS:
        sys.stderr.write(
            f"note: the robot weighs {total_mass:g} kg: its masses look like grams (URDF "
            f"uses kilograms: {total_mass:g} g is {total_mass / 1000.0:g} kg)\n"
        )


def _joint_link(joint: ET.Element, end: str) -> str | None:
    """The link named by a joint's ``<parent>`` or ``<child>`` element (``end``)."""
    element = joint.find(end)
    return None if element is None else element.get("link")


def _bare_link(link: ET.Element, joints: list[ET.Element]) -> ET.Element | None:
    """The one joint below ``link`` when the link is massless, without visual; else ``None``."""
    name = link.get("name")
    below = [j for j in joints if _joint_link(j, "parent") == name]
    mass = link.find("inertial/mass")
    massless = mass is None or float(mass.get("value", "0")) == 0.0
    if massless and link.find("visual") is None and len(below) == 1:
        return below[0]
    return None


def _without_inertia(link: ET.Element) -> bool:
    """Whether a link carries no inertia at all: no ``<inertial>``, or zero mass and tensor.

    A boom's links move with the robot: one with a rotational inertia (mass 0, ``iyy`` 1)
    would turn with the torso, and dropping it would lose that inertia.
    """
    inertia = link.find("inertial/inertia")
    if inertia is None:
        return True
    try:
        return all(float(inertia.get(k, "0")) == 0.0
                   for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    except ValueError:  # not a number: not a boom link (the inertial checks say why)
        return False


def _planar_axis(joint: ET.Element) -> str | None:
    """The direction a joint of a planar base made of joints moves along, or ``None``.

    ``"x"`` or ``"z"`` for a prismatic joint along ±x or ±z, ``"y"`` for a revolute (or
    continuous) joint about ±y, each with an origin that does not rotate. The axis is read
    as the URDF gives it (default ``1 0 0``), to :data:`_AXIS_TOL`.
    """
    origin = joint.find("origin")
    rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else
                              "0 0 0").split()]
    axis_element = joint.find("axis")
    xyz = axis_element.get("xyz", "1 0 0") if axis_element is not None else "1 0 0"
    axis = np.array([float(v) for v in xyz.split()])
    norm = float(np.linalg.norm(axis))
    if any(abs(a) > _AXIS_TOL for a in rpy) or norm == 0.0:
        return None
    unit = np.abs(axis / norm)
    kinds = {"prismatic": ("x", "z"), "revolute": ("y",), "continuous": ("y",)}
    for kind in kinds.get(joint.get("type", ""), ()):
        off = np.delete(unit, "xyz".index(kind))  # each other component, as for the legs
        if np.all(off <= _AXIS_TOL):
            return kind
    return None


def _boom(
    links: dict[str | None, ET.Element], joints: list[ET.Element], first: ET.Element
) -> list[tuple[ET.Element, ET.Element]] | None:
    """A planar base made of joints below the root: its three links and joints, or ``None``.

    From the root link down, three joints, a prismatic along x, a prismatic along z and a
    revolute about ±y in any order (:func:`_planar_axis`), joined by links without mass,
    inertia or visual, each with that one joint below it: a boom (or planar
    gantry) that lets the robot move in the sagittal plane only. The root link is checked
    by the caller.
    """
    chain: list[tuple[ET.Element, ET.Element]] = []
    link, joint = links[_joint_link(first, "parent")], first
    for i in range(3):
        chain.append((link, joint))
        if i == 2:
            break
        child = links.get(_joint_link(joint, "child"))
        below = None if child is None else _bare_link(child, joints)
        if child is None or below is None or not _without_inertia(child):
            return None
        link, joint = child, below
    if sorted(_planar_axis(j) or "" for _, j in chain) != ["x", "y", "z"]:
        return None
    return chain


def _dummy_roots(root: ET.Element) -> list[tuple[ET.Element, ET.Element]]:
    """The massless root links (``world``) to drop, each with the one joint below it.

    A root link qualifies when it has no mass (no ``<inertial>``, or mass 0), no visual,
    and exactly one child joint, of type ``floating``, ``planar`` or ``fixed``: it stands
    for the world or a floating base, which the planar root joint replaces. So does a
    planar base made of joints (:func:`_boom`): the root link and the two links below it,
    with their prismatic x, prismatic z and revolute y joints. Repeated while the new root
    qualifies.
    """
    links = {link.get("name"): link for link in root.findall("link")}
    joints = list(root.findall("joint"))
    dropped: list[tuple[ET.Element, ET.Element]] = []
    while True:
        children = {_joint_link(j, "child") for j in joints}
        roots = [name for name in links if name not in children]
        if len(roots) != 1:
            return dropped
        below = _bare_link(links[roots[0]], joints)
        if below is None:
            return dropped
        if below.get("type") in _ROOT_JOINT_TYPES:
            chain = [(links[roots[0]], below)]
        else:
            boom = _boom(links, joints, below)
            if boom is None:
                return dropped
            chain = boom
        for link, joint in chain:
            dropped.append((link, joint))
            del links[link.get("name")]
            joints.remove(joint)


def _drop_dummy_roots(text: str, root: ET.Element) -> tuple[str, tuple[str, ...]]:
    """The URDF text without its massless root links (:func:`_dummy_roots`), and their names."""
    dropped = _dummy_roots(root)
    if not dropped:
        return text, ()
    tree = ET.fromstring(text)  # a copy: the caller's tree is left as read
    names = set()
    for link, joint in dropped:
        names.add(("link", link.get("name")))
        names.add(("joint", joint.get("name")))
    for element in list(tree):
        if (element.tag, element.get("name")) in names:
            tree.remove(element)
    described = tuple(
        f"link {link.get('name')!r} and its {joint.get('type')} joint {joint.get('name')!r}"
        for link, joint in dropped
    )
    return ET.tostring(tree, encoding="unicode"), described


def _planar_root() -> pin.JointModelComposite:
    root = pin.JointModelComposite(3)
    root.addJoint(pin.JointModelPX())
    root.addJoint(pin.JointModelPZ())
    root.addJoint(pin.JointModelRY())
    return root


@contextmanager
def _native_stderr_captured() -> Iterator[list[str]]:
    """Capture what C++ code (urdfdom) writes to file descriptor 2 while the block runs.

    urdfdom prints its parse errors to the process's stderr, several lines long, and throws
    a generic exception; the captured text goes into the one-line error instead. If fd 2
    cannot be redirected, nothing is captured.
    """
    captured: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield captured
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield captured
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            captured.append(tmp.read().decode("utf-8", errors="replace"))


def _build_model(path: Path, text: str) -> tuple[pin.Model, str]:
    """Build the Pinocchio model; return it with what urdfdom printed (its warnings)."""
    failure: Exception | None = None
    with _native_stderr_captured() as console:
        try:
            model = pin.buildModelFromXML(text, _planar_root())
        except Exception as exc:  # Pinocchio raises ValueError/RuntimeError on bad URDF
            failure = exc
    printed = "".join(console)
    if failure is not None:
        detail = " ".join(re.sub(r"at line \d+ in \S+", "", printed).split())
        detail = detail.removeprefix("Error: ").strip()
        reason = f"{str(failure).rstrip('.')}: {detail}" if detail else str(failure)
        raise URDFError(str(path), f"rejected by Pinocchio ({reason})") from None
    return model, printed


def _joint_axis_y(model: pin.Model, data: pin.Data, joint: int) -> float:
    """Return ±1 for a revolute joint about ±y (world), or raise."""
    name = model.names[joint]
    jm = model.joints[joint]
    if jm.nv == 1 and jm.nq == 2:  # Pinocchio's unbounded revolute: a URDF "continuous"
        raise NotAPlanarBipedError(
            f"joint {name!r} is continuous; the hips and knees must be type=\"revolute\" "
            "with <limit lower upper effort> (the ranges and effort limits are used)"
        )
    if jm.nv != 1 or jm.nq != 1:
        raise NotAPlanarBipedError(
            f"joint {name!r} has nq={jm.nq}, nv={jm.nv}; only revolute joints with limits "
            "(nq = nv = 1) are supported"
        )
    jac = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.WORLD)[:, jm.idx_v]
    ang = jac[3:]
    if np.linalg.norm(ang) < _AXIS_TOL:
        if jm.shortname().startswith("JointModelP"):  # PX, PY, PZ, PrismaticUnaligned
            raise NotAPlanarBipedError(
                f"joint {name!r} is prismatic; a planar biped has revolute hips and knees only"
            )
        raise NotAPlanarBipedError(
            f"joint {name!r} turns about a zero axis (<axis xyz=\"0 0 0\"/>, or an <axis> "
            "without xyz); give it the axis \"0 1 0\" or \"0 -1 0\""
        )
    if abs(abs(ang[1]) - 1.0) > _AXIS_TOL or abs(ang[0]) > _AXIS_TOL or abs(ang[2]) > _AXIS_TOL:
        tilt = float(np.arctan2(np.hypot(ang[0], ang[2]), abs(ang[1])))
        raise NotAPlanarBipedError(
            f"joint {name!r} turns about {np.array2string(ang, precision=9)} in the world, "
            f"{tilt:.3g} rad from ±y; every joint axis must be normal to the sagittal x-z "
            f"plane (±y, to {_AXIS_TOL:g})"
        )
    return float(np.sign(ang[1]))


def _foot_frame(model: pin.Model, knee: int, named: Sequence[int] = ()) -> int:
    """The point foot on the knee's body: a named frame, or the one farthest from the knee.

    With ``named`` (frame ids given by the user), the one on the knee's body. Otherwise the
    frame (not a joint frame) farthest from the knee axis in the sagittal plane; frames at
    one point (a fixed joint and its child link) are one candidate, the link's frame
    preferred. Two candidates at different points equally far are ambiguous.
    """
    if named:
        mine = [fid for fid in named if model.frames[fid].parentJoint == knee]
        if len(mine) != 1:
            raise NotAPlanarBipedError(
                f"the leg ending at joint {model.names[knee]!r} has {len(mine)} of the named "
                f"feet ({[model.frames[f].name for f in named]}) on its shank; name one foot "
                "frame per leg"
            )
        return mine[0]
    candidates: list[tuple[float, int]] = []
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != knee or frame.type == pin.FrameType.JOINT:
            continue
        d = float(np.linalg.norm(frame.placement.translation[[0, 2]]))
        if d >= _STRAIGHT_TOL:
            candidates.append((d, fid))
    if not candidates:
        # a link fixed to the shank at the knee itself: a foot there, not a missing one
        at_knee = [frame.name for frame in model.frames
                   if frame.parentJoint == knee and frame.type == pin.FrameType.BODY
                   and model.frames[frame.parentFrame].type == pin.FrameType.FIXED_JOINT]
        if at_knee:
            raise NotAPlanarBipedError(
                f"the leg ending at joint {model.names[knee]!r} has its foot frame(s) "
                f"{at_knee} at the knee: a tibia of zero length; put the foot's fixed joint "
                "at the tip of the shank (its <origin>)"
            )
        raise NotAPlanarBipedError(
            f"the leg ending at joint {model.names[knee]!r} has no foot frame; add a fixed "
            "joint and a link at the tip of the shank"
        )
    far = max(d for d, _ in candidates)
    tips = [fid for d, fid in candidates if d >= far - 1e-12]
    points = [model.frames[fid].placement.translation[[0, 2]] for fid in tips]
    if any(np.linalg.norm(p - points[0]) > _STRAIGHT_TOL for p in points):
        raise NotAPlanarBipedError(
            f"the foot of the leg ending at joint {model.names[knee]!r} is ambiguous: frames "
            f"{[model.frames[f].name for f in tips]} are equally far from the knee at "
            "different points; name the feet (feet=(...), --feet A,B)"
        )
    bodies = [fid for fid in tips if model.frames[fid].type == pin.FrameType.BODY]
    return (bodies or tips)[-1]


def _named_frames(model: pin.Model, feet: Sequence[str] | None) -> tuple[int, ...]:
    """Frame ids of the named feet, checked: two distinct names of existing frames."""
    if feet is None:
        return ()
    if isinstance(feet, str) or not isinstance(feet, Sequence):
        raise ParameterTypeError(
            "feet", feet, f"must be a pair of frame names, got {type(feet).__name__}"
        )
    names = list(feet)
    if len(names) != 2 or len(set(names)) != 2 or not all(isinstance(n, str) for n in names):
        raise ParameterError("feet", feet, "must name two different foot frames")
    ids = []
    children = _children(model)
    for name in names:
        if not model.existFrame(name):
            shank = sorted(
                {
                    f.name
                    for f in model.frames
                    if f.type != pin.FrameType.JOINT
                    and f.parentJoint > 1
                    and not children[f.parentJoint]
                }
            )
            raise NotAPlanarBipedError(
                f"no frame named {name!r} for a foot (frames on the shanks: {shank})"
            )
        ids.append(int(model.getFrameId(name)))
    return tuple(ids)


def _children(model: pin.Model) -> dict[int, list[int]]:
    """Child joints of every joint."""
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        children[model.parents[j]].append(j)
    return children


def _not_sagittal(model: pin.Model, data: pin.Data) -> list[str]:
    """Names of the 1-dof joints below the root that do not turn about ±y: lock candidates."""
    names = []
    for j in range(2, model.njoints):
        jm = model.joints[j]
        if jm.nv != 1:
            names.append(model.names[j])
            continue
        ang = pin.getJointJacobian(model, data, j, pin.ReferenceFrame.WORLD)[3:, jm.idx_v]
        if abs(abs(ang[1]) - 1.0) > _AXIS_TOL:
            names.append(model.names[j])
    return names


#: The torso's mass is on the root but no BODY frame names it (a model built in code).
_NO_TORSO_FRAME = (
    "the torso has no BODY frame: the model's root body ({mass:.4g} kg: the inertia on "
    "joint 0, the universe, of a fixed-base model, or on its root joint) is named by no "
    "frame of type BODY; add one, e.g. model.addBodyFrame('torso', 0, pin.SE3.Identity(), "
    "0) for a fixed-base model (on the root joint's id and frame otherwise), and load the "
    "model again"
)
#: What a model built in code is told when its root body has no mass.
_NO_TORSO_INERTIA = (
    "; give the torso's inertia to the model's root body: model.appendBodyToJoint(0, "
    "inertia, pin.SE3.Identity()) for a fixed-base model (the root joint's id otherwise), "
    "with a BODY frame for it, model.addBodyFrame('torso', 0, pin.SE3.Identity(), 0)"
)


def _root_hint(model: pin.Model, hips: Sequence[int]) -> str:
    """Why the root link carries fewer than two legs, as far as the model tells."""
    root = next((repr(f.name) for f in model.frames  # a model in code may name it nowhere
                 if f.parentJoint == 1 and f.type == pin.FrameType.BODY), "unnamed")
    kind = {"JointModelFreeFlyer": "floating", "JointModelPlanar": "planar"}.get(
        model.joints[hips[0]].shortname() if len(hips) == 1 else "")
    if kind is not None:
        return (
            f"; the root link ({root}) is joined to the robot by the {kind} joint "
            f"{model.names[hips[0]]!r} and kept as the torso because it has a mass, an "
            "inertia or a visual: a root link that stands for the world has none of them "
            "(then it and its joint are dropped, and the link below is the torso)"
        )
    if model.inertias[1].mass == 0.0 and hips:
        return _BOOM_HINT
    return (
        f"; the root link (the one that is no joint's child, {root}) must be the "
        "torso, with both legs' hips on it, so re-root the tree at the torso"
    )


#: What a massless root link that carries joints is told (a boom the loader did not take).
_BOOM_HINT = (
    "; the root link has no mass: if these joints are a planar base made of joints (a "
    "boom), remove them so that the torso is the root link, or joined to a massless root "
    "link by one floating, planar or fixed joint (a boom of a prismatic x, a prismatic z "
    "and a revolute y joint between links without mass, inertia or visual, origins without "
    "rotation, is itself replaced by the planar base)"
)


def _lock_value(model: pin.Model, joint: int) -> float:
    """The angle a lock hint proposes for ``joint``: 0, or the end of its range nearest 0."""
    jm = model.joints[joint]
    if jm.nq != 1:
        return 0.0
    lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
    return float(min(max(0.0, lo), hi))


#: The most joints a lock hint lists in full, with the ``--lock`` to type.
_MAX_LOCK_HINT = 8


def _lock_hint(model: pin.Model, names: Sequence[str], what: str) -> str:
    """``"; lock WHAT (A, B) with locked={...} or --lock A=0,B=0"``: a message's tail.

    Each joint is proposed at 0, or at the end of its range nearest 0. Beyond
    :data:`_MAX_LOCK_HINT` joints the option is shown with placeholders.
    """
    if len(names) > _MAX_LOCK_HINT:
        shown = ", ".join(names[:_MAX_LOCK_HINT])
        return (
            f"; lock {what} ({len(names)} joints: {shown}, ...) with --lock "
            "NAME=ANGLE,... (API: locked={NAME: ANGLE, ...})"
        )
    pairs = [(n, _lock_value(model, int(model.getJointId(n)))) for n in names]
    return (
        f"; lock {what} ({', '.join(names)}) with "
        f"locked={{{', '.join(f'{n!r}: {v!r}' for n, v in pairs)}}} or --lock "
        + ",".join(f"{n}={v:g}" for n, v in pairs)
    )


def _chain(children: dict[int, list[int]], first: int) -> list[int]:
    """The joints of the subtree that starts at joint ``first``, in depth-first order."""
    joints, todo = [], [first]
    while todo:
        j = todo.pop()
        joints.append(j)
        todo.extend(reversed(children[j]))
    return joints


def _extra_chains_hint(model: pin.Model, children: dict[int, list[int]], hips: list[int]) -> str:
    """What to lock when the torso carries more than two chains (a waist, arms).

    A chain that could be a leg is unbranched with two joints or more (a hip and a knee at
    least). With exactly two such chains, the others are named with the ``--lock`` that
    removes them; otherwise every chain is listed, to lock all but the two legs.
    """
    chains = {h: _chain(children, h) for h in hips}
    legs = [h for h, js in chains.items()
            if len(js) >= 2 and all(len(children[j]) <= 1 for j in js)]
    if len(legs) == 2:
        extra = [str(model.names[j]) for h in hips if h not in legs for j in chains[h]]
        return _lock_hint(model, extra, "the joints of the chains that are not hip-knee legs")
    listed = "; ".join(
        ", ".join(str(model.names[j]) for j in js[:_MAX_LOCK_HINT])
        + (f", ... ({len(js)} joints)" if len(js) > _MAX_LOCK_HINT else "")
        for js in chains.values()
    )
    return (
        f"; which two are the legs is not clear from the structure (chains: {listed}): lock "
        "the joints of every chain but the two legs with --lock NAME=ANGLE,... (API: "
        "locked={NAME: ANGLE, ...})"
    )


def _shank_points(model: pin.Model, knee: int) -> list[tuple[np.ndarray, int]]:
    """The distinct points of the frames on the knee's body, as ``(x-z position, frame)``.

    Joint frames are left out; frames at one point (a fixed joint and its child link) are
    one point, named by the link's (body) frame.
    """
    points: list[tuple[np.ndarray, int]] = []
    for fid, frame in enumerate(model.frames):
        if frame.parentJoint != knee or frame.type == pin.FrameType.JOINT:
            continue
        p = np.asarray(frame.placement.translation)[[0, 2]]
        same = [i for i, (q, _) in enumerate(points) if np.linalg.norm(p - q) <= _STRAIGHT_TOL]
        if not same:
            points.append((p, fid))
        elif frame.type == pin.FrameType.BODY:
            i = same[0]
            if model.frames[points[i][1]].type != pin.FrameType.BODY:
                points[i] = (points[i][0], fid)
    return points


def _feet_below(model: pin.Model, data: pin.Data, knee: int) -> list[int]:
    """Frames on the knee's body straight below the knee at ``q = 0``, the farthest first.

    ``data`` holds the frame placements at ``q = 0``. Frames at one point count once
    (:func:`_shank_points`).
    """
    p_knee = data.oMi[knee].translation
    below = []
    for _, fid in _shank_points(model, knee):
        dx, dz = data.oMf[fid].translation[[0, 2]] - p_knee[[0, 2]]
        if abs(dx) <= _STRAIGHT_TOL and dz < -_STRAIGHT_TOL:
            below.append((float(dz), fid))
    return [fid for _, fid in sorted(below)]


def _feet_hint(
    model: pin.Model, data: pin.Data, hips: list[int], hip: int, knee: int, foot: int
) -> str:
    """A message's tail: the frames of the shank straight below the knee, and the ``--feet``.

    The frames are those on the knee's body of the leg at ``hip`` other than ``foot``; the
    ``--feet`` pair takes each leg's farthest such frame, when both legs have one. ``""``
    when there is no such frame.
    """
    mine = [f for f in _feet_below(model, data, knee) if f != foot]
    if not mine:
        return ""
    names = [model.frames[f].name for f in mine]
    children = _children(model)
    pair: list[str] = []
    for h in hips:
        below = mine if h == hip else (
            _feet_below(model, data, children[h][0]) if len(children[h]) == 1 else [])
        if below:
            pair.append(model.frames[below[0]].name)
    said = f" (its shank carries {names} straight below the knee)"
    if len(pair) == 2:
        return f"{said}: --feet {pair[0]},{pair[1]} (API: feet={tuple(pair)!r})"
    return f"{said}, one frame per leg, with --feet A,B (API: feet=(A, B))"


def _require_straight_leg(
    model: pin.Model,
    data: pin.Data,
    hips: list[int],
    hip: int,
    knee: int,
    foot: int,
    named: bool,
) -> None:
    """The knee straight below the hip and the foot straight below the knee at ``q = 0``.

    ``data`` holds the placements at ``q = 0``. A point at the joint above it (within
    ``_STRAIGHT_TOL``) is a segment of zero length, and is said to be one; a foot frame
    that is not below the knee is named, with the frames of its shank that are.
    """
    leg = model.names[hip]
    p_hip, p_knee = data.oMi[hip].translation, data.oMi[knee].translation
    p_foot = data.oMf[foot].translation
    dx, dz = p_knee[0] - p_hip[0], p_knee[2] - p_hip[2]
    if math.hypot(dx, dz) <= _STRAIGHT_TOL:
        raise NotAPlanarBipedError(
            f"at zero joint angles the knee {model.names[knee]!r} of leg {leg!r} is at the "
            f"hip joint above it (dx={dx:.4g} m, dz={dz:.4g} m): a femur of zero length; the "
            "knee must hang below the hip by the femur's length at q = 0"
        )
    if abs(dx) > _STRAIGHT_TOL or dz >= 0.0:
        raise NotAPlanarBipedError(
            f"at zero joint angles the knee of leg {leg!r} is not straight below the joint "
            f"above it (dx={dx:.4g} m, dz={dz:.4g} m); the convention needs straight legs "
            "hanging below the hip at q = 0"
        )
    name = model.frames[foot].name
    dx, dz = p_foot[0] - p_knee[0], p_foot[2] - p_knee[2]
    hint = _feet_hint(model, data, hips, hip, knee, foot)
    if math.hypot(dx, dz) <= _STRAIGHT_TOL:
        raise NotAPlanarBipedError(
            f"at zero joint angles the foot frame {name!r} of leg {leg!r} is at the knee "
            f"joint above it (dx={dx:.4g} m, dz={dz:.4g} m): a tibia of zero length; name "
            "the frame at the end of the shank as the foot"
            + (hint or " with --feet (API: feet=...)")
        )
    if abs(dx) > _STRAIGHT_TOL or dz >= 0.0:
        chosen = "named as the foot" if named else (
            "taken as the foot: the frame on the shank farthest from the knee")
        raise NotAPlanarBipedError(
            f"at zero joint angles the foot of leg {leg!r} is not straight below the joint "
            f"above it: frame {name!r} ({chosen}) is at dx={dx:.4g} m, dz={dz:.4g} m from "
            "the knee; the convention needs straight legs hanging below the hip at q = 0"
            + (f"; name the frame at the end of the shank as the foot{hint}" if hint else
               "; no other frame on its shank is straight below the knee")
        )


def _identify_legs(model: pin.Model, feet: Sequence[str] | None = None) -> tuple[Leg, Leg]:
    data = model.createData()
    q0 = pin.neutral(model)
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q0)

    named = _named_frames(model, feet)
    children = _children(model)
    hips = children[1]
    if len(hips) != 2:
        raise NotAPlanarBipedError(
            f"the torso carries {len(hips)} chain(s) of joints "
            f"({[model.names[h] for h in hips]}); a biped has exactly two legs"
            + (_extra_chains_hint(model, children, hips) if len(hips) > 2
               else _root_hint(model, hips))
        )
    if model.njoints - 2 != 4:
        extra = _not_sagittal(model, data)
        hint = (
            _lock_hint(model, extra, "the joints that do not turn about ±y")
            if extra and model.njoints - 2 - len(extra) == 4
            else ""
        )
        raise NotAPlanarBipedError(
            f"found {model.njoints - 2} actuated joints; a planar five-link biped has four "
            f"(a hip and a knee per leg){hint}"
        )
    legs = []
    for hip in hips:
        knees = children[hip]
        if len(knees) != 1:
            raise NotAPlanarBipedError(
                f"leg at hip {model.names[hip]!r} has {len(knees)} joint(s) after the hip; "
                "each leg needs exactly one knee"
            )
        knee = knees[0]
        if children[knee]:
            raise NotAPlanarBipedError(
                f"leg at hip {model.names[hip]!r} has joints after the knee; each leg is "
                "hip - knee - point foot"
            )
        hip_sign = _joint_axis_y(model, data, hip)
        knee_sign = _joint_axis_y(model, data, knee)
        foot = _foot_frame(model, knee, named)
        _require_straight_leg(model, data, hips, hip, knee, foot, bool(named))
        p_hip = data.oMi[hip].translation
        p_knee = data.oMi[knee].translation
        p_foot = data.oMf[foot].translation
        jm_h, jm_k = model.joints[hip], model.joints[knee]
        legs.append(
            Leg(
                name=model.names[hip],
                hip_joint=hip,
                knee_joint=knee,
                hip_q=jm_h.idx_q,
                knee_q=jm_k.idx_q,
                hip_v=jm_h.idx_v,
                knee_v=jm_k.idx_v,
                hip_sign=hip_sign,
                knee_sign=knee_sign,
                foot_frame=foot,
                foot_frame_name=model.frames[foot].name,
                femur_length=float(abs(p_hip[2] - p_knee[2])),
                tibia_length=float(abs(p_knee[2] - p_foot[2])),
                hip_effort_limit=float(model.effortLimit[jm_h.idx_v]),
                knee_effort_limit=float(model.effortLimit[jm_k.idx_v]),
            )
        )
    a, b = legs
    for attr in ("femur_length", "tibia_length"):
        if abs(getattr(a, attr) - getattr(b, attr)) > LEG_LENGTH_TOL:
            raise NotAPlanarBipedError(
                f"the legs differ in {attr} ({getattr(a, attr):.6g} vs "
                f"{getattr(b, attr):.6g} m); leg relabeling needs legs of the same lengths "
                f"(within {LEG_LENGTH_TOL:g} m; their masses and inertias may differ)"
            )
    for leg in legs:
        if not (leg.hip_effort_limit > 0 and leg.knee_effort_limit > 0):
            raise NotAPlanarBipedError(
                f"leg {leg.name!r} has a non-positive effort limit; set <limit effort=...> "
                "on its hip and knee"
            )
        for joint, effort in ((leg.hip_joint, leg.hip_effort_limit),
                              (leg.knee_joint, leg.knee_effort_limit)):
            if not math.isfinite(effort):
                raise NotAPlanarBipedError(
                    f"joint {model.names[joint]!r} has an infinite effort limit; the "
                    "controller's torque rows and the simulator's torque check need finite "
                    "limits: give each hip and knee a finite effort (a pinocchio.Model's "
                    "effortLimit)"
                )
    hip_a, hip_b = data.oMi[a.hip_joint].translation, data.oMi[b.hip_joint].translation
    if abs(hip_a[0] - hip_b[0]) > _STRAIGHT_TOL or abs(hip_a[2] - hip_b[2]) > _STRAIGHT_TOL:
        raise NotAPlanarBipedError(
            "the two hip axes are not on one line normal to the sagittal plane; both legs "
            "must hang from the same hip point"
        )
    return a, b


def body_name(model: pin.Model, joint: int) -> str:
    """Link name of the rigid body moved by ``joint`` (fixed child links merged into it).

    The body frame that hangs directly from the joint frame; else the first body frame on
    the joint (a model re-rooted by ``appendModel`` has a fixed frame in between); else the
    name of the joint itself.
    """
    bodies = [
        f for f in model.frames if f.parentJoint == joint and f.type == pin.FrameType.BODY
    ]
    direct = [f for f in bodies if model.frames[f.parentFrame].type == pin.FrameType.JOINT]
    return (direct or bodies)[0].name if bodies else str(model.names[joint])


def _check_bodies(model: pin.Model, in_code: bool = False) -> None:
    """Every moving body has a positive mass (in range) and a positive-definite inertia.

    ``in_code``: the model was built in code, not read from a URDF (the hints differ).
    """
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        name = body_name(model, j)
        # the root joint is the floating base the loader adds: its body is the URDF's root
        body = "the base body" if j == 1 else f"the body moved by joint {model.names[j]!r}"
        in_model = f"the model's inertia of joint {model.names[j]!r}: pin.Inertia(mass, lever, I)"
        numbers = np.concatenate(([inertia.mass], inertia.lever, inertia.inertia.ravel()))
        if not np.all(np.isfinite(numbers)):
            raise InertialParameterError(
                name, f"{body} has a mass, centre of mass or inertia that is not finite "
                f"(mass {inertia.mass:g} kg, lever {inertia.lever}); give finite ones"
                + (f" ({in_model})" if in_code else "")
            )
        if inertia.mass <= 0.0:
            hint = ("; give its link a positive <mass value=...> inside <inertial> (a "
                    "missing or misspelled <inertial> tag also gives 0 kg: parsers skip tags "
                    "they do not know)" if inertia.mass == 0.0 else "; give it a positive mass")
            if in_code:
                hint = (_NO_TORSO_INERTIA if j == 1 and inertia.mass == 0.0
                        else f"; give it a positive mass ({in_model})")
            raise InertialParameterError(name, f"{body} has mass {inertia.mass:g} kg{hint}")
        eig = symmetric_eigenvalues(inertia.inertia)
        if not np.all(eig > 0.0):
            needs = (f"a body with mass needs a positive-definite inertia, and I_yy > 0 above "
                     f"all ({in_model}, I positive definite)" if in_code else _NEEDS_IYY)
            raise InertialParameterError(
                name, f"{body} has a non-positive-definite inertia {eig}; {needs}"
            )
        low, high = BODY_MASS_RANGE
        if not low <= inertia.mass <= high:
            raise InertialParameterError(
                name,
                f"the body has mass {inertia.mass:.3g} kg (with its fixed links), outside "
                f"[{low:g}, {high:g}] kg; check the URDF's units (masses in kg)",
            )


#: A leg longer than this [m] is taken to be in millimetres when the mass matrix is refused.
_IMPLAUSIBLE_LEG_LENGTH = 10.0


def _check_conditioning(model: pin.Model, leg_length: float = 0.0) -> None:
    """Refuse masses and inertias that double precision cannot resolve together.

    ``leg_length`` [m]: above :data:`_IMPLAUSIBLE_LEG_LENGTH`, the message says that the
    lengths may be in millimetres.
    """
    data = model.createData()
    M = pin.crba(model, data, pin.neutral(model))
    eig = symmetric_eigenvalues(np.triu(M) + np.triu(M, 1).T)
    cond = eig[-1] / eig[0] if eig[0] > 0.0 else math.inf
    if not cond <= MAX_MASS_MATRIX_CONDITION:
        masses = ", ".join(
            f"{body_name(model, j)} {model.inertias[j].mass:.3g} kg "
            f"{model.inertias[j].inertia[1, 1]:.3g} kg m^2"
            for j in range(1, model.njoints)
        )
        raise InertialParameterError(
            None,
            f"the mass matrix at q = 0 has condition number {cond:.3g}, more than "
            f"{MAX_MASS_MATRIX_CONDITION:g}: the masses and inertias differ by too much for "
            f"double precision (bodies: {masses}); check the URDF's inertial values"
            + (f"; the legs are {leg_length:.4g} m long: the lengths may be in millimetres "
               "(URDF uses metres)" if leg_length > _IMPLAUSIBLE_LEG_LENGTH else ""),
        )


def urdf_file_sha256(path: str | os.PathLike[str]) -> str | None:
    """SHA-256 (hex) of a URDF file's bytes, as :attr:`Biped.urdf_sha256` records it.

    ``None`` if the file is missing, unreadable or larger than :data:`MAX_URDF_BYTES`.
    """
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_URDF_BYTES + 1)
    except OSError:
        return None
    return hashlib.sha256(data).hexdigest() if len(data) <= MAX_URDF_BYTES else None


def read_urdf(urdf: str | os.PathLike[str]) -> Any:
    """Read a URDF with the loader's safety checks and parse it with yourdfpy.

    yourdfpy is the human-readable inspector (links, joints, axes, limits as written);
    :func:`load_biped` is the strict loader. Used by ``rabbit-pin check``.

    Returns
    -------
    yourdfpy.URDF
        The parsed file (no meshes loaded).

    Raises
    ------
    URDFError
        What :func:`load_biped` raises for the file itself (missing, too large, unsafe,
        malformed, refused by yourdfpy).
    InertialParameterError
        A mass or inertia attribute that is not a finite number.
    """
    path = require_path(urdf, "urdf").expanduser().resolve()
    return _parse_with_yourdfpy(path, _read_safely(path).text)


@dataclass(frozen=True)
class _Source:
    """A robot description turned into a planar-rooted Pinocchio model, before locking."""

    model: pin.Model
    geometry: pin.GeometryModel | None
    path: Path
    sha256: str
    description: str = ""
    dropped: tuple[str, ...] = ()
    warnings: str = ""
    robot: Any = None  # the yourdfpy reading of a URDF, for the link-level checks


def _urdf_source(urdf: str | os.PathLike[str] | None) -> _Source:
    path = require_path(urdf, "urdf").expanduser().resolve() if urdf is not None else urdf_path()
    read = _read_safely(path)
    robot = _parse_with_yourdfpy(path, read.text)
    text, dropped = _drop_dummy_roots(read.text, read.root)
    model, warnings = _build_model(path, text)
    return _Source(
        model=model,
        geometry=None,
        path=path,
        sha256=read.sha256,
        description=text,
        dropped=dropped,
        warnings=warnings,
        robot=robot,
    )


def _is_planar_root(model: pin.Model) -> bool:
    """Joint 1 is the planar base ``PX · PZ · RY`` under the universe."""
    if model.njoints < 2 or model.parents[1] != 0:
        return False
    jm = model.joints[1]
    if jm.shortname() != "JointModelComposite":
        return False
    parts = [j.shortname() for j in jm.extract().joints]
    return parts == ["JointModelPX", "JointModelPZ", "JointModelRY"]


def model_sha256(model: pin.Model) -> str:
    """SHA-256 of a Pinocchio model's structure and numbers: its identity in walk records.

    Joint names, types, parents, placements, inertias and limits, and the frames' names,
    parents and placements, in order. Two models with the same value hash alike.
    """
    h = hashlib.sha256()
    for j in range(model.njoints):
        jm, inertia = model.joints[j], model.inertias[j]
        h.update(f"{model.names[j]}|{jm.shortname()}|{model.parents[j]}|".encode())
        h.update(np.asarray(model.jointPlacements[j].homogeneous, dtype=float).tobytes())
        h.update(np.asarray([inertia.mass, *inertia.lever], dtype=float).tobytes())
        h.update(np.asarray(inertia.inertia, dtype=float).tobytes())
    for limits in (model.effortLimit, model.lowerPositionLimit, model.upperPositionLimit):
        h.update(np.asarray(limits, dtype=float).tobytes())
    for f in model.frames:
        h.update(f"{f.name}|{f.parentJoint}|{int(f.type)}|".encode())
        h.update(np.asarray(f.placement.homogeneous, dtype=float).tobytes())
    return h.hexdigest()


def _reduce(
    model: pin.Model, geometry: pin.GeometryModel | None, joints: list[int], q: np.ndarray
) -> tuple[pin.Model, pin.GeometryModel | None]:
    """``pin.buildReducedModel`` with or without a geometry model."""
    if geometry is None:
        return pin.buildReducedModel(model, joints, q), None
    reduced, geoms = pin.buildReducedModel(model, [geometry], joints, q)
    return reduced, geoms[0]


def _joint_at(model: pin.Model, i: int, tangent: bool) -> str:
    """Name of the joint whose configuration (``tangent``: velocity) entries hold index ``i``."""
    for j in range(1, model.njoints):
        jm = model.joints[j]
        start, size = (jm.idx_v, jm.nv) if tangent else (jm.idx_q, jm.nq)
        if start <= i < start + size:
            return str(model.names[j])
    return "?"


def _model_source(model: pin.Model, geometry: pin.GeometryModel | None) -> _Source:
    """A Pinocchio model built in code, given the planar root joint if it lacks it."""
    if geometry is not None:
        geometry = require_instance(geometry, "geometry", pin.GeometryModel)
    numbers = [np.asarray(p.homogeneous) for p in model.jointPlacements]
    numbers += [np.asarray(f.placement.homogeneous) for f in model.frames]
    if not all(np.all(np.isfinite(x)) for x in numbers):
        raise NotAPlanarBipedError(
            f"model {model.name!r}: a joint or frame placement is not finite"
        )
    for lower, upper, what, tangent in (
        (model.lowerPositionLimit, model.upperPositionLimit, "position", False),
        (model.lowerEffortLimit, model.upperEffortLimit, "effort", True),
    ):
        lo, hi = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        bad = np.isnan(lo) | np.isnan(hi) | (lo > hi)
        if bad.any():
            i = int(np.argmax(bad))
            joint = _joint_at(model, i, tangent)
            fault = "NaN" if np.isnan(lo[i]) or np.isnan(hi[i]) else "lower above upper"
            raise NotAPlanarBipedError(
                f"model {model.name!r}: joint {joint!r} has {what} limits [{lo[i]:g}, "
                f"{hi[i]:g}] ({fault}); give limits that are numbers, with lower <= upper"
            )
    armature = np.asarray(model.armature, dtype=float)
    if np.any(armature != 0.0):  # the loaded biped is rebuilt from the joints and bodies
        i = int(np.argmax(armature != 0.0))
        raise NotAPlanarBipedError(
            f"model {model.name!r}: joint {_joint_at(model, i, True)!r} has armature "
            f"{armature[i]:g} kg m^2 (a rotor inertia), which rabbit-pin does not model: "
            "set model.armature to zero; SimulationOptions(joint_armature=...) adds one "
            "to the simulated plant only (a model mismatch the controller does not know)"
        )
    gravity = np.asarray(model.gravity.linear, dtype=float)
    if not np.allclose(gravity, [0.0, 0.0, -GRAVITY], rtol=0.0, atol=1e-12):
        raise NotAPlanarBipedError(
            f"model {model.name!r}: gravity {gravity.tolist()} m/s^2; rabbit-pin walks under "
            f"(0, 0, -{GRAVITY}) m/s^2"
        )
    name = model.name or "model"
    sha = model_sha256(model)
    path = Path(f"<pinocchio model {name}>")
    geometry = geometry.copy() if geometry is not None else None
    if _is_planar_root(model):
        return _Source(model=pin.Model(model), geometry=geometry, path=path, sha256=sha)
    dropped: tuple[str, ...] = ()
    roots = _children(model)[0]
    if len(roots) == 1 and model.joints[roots[0]].nv > 1:  # a floating base: a free-flyer
        dropped = (f"root joint {model.names[roots[0]]!r} ({model.joints[roots[0]].shortname()})",)
        model, geometry = _reduce(model, geometry, [roots[0]], pin.neutral(model))
    if model.existFrame(PLANAR_BASE):
        raise NotAPlanarBipedError(
            f"model {name!r} has a frame named {PLANAR_BASE!r}, the name of the planar root "
            "joint it is given; rename it"
        )
    base = pin.Model()
    base.name = name
    root = base.addJoint(0, _planar_root(), pin.SE3.Identity(), PLANAR_BASE)
    frame = base.addJointFrame(root, 0)
    if geometry is None:
        rooted, geometry = pin.appendModel(base, model, frame, pin.SE3.Identity()), None
    else:
        rooted, geometry = pin.appendModel(
            base, model, pin.GeometryModel(), geometry, frame, pin.SE3.Identity()
        )
    rooted.name = name
    return _Source(model=rooted, geometry=geometry, path=path, sha256=sha, dropped=dropped)


def _lock_joints(
    model: pin.Model,
    geometry: pin.GeometryModel | None,
    locked: Mapping[str, Any] | None,
) -> tuple[pin.Model, pin.GeometryModel | None, tuple[tuple[str, float], ...]]:
    """Lock the named joints at their values (``pin.buildReducedModel``).

    The bodies of the locked joints merge into their parents; their frames stay, on the
    parent joint, so the links keep their names (and the viewer finds their visuals).
    """
    if locked is None:
        return model, geometry, ()
    if not isinstance(locked, Mapping):
        raise ParameterTypeError(
            "locked",
            locked,
            f"must map joint names to values, e.g. {{'FL_HAA': 0.0}}, got {type(locked).__name__}",
        )
    if not locked:
        return model, geometry, ()
    q = pin.neutral(model)
    joints: list[int] = []
    pairs: list[tuple[str, float]] = []
    movable = [str(model.names[j]) for j in range(2, model.njoints)]
    for name, raw in locked.items():
        if not isinstance(name, str):
            raise ParameterTypeError("locked", name, "joint names must be strings")
        value = require_number(raw, f"locked[{name!r}]", "[rad or m]")
        if name not in movable:
            raise ParameterError(
                "locked", name, f"no joint of the model to lock by that name (joints: {movable})"
            )
        j = int(model.getJointId(name))
        jm = model.joints[j]
        if jm.nv != 1:
            raise ParameterError(
                "locked", name, f"joint {name!r} has {jm.nv} degrees of freedom; only 1-dof "
                "joints are locked at a value"
            )
        if jm.nq == 1:
            lo, hi = model.lowerPositionLimit[jm.idx_q], model.upperPositionLimit[jm.idx_q]
            if not lo <= value <= hi:
                raise ParameterError(
                    f"locked[{name!r}]", value, f"outside the joint's range [{lo:g}, {hi:g}]"
                )
            q[jm.idx_q] = value
        else:  # a continuous joint: (cos, sin)
            q[jm.idx_q : jm.idx_q + 2] = (math.cos(value), math.sin(value))
        joints.append(j)
        pairs.append((name, value))
    reduced, geometry = _reduce(model, geometry, sorted(joints), q)
    reduced.name = model.name
    return reduced, geometry, tuple(pairs)


def _package_dirs(package_dirs: Sequence[str | Path]) -> tuple[Path, ...]:
    if isinstance(package_dirs, (str, os.PathLike)):
        package_dirs = [package_dirs]
    if not isinstance(package_dirs, (list, tuple)):
        raise ParameterTypeError(
            "package_dirs", package_dirs,
            f"must be a folder or a list of folders, got {type(package_dirs).__name__}",
        )
    dirs = []
    for i, d in enumerate(package_dirs):
        path = require_path(d, f"package_dirs[{i}]").expanduser().resolve()
        if not path.is_dir():
            raise ParameterError(f"package_dirs[{i}]", str(d), "must be an existing folder")
        dirs.append(path)
    return tuple(dirs)


def load_biped(
    urdf: str | Path | pin.Model | None = None,
    *,
    locked: Mapping[str, float] | None = None,
    feet: Sequence[str] | None = None,
    package_dirs: Sequence[str | Path] = (),
    geometry: pin.GeometryModel | None = None,
) -> Biped:
    """Load a planar biped from a URDF (or a Pinocchio model) and identify its legs.

    Parameters
    ----------
    urdf
        Path of the URDF file (``str`` or ``os.PathLike``), at most :data:`MAX_URDF_BYTES`;
        or a ``pinocchio.Model`` built in code (fixed base, a free-flyer root, or already
        the planar root ``PX · PZ · RY``). ``None`` loads the built-in RABBIT.
    locked
        Joints to lock, ``{name: value}`` [rad, or m for a prismatic joint]: the extra
        joints of a robot that is not planar (Bolt's hip abduction ``FL_HAA``, ``FR_HAA``).
    feet
        Names of the two foot frames, when the frame farthest from each knee is not the
        foot (or two frames are equally far).
    package_dirs
        Folders in which the viewer resolves ``package://`` mesh names (the model itself
        needs no mesh).
    geometry
        The visual geometry of a ``pinocchio.Model`` given as ``urdf`` (optional).

    Returns
    -------
    Biped
        The immutable description: Pinocchio model with the planar floating base, the two
        legs, the torso frame, the total mass and the effort limits.

    Raises
    ------
    ParameterTypeError
        ``urdf`` is neither a path nor a ``pinocchio.Model``; ``locked``, ``feet`` or
        ``geometry`` of the wrong type.
    ParameterError
        ``locked`` names no joint of the model, or a value outside its range; ``feet`` does
        not name two frames; a ``package_dirs`` entry is not a folder.
    URDFError
        Missing or too large a file, malformed XML, an entity declaration, nesting deeper
        than :data:`MAX_XML_DEPTH`, a numeric attribute that is not finite, or a parser
        rejection.
    NotAPlanarBipedError
        The tree (after locking) is not two hip–knee–foot chains of revolute joints about
        ±y, or a named foot is not on a shank.
    InertialParameterError
        A mass or inertia that is not finite, negative, a moving body without mass, a body
        mass outside :data:`BODY_MASS_RANGE`, or a mass matrix whose condition number
        exceeds :data:`MAX_MASS_MATRIX_CONDITION`.
    """
    if isinstance(urdf, pin.Model):
        source = _model_source(urdf, geometry)
    elif urdf is None or isinstance(urdf, (str, os.PathLike)):
        if geometry is not None:
            raise ParameterError(
                "geometry", type(geometry).__name__, "goes with a pinocchio.Model; a URDF's "
                "own <visual> elements are read"
            )
        source = _urdf_source(urdf)
    else:
        raise ParameterTypeError(
            "urdf",
            urdf,
            "must be a path (str or os.PathLike) of a URDF or a pinocchio.Model, got "
            f"{type(urdf).__name__}",
        )
    dirs = _package_dirs(package_dirs)
    model, visual, locks = _lock_joints(source.model, source.geometry, locked)
    # structure first: a non-biped is reported as such, not for a massless dummy link or
    # a coupling of joints it would not keep (a gripper's fingers)
    legs = _identify_legs(model, feet)
    if source.robot is not None:
        _check_mimic(source.robot, model)  # the model's joints are now the hips and knees
        _check_link_inertials(source.robot)
    _check_bodies(model, in_code=source.robot is None)
    _check_conditioning(model, legs[0].femur_length + legs[0].tibia_length)
    torso_frame = next(
        (
            i
            for i, f in enumerate(model.frames)
            if f.parentJoint == 1 and f.type == pin.FrameType.BODY
        ),
        -1,
    )
    if torso_frame < 0:
        raise NotAPlanarBipedError(_NO_TORSO_FRAME.format(mass=model.inertias[1].mass))
    total_mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    if source.warnings:
        sys.stderr.write(source.warnings)  # urdfdom's warnings of a model that passed
    _note_joint_friction(model)
    _note_degree_ranges(model)
    _note_heavy(total_mass)
    return Biped(
        name=model.name,
        urdf=source.path,
        model=model,
        legs=legs,
        torso_frame=torso_frame,
        torso_name=model.frames[torso_frame].name,
        total_mass=total_mass,
        urdf_sha256=source.sha256,
        locked=locks,
        dropped=source.dropped,
        package_dirs=dirs,
        description=source.description,
        geometry=visual,
    )
