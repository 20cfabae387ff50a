"""fxtsmc_msgs_py.transforms: the link transforms of fxtsmc_sim.link_poses as tf2_msgs/TFMessage
(through rclpy's serialization and back, value for value), /robot_description, the viewer QoS,
and clear refusals of what is not a transform."""

from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from tf2_msgs.msg import TFMessage

from fxtsmc_msgs_py import transforms as tf
from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_sim.link_poses import link_transforms

PANDA_URDF_PATH = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
T_NS = 12_345_678_901


@pytest.fixture(scope="module")
def panda_transforms():
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(PANDA_URDF_PATH), useFixedBase=True, physicsClientId=client)
        for j, q in enumerate((0.3, -0.7, 0.2, -2.1, 0.4, 1.9, 0.8)):
            pybullet.resetJointState(body, j, q, physicsClientId=client)
        yield link_transforms(client, body)
    finally:
        pybullet.disconnect(physicsClientId=client)


@pytest.mark.parametrize("group", ["movable", "fixed"])
def test_tf_message_round_trips_the_link_transforms(panda_transforms, group):
    sent = getattr(panda_transforms, group)
    back = tf.transforms_from_msg(deserialize_message(serialize_message(tf.tf_message(sent, T_NS)), TFMessage))
    assert [(b.parent, b.child, b.t_ns) for b in back] == [(s.parent, s.child, T_NS) for s in sent]
    for b, s in zip(back, sent):
        assert np.array_equal(b.translation, s.translation) and np.array_equal(b.rotation, s.rotation)


def test_the_stamp_is_sim_time_in_sec_and_nanosec(panda_transforms):
    stamp = tf.tf_message(panda_transforms.movable, T_NS).transforms[0].header.stamp
    assert (stamp.sec, stamp.nanosec) == (12, 345_678_901)


def test_viewer_qos_is_robot_state_publishers():
    for latched in (tf.ROBOT_DESCRIPTION_QOS, tf.TF_STATIC_QOS):
        assert latched.durability == DurabilityPolicy.TRANSIENT_LOCAL and latched.depth == 1
        assert latched.reliability == ReliabilityPolicy.RELIABLE
    assert tf.TF_QOS.durability == DurabilityPolicy.VOLATILE and tf.TF_QOS.depth == 100
    assert (tf.TOPIC_ROBOT_DESCRIPTION, tf.TOPIC_TF, tf.TOPIC_TF_STATIC) == ("/robot_description", "/tf", "/tf_static")


@pytest.mark.parametrize("transform, message", [
    (("base", "link", [0, 0], [0, 0, 0, 1]), "link: translation: expected shape (3,)"),
    (("base", "link", [0, 0, float("nan")], [0, 0, 0, 1]), "link: translation: every entry must be finite"),
    (("base", "link", [0, 0, 0], [0, 0, 0, 2]), "link: rotation (x, y, z, w) must be a unit quaternion"),
    (("base", "link", [0, 0, 0], [0, 0, 1]), "link: rotation (x, y, z, w): expected shape (4,)"),
    (("", "link", [0, 0, 0], [0, 0, 0, 1]), "link: parent frame: a frame name must be a non-empty string"),
    (("base", None, [0, 0, 0], [0, 0, 0, 1]), "child frame: a frame name must be a non-empty string"),
])
def test_what_is_not_a_transform_is_refused_by_name(transform, message):
    with pytest.raises(ValueError) as error:
        tf.tf_message([transform], T_NS)
    assert str(error.value).startswith(message)


def test_a_negative_stamp_is_refused():
    with pytest.raises(ValueError, match="sim time must be >= 0"):
        tf.tf_message([("base", "link", [0, 0, 0], [0, 0, 0, 1])], -1)


def test_robot_description_is_the_urdf_text():
    text = PANDA_URDF_PATH.read_text()
    assert tf.robot_description_msg(text).data == text
    for bad in ("", "   ", None, b"<robot/>"):
        with pytest.raises(ValueError, match="robot_description: must be the URDF's text"):
            tf.robot_description_msg(bad)
