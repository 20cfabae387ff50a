"""What a viewer (RViz, Foxglove) reads of a robot, as robot_state_publisher publishes it.

  /robot_description  std_msgs/String: the URDF's text, transient local (ROBOT_DESCRIPTION_QOS)
  /tf                 tf2_msgs/TFMessage: the movable joints' link transforms (TF_QOS)
  /tf_static          tf2_msgs/TFMessage: the fixed joints' link transforms, transient local
                      (TF_STATIC_QOS)

QoS as robot_state_publisher and tf2_ros offer them: /robot_description and /tf_static reliable,
transient local, keep last 1 (a viewer started later still gets the last one); /tf reliable,
volatile, keep last 100 (tf2_ros' DynamicBroadcasterQoS). A transform is (parent frame, child
frame, translation (3,) m, rotation (4,) unit quaternion x, y, z, w): the child frame's pose in
the parent's, as fxtsmc_sim.link_poses.LinkTransform holds it.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import numpy as np
from geometry_msgs.msg import TransformStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from fxtsmc_msgs_py.interface import ns_from_stamp, stamp_from_ns
from fxtsmc_msgs_py.vectors import joint_vector

TOPIC_ROBOT_DESCRIPTION = "/robot_description"
TOPIC_TF = "/tf"
TOPIC_TF_STATIC = "/tf_static"
TF_DEPTH = 100
_LATCHED = dict(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL)
ROBOT_DESCRIPTION_QOS = QoSProfile(**_LATCHED)
TF_STATIC_QOS = QoSProfile(**_LATCHED)
TF_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=TF_DEPTH, reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.VOLATILE)
UNIT_TOLERANCE = 1e-6  # |‖q‖ − 1| above this is refused: not a rotation


class StampedTransform(NamedTuple):
    """One transform of a TFMessage, decoded."""

    parent: str
    child: str
    translation: np.ndarray  # (3,) m
    rotation: np.ndarray  # (4,) x, y, z, w
    t_ns: int  # header.stamp


def _frame(name: str, value) -> str:
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name}: a frame name must be a non-empty string, got {value!r}")
    return value


def transform_stamped(parent: str, child: str, translation, rotation, t_ns: int) -> TransformStamped:
    """One TransformStamped; ValueError naming the child frame for an empty frame name, a
    translation that is not 3 finite numbers or a rotation that is not a unit quaternion."""
    child = _frame("child frame", child)
    parent = _frame(f"{child}: parent frame", parent)
    t = joint_vector(f"{child}: translation", translation, 3)
    q = joint_vector(f"{child}: rotation (x, y, z, w)", rotation, 4)
    if abs(float(np.linalg.norm(q)) - 1.0) > UNIT_TOLERANCE:
        raise ValueError(f"{child}: rotation (x, y, z, w) must be a unit quaternion, got {q.tolist()}")
    msg = TransformStamped()
    msg.header.stamp = stamp_from_ns(t_ns)
    msg.header.frame_id, msg.child_frame_id = parent, child
    msg.transform.translation.x, msg.transform.translation.y, msg.transform.translation.z = t.tolist()
    (msg.transform.rotation.x, msg.transform.rotation.y, msg.transform.rotation.z,
     msg.transform.rotation.w) = q.tolist()
    return msg


def tf_message(transforms: Iterable, t_ns: int) -> TFMessage:
    """A TFMessage of `transforms` (each (parent, child, translation, rotation), e.g.
    fxtsmc_sim.link_poses.LinkTransform), every one stamped `t_ns` (sim time, ns)."""
    return TFMessage(transforms=[transform_stamped(parent, child, translation, rotation, t_ns)
                                 for parent, child, translation, rotation in transforms])


def transforms_from_msg(msg: TFMessage) -> list[StampedTransform]:
    """The transforms of a TFMessage, in its order."""
    return [StampedTransform(
        parent=t.header.frame_id, child=t.child_frame_id,
        translation=np.array([t.transform.translation.x, t.transform.translation.y, t.transform.translation.z]),
        rotation=np.array([t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
                           t.transform.rotation.w]),
        t_ns=ns_from_stamp(t.header.stamp)) for t in msg.transforms]


def robot_description_msg(urdf_text: str) -> String:
    """/robot_description: the URDF's text (ValueError unless it is a non-empty string)."""
    if not isinstance(urdf_text, str) or not urdf_text.strip():
        raise ValueError(f"robot_description: must be the URDF's text, got {urdf_text!r:.80}")
    return String(data=urdf_text)
