"""The link poses a viewer needs (RViz, Foxglove: /tf and /tf_static), read from PyBullet.

Frames are the URDF's link frames (PyBullet's link frames), not the inertial frames at the
links' centres of mass. PyBullet gives a link's URDF frame as getLinkState's
worldLinkFramePosition/Orientation, but rounded to single precision (errors up to ~1e-7 m and
~1e-7 in the rotation), while its inertial frame (linkWorldPosition/Orientation) and the
inertial frame's place in the link frame (localInertialFramePosition/Orientation, also
getDynamicsInfo's) are doubles: so here a link's URDF frame is T_world_inertial ·
T_link_inertial⁻¹, exact to rounding. The same holds for the base, whose pose
(getBasePositionAndOrientation) is its inertial frame too: a fixed base loaded at the origin has
its URDF frame at the origin and its pose at its <inertial><origin>. After a stepSimulation,
getLinkState's poses are those of the joint positions before the step (one physics step old)
unless asked with computeForwardKinematics: they are always asked for anew here.

Each link's pose is given in its parent link's frame, T_parent_child = T_world_parent⁻¹ ·
T_world_child (a rotation R and a translation t: p_parent = R p_child + t), one per joint of the
URDF, named by the URDF's link names (parent → child). Fixed joints' transforms never change
(/tf_static); those of the other joints (revolute, continuous, prismatic: /tf) follow q.
Rotations are unit quaternions (x, y, z, w), geometry_msgs' order and PyBullet's.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fxtsmc_robots.quiet_pybullet import pybullet


class LinkTransform(NamedTuple):
    """One link's pose in its parent link's frame."""

    parent: str  # the parent link's name (URDF)
    child: str  # this link's name (URDF)
    translation: np.ndarray  # (3,) m: the child frame's origin in the parent frame
    rotation: np.ndarray  # (4,) unit quaternion x, y, z, w: the child frame's axes in the parent frame


class LinkTransforms(NamedTuple):
    """Every joint's transform, split as a viewer's topics want them."""

    movable: tuple[LinkTransform, ...]  # revolute, continuous, prismatic joints (/tf)
    fixed: tuple[LinkTransform, ...]  # fixed joints (/tf_static)


class LinkTree(NamedTuple):
    """What a body's link frames need that never changes, read once per loaded body."""

    root: str  # the base link's name
    names: tuple[str, ...]  # link index (= joint index) -> the link's name
    parents: tuple[int, ...]  # link index -> its parent's index (-1: the base)
    fixed: tuple[bool, ...]  # link index -> whether its joint is fixed
    inertial_inverses: tuple[tuple[np.ndarray, np.ndarray], ...]  # link index + 1 -> T_link_inertial⁻¹ (t, q)


def quaternion_product(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a ⊗ b of quaternions (x, y, z, w): the rotation b, then a."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors, written out: np.cross costs ~35 µs a call (its axis handling),
    which made /tf at 100 Hz cost a tenth of the lockstep graph's time (bench (k))."""
    ax, ay, az = a
    bx, by, bz = b
    return np.array([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx])


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R(q) v for a unit quaternion q (x, y, z, w): v + 2w (u × v) + 2 u × (u × v), u = (x, y, z)."""
    u, w = q[:3], q[3]
    uv = cross(u, v)
    return v + 2.0 * w * uv + 2.0 * cross(u, uv)


def conjugate(q: np.ndarray) -> np.ndarray:
    """The inverse rotation of a unit quaternion (x, y, z, w)."""
    return np.array([-q[0], -q[1], -q[2], q[3]])


def compose(first: tuple[np.ndarray, np.ndarray], second: tuple[np.ndarray, np.ndarray]):
    """T_first · T_second of poses (t, q): (t₁ + R₁ t₂, q₁ ⊗ q₂)."""
    (t1, q1), (t2, q2) = first, second
    return t1 + rotate(q1, t2), quaternion_product(q1, q2)


def inverse(pose: tuple[np.ndarray, np.ndarray]):
    """T⁻¹ of a pose (t, q): (−R⁻¹ t, q*)."""
    t, q = pose
    q_inverse = conjugate(q)
    return -rotate(q_inverse, t), q_inverse


def _pose(position, orientation) -> tuple[np.ndarray, np.ndarray]:
    return np.array(position, dtype=float), np.array(orientation, dtype=float)


def link_tree(client: int, body: int) -> LinkTree:
    """The names, parents and joint kinds of a loaded body's links, and their inertial frames."""
    count = pybullet.getNumJoints(body, physicsClientId=client)
    infos = [pybullet.getJointInfo(body, j, physicsClientId=client) for j in range(count)]
    inertials = [pybullet.getDynamicsInfo(body, link, physicsClientId=client)[3:5] for link in range(-1, count)]
    return LinkTree(
        root=pybullet.getBodyInfo(body, physicsClientId=client)[0].decode(),
        names=tuple(info[12].decode() for info in infos),
        parents=tuple(int(info[16]) for info in infos),
        fixed=tuple(info[2] == pybullet.JOINT_FIXED for info in infos),
        inertial_inverses=tuple(inverse(_pose(*inertial)) for inertial in inertials),
    )


def world_link_frames(client: int, body: int, tree: LinkTree) -> tuple[tuple, list[tuple]]:
    """(the base's URDF frame, [each link's URDF frame]) in the world, poses (t, q), now: each
    T_world_inertial · T_link_inertial⁻¹ (module docstring: not worldLinkFrame, single precision)."""
    base = compose(_pose(*pybullet.getBasePositionAndOrientation(body, physicsClientId=client)),
                   tree.inertial_inverses[0])
    if not tree.names:
        return base, []
    states = pybullet.getLinkStates(body, list(range(len(tree.names))), computeForwardKinematics=1,
                                    physicsClientId=client)
    return base, [compose(_pose(state[0], state[1]), tree.inertial_inverses[index + 1])
                  for index, state in enumerate(states)]


def link_transforms(client: int, body: int, tree: LinkTree | None = None) -> LinkTransforms:
    """Every joint's T_parent_child now (module docstring); `tree` from `link_tree`, read anew if None."""
    tree = tree if tree is not None else link_tree(client, body)
    base, links = world_link_frames(client, body, tree)
    movable, fixed = [], []
    for index, (name, parent) in enumerate(zip(tree.names, tree.parents)):
        parent_pose, parent_name = (base, tree.root) if parent < 0 else (links[parent], tree.names[parent])
        translation, rotation = compose(inverse(parent_pose), links[index])
        transform = LinkTransform(parent_name, name, translation, rotation / np.linalg.norm(rotation))
        (fixed if tree.fixed[index] else movable).append(transform)
    return LinkTransforms(movable=tuple(movable), fixed=tuple(fixed))
