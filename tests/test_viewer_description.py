"""fxtsmc_robots.urdf_robot.viewer_description: the URDF's text for /robot_description with every
mesh an absolute file:// URI that exists, resolved as the plant resolves it (relative to the
URDF's folder, package:// through the ament index, else PyBullet's way), the rest of the text
kept; the iiwa7 (relative paths in pybullet_data) and the Franka Panda (package://meshes/...,
no such ROS package)."""

import xml.etree.ElementTree as ElementTree
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import pytest

from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH
from fxtsmc_robots.urdf_robot import UnusableUrdf, robot_from_urdf, viewer_description
from fxtsmc_robots.urdf_model import urdf_joint_facts

PANDA_URDF_PATH = IIWA7_URDF_PATH.parents[1] / "franka_panda" / "panda.urdf"


def _meshes(text: str) -> list[str]:
    return [mesh.get("filename") for mesh in ElementTree.fromstring(text.lstrip()).iter("mesh")]


def _file_path(uri: str) -> Path:
    parsed = urlparse(uri)
    assert parsed.scheme == "file" and parsed.netloc == "", uri
    return Path(unquote(parsed.path))


@pytest.mark.parametrize("urdf_path, rule", [
    (IIWA7_URDF_PATH, lambda original: IIWA7_URDF_PATH.parent / original),
    (PANDA_URDF_PATH, lambda original: PANDA_URDF_PATH.parent / original[len("package://"):]),
])
def test_every_mesh_becomes_an_absolute_file_uri_that_exists(urdf_path, rule):
    original = _meshes(urdf_path.read_text())
    rewritten = _meshes(viewer_description(urdf_path))
    assert len(original) == len(rewritten) > 10
    for before, after in zip(original, rewritten):
        path = _file_path(after)
        assert path.is_absolute() and path.is_file()
        assert path == rule(before).resolve()


@pytest.mark.parametrize("urdf_path", [IIWA7_URDF_PATH, PANDA_URDF_PATH])
def test_the_rest_of_the_urdf_is_kept(urdf_path):
    text = viewer_description(urdf_path)
    original = urdf_path.read_text()
    assert text.startswith("<?xml") == original.lstrip().startswith("<?xml")
    assert text.count("<!--") == original.count("<!--")
    strip = (lambda root: [(e.tag, {k: v for k, v in e.attrib.items() if e.tag != "mesh"})
                           for e in root.iter()])
    assert strip(ElementTree.fromstring(text.split("?>", 1)[-1] if text.startswith("<?xml") else text)) == \
        strip(ElementTree.parse(urdf_path).getroot())


def test_the_text_loads_as_the_same_robot():
    """What a subscriber of /robot_description gets is a URDF the plant loads (its meshes found)."""
    robot = robot_from_urdf(viewer_description(IIWA7_URDF_PATH))
    assert robot.joint_names == tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
    loaded, original = (urdf_joint_facts(path, robot.joint_names) for path in (robot.urdf_path, IIWA7_URDF_PATH))
    assert all(np.array_equal(a, b) for a, b in zip(loaded, original))


def test_package_uris_resolve_through_the_ament_index(tmp_path, monkeypatch):
    prefix = tmp_path / "prefix"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "my_robot_description").write_text("")
    mesh = prefix / "share" / "my_robot_description" / "meshes" / "base link.stl"
    mesh.parent.mkdir(parents=True)
    mesh.write_bytes(b"solid base\nendsolid base\n")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    text = ('<robot name="r"><link name="base"><visual><geometry>'
            '<mesh filename="package://my_robot_description/meshes/base link.stl"/></geometry></visual></link>'
            '<link name="arm"/><joint name="j" type="continuous"><parent link="base"/><child link="arm"/>'
            '<limit effort="1"/></joint></robot>')
    (uri,) = _meshes(viewer_description(text))
    assert uri.startswith("file:///") and uri.endswith("/base%20link.stl") and _file_path(uri) == mesh.resolve()
    assert robot_from_urdf(viewer_description(text)).name == "r"  # and the plant reads the URI back


def test_a_string_resolves_relative_meshes_against_mesh_dir():
    text = ('<robot name="r"><link name="base"><visual><geometry>'
            '<mesh filename="meshes/link_0.obj"/></geometry></visual></link></robot>')
    (uri,) = _meshes(viewer_description(text, mesh_dir=IIWA7_URDF_PATH.parent))
    assert _file_path(uri) == (IIWA7_URDF_PATH.parent / "meshes" / "link_0.obj").resolve()


def test_a_mesh_that_does_not_resolve_is_refused_by_name(tmp_path):
    urdf = tmp_path / "broken.urdf"
    urdf.write_text('<robot name="r"><link name="base"><visual><geometry>'
                    '<mesh filename="package://nowhere/base.stl"/></geometry></visual></link></robot>')
    with pytest.raises(UnusableUrdf, match=r"broken\.urdf: mesh 'package://nowhere/base\.stl' does not resolve"):
        viewer_description(urdf)
    with pytest.raises(UnusableUrdf, match="no such file"):
        viewer_description(tmp_path / "missing.urdf")
