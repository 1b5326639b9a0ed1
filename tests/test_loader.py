"""Real-world descriptions load (issue #11): zero-mass links, locked joints, named feet,
floating bases, Pinocchio models, named robots; each reduced to the one planar structure."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from rabbit_pin.exceptions import (
    InertialParameterError,
    NotAPlanarBipedError,
    ParameterError,
    ParameterTypeError,
    URDFError,
)
from rabbit_pin.model import PLANAR_BASE, Biped, load_biped, model_sha256
from rabbit_pin.resources import (
    example_robot_data_file,
    example_robot_data_share,
    package_search_path,
    urdf_path,
)
from rabbit_pin.robots import load_robot, robot_spec, robot_with_sha256, robots

BOLT = "bolt_description/robots/bolt.urdf"
BOLT_LOCKS = {"FL_HAA": 0.0, "FR_HAA": 0.0}


def _rabbit() -> str:
    return urdf_path().read_text(encoding="utf-8")


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.urdf"
    path.write_text(text, encoding="utf-8")
    return path


def _same_dynamics(a: Biped, b: Biped) -> None:
    """Mass matrix and bias forces agree at random states (the same planar robot)."""
    rng = np.random.default_rng(4)
    da, db = a.create_data(), b.create_data()
    for _ in range(5):
        q, v = rng.normal(size=7), rng.normal(size=7)
        np.testing.assert_allclose(pin.crba(a.model, da, q), pin.crba(b.model, db, q), atol=1e-12)
        np.testing.assert_allclose(
            pin.nonLinearEffects(a.model, da, q, v),
            pin.nonLinearEffects(b.model, db, q, v),
            atol=1e-10,
        )


def _structure(biped: Biped) -> None:
    """What PinnedChain and the simulator rely on: root joint 1 = PX·PZ·RY carrying the
    torso, then per leg hip -> knee -> a foot frame on the knee's body."""
    m = biped.model
    assert m.nq == m.nv == 7 and m.njoints == 6
    root = m.joints[1]
    assert [j.shortname() for j in root.extract().joints] == [
        "JointModelPX", "JointModelPZ", "JointModelRY"
    ]
    assert m.frames[biped.torso_frame].parentJoint == 1
    for leg in biped.legs:
        assert m.parents[leg.hip_joint] == 1 and m.parents[leg.knee_joint] == leg.hip_joint
        assert m.frames[leg.foot_frame].parentJoint == leg.knee_joint


# --- Bolt -------------------------------------------------------------------------------


def test_bolt_is_a_seven_dof_planar_biped_of_1254_g() -> None:
    bolt = load_robot("bolt")
    _structure(bolt)
    assert bolt.name == "bolt"
    assert bolt.total_mass == pytest.approx(1.254, abs=5e-4)
    for leg in bolt.legs:
        assert leg.femur_length == pytest.approx(0.2, abs=1e-12)
        assert leg.tibia_length == pytest.approx(0.2, abs=1e-12)
    assert [leg.foot_frame_name for leg in bolt.legs] == ["FL_FOOT", "FR_FOOT"]
    assert [leg.name for leg in bolt.legs] == ["FL_HFE", "FR_HFE"]
    assert bolt.locked == (("FL_HAA", 0.0), ("FR_HAA", 0.0))
    assert bolt.torso_name == "base_link"
    # the shoulders (and the massless feet) merged into the bodies they are fixed to
    masses = [bolt.model.inertias[j].mass for j in range(1, 6)]
    assert masses[0] == pytest.approx(0.61436936 + 0.14004265 + 0.14004412)
    assert bolt.urdf == example_robot_data_file(BOLT)


def test_bolt_is_found_through_the_installed_package() -> None:
    share = example_robot_data_share()
    assert share is not None and (share / "example-robot-data").is_dir()
    assert "site-packages" in share.parts or "dist-packages" in share.parts
    assert robot_spec("bolt").urdf() == share / "example-robot-data" / "robots" / BOLT
    assert share in package_search_path()


def test_bolt_without_locks_says_which_joints_to_lock() -> None:
    with pytest.raises(NotAPlanarBipedError, match=r"6 actuated joints.*--lock FL_HAA=0,FR_HAA=0"):
        load_biped(example_robot_data_file(BOLT))


def test_locked_joints_by_hand_give_the_named_robot() -> None:
    by_hand = load_biped(example_robot_data_file(BOLT), locked=BOLT_LOCKS)
    assert [leg.foot_frame_name for leg in by_hand.legs] == ["FL_FOOT", "FR_FOOT"]
    _same_dynamics(by_hand, load_robot("bolt"))


def test_a_joint_locked_away_from_zero_moves_its_bodies() -> None:
    """HAA locked at 0.1 rad tilts each leg out of the sagittal plane: the knees are then
    no longer about ±y, and the loader says so."""
    with pytest.raises(NotAPlanarBipedError, match="±y"):
        load_biped(example_robot_data_file(BOLT), locked={"FL_HAA": 0.1, "FR_HAA": -0.1})


@pytest.mark.parametrize(
    ("locked", "error", "fragment"),
    [
        ({"FL_HAA": 0.0, "NO_SUCH": 0.0}, ParameterError, "no joint of the model.*FL_HFE"),
        ({"FL_HAA": 20.0, "FR_HAA": 0.0}, ParameterError, r"outside the joint's range \[-10, 10\]"),
        ({"FL_HAA": "0", "FR_HAA": 0.0}, ParameterTypeError, "must be a finite number"),
        ({"FL_HAA": float("nan")}, ParameterError, "finite"),
        ({"root_joint": 0.0}, ParameterError, "no joint of the model"),
        ([("FL_HAA", 0.0)], ParameterTypeError, "must map joint names"),
        (5, ParameterTypeError, "must map joint names.*got int"),
    ],
)
def test_bad_locks_are_typed_errors(locked, error, fragment) -> None:
    with pytest.raises(error, match=fragment):
        load_biped(example_robot_data_file(BOLT), locked=locked)


def test_package_dirs_of_the_wrong_type_are_typed_errors() -> None:
    with pytest.raises(ParameterTypeError, match="a folder or a list of folders, got int"):
        load_biped(package_dirs=5)  # type: ignore[arg-type]


# --- feet -------------------------------------------------------------------------------


def test_named_feet_resolve_an_ambiguous_foot(tmp_path, bad_urdfs) -> None:
    path = bad_urdfs["ambiguous_foot"].materialise(tmp_path)
    with pytest.raises(NotAPlanarBipedError, match=r"ambiguous.*left_marker.*left_foot|"
                       r"ambiguous.*left_foot.*left_marker"):
        load_biped(path)
    biped = load_biped(path, feet=("right_foot", "left_foot"))  # in any order
    assert [leg.foot_frame_name for leg in biped.legs] == ["left_foot", "right_foot"]
    _same_dynamics(biped, load_biped())
    with pytest.raises(NotAPlanarBipedError, match="foot of leg 'left_hip' is not straight"):
        load_biped(path, feet=("right_foot", "left_marker"))  # named, but not below the knee


@pytest.mark.parametrize(
    ("feet", "error", "fragment"),
    [
        (("left_foot", "no_such_frame"), NotAPlanarBipedError, "no frame named 'no_such_frame'"),
        (("left_femur", "right_foot"), NotAPlanarBipedError, "0 of the named feet"),
        (("left_foot", "left_tibia"), NotAPlanarBipedError, "2 of the named feet"),
        (("left_foot", "left_foot"), ParameterError, "two different"),
        (("left_foot",), ParameterError, "two different"),
        ("left_foot,right_foot", ParameterTypeError, "pair of frame names"),
    ],
)
def test_bad_feet_are_typed_errors(feet, error, fragment) -> None:
    with pytest.raises(error, match=fragment):
        load_biped(urdf_path(), feet=feet)


# --- zero-mass links, floating bases ------------------------------------------------------


def test_zero_mass_links_are_merged_as_pinocchio_does(tmp_path) -> None:
    """Massless feet with an inertial (Bolt's), a massless sensor link on the torso and a
    massless marker: the robot is RABBIT, give or take the feet's tiny inertia."""
    text = _rabbit()
    for side in ("left", "right"):
        text = text.replace(
            f'<link name="{side}_foot">',
            f'<link name="{side}_foot">\n    <inertial><origin xyz="0 0 0.0004"/>'
            '<mass value="0.0"/><inertia ixx="5.7e-7" ixy="0" ixz="0" iyy="8.4e-7" iyz="0" '
            'izz="5.3e-7"/></inertial>',
        )
    text = text.replace(
        "  <!-- left leg -->",
        '  <joint name="imu_fix" type="fixed"><parent link="torso"/><child link="imu"/>'
        '<origin xyz="0 0 0.3"/></joint>\n  <link name="imu"><inertial><mass value="0"/>'
        '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>\n'
        "  <!-- left leg -->",
    )
    biped = load_biped(_write(tmp_path, "massless", text))
    rabbit = load_biped()
    assert biped.total_mass == rabbit.total_mass
    tibia = biped.model.inertias[biped.legs[0].knee_joint]
    ref = rabbit.model.inertias[rabbit.legs[0].knee_joint]
    assert tibia.mass == ref.mass
    np.testing.assert_allclose(tibia.inertia, ref.inertia, atol=1e-6)
    assert biped.model.existFrame("imu")


@pytest.mark.parametrize("joint_type", ["floating", "planar", "fixed"])
def test_a_floating_base_is_replaced_by_the_planar_one(tmp_path, joint_type) -> None:
    text = _rabbit().replace(
        '<robot name="rabbit">',
        f'<robot name="rabbit">\n  <link name="world"/>\n  <joint name="base" type="{joint_type}">'
        '<parent link="world"/><child link="torso"/></joint>',
    )
    biped = load_biped(_write(tmp_path, f"world_{joint_type}", text))
    _structure(biped)
    assert biped.torso_name == "torso"
    assert biped.dropped == (f"link 'world' and its {joint_type} joint 'base'",)
    _same_dynamics(biped, load_biped())
    # the viewer reads the visuals of the text the model was built from
    from rabbit_pin.viewer.geometry import visual_model

    assert visual_model(biped).ngeoms == 7


# --- a Pinocchio model given in code -----------------------------------------------------


@pytest.mark.parametrize("root", ["fixed", "free-flyer", "planar"])
def test_a_pinocchio_model_is_accepted(root) -> None:
    from rabbit_pin.model import _planar_root

    text = _rabbit()
    joint = {"fixed": None, "free-flyer": pin.JointModelFreeFlyer(), "planar": _planar_root()}
    model = pin.buildModelFromXML(text) if joint[root] is None else pin.buildModelFromXML(
        text, joint[root]
    )
    geometry = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    before = model_sha256(model)
    biped = load_biped(model, geometry=geometry)
    _structure(biped)
    _same_dynamics(biped, load_biped())
    assert model_sha256(model) == before, "the caller's model is not changed"
    assert biped.urdf_sha256 == before and biped.urdf == Path("<pinocchio model rabbit>")
    assert biped.geometry is not None and biped.geometry.ngeoms == 7
    assert (root == "free-flyer") == bool(biped.dropped)
    if root != "planar":
        assert biped.model.names[1] == PLANAR_BASE
    from rabbit_pin.viewer.geometry import visual_model

    assert [o.parentJoint for o in visual_model(biped).geometryObjects] == [1, 2, 3, 3, 4, 5, 5]


def test_a_reduced_bolt_model_is_accepted() -> None:
    """What the issue reported as a raw TypeError: load_biped(<reduced pin.Model>)."""
    full = pin.buildModelFromUrdf(str(example_robot_data_file(BOLT)), pin.JointModelFreeFlyer())
    ids = [full.getJointId(n) for n in BOLT_LOCKS]
    reduced = pin.buildReducedModel(full, ids, pin.neutral(full))
    biped = load_biped(reduced)
    _structure(biped)
    _same_dynamics(biped, load_robot("bolt"))
    # and locking in the loader is the same
    _same_dynamics(load_biped(full, locked=BOLT_LOCKS), biped)


def test_wrong_inputs_are_typed_errors() -> None:
    with pytest.raises(ParameterTypeError, match="path .* or a pinocchio.Model, got int"):
        load_biped(3)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="geometry.*goes with a pinocchio.Model"):
        load_biped(urdf_path(), geometry=pin.GeometryModel())
    with pytest.raises(ParameterTypeError, match="geometry"):
        load_biped(pin.buildModelFromXML(_rabbit()), geometry="visuals")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="package_dirs.*existing folder"):
        load_biped(urdf_path(), package_dirs=["/no/such/folder"])
    weird = pin.buildModelFromXML(_rabbit())
    weird.gravity = pin.Motion(np.array([0.0, 0.0, -1.62, 0.0, 0.0, 0.0]))
    with pytest.raises(NotAPlanarBipedError, match="gravity"):
        load_biped(weird)


def test_a_model_without_mass_is_refused() -> None:
    model = pin.buildModelFromXML(_rabbit())
    model.inertias[model.getJointId("left_knee")] = pin.Inertia.Zero()
    with pytest.raises(InertialParameterError, match="left_tibia.*mass 0"):
        load_biped(model)


def test_a_model_with_armature_is_refused_rather_than_rebuilt_without_it() -> None:
    """The loaded biped is rebuilt from the joints and bodies: an armature on the given
    model would be dropped without a word (the plant and the controller without it)."""
    model = pin.buildModelFromXML(_rabbit())
    armature = np.zeros(model.nv)
    armature[model.joints[model.getJointId("left_knee")].idx_v] = 0.5
    model.armature = armature
    with pytest.raises(NotAPlanarBipedError, match="'left_knee' has armature 0.5") as e:
        load_biped(model)
    assert "joint_armature" in str(e.value)
    model.armature = np.zeros(model.nv)
    assert load_biped(model).total_mass == pytest.approx(32.0)


def test_a_model_with_an_infinite_effort_limit_is_refused() -> None:
    """A URDF cannot give one; a model in code can, and the legs' comparison
    (rabbit_pin.symmetry, scaled by the largest limit) and the torque rows need finite ones."""
    model = pin.buildModelFromXML(_rabbit())
    effort = np.array(model.effortLimit)
    effort[model.joints[model.getJointId("right_knee")].idx_v] = np.inf
    model.effortLimit = effort
    with pytest.raises(NotAPlanarBipedError, match="'right_knee' has an infinite effort limit"):
        load_biped(model)


# --- named robots -------------------------------------------------------------------------


def test_named_robots() -> None:
    assert {"rabbit", "heron", "bolt", "westervelt_example"} <= set(robots())
    assert load_robot("rabbit").urdf == urdf_path()
    assert load_robot("westervelt_example").name == "westervelt_example"
    heron = load_robot("heron")
    assert heron.total_mass == pytest.approx(26.0)
    assert heron.leg_length == pytest.approx(0.95)
    with pytest.raises(ParameterError, match="no such robot.*rabbit, heron, bolt"):
        load_robot("atlas")
    sha = load_robot("bolt").urdf_sha256
    spec = robot_with_sha256(sha)
    assert spec is not None and spec.name == "bolt"
    assert robot_with_sha256("0" * 64) is None


def test_a_named_robot_takes_extra_options() -> None:
    bolt = load_robot("bolt", feet=("FR_FOOT", "FL_FOOT"))
    assert [leg.foot_frame_name for leg in bolt.legs] == ["FL_FOOT", "FR_FOOT"]
    with pytest.raises(ParameterError, match="outside the joint's range"):
        load_robot("bolt", locked={"FL_HAA": 11.0})


def test_a_missing_example_robot_data_is_a_urdf_error(monkeypatch) -> None:
    import rabbit_pin.resources as res

    monkeypatch.setattr(res, "example_robot_data_share", lambda: None)
    with pytest.raises(URDFError, match="example-robot-data is not installed"):
        res.example_robot_data_file(BOLT)


def test_heron_documents_its_numbers() -> None:
    """The table in urdf/heron.urdf is the model's, and the knees cannot hyperextend."""
    heron = load_robot("heron")
    text = urdf_path("heron.urdf").read_text(encoding="utf-8")
    from rabbit_pin.info import body_infos

    bodies = {b.name: b for b in body_infos(heron)}
    for name, mass, length, com, inertia in (
        ("torso", 14.0, 0.55, 0.1604, 0.398),
        ("thigh", 4.0, 0.50, 0.1438, 0.0615),
        ("shank", 2.0, 0.45, 0.2250, 0.0589),
    ):
        assert f"| {name:<5} | {mass:<7} | {length:<8.2f} | {com:.4f}" in text, name
        body = bodies["torso" if name == "torso" else f"left_{name}"]
        assert body.mass == mass and body.inertia_yy == pytest.approx(inertia)
        assert abs(body.com[1]) == pytest.approx(com)
    m = heron.model
    for leg in heron.legs:
        assert m.lowerPositionLimit[m.joints[leg.knee_joint].idx_q] == 0.0
        assert leg.hip_effort_limit == leg.knee_effort_limit == 150.0


def test_an_axis_within_1e_6_of_y_is_accepted_as_written(tmp_path) -> None:
    # A hip axis tilted by 5e-7 rad, as a rounded angle in an rpy leaves it: the robot loads,
    # and its dynamics differ from RABBIT's by the order of the tilt, not more.

    text = urdf_path().read_text()
    path = tmp_path / "tilted.urdf"
    path.write_text(text.replace('<axis xyz="0 1 0"/>', '<axis xyz="5e-7 1 0"/>', 1))
    tilted, rabbit = load_biped(path), load_biped()
    q = pin.neutral(rabbit.model)
    q[3:] = [0.1, -0.2, 0.3, 0.4]  # after the planar base (x, z, pitch)
    M_t = pin.crba(tilted.model, tilted.create_data(), q)
    M_r = pin.crba(rabbit.model, rabbit.create_data(), q)
    gap = float(np.abs(M_t - M_r).max() / np.abs(M_r).max())
    assert 0.0 < gap < 1e-6  # written as given (not snapped to y), and within the tilt


# --- what a new user's second trial found -------------------------------------------------


def test_the_foot_taken_is_named_with_the_frames_to_name_instead(tmp_path, bad_urdfs) -> None:
    """A toe marker farther from the knee than the sole is taken as the foot: the message
    names it and gives the --feet that loads the robot (which is then RABBIT)."""
    path = bad_urdfs["toe_marker_foot"].materialise(tmp_path)
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(path)
    message = str(info.value)
    assert "frame 'left_toe' (taken as the foot: the frame on the shank farthest from the knee)" \
        in message
    assert "is at dx=0.04 m, dz=-0.4 m from the knee" in message
    assert "its shank carries ['left_foot'] straight below the knee" in message
    assert "--feet left_foot,right_foot (API: feet=('left_foot', 'right_foot'))" in message
    _same_dynamics(load_biped(path, feet=("left_foot", "right_foot")), load_biped())
    # a named foot that is not below the knee is named as such
    with pytest.raises(NotAPlanarBipedError, match=r"frame 'left_toe' \(named as the foot\)"):
        load_biped(path, feet=("left_toe", "right_foot"))


def test_a_foot_with_no_other_frame_below_the_knee_says_so(tmp_path) -> None:
    text = _rabbit().replace(
        '<child link="left_foot"/>\n    <origin xyz="0 0 -0.4"',
        '<child link="left_foot"/>\n    <origin xyz="0.05 0 -0.4"',
    )
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(_write(tmp_path, "bent_tibia", text))
    assert "frame 'left_foot' (taken as the foot" in str(info.value)
    assert str(info.value).endswith("; no other frame on its shank is straight below the knee")


def test_a_zero_length_segment_is_said_to_be_one(tmp_path, bad_urdfs) -> None:
    """Bolt with its lower-leg body frames named as the feet: they are at the knee."""
    with pytest.raises(NotAPlanarBipedError) as info:
        load_robot("bolt", feet=("FL_LOWER_LEG", "FR_LOWER_LEG"))
    message = str(info.value)
    assert "the foot frame 'FL_LOWER_LEG' of leg 'FL_HFE' is at the knee joint above it" in message
    assert "a tibia of zero length; name the frame at the end of the shank as the foot" in message
    assert "--feet FL_FOOT,FR_FOOT (API: feet=('FL_FOOT', 'FR_FOOT'))" in message
    assert "not straight below" not in message
    path = bad_urdfs["zero_length_femur"].materialise(tmp_path)
    with pytest.raises(NotAPlanarBipedError, match="a femur of zero length"):
        load_biped(path)


def test_extra_chains_on_the_torso_get_the_lock_that_removes_them(tmp_path, bad_urdfs) -> None:
    """A waist (a third chain) and two arms (four chains): the chains that are not legs are
    named with the --lock that loads the robot; three legs cannot be told apart."""
    path = bad_urdfs["waist_chain"].materialise(tmp_path)
    with pytest.raises(NotAPlanarBipedError, match=r"--lock waist=0$"):
        load_biped(path)
    _structure(load_biped(path, locked={"waist": 0.0}))
    arms = "".join(
        f'  <joint name="{side}_shoulder" type="revolute"><parent link="torso"/>'
        f'<child link="{side}_arm"/><origin xyz="0 {y} 0.5"/><axis xyz="0 1 0"/>'
        '<limit lower="0.2" upper="2" effort="50" velocity="10"/></joint>\n'
        f'  <link name="{side}_arm"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" '
        'ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>\n'
        for side, y in (("left", 0.2), ("right", -0.2))
    )
    path = _write(tmp_path, "arms", _rabbit().replace("  <!-- left leg -->",
                                                      arms + "  <!-- left leg -->"))
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(path)
    message = str(info.value)
    assert "the torso carries 4 chain(s) of joints" in message
    # each at 0, or at the end of its range nearest 0 (here 0.2)
    assert ("lock the joints of the chains that are not hip-knee legs (left_shoulder, "
            "right_shoulder) with locked={'left_shoulder': 0.2, 'right_shoulder': 0.2} or "
            "--lock left_shoulder=0.2,right_shoulder=0.2") in message
    _structure(load_biped(path, locked={"left_shoulder": 0.2, "right_shoulder": 0.2}))
    path = bad_urdfs["three_legs"].materialise(tmp_path)
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(path)
    assert ("which two are the legs is not clear from the structure (chains: left_hip, "
            "left_knee; middle_hip, middle_knee; right_hip, right_knee): lock the joints of "
            "every chain but the two legs with --lock NAME=ANGLE,...") in str(info.value)


def _on_boom(order: str, *, offset: str = "0 0 0") -> str:
    """RABBIT on a boom: world -> three joints (``order`` of x, z, y) -> torso, between
    massless links; the first joint's origin at ``offset``."""
    kinds = {
        "x": ('type="prismatic"', '<axis xyz="1 0 0"/>', "-100", "100"),
        "z": ('type="prismatic"', '<axis xyz="0 0 -1"/>', "-2", "2"),
        "y": ('type="revolute"', '<axis xyz="0 -1 0"/>', "-1.5", "1.5"),
    }
    links = ["world", "boom_1", "boom_2", "torso"]
    parts = ['  <link name="world"/>\n', '  <link name="boom_1"/>\n', '  <link name="boom_2"/>\n']
    for i, axis in enumerate(order):
        kind, xyz, lo, hi = kinds[axis]
        origin = f'<origin xyz="{offset if i == 0 else "0 0 0"}" rpy="0 0 0"/>'
        parts.append(
            f'  <joint name="slide_{axis}" {kind}><parent link="{links[i]}"/>'
            f'<child link="{links[i + 1]}"/>{origin}{xyz}'
            f'<limit lower="{lo}" upper="{hi}" effort="0" velocity="10"/></joint>\n'
        )
    return _rabbit().replace('<robot name="rabbit">\n', '<robot name="rabbit">\n' + "".join(parts))


@pytest.mark.parametrize("order", ["xzy", "yxz", "zyx"])
def test_a_planar_base_made_of_joints_is_replaced_by_the_planar_one(tmp_path, order) -> None:
    """A boom (prismatic x, prismatic z, revolute y between massless links, in any order)
    is a planar base: it is dropped like a floating joint, and the robot is RABBIT."""
    biped = load_biped(_write(tmp_path, f"boom_{order}", _on_boom(order, offset="0 0 1.2")))
    _structure(biped)
    assert biped.torso_name == "torso"
    assert biped.dropped == (
        f"link 'world' and its {'revolute' if order[0] == 'y' else 'prismatic'} joint "
        f"'slide_{order[0]}'",
        f"link 'boom_1' and its {'revolute' if order[1] == 'y' else 'prismatic'} joint "
        f"'slide_{order[1]}'",
        f"link 'boom_2' and its {'revolute' if order[2] == 'y' else 'prismatic'} joint "
        f"'slide_{order[2]}'",
    )
    _same_dynamics(biped, load_biped())


def test_a_robot_on_a_boom_walks_as_the_robot_without_it(tmp_path) -> None:
    from rabbit_pin.app import walk

    boom = walk(load_biped(_write(tmp_path, "boom", _on_boom("xzy"))), steps=2).result
    free = walk(load_biped(), steps=2).result
    np.testing.assert_allclose(boom.touchdowns, free.touchdowns, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(boom.z[-1], free.z[-1], rtol=0.0, atol=1e-10)
    np.testing.assert_allclose(boom.q, free.q, rtol=0.0, atol=1e-10)


def _model_in_code(*, frame: bool = True, inertia: bool = True) -> pin.Model:
    """A fixed-base biped built in code: the torso's inertia on joint 0 (the universe)."""
    m = pin.Model()
    if inertia:
        m.appendBodyToJoint(0, pin.Inertia(16.0, np.array([0, 0, 0.3]), np.diag([1.6, 1.6, 0.2])),
                            pin.SE3.Identity())
    if frame:
        m.addBodyFrame("trunk", 0, pin.SE3.Identity(), 0)
    for side, y in (("l", 0.15), ("r", -0.15)):
        h = m.addJoint(0, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, y, 0])),
                       f"{side}_hip", np.array([300.0]), np.array([12.0]), np.array([-1.0]),
                       np.array([1.3]))
        m.appendBodyToJoint(h, pin.Inertia(8.0, np.array([0, 0, -0.27]),
                                           np.diag([0.24, 0.24, 0.012])), pin.SE3.Identity())
        m.addBodyFrame(f"{side}_thigh", h, pin.SE3.Identity(), m.addJointFrame(h))
        k = m.addJoint(h, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, -0.6])),
                       f"{side}_knee", np.array([300.0]), np.array([12.0]), np.array([0.0]),
                       np.array([2.0]))
        m.appendBodyToJoint(k, pin.Inertia(4.0, np.array([0, 0, -0.24]),
                                           np.diag([0.12, 0.12, 0.006])), pin.SE3.Identity())
        f = m.addBodyFrame(f"{side}_shank", k, pin.SE3.Identity(), m.addJointFrame(k))
        m.addFrame(pin.Frame(f"{side}_foot", k, f, pin.SE3(np.eye(3), np.array([0, 0, -0.6])),
                             pin.FrameType.OP_FRAME))
    return m


def test_a_model_in_code_without_a_torso_frame_is_told_what_is_missing() -> None:
    assert load_biped(_model_in_code()).torso_name == "trunk"
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(_model_in_code(frame=False))
    message = str(info.value)
    assert "floating base" not in message
    assert "the torso has no BODY frame: the model's root body (16 kg" in message
    assert "model.addBodyFrame('torso', 0, pin.SE3.Identity(), 0)" in message
    with pytest.raises(InertialParameterError) as info:
        load_biped(_model_in_code(inertia=False))
    assert "the base body has mass 0 kg; give the torso's inertia to the model's root body: " \
        "model.appendBodyToJoint(0, inertia, pin.SE3.Identity())" in str(info.value)
    assert "<inertial>" not in str(info.value)


def test_a_one_legged_model_in_code_without_frames_is_a_typed_error() -> None:
    # no BODY frame names the root: the message says so rather than failing to find one
    m = pin.Model()
    m.appendBodyToJoint(0, pin.Inertia(16.0, np.array([0, 0, 0.3]), np.diag([1.6, 1.6, 0.2])),
                        pin.SE3.Identity())
    h = m.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "hip")
    m.appendBodyToJoint(h, pin.Inertia(8.0, np.array([0, 0, -0.27]), np.diag([0.2, 0.2, 0.01])),
                        pin.SE3.Identity())
    k = m.addJoint(h, pin.JointModelRY(), pin.SE3(np.eye(3), np.array([0, 0, -0.6])), "knee")
    m.appendBodyToJoint(k, pin.Inertia(4.0, np.array([0, 0, -0.24]), np.diag([0.1, 0.1, 0.01])),
                        pin.SE3.Identity())
    with pytest.raises(NotAPlanarBipedError, match=r"the torso carries 1 chain\(s\) of joints "
                       r"\(\['hip'\]\); a biped has exactly two legs; the root link \(the one "
                       r"that is no joint's child, unnamed\) must be the torso"):
        load_biped(m)


@pytest.mark.parametrize(
    ("mass", "says"),
    [(float("nan"), r"has a mass, centre of mass or inertia that is not finite \(mass nan kg"),
     (-1.0, r"has mass -1 kg; give it a positive mass")],
    ids=["nan", "negative"],
)
def test_a_bad_mass_in_a_model_in_code_is_told_how_to_set_it(mass, says) -> None:
    model = _model_in_code()
    knee = model.getJointId("l_knee")
    old = model.inertias[knee]
    model.inertias[knee] = pin.Inertia(mass, old.lever, old.inertia)
    with pytest.raises(InertialParameterError, match=says) as info:
        load_biped(model)
    assert ("(the model's inertia of joint 'l_knee': pin.Inertia(mass, lever, I))"
            in str(info.value))
    assert "<inertial>" not in str(info.value) and "<mass" not in str(info.value)


def test_a_link_without_rotational_inertia_is_told_it_needs_iyy(tmp_path, bad_urdfs) -> None:
    with pytest.raises(InertialParameterError) as info:
        load_biped(bad_urdfs["zero_inertia"].materialise(tmp_path))
    assert "not positive definite (eigenvalues [0. 0. 0.]); a link with mass needs a " \
        "positive-definite inertia, and I_yy > 0 above all" in str(info.value)


@pytest.mark.parametrize(
    ("old", "new"),
    [('<link name="boom_2"/>', '<link name="boom_2"><inertial><mass value="0"/><inertia '
      'ixx="0" ixy="0" ixz="0" iyy="1" iyz="0" izz="0"/></inertial></link>'),
     ('<axis xyz="0 0 -1"/>', '<axis xyz="0 0.0014 -1"/>')],
    ids=["a-link-with-inertia", "a-slide-off-z"],
)
def test_a_boom_that_is_not_a_planar_base_is_not_dropped(tmp_path, old, new) -> None:
    """A boom link with a rotational inertia turns with the robot (dropping it would lose
    the inertia); an axis 1.4e-3 off z is not z (the legs' axes must be within 1e-6)."""
    text = _on_boom("xyz" if old.startswith("<link") else "xzy")
    assert old in text
    with pytest.raises(NotAPlanarBipedError, match="remove them so that the torso is the root"):
        load_biped(_write(tmp_path, "not_a_boom", text.replace(old, new)))


def test_a_boom_base_is_not_taken_for_the_torso(tmp_path, bad_urdfs) -> None:
    """A boom whose z slide is tilted is no planar base: refused, saying what to do."""
    with pytest.raises(NotAPlanarBipedError) as info:
        load_biped(bad_urdfs["tilted_boom"].materialise(tmp_path))
    assert "remove them so that the torso is the root link" in str(info.value)
