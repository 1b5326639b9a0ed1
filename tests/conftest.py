"""Shared fixtures: loaded models, state builders and a catalogue of bad URDFs.

Session fixtures
----------------
``biped`` / ``dyn``
    The built-in RABBIT and its dynamics workspace.
``any_biped`` / ``any_dyn``
    Parametrized over RABBIT and the Westervelt example robot: a physics test that asks
    for them runs once per robot.
``every_biped`` / ``every_dyn``
    Those two and every robot of the URDF swap (issue #11): HERON, Bolt (reduced from
    example-robot-data), RABBIT scaled x0.5 and x1.5 (efforts x1.5^4) and RABBIT given
    as a free-flyer ``pinocchio.Model``. ``load_robot_named(name, folder)`` loads one.

Bad URDFs
---------
A test that takes the argument ``bad_case`` is parametrized over :data:`BAD_URDFS`
(see :func:`pytest_generate_tests`); the fixture ``bad_urdf`` writes the case's file into
``tmp_path`` and returns its path. ``tests/test_bad_urdf.py`` checks the exception type
and message, ``tests/test_cli_info.py`` the command line's one-line error.

Records
-------
``saved_walk`` is a one-step walk record of RABBIT saved once per session, for tests that
damage it. Bounded child processes of the command line are in ``tests/bounded.py``.

Signals and time
----------------
Every test has a time limit (``timeout`` in ``pyproject.toml``, pytest-timeout; tests
with servers or signals set a shorter one). A test that interrupts this process asks
for ``sigint_handler``: Python's own SIGINT handler for the duration of the test, so
that ``_thread.interrupt_main()`` raises ``KeyboardInterrupt`` even when the suite was
started with SIGINT ignored (``(trap '' INT; pytest)``, or a background job of a
non-interactive shell), where it would otherwise do nothing.
"""

from __future__ import annotations

import os
import re
import signal
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import null_space
from scipy.optimize import brentq

from rabbit_pin.conventions import NZ1, labeling, pinned_configuration
from rabbit_pin.dynamics import BipedDynamics
from rabbit_pin.exceptions import (
    InertialParameterError,
    NotAPlanarBipedError,
    RabbitPinError,
    URDFError,
)
from rabbit_pin.model import Biped, load_biped
from rabbit_pin.resources import urdf_path

os.environ.setdefault("MPLBACKEND", "Agg")

#: Shipped URDFs that every key physics test runs on.
SHIPPED = ("rabbit.urdf", "westervelt_example.urdf")
DATA = Path(__file__).parent / "data"


# --- models -------------------------------------------------------------------------------


@pytest.fixture(scope="session")
def biped() -> Biped:
    return load_biped()


@pytest.fixture(scope="session")
def dyn(biped: Biped) -> BipedDynamics:
    return BipedDynamics(biped)


@pytest.fixture(scope="session", params=SHIPPED, ids=lambda name: name.removesuffix(".urdf"))
def any_biped(request: pytest.FixtureRequest) -> Biped:
    return load_biped(urdf_path(request.param))


@pytest.fixture(scope="session")
def any_dyn(any_biped: Biped) -> BipedDynamics:
    return BipedDynamics(any_biped)


#: The robots of the URDF swap beyond the two above (see the module docstring).
NEW_ROBOTS = ("heron", "bolt", "rabbit_x0.5", "rabbit_x1.5", "rabbit_model")
#: Scaled RABBITs: name -> (length scale, effort factor).
SCALED = {"rabbit_x0.5": (0.5, 1.0), "rabbit_x1.5": (1.5, 1.5**4)}


def load_robot_named(name: str, folder: Path) -> Biped:
    """Load one of :data:`SHIPPED` or :data:`NEW_ROBOTS` (scaled URDFs written to ``folder``)."""
    from scaled import scaled_rabbit

    from rabbit_pin.robots import load_robot

    if name in SCALED:
        scale, effort = SCALED[name]
        path = folder / f"{name}.urdf"
        if not path.is_file():
            path.write_text(scaled_rabbit(scale, effort, name=name), encoding="utf-8")
        return load_biped(path)
    if name == "rabbit_model":
        return load_biped(pin.buildModelFromUrdf(str(urdf_path()), pin.JointModelFreeFlyer()))
    if name.endswith(".urdf"):
        return load_biped(urdf_path(name))
    return load_robot(name)


@pytest.fixture(scope="session")
def robot_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Where the scaled RABBITs are written, once per session."""
    return tmp_path_factory.mktemp("robots")


@pytest.fixture(
    scope="session",
    params=SHIPPED + NEW_ROBOTS,
    ids=lambda name: name.removesuffix(".urdf"),
)
def every_biped(request: pytest.FixtureRequest, robot_folder: Path) -> Biped:
    return load_robot_named(request.param, robot_folder)


@pytest.fixture(scope="session")
def every_dyn(every_biped: Biped) -> BipedDynamics:
    return BipedDynamics(every_biped)

# --- signals ------------------------------------------------------------------------------


@pytest.fixture
def sigint_handler() -> Iterator[None]:
    """Python's default SIGINT handler (``KeyboardInterrupt``) while the test runs."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


# --- state builders -----------------------------------------------------------------------


def random_state(biped: Biped, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """An arbitrary (not pinned) state: base in a box, all angles in (−π, π)."""
    q = np.empty(biped.nq)
    q[:2] = rng.uniform(-1.0, 1.0, 2)
    q[2:] = rng.uniform(-np.pi, np.pi, biped.nq - 2)
    v = rng.normal(0.0, 1.0, biped.nv)
    return q, v


def random_z(rng: np.random.Generator, angle: float = 0.6, rate: float = 1.0) -> np.ndarray:
    """A controller state ``Z = (Z1, Z2)`` with angles in ±angle and rates ~ N(0, rate)."""
    return np.concatenate([rng.uniform(-angle, angle, NZ1), rng.normal(0.0, rate, NZ1)])


def double_support_z1(
    biped: Biped,
    data: pin.Data,
    stance: int,
    q1: float,
    hip_st: float,
    knee_st: float,
    knee_sw: float,
) -> np.ndarray:
    """``Z1`` with the stance foot at the origin and the swing foot on the ground ahead.

    The swing hip angle is solved (Brent) so that the swing foot is at ``z = 0`` with
    ``x > 0``; the stance leg must trail (its foot behind the hip).
    """
    lab = labeling(biped, stance)

    def swing_foot(hip_sw: float) -> np.ndarray:
        z1 = np.array([q1, hip_st, hip_sw, knee_st, knee_sw])
        q, _ = pinned_configuration(biped, data, z1, stance)
        pin.forwardKinematics(biped.model, data, q)
        return pin.updateFramePlacement(biped.model, data, lab.swing_foot).translation[[0, 2]]

    grid = np.linspace(0.0, -1.6, 81) - q1
    heights = np.array([swing_foot(h)[1] for h in grid])
    ahead = np.array([swing_foot(h)[0] > 0.0 for h in grid])
    crossing = np.flatnonzero((heights[:-1] <= 0.0) & (heights[1:] > 0.0) & ahead[1:])
    if crossing.size == 0:
        raise AssertionError("no double-support configuration with these angles")
    i = int(crossing[0])
    hip_sw = brentq(lambda h: swing_foot(h)[1], grid[i], grid[i + 1], xtol=1e-15, rtol=1e-15)
    return np.array([q1, hip_st, hip_sw, knee_st, knee_sw])


def pre_impact_state(
    dyn: BipedDynamics, stance: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """A seeded double-support ``(q, v⁻)``: stance foot pinned, swing foot moving down.

    The swing foot velocity is ``(ż, ẋ) = (−c, 0)`` with ``c ∈ [0.2, 1] m/s``, plus a
    random motion that leaves the swing foot velocity unchanged.
    """
    biped, data = dyn.biped, biped_data(dyn)
    z1 = double_support_z1(
        biped,
        data,
        stance,
        q1=rng.uniform(-0.1, 0.1),
        hip_st=rng.uniform(0.15, 0.3),
        knee_st=rng.uniform(0.1, 0.3),
        knee_sw=rng.uniform(0.1, 0.3),
    )
    q, K_prime = pinned_configuration(biped, data, z1, stance)
    A = dyn.contact_jacobian(q, 1 - stance) @ K_prime  # swing foot (ż, ẋ) per unit Z2
    target = np.array([-rng.uniform(0.2, 1.0), 0.0])
    z2 = np.linalg.lstsq(A, target, rcond=None)[0] + null_space(A) @ rng.normal(0.0, 0.5, 3)
    return q, K_prime @ z2


def biped_data(dyn: BipedDynamics) -> pin.Data:
    """Scratch space separate from the workspace's own (kinematics helpers use it)."""
    return dyn.biped.create_data()


@pytest.fixture(scope="session")
def state_tools() -> dict[str, Callable[..., object]]:
    """The state builders above, for tests (pytest discourages importing conftest)."""
    return {
        "random_state": random_state,
        "random_z": random_z,
        "double_support_z1": double_support_z1,
        "pre_impact_state": pre_impact_state,
    }


@pytest.fixture
def rabbit_with_limits(tmp_path: Path) -> Callable[[dict[str, tuple[str, str]]], Biped]:
    """RABBIT with, in each named joint's element, ``old`` replaced by ``new`` (its limits)."""

    def build(edits: dict[str, tuple[str, str]]) -> Biped:
        text = urdf_path().read_text()
        for joint, (old, new) in edits.items():
            start = text.index(f'<joint name="{joint}"')
            end = text.index("</joint>", start)
            assert old in text[start:end], (joint, old)
            text = text[:start] + text[start:end].replace(old, new) + text[end:]
        path = tmp_path / "rabbit_limits.urdf"
        path.write_text(text)
        return load_biped(path)

    return build


@pytest.fixture(scope="session")
def pre_impact_states(any_dyn: BipedDynamics) -> dict[int, list[tuple[np.ndarray, np.ndarray]]]:
    """Twenty seeded pre-impact states ``(q, v⁻)`` per stance leg, for each shipped robot."""
    states = {}
    for stance in (0, 1):
        rng = np.random.default_rng(100 + stance)
        states[stance] = [pre_impact_state(any_dyn, stance, rng) for _ in range(20)]
    return states


# --- bad URDFs ----------------------------------------------------------------------------


def _rabbit_text() -> str:
    return urdf_path().read_text(encoding="utf-8")


def _edit(old: str, new: str, nth: int = 0) -> Callable[[], str]:
    """Build rabbit.urdf with the ``nth`` occurrence (0-based) of ``old`` replaced."""

    def build() -> str:
        text = _rabbit_text()
        parts = text.split(old)
        if len(parts) <= nth + 1:
            raise AssertionError(f"rabbit.urdf has no occurrence {nth} of {old!r}; update the case")
        return old.join(parts[: nth + 1]) + new + old.join(parts[nth + 1 :])

    return build


def _three_legs() -> str:
    text = _rabbit_text()
    start = text.index("  <!-- left leg -->")
    end = text.index("  <!-- right leg -->")
    middle = text[start:end].replace("left_", "middle_").replace("left leg", "middle leg")
    return text[:end] + middle + text[end:]


def _no_foot() -> str:
    text = _rabbit_text()
    # drop the left ankle joint and the left foot link: the tibia ends without a foot frame
    text = re.sub(r'  <joint name="left_ankle".*?</joint>\n', "", text, flags=re.S)
    return re.sub(r'  <link name="left_foot">.*?</link>\n', "", text, flags=re.S)


def _ankle_joint() -> str:
    text = _rabbit_text()
    return text.replace(
        '<joint name="left_ankle" type="fixed">',
        '<joint name="left_ankle" type="revolute">\n    <axis xyz="0 1 0"/>\n'
        '    <limit lower="-1" upper="1" effort="150" velocity="20"/>',
    ).replace(
        '<link name="left_foot">',
        '<link name="left_foot">\n    <inertial><mass value="0.1"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>',
    )


def _ambiguous_foot() -> str:
    """A marker on the left tibia exactly as far from the knee as the foot (0.4 m)."""
    text = _rabbit_text()
    marker = (
        '  <joint name="left_marker_fix" type="fixed">\n    <parent link="left_tibia"/>\n'
        '    <child link="left_marker"/>\n    <origin xyz="0.24 0 -0.32" rpy="0 0 0"/>\n'
        '  </joint>\n  <link name="left_marker"/>\n'
    )
    return text.replace("  <!-- right leg -->", marker + "  <!-- right leg -->")


def _massless_link_negative_inertia() -> str:
    text = _rabbit_text()
    return text.replace(
        '<link name="left_foot">',
        '<link name="left_foot">\n    <inertial><mass value="0"/>'
        '<inertia ixx="-1e-3" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>',
    )


def _toe_marker() -> str:
    """A toe marker on the left tibia, 4 cm ahead of the foot: farther from the knee."""
    toe = (
        '  <joint name="left_toe_fix" type="fixed"><parent link="left_tibia"/>'
        '<child link="left_toe"/><origin xyz="0.04 0 -0.4"/></joint>\n'
        '  <link name="left_toe"/>\n'
    )
    return _rabbit_text().replace("  <!-- right leg -->", toe + "  <!-- right leg -->")


def _waist() -> str:
    """A third chain on the torso: a waist joint carrying an upper body."""
    waist = (
        '  <joint name="waist" type="revolute"><parent link="torso"/><child link="chest"/>'
        '<origin xyz="0 0 0.4"/><axis xyz="0 1 0"/>'
        '<limit lower="-0.5" upper="0.5" effort="50" velocity="5"/></joint>\n'
        '  <link name="chest"><inertial><mass value="2"/><inertia ixx="0.02" ixy="0" ixz="0" '
        'iyy="0.02" iyz="0" izz="0.01"/></inertial></link>\n'
    )
    return _rabbit_text().replace("  <!-- left leg -->", waist + "  <!-- left leg -->")


def _millimetres() -> str:
    """Every origin in millimetres (masses and inertias left in kg and kg m^2)."""

    def scale(match: re.Match[str]) -> str:
        values = " ".join(f"{1000 * float(v):g}" for v in match.group(1).split())
        return f'<origin xyz="{values}"'

    return re.sub(r'<origin xyz="([^"]*)"', scale, _rabbit_text())


def _tilted_boom() -> str:
    """RABBIT on a boom (world -> slide x -> slide z -> pitch -> torso) whose z slide is
    tilted: not a planar base, so it is not replaced."""
    boom = (
        '  <link name="world"/>\n'
        '  <joint name="slide_x" type="prismatic"><parent link="world"/><child link="boom_x"/>'
        '<axis xyz="1 0 0"/><limit lower="-100" upper="100" effort="0" velocity="10"/></joint>\n'
        '  <link name="boom_x"/>\n'
        '  <joint name="slide_z" type="prismatic"><parent link="boom_x"/><child link="boom_z"/>'
        '<axis xyz="0 0.5 1"/><limit lower="0" upper="2" effort="0" velocity="10"/></joint>\n'
        '  <link name="boom_z"/>\n'
        '  <joint name="pitch" type="revolute"><parent link="boom_z"/><child link="torso"/>'
        '<axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="0" velocity="10"/></joint>\n'
    )
    return _rabbit_text().replace('<robot name="rabbit">\n', '<robot name="rabbit">\n' + boom, 1)


def _visible_world() -> str:
    """RABBIT under a ``world`` link that has a visual, by a floating joint: kept as a body."""
    world = (
        '  <link name="world"><visual><geometry><box size="1 1 0.01"/></geometry></visual>'
        '</link>\n'
        '  <joint name="float" type="floating"><parent link="world"/><child link="torso"/>'
        '</joint>\n'
    )
    return _rabbit_text().replace('<robot name="rabbit">\n', '<robot name="rabbit">\n' + world, 1)


_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE robot [
  <!ENTITY lol "lol">
  <!ENTITY lol1 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
  <!ENTITY lol2 "&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;&lol1;">
  <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
  <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
  <!ENTITY lol5 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
  <!ENTITY lol6 "&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;&lol5;">
  <!ENTITY lol7 "&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;&lol6;">
  <!ENTITY lol8 "&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;&lol7;">
  <!ENTITY lol9 "&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;&lol8;">
]>
"""


def _billion_laughs() -> str:
    text = _rabbit_text().replace('<?xml version="1.0"?>\n', _LAUGHS, 1)
    return text.replace('<robot name="rabbit">', '<robot name="&lol9;">', 1)


def _external_entity() -> str:
    header = (
        '<?xml version="1.0"?>\n<!DOCTYPE robot [ <!ENTITY secret SYSTEM "file:///etc/passwd"> ]>\n'
    )
    text = _rabbit_text().replace('<?xml version="1.0"?>\n', header, 1)
    return text.replace('<robot name="rabbit">', '<robot name="&secret;">', 1)


def example_robot_urdf(relative: str) -> Path:
    """A URDF of the installed example-robot-data (cmeel prefix), or skip."""
    import cmeel  # type: ignore[import-not-found]

    prefix = Path(cmeel.__file__).resolve().parent.parent / "cmeel.prefix"
    path = prefix / "share" / "example-robot-data" / "robots" / relative
    if not path.is_file():
        pytest.skip(f"example-robot-data file {relative} is not installed")
    return path


@dataclass(frozen=True)
class BadURDF:
    """One way a URDF can be unusable, and what load_biped must say about it.

    Attributes
    ----------
    name
        Case id.
    error
        The exception type expected (a subclass of RabbitPinError).
    fragment
        A regular expression the message must match (case-insensitive).
    text
        Builds the file contents (str, or bytes for encoding errors); ``None`` for the
        cases that are not a file written by the test.
    path
        For the non-written cases: ``"missing"``, ``"directory"`` or an example-robot-data
        path relative to ``robots/``.
    """

    name: str
    error: type[RabbitPinError]
    fragment: str
    text: Callable[[], str | bytes] | None = None
    path: str | None = None

    def materialise(self, folder: Path) -> Path:
        """Write the case into ``folder`` (or locate it) and return the path to load."""
        if self.text is not None:
            target = folder / f"{self.name}.urdf"
            content = self.text()
            if isinstance(content, bytes):
                target.write_bytes(content)
            else:
                target.write_text(content, encoding="utf-8")
            return target
        if self.path == "missing":
            return folder / "no_such_robot.urdf"
        if self.path == "directory":
            return folder
        assert self.path is not None
        return example_robot_urdf(self.path)


BAD_URDFS: tuple[BadURDF, ...] = (
    BadURDF("missing_file", URDFError, "file not found", path="missing"),
    BadURDF("directory", URDFError, "not a regular file", path="directory"),
    BadURDF("empty_file", URDFError, "malformed XML", text=lambda: ""),
    BadURDF("malformed_xml", URDFError, "malformed XML", text=lambda: _rabbit_text()[:-40]),
    BadURDF("not_utf8", URDFError, "UTF-8", text=lambda: b"<robot name='\xff\xfe'/>"),
    BadURDF("sdf_root", URDFError, "<sdf>", text=lambda: '<sdf version="1.6"><model/></sdf>'),
    BadURDF(
        "unknown_parent_link",
        URDFError,
        r"rejected by (yourdfpy|Pinocchio).*no_such_link.*not found",
        text=_edit('<parent link="left_femur"/>', '<parent link="no_such_link"/>'),
    ),
    BadURDF("billion_laughs", URDFError, "ENTITY.*refused", text=_billion_laughs),
    BadURDF("external_entity", URDFError, "ENTITY.*refused", text=_external_entity),
    BadURDF("three_legs", NotAPlanarBipedError, "exactly two legs", text=_three_legs),
    BadURDF(
        "leg_without_knee",
        NotAPlanarBipedError,
        "four|knee",
        text=_edit(
            '<joint name="left_knee" type="revolute">', '<joint name="left_knee" type="fixed">'
        ),
    ),
    BadURDF(
        "joint_after_knee",
        NotAPlanarBipedError,
        "actuated joints|after the knee",
        text=_ankle_joint,
    ),
    BadURDF(
        "prismatic_knee",
        NotAPlanarBipedError,
        "prismatic",
        text=_edit(
            '<joint name="left_knee" type="revolute">', '<joint name="left_knee" type="prismatic">'
        ),
    ),
    BadURDF(
        "continuous_hip",
        NotAPlanarBipedError,
        "'right_hip' is continuous; the hips and knees must be type=\"revolute\"",
        text=_edit(
            '<joint name="right_hip" type="revolute">', '<joint name="right_hip" type="continuous">'
        ),
    ),
    BadURDF(
        "hip_axis_x",
        NotAPlanarBipedError,
        r"±y",
        text=_edit('<axis xyz="0 1 0"/>', '<axis xyz="1 0 0"/>'),
    ),
    BadURDF(
        "hip_axis_tilted_2e-6",
        NotAPlanarBipedError,
        r"2e-06 rad from ±y; .*\(±y, to 1e-06\)",
        text=_edit('<axis xyz="0 1 0"/>', '<axis xyz="2e-6 1 0"/>'),
    ),
    BadURDF(
        "knee_axis_z",
        NotAPlanarBipedError,
        r"±y",
        text=_edit('<axis xyz="0 1 0"/>', '<axis xyz="0 0 1"/>', nth=1),
    ),
    BadURDF(
        "bent_knee_at_zero",
        NotAPlanarBipedError,
        "straight below",
        text=_edit(
            '<origin xyz="0 0 -0.4" rpy="0 0 0"/>', '<origin xyz="0.1 0 -0.4" rpy="0 0 0"/>'
        ),
    ),
    BadURDF(
        "unequal_tibias",
        NotAPlanarBipedError,
        r"differ in tibia_length \(0\.4 vs 0\.45 m\); .*same lengths \(within 1e-09 m; their "
        "masses and inertias may differ",
        text=_edit(
            '<child link="right_foot"/>\n    <origin xyz="0 0 -0.4"',
            '<child link="right_foot"/>\n    <origin xyz="0 0 -0.45"',
        ),
    ),
    BadURDF("no_foot_frame", NotAPlanarBipedError, "no foot frame", text=_no_foot),
    BadURDF(
        "zero_effort_limit",
        NotAPlanarBipedError,
        "effort limit",
        text=_edit('effort="150"', 'effort="0"'),
    ),
    BadURDF(
        "zero_mass",
        InertialParameterError,
        "left_femur.*mass 0",
        text=_edit('<mass value="6.8"/>', '<mass value="0.0"/>'),
    ),
    BadURDF(
        "misspelled_inertial",
        InertialParameterError,
        "link 'torso': the base body has mass 0 kg; .*misspelled <inertial>",
        text=lambda: _edit("</inertial>", "</inertail>")().replace("<inertial>", "<inertail>", 1),
    ),
    BadURDF(
        "negative_mass",
        InertialParameterError,
        "right_tibia.*mass -3.2",
        text=_edit('<mass value="3.2"/>', '<mass value="-3.2"/>', nth=1),
    ),
    BadURDF(
        "negative_inertia",
        InertialParameterError,
        "torso.*not positive definite",
        text=_edit('iyy="1.33"', 'iyy="-1.33"'),
    ),
    BadURDF(
        "zero_inertia",
        InertialParameterError,
        "left_tibia.*not positive definite",
        text=_edit(
            'ixx="0.20" ixy="0" ixz="0" iyy="0.20" iyz="0" izz="0.01"',
            'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"',
        ),
    ),
    BadURDF(
        "massless_shank",
        InertialParameterError,
        "left_tibia.*mass 0",
        text=_edit('<mass value="3.2"/>', '<mass value="0"/>'),
    ),
    BadURDF(
        "massless_link_negative_inertia",
        InertialParameterError,
        "left_foot.*massless link with a negative inertia",
        text=_massless_link_negative_inertia,
    ),
    BadURDF("ambiguous_foot", NotAPlanarBipedError, "ambiguous.*feet", text=_ambiguous_foot),
    # what parsers would drop without a word, or refuse only later
    BadURDF(
        "inertial_without_mass",
        InertialParameterError,
        r"link 'torso': its <inertial> has no <mass value=\.\.\.>",
        text=_edit('<mass value="12.0"/>', ""),
    ),
    BadURDF(
        "two_inertials",
        URDFError,
        r"link 'torso' has 2 <inertial> elements; a link has at most one",
        text=_edit("</inertial>", '</inertial>\n    <inertial><mass value="1"/>'
                   '<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>'),
    ),
    BadURDF(
        "mimic_knee",
        NotAPlanarBipedError,
        r"joint 'right_knee' mimics joint 'left_knee' \(<mimic>\)",
        text=_edit('<joint name="right_knee" type="revolute">',
                   '<joint name="right_knee" type="revolute">\n    <mimic joint="left_knee"/>'),
    ),
    BadURDF(
        "range_lower_above_upper",
        URDFError,
        r"joint 'left_hip': <limit lower=1\.2 upper=-1\.2> has its lower end above its upper",
        text=_edit('lower="-1.2" upper="1.2"', 'lower="1.2" upper="-1.2"'),
    ),
    BadURDF(
        "world_with_visual",
        NotAPlanarBipedError,
        r"the root link \('world'\) is joined to the robot by the floating joint 'float' and "
        r"kept "
        r"as the torso because it has a mass, an inertia or a visual",
        text=_visible_world,
    ),
    BadURDF(
        "foot_at_knee",
        NotAPlanarBipedError,
        r"the leg ending at joint 'left_knee' has its foot frame\(s\) \['left_foot'\] at the "
        r"knee: a tibia of zero length",
        text=_edit('<origin xyz="0 0 -0.4" rpy="0 0 0"/>\n  </joint>\n  <link name="left_foot">',
                   '<origin xyz="0 0 0" rpy="0 0 0"/>\n  </joint>\n  <link name="left_foot">'),
    ),
    BadURDF(
        "effort_negative",
        URDFError,
        r"joint 'left_hip': <limit effort=-150> is negative; give the joint's largest torque",
        text=_edit('lower="-1.2" upper="1.2" effort="150"',
                   'lower="-1.2" upper="1.2" effort="-150"'),
    ),
    BadURDF(
        "velocity_negative",
        URDFError,
        r"joint 'left_hip': <limit velocity=-20> is negative; give the joint's largest speed",
        text=_edit('lower="-1.2" upper="1.2" effort="150" velocity="20"',
                   'lower="-1.2" upper="1.2" effort="150" velocity="-20"'),
    ),
    BadURDF(
        "range_upper_missing",
        URDFError,
        r"joint 'left_hip': <limit lower=0\.1 upper=0> .*\(a missing end is 0\)",
        text=_edit('lower="-1.2" upper="1.2"', 'lower="0.1"'),
    ),
    BadURDF(
        "zero_axis",
        NotAPlanarBipedError,
        r"joint 'left_hip' turns about a zero axis",
        text=_edit('<axis xyz="0 1 0"/>', '<axis xyz="0 0 0"/>'),
    ),
    BadURDF(
        "axis_without_xyz",
        NotAPlanarBipedError,
        r"joint 'left_hip' turns about a zero axis",
        text=_edit('<axis xyz="0 1 0"/>', "<axis/>"),
    ),
    # what a new user's second trial found (each message names what to do)
    BadURDF(
        "toe_marker_foot",
        NotAPlanarBipedError,
        r"frame 'left_toe' \(taken as the foot.*straight below the knee\): "
        r"--feet left_foot,right_foot",
        text=_toe_marker,
    ),
    BadURDF(
        "zero_length_femur",
        NotAPlanarBipedError,
        r"the knee 'left_knee' of leg 'left_hip' is at the hip joint above it .*: a femur "
        "of zero length",
        text=_edit('<child link="left_tibia"/>\n    <origin xyz="0 0 -0.4"',
                   '<child link="left_tibia"/>\n    <origin xyz="0 0 0"'),
    ),
    BadURDF(
        "waist_chain",
        NotAPlanarBipedError,
        r"3 chain.*exactly two legs; lock the joints of the chains that are not hip-knee legs "
        r"\(waist\) with locked=\{'waist': 0\.0\} or --lock waist=0$",
        text=_waist,
    ),
    BadURDF(
        "lengths_in_millimetres",
        InertialParameterError,
        r"condition number .*; the legs are 800 m long: the lengths may be in millimetres "
        r"\(URDF uses metres\)",
        text=_millimetres,
    ),
    BadURDF(
        "tilted_boom",
        NotAPlanarBipedError,
        r"1 chain.*\['slide_x'\].*the root link has no mass: if these joints are a planar "
        "base made of joints",
        text=_tilted_boom,
    ),
    BadURDF(
        "bolt_unlocked",
        NotAPlanarBipedError,
        "6 actuated joints.*--lock FL_HAA=0,FR_HAA=0",
        path="bolt_description/robots/bolt.urdf",
    ),
    BadURDF(
        "ur5_arm",
        NotAPlanarBipedError,
        "1 chain.*exactly two legs",
        path="ur_description/urdf/ur5_robot.urdf",
    ),
    BadURDF(
        "double_pendulum",
        NotAPlanarBipedError,
        "exactly two legs",
        path="double_pendulum_description/urdf/double_pendulum.urdf",
    ),
    BadURDF(
        "human_three_chains",
        NotAPlanarBipedError,
        "3 chain",
        path="human_description/robots/human.urdf",
    ),
)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    if "bad_case" in metafunc.fixturenames:
        metafunc.parametrize("bad_case", BAD_URDFS, ids=[c.name for c in BAD_URDFS])


@pytest.fixture
def bad_urdf(bad_case: BadURDF, tmp_path: Path) -> Path:
    return bad_case.materialise(tmp_path)


@pytest.fixture(scope="session")
def bad_urdfs() -> dict[str, BadURDF]:
    """The whole catalogue by name, for tests about one particular case."""
    return {c.name: c for c in BAD_URDFS}


@pytest.fixture(scope="session")
def saved_walk(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A one-step walk of RABBIT, saved once: a valid walk record to damage in tests."""
    from rabbit_pin.app import walk

    path = tmp_path_factory.mktemp("record") / "walk.npz"
    walk(load_biped(), steps=1).result.save(path)
    return path
