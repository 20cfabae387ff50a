"""fxtsmc_sim.link_poses: each link's pose in its parent's frame, for /tf and /tf_static.

Held against two references for arm3, the iiwa7 and the Franka Panda (pybullet_data), at random
joint positions, one physics step after they were set (PyBullet's cached link poses are then one
step old: the forward kinematics must be asked anew): composed along the chain from the base, the transforms give PyBullet's own world poses
of the URDF link frames to 1e-9 (those PyBullet gives in double precision); and each one is the URDF's joint origin times the joint's
motion at its q (the kinematics robot_state_publisher applies, read here from the URDF's XML
alone), so the frames are the URDF's and not the inertial ones."""

import math
import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from fxtsmc_robots.arm3 import ARM3_URDF_PATH
from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH
from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_sim.link_poses import link_transforms, link_tree

PANDA_URDF_PATH = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
URDFS = {"arm3": ARM3_URDF_PATH, "iiwa7": IIWA7_URDF_PATH, "panda": PANDA_URDF_PATH}
TOLERANCE = 1e-9
SINGLE_PRECISION_TOLERANCE = 1e-6  # PyBullet's worldLinkFrame (fxtsmc_sim.link_poses)
CONFIGURATIONS = 5


@pytest.fixture(params=sorted(URDFS))
def loaded(request):
    """(URDF path, client, body): loaded as the plant loads it."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(URDFS[request.param]), useFixedBase=True,
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        yield URDFS[request.param], client, body
    finally:
        pybullet.disconnect(physicsClientId=client)


def _random_positions(client, body, rng) -> dict[str, float]:
    """Every movable joint at a random position within its limits (±π where it has none) and a
    random velocity, free (motors off), then one physics step: the positions after it. After a
    step, PyBullet's cached link poses are those before it (fxtsmc_sim.link_poses)."""
    movable = []
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        if info[2] == pybullet.JOINT_FIXED:
            continue
        lower, upper = info[8], info[9]
        if not lower < upper:
            lower, upper = -math.pi, math.pi
        pybullet.resetJointState(body, j, float(rng.uniform(lower, upper)), float(rng.uniform(-2.0, 2.0)),
                                 physicsClientId=client)
        pybullet.setJointMotorControl2(body, j, pybullet.VELOCITY_CONTROL, force=0.0, physicsClientId=client)
        movable.append((info[1].decode(), j))
    pybullet.stepSimulation(physicsClientId=client)
    return {name: pybullet.getJointState(body, j, physicsClientId=client)[0] for name, j in movable}


def _matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _rpy_matrix(roll, pitch, yaw) -> np.ndarray:
    """URDF's rpy: about the fixed x, then y, then z: Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    return (np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]) @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]]))


def _axis_angle_matrix(axis, angle) -> np.ndarray:
    k = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross


def _urdf_joint_transforms(urdf_path, positions) -> dict[str, tuple[str, str, np.ndarray, np.ndarray]]:
    """From the URDF's XML alone: child -> (parent, kind, R, t) of T_parent_child = origin · motion(q)."""
    joints = {}
    for joint in ElementTree.parse(urdf_path).getroot().findall("joint"):
        origin = joint.find("origin")
        xyz = np.array([float(v) for v in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
        rpy = [float(v) for v in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()]
        axis_element = joint.find("axis")
        axis = [float(v) for v in (axis_element.get("xyz") if axis_element is not None else "1 0 0").split()]
        kind, rotation, translation = joint.get("type"), _rpy_matrix(*rpy), xyz
        q = positions.get(joint.get("name"), 0.0)
        if kind in ("revolute", "continuous"):
            rotation = rotation @ _axis_angle_matrix(axis, q)
        elif kind == "prismatic":
            translation = xyz + rotation @ (np.asarray(axis) / np.linalg.norm(axis) * q)
        joints[joint.find("child").get("link")] = (joint.find("parent").get("link"), kind, rotation, translation)
    return joints


def _homogeneous(rotation, translation) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3], matrix[:3, 3] = rotation, translation
    return matrix


def test_composed_transforms_give_pybullets_world_link_frames(loaded):
    """PyBullet's URDF link frame of each link: linkWorldPosition/Orientation (the inertial frame)
    times localInertialFramePosition/Orientation⁻¹, to 1e-9; and its worldLinkFramePosition/
    Orientation, which PyBullet rounds to single precision, to 1e-6."""
    urdf_path, client, body = loaded
    tree = link_tree(client, body)
    rng = np.random.default_rng(31)
    for _ in range(CONFIGURATIONS):
        _random_positions(client, body, rng)
        transforms = link_transforms(client, body, tree)
        by_child = {t.child: t for t in (*transforms.movable, *transforms.fixed)}
        assert len(by_child) == len(tree.names) == pybullet.getNumJoints(body, physicsClientId=client)
        world = {tree.root: np.eye(4)}  # a fixed base loaded at the origin

        def world_pose(link):
            if link not in world:
                t = by_child[link]
                world[link] = world_pose(t.parent) @ _homogeneous(_matrix(t.rotation), t.translation)
            return world[link]

        for index, name in enumerate(tree.names):
            state = pybullet.getLinkState(body, index, computeForwardKinematics=1, physicsClientId=client)
            inertial = _homogeneous(_matrix(state[1]), state[0]) @ np.linalg.inv(
                _homogeneous(_matrix(state[3]), state[2]))
            assert np.max(np.abs(world_pose(name) - inertial)) < TOLERANCE, name
            single = _homogeneous(_matrix(state[5]), state[4])
            assert np.max(np.abs(world_pose(name) - single)) < SINGLE_PRECISION_TOLERANCE, name


def test_each_transform_is_the_urdf_joint_origin_times_its_motion(loaded):
    urdf_path, client, body = loaded
    tree = link_tree(client, body)
    rng = np.random.default_rng(7)
    for _ in range(CONFIGURATIONS):
        positions = _random_positions(client, body, rng)
        urdf = _urdf_joint_transforms(urdf_path, positions)
        transforms = link_transforms(client, body, tree)
        for group, fixed in ((transforms.movable, False), (transforms.fixed, True)):
            for t in group:
                parent, kind, rotation, translation = urdf[t.child]
                assert t.parent == parent and (kind == "fixed") == fixed, t.child
                assert np.max(np.abs(t.translation - translation)) < TOLERANCE, t.child
                assert np.max(np.abs(_matrix(t.rotation) - rotation)) < TOLERANCE, t.child
                assert abs(np.linalg.norm(t.rotation) - 1.0) < 1e-15


def test_fixed_and_movable_joints_are_split_as_the_urdf_types_them():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(PANDA_URDF_PATH), useFixedBase=True, physicsClientId=client)
        transforms = link_transforms(client, body)
    finally:
        pybullet.disconnect(physicsClientId=client)
    assert [(t.parent, t.child) for t in transforms.fixed] == [
        ("panda_link7", "panda_link8"), ("panda_link8", "panda_hand"), ("panda_hand", "panda_grasptarget")]
    assert [t.child for t in transforms.movable] == [f"panda_link{i}" for i in range(1, 8)] + [
        "panda_leftfinger", "panda_rightfinger"]
    assert transforms.movable[0].parent == "panda_link0"


def test_the_base_frame_is_the_urdfs_not_its_inertial_frame():
    """The iiwa's base link has its centre of mass at (−0.1, 0, 0.07): PyBullet's base pose is
    there, the URDF frame (the parent of joint 1, 0.1575 m below link 1) at the origin."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(IIWA7_URDF_PATH), useFixedBase=True,
                                 flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
        assert pybullet.getBasePositionAndOrientation(body, physicsClientId=client)[0] == pytest.approx((-0.1, 0, 0.07))
        first = link_transforms(client, body).movable[0]
    finally:
        pybullet.disconnect(physicsClientId=client)
    assert first.parent == "lbr_iiwa_link_0" and first.child == "lbr_iiwa_link_1"
    assert np.max(np.abs(first.translation - [0.0, 0.0, 0.1575])) < TOLERANCE


def test_the_urdf_paths_are_there():
    assert all(os.path.isfile(path) for path in URDFS.values())


def test_the_written_out_cross_product_is_numpys():
    """link_poses.cross (np.cross is ~35 µs a call): the same floats, bit for bit."""
    from fxtsmc_sim.link_poses import cross

    rng = np.random.default_rng(31)
    for a, b in zip(rng.normal(size=(500, 3)) * 10.0 ** rng.integers(-6, 6, size=(500, 1)),
                    rng.normal(size=(500, 3))):
        assert np.array_equal(cross(a, b), np.cross(a, b))
