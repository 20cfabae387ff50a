"""A robot row from any URDF (`fxtsmc_robots.urdf_robot`): the rule on the Franka Panda and on
arm3, file and robot_description string alike, and one refusal per unusable URDF."""

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from fxtsmc_robots.robots import ARM3_ROBOT
from fxtsmc_robots.urdf_model import sample_urdf_property_bounds, urdf_joint_facts
from fxtsmc_robots.urdf_robot import ROBOT_DESCRIPTION, UnusableUrdf, robot_from_urdf
from helpers.cli import FXTSMC

PANDA_URDF = os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf")
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))
# franka_panda/panda.urdf, <limit effort> of panda_joint1..7 (lines 53-216 of the file)
PANDA_EFFORT_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
# its <limit lower upper>, rad
PANDA_POSITION_LIMITS = ((-2.9671, 2.9671), (-1.8326, 1.8326), (-2.9671, 2.9671), (-3.1416, 0.0),
                         (-2.9671, 2.9671), (-0.0873, 3.8223), (-2.9671, 2.9671))


def urdf(joints: str, link_extra: str = "") -> str:
    """A two-link robot: base, one child per joint in `joints` (each names its child link)."""
    links = "".join(f'<link name="l{i}">{link_extra}</link>' for i in range(1, joints.count("<joint") + 1))
    return f'<?xml version="1.0"?><robot name="tiny"><link name="base"/>{links}{joints}</robot>'


def joint(name, kind, child, limit='<limit effort="10" lower="-1" upper="1" velocity="1"/>', extra=""):
    return (f'<joint name="{name}" type="{kind}"><parent link="base"/><child link="{child}"/>'
            f'<axis xyz="0 0 1"/>{limit}{extra}</joint>')


def write(tmp_path, text, name="robot.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def refusal(source) -> str:
    with pytest.raises(UnusableUrdf) as caught:
        robot_from_urdf(source)
    assert isinstance(caught.value, ValueError)
    return str(caught.value)


def test_the_panda_controls_its_seven_arm_joints_and_holds_its_fingers():
    panda = robot_from_urdf(PANDA_URDF)
    assert panda.name == "panda"
    assert panda.joint_names == PANDA_JOINTS
    assert panda.effort_limits == PANDA_EFFORT_LIMITS
    assert panda.position_limits == PANDA_POSITION_LIMITS
    assert panda.damping == (0.0,) * 7  # the file has no <dynamics>
    assert panda.held_joints == ("panda_finger_joint1", "panda_finger_joint2")  # prismatic
    assert panda.analytic_model is None and panda.params_file is None
    assert str(panda.urdf_path) == PANDA_URDF  # PyBullet finds its meshes itself: loaded as it is


def test_the_rule_reads_what_pybullet_parses():
    panda = robot_from_urdf(PANDA_URDF)
    facts = urdf_joint_facts(panda.urdf_path, panda.joint_names)
    np.testing.assert_array_equal(facts.effort_limits, panda.effort_limits)
    np.testing.assert_array_equal(facts.damping, panda.damping)
    np.testing.assert_array_equal(np.column_stack([facts.lower, facts.upper]), panda.position_limits)


def test_arm3s_urdf_gives_its_row():
    arm3 = robot_from_urdf(ARM3_ROBOT.urdf_path)
    assert arm3.name == ARM3_ROBOT.name
    assert arm3.joint_names == ARM3_ROBOT.joint_names
    assert arm3.effort_limits == ARM3_ROBOT.effort_limits
    assert arm3.held_joints == ARM3_ROBOT.held_joints == ()
    # continuous joints: ±inf, where the row says None (no limits), the same fact
    assert ARM3_ROBOT.position_limits is None and arm3.position_limits == ((-math.inf, math.inf),) * 3
    # arm3.urdf says <dynamics damping="0">: its D = diag(0.5, 0.4, 0.2) is stated in arm3.ARM3
    # and applied by the plant, so the rule reads 0 where the row has D.
    assert arm3.damping == (0.0, 0.0, 0.0) and ARM3_ROBOT.damping == (0.5, 0.4, 0.2)


@pytest.mark.parametrize("path", [PANDA_URDF, ARM3_ROBOT.urdf_path])
def test_a_file_and_its_robot_description_give_the_same_row(path):
    from_file = robot_from_urdf(path)
    from_text = robot_from_urdf("\n  " + Path(path).read_text(), mesh_dir=os.path.dirname(path))
    assert dataclasses.replace(from_text, urdf_path=from_file.urdf_path) == from_file
    # the string is written to a private file (meshes as absolute paths) that PyBullet reads alike
    assert from_text.urdf_path != from_file.urdf_path
    for a, b in zip(urdf_joint_facts(from_text.urdf_path, from_text.joint_names),
                    urdf_joint_facts(path, from_file.joint_names)):
        np.testing.assert_array_equal(a, b)


def test_continuous_joints_with_an_effort_limit_are_controlled_and_fixed_ones_ignored(tmp_path):
    text = urdf(joint("yaw", "continuous", "l1", '<limit effort="5" velocity="1"/>', '<dynamics damping="0.3"/>')
                + joint("bolt", "fixed", "l2", "") + joint("pitch", "revolute", "l3"))
    robot = robot_from_urdf(write(tmp_path, text), name="mine")
    assert robot.name == "mine"
    assert robot.joint_names == ("yaw", "pitch")
    assert robot.damping == (0.3, 0.0)
    assert robot.position_limits == ((-math.inf, math.inf), (-1.0, 1.0))


def test_a_missing_file_is_refused(tmp_path):
    path = tmp_path / "absent.urdf"
    assert refusal(path) == f"{path}: no such file"


def test_text_that_is_not_xml_is_refused(tmp_path):
    path = write(tmp_path, "<robot name='x'><link></robot>")
    assert refusal(path).startswith(f"{path}: does not parse as XML (mismatched tag")
    assert refusal("  <robot").startswith(f"{ROBOT_DESCRIPTION}: does not parse as XML")


def test_xml_that_is_not_a_robot_is_refused(tmp_path):
    path = write(tmp_path, "<sdf version='1.6'><model name='x'/></sdf>")
    assert refusal(path) == f"{path}: not a URDF (its root element is <sdf>, not <robot>)"


def test_no_movable_joint_is_refused(tmp_path):
    path = write(tmp_path, urdf(joint("bolt", "fixed", "l1", "") + joint("finger", "prismatic", "l2")))
    assert refusal(path) == f"{path}: no movable joint to control (needs a revolute or continuous joint)"


@pytest.mark.parametrize("kind", ["continuous", "revolute"])
@pytest.mark.parametrize("limit, reason", [
    ("", "has no <limit effort>"),
    ('<limit velocity="1" lower="-1" upper="1"/>', "has no <limit effort>"),
    ('<limit effort="0" velocity="1" lower="-1" upper="1"/>',
     "has effort limit 0 N·m; a controlled joint needs one > 0"),
    ('<limit effort="-3" velocity="1" lower="-1" upper="1"/>',
     "has effort limit -3 N·m; a controlled joint needs one > 0"),
])
def test_a_joint_without_a_positive_effort_limit_is_refused(tmp_path, kind, limit, reason):
    path = write(tmp_path, urdf(joint("ok", "revolute", "l1") + joint("elbow", kind, "l2", limit)))
    assert refusal(path) == f"{path}: joint 'elbow' {reason}"


def test_a_revolute_joint_that_cannot_move_is_refused(tmp_path):
    path = write(tmp_path, urdf(joint("stuck", "revolute", "l1", '<limit effort="1" velocity="1"/>')))
    assert refusal(path) == f"{path}: revolute joint 'stuck' has limits lower=0 ≥ upper=0 rad, so it cannot move"


@pytest.mark.parametrize("kind", ["floating", "planar"])
def test_a_floating_or_planar_joint_is_refused(tmp_path, kind):
    path = write(tmp_path, urdf(joint("arm", "revolute", "l1") + joint("base", kind, "l2", "")))
    assert refusal(path) == (f"{path}: joint 'base' is {kind}; only a fixed-base arm (revolute, continuous, "
                             f"prismatic held, fixed joints) can be used")


def mesh(uri):
    return f'<visual><geometry><mesh filename="{uri}"/></geometry></visual>'


def test_a_missing_relative_mesh_is_refused(tmp_path):
    path = write(tmp_path, urdf(joint("arm", "revolute", "l1"), mesh("meshes/arm.stl")))
    assert refusal(path) == f"{path}: mesh 'meshes/arm.stl' does not resolve (looked for {tmp_path}/meshes/arm.stl)"
    (tmp_path / "meshes").mkdir()
    (tmp_path / "meshes" / "arm.stl").write_text("solid arm\nendsolid arm\n")
    assert robot_from_urdf(path).urdf_path == path  # found where PyBullet looks: loaded as it is


def test_a_package_uri_of_no_installed_package_is_refused(tmp_path):
    path = write(tmp_path, urdf(joint("arm", "revolute", "l1"), mesh("package://no_such_pkg_fxtsmc/m/arm.stl")))
    assert refusal(path) == (f"{path}: mesh 'package://no_such_pkg_fxtsmc/m/arm.stl' does not resolve "
                             f"(looked for {tmp_path}/no_such_pkg_fxtsmc/m/arm.stl; no package "
                             f"'no_such_pkg_fxtsmc' in the ament index)")


def test_a_package_uri_resolves_through_the_ament_index():
    # fxtsmc_robots is an installed package (share/fxtsmc_robots/package.xml, from its setup.py);
    # PyBullet cannot find it there, so the row points at a copy with the absolute path.
    from ament_index_python.packages import get_package_share_directory

    share = get_package_share_directory("fxtsmc_robots")
    robot = robot_from_urdf(urdf(joint("arm", "revolute", "l1"), mesh("package://fxtsmc_robots/package.xml")))
    assert f'filename="{os.path.realpath(os.path.join(share, "package.xml"))}"' in robot.urdf_path.read_text()


def test_a_missing_mesh_in_a_robot_description_is_refused():
    text = urdf(joint("arm", "revolute", "l1"), mesh("file:///no/such/arm.stl"))
    assert refusal(text) == (f"{ROBOT_DESCRIPTION}: mesh 'file:///no/such/arm.stl' does not resolve "
                             f"(looked for /no/such/arm.stl); give robot_description_root, the folder its "
                             f"meshes are relative to")


def test_a_robot_description_resolves_its_meshes_from_the_root_it_is_given(tmp_path, monkeypatch):
    """pybullet_data's Panda names its meshes `package://meshes/...` (no such ROS package): from
    another working directory its text resolves them only from the folder given as its root,
    into a copy with absolute paths; without the root, the refusal names the mesh, where it
    looked and the parameter to give."""
    monkeypatch.chdir(tmp_path)
    text = Path(PANDA_URDF).read_text()
    assert refusal(text) == (f"{ROBOT_DESCRIPTION}: mesh 'package://meshes/collision/link0.obj' does not resolve "
                             f"(looked for {tmp_path}/meshes/collision/link0.obj; no package 'meshes' in the "
                             f"ament index); give robot_description_root, the folder its meshes are relative to")
    robot = robot_from_urdf(text, mesh_dir=os.path.dirname(PANDA_URDF))
    assert robot.joint_names == PANDA_JOINTS
    mesh = os.path.join(os.path.realpath(os.path.dirname(PANDA_URDF)), "meshes", "collision", "link0.obj")
    assert f'filename="{mesh}"' in robot.urdf_path.read_text()


def test_the_property_bounds_of_a_robot_with_held_joints_are_its_controlled_block():
    """The Panda's model bounds with its fingers held where they load: H, C and g of the seven arm
    joints (a finger's mass still loads the hand); continuous joints' infinite limits drawn in
    [−π, π]. The same seed gives the same bounds; a movable joint neither controlled nor held is
    refused."""
    panda = robot_from_urdf(PANDA_URDF)
    bounds = sample_urdf_property_bounds(panda, n_samples=200, seed=4)
    assert 0.0 < bounds.lambda_h < bounds.lambda_H < math.inf and 0.0 < bounds.k_g < math.inf
    assert 0.0 < bounds.k_c < math.inf
    assert sample_urdf_property_bounds(panda, n_samples=200, seed=4) == bounds
    with pytest.raises(ValueError, match="every movable joint of the URDF controlled or held"):
        sample_urdf_property_bounds(dataclasses.replace(panda, held_joints=()), n_samples=10)
    unbounded = dataclasses.replace(panda, position_limits=((-math.inf, math.inf),) * panda.n_joints)
    assert math.isfinite(sample_urdf_property_bounds(unbounded, n_samples=50).lambda_H)


def test_fxtsmc_robot_reads_any_urdf_and_refuses_one_it_cannot_use(tmp_path):
    """`fxtsmc robot --urdf FILE`: the row the plant would load and the sampled bounds (the
    function's, for the same seed); a URDF it cannot use is one line on stderr naming the file,
    exit code 2."""
    import json
    import subprocess

    from fxtsmc_tools.arguments import EXIT_USAGE

    command = [*FXTSMC, "robot", "--samples", "30"]
    result = subprocess.run([*command, "--urdf", PANDA_URDF, "--json"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    printed = json.loads(result.stdout)
    assert printed["parameters"]["joint_names"] == list(PANDA_JOINTS)
    assert printed["parameters"]["held_joints"] == ["panda_finger_joint1", "panda_finger_joint2"]
    assert printed["bounds"] == dataclasses.asdict(sample_urdf_property_bounds(robot_from_urdf(PANDA_URDF),
                                                                                n_samples=30))
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='x'><link name='a'/>")
    result = subprocess.run([*command, "--urdf", str(broken)], capture_output=True, text=True, timeout=120)
    assert result.returncode == EXIT_USAGE and str(broken) in result.stderr.strip().splitlines()[-1], result.stderr
    assert "Traceback" not in result.stderr
