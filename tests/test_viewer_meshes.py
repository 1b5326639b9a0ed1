"""Meshes of real-world URDFs: ``package://`` names resolve (example-robot-data, a
``--package-dir``, ``ROS_PACKAGE_PATH``), and locked links keep their visuals (issue #11)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from rabbit_pin import viewer
from rabbit_pin.app.cli import main
from rabbit_pin.exceptions import ViewerError
from rabbit_pin.model import load_biped
from rabbit_pin.resources import example_robot_data_file, urdf_path
from rabbit_pin.robots import load_robot
from rabbit_pin.viewer.geometry import mesh_folders, visual_model

pytest.importorskip("meshcat")

FOOT_MESH = "bolt_description/meshes/stl/bolt_foot.stl"


def test_bolt_is_drawn_with_its_meshes() -> None:
    bolt = load_robot("bolt")
    geom = visual_model(bolt)
    meshes = [Path(o.meshPath) for o in geom.geometryObjects]
    assert len(meshes) == 9  # base, 2 shoulders (locked onto the base), 2 x (femur, tibia, foot)
    assert all(p.suffix == ".stl" and p.is_file() for p in meshes), meshes
    shoulders = [o for o in geom.geometryObjects if o.name.startswith(("FL_SHOULDER", "FR_SH"))]
    assert [o.parentJoint for o in shoulders] == [1, 1]  # the HAA joints were locked
    viewer.check_drawable(bolt)


def _robot_with_a_package_mesh(tmp_path: Path) -> tuple[Path, Path]:
    """RABBIT whose left foot is drawn by ``package://my_feet/meshes/foot.stl``."""
    package = tmp_path / "packages"
    (package / "my_feet" / "meshes").mkdir(parents=True)
    shutil.copyfile(example_robot_data_file(FOOT_MESH), package / "my_feet/meshes/foot.stl")
    text = urdf_path().read_text(encoding="utf-8").replace(
        '<geometry><cylinder radius="0.025" length="0.03"/></geometry>',
        '<geometry><mesh filename="package://my_feet/meshes/foot.stl"/></geometry>',
        1,
    )
    path = tmp_path / "robot" / "rabbit_mesh_feet.urdf"
    path.parent.mkdir()
    path.write_text(text, encoding="utf-8")
    return path, package


def test_a_package_mesh_needs_its_folder(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.delenv("ROS_PACKAGE_PATH", raising=False)
    path, package = _robot_with_a_package_mesh(tmp_path)
    biped = load_biped(path)  # the model needs no mesh
    with pytest.raises(ViewerError, match="package://my_feet.*--package-dir DIR"):
        visual_model(biped)
    found = load_biped(path, package_dirs=[package])
    assert package.resolve() in mesh_folders(found)
    assert any(o.meshPath.endswith("foot.stl") for o in visual_model(found).geometryObjects)
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(package))
    assert visual_model(biped).ngeoms == 7
    # the command line says it before walking, in one line, and finds it with the option
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    html = tmp_path / "w.html"
    assert main(["walk", "--urdf", str(path), "--steps", "1", "--html", str(html)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--package-dir" in err[0], err
    assert main(["walk", "--urdf", str(path), "--steps", "1", "--html", str(html),
                 "--package-dir", str(package)]) == 0
    assert html.stat().st_size > 10_000


def test_a_bolt_record_is_viewed_as_bolt(tmp_path, capsys) -> None:
    """A saved Bolt walk names bolt.urdf, which needs its locks: view finds the robot."""
    record, html = tmp_path / "bolt.npz", tmp_path / "bolt.html"
    assert main(["walk", "--robot", "bolt", "--steps", "1", "--save", str(record)]) == 0
    assert main(["view", str(record), "--html", str(html)]) == 0
    assert html.stat().st_size > 10_000
    assert main(["view", str(record), "--robot", "bolt", "--html", str(html)]) == 0
    capsys.readouterr()
    assert main(["view", str(record), "--robot", "heron", "--html", str(html)]) == 2
    assert "is not the robot of this record" in capsys.readouterr().err
