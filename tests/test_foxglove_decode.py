"""A bag of the viewer topics, read back with Foxglove's own libraries (tests/js: @mcap/core,
@mcap/support, @foxglove/rosmsg, @foxglove/rosmsg2-serialization, run by Node).

An rclpy node in this process publishes /robot_description (std_msgs/String) and /tf_static
(tf2_msgs/TFMessage), both transient local, before the recorder starts, then /tf messages; the
project's `ros2 bag record` records them; Foxglove's reader must parse every schema the recorder
wrote (ros2msg with the dependent definitions) and decode every message to the values sent,
with no trailing bytes, the channels carrying Jazzy's type hashes and the publishers' QoS."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from rclpy.duration import Duration
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from helpers.domains import fresh_domain_id
from helpers.foxglove import PANDA_URDF_PATH, decode_with_foxglove
from helpers.processes import terminate
from helpers.waiting import spin_until
from fxtsmc_msgs_py import transforms as tf
from fxtsmc_robots.arm3 import ARM3_URDF_PATH
from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH
from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_robots.urdf_robot import viewer_description
from fxtsmc_sim.link_poses import link_transforms, link_tree

RECORD = [sys.executable, "-m", "fxtsmc_bag", "record"]  # what our `ros2 bag` runs
TF_COUNT = 20
TF_PERIOD_NS = 10_000_000
STATIC_STAMP_NS = 0
JAZZY = get_typestore(Stores.ROS2_JAZZY)


def _arm3_tf_messages() -> list[TFMessage]:
    """/tf message k: arm3's movable joints at q_k, stamped k·TF_PERIOD_NS."""
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(ARM3_URDF_PATH), useFixedBase=True, physicsClientId=client)
        tree = link_tree(client, body)
        messages = []
        for k in range(TF_COUNT):
            for j in range(3):
                pybullet.resetJointState(body, j, 0.1 * k - 0.4 * j, physicsClientId=client)
            messages.append(tf.tf_message(link_transforms(client, body, tree).movable, k * TF_PERIOD_NS))
        return messages
    finally:
        pybullet.disconnect(physicsClientId=client)


def _panda_static_message() -> TFMessage:
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(PANDA_URDF_PATH), useFixedBase=True, physicsClientId=client)
        return tf.tf_message(link_transforms(client, body).fixed, STATIC_STAMP_NS)
    finally:
        pybullet.disconnect(physicsClientId=client)


def _as_decoded(msg: TFMessage) -> dict:
    """A TFMessage as Foxglove's reader decodes it (field names of the .msg, time as sec/nanosec)."""
    return {"transforms": [{
        "header": {"stamp": {"sec": t.header.stamp.sec, "nanosec": t.header.stamp.nanosec},
                   "frame_id": t.header.frame_id},
        "child_frame_id": t.child_frame_id,
        "transform": {"translation": {"x": t.transform.translation.x, "y": t.transform.translation.y,
                                      "z": t.transform.translation.z},
                      "rotation": {"x": t.transform.rotation.x, "y": t.transform.rotation.y,
                                   "z": t.transform.rotation.z, "w": t.transform.rotation.w}},
    } for t in msg.transforms]}


@pytest.fixture(scope="module")
def ros_graph():
    """(environment for the recorder, node, executor): an rclpy node in this process, in a ROS
    domain of this module's own (conftest's ros_env and probe, for the whole module)."""
    import os

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fxtsmc_node.dds_transport import configure_environment

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    configure_environment()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("fxtsmc_test_viewer_topics", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield env, node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


@pytest.fixture(scope="module")
def viewer_bag(tmp_path_factory, ros_graph):
    """(the bag's MCAP file, what was published): recorded by our `ros2 bag record`."""
    ros_env, node, executor = ros_graph
    tmp_path = tmp_path_factory.mktemp("viewer")
    description = viewer_description(IIWA7_URDF_PATH)
    static, dynamic = _panda_static_message(), _arm3_tf_messages()
    publishers = {
        tf.TOPIC_ROBOT_DESCRIPTION: node.create_publisher(String, tf.TOPIC_ROBOT_DESCRIPTION, tf.ROBOT_DESCRIPTION_QOS),
        tf.TOPIC_TF_STATIC: node.create_publisher(TFMessage, tf.TOPIC_TF_STATIC, tf.TF_STATIC_QOS),
        tf.TOPIC_TF: node.create_publisher(TFMessage, tf.TOPIC_TF, tf.TF_QOS),
    }
    # Latched before anyone listens: the recorder must still get them (transient local).
    publishers[tf.TOPIC_ROBOT_DESCRIPTION].publish(tf.robot_description_msg(description))
    publishers[tf.TOPIC_TF_STATIC].publish(static)
    folder = tmp_path / "viewer_bag"
    recorder = subprocess.Popen(RECORD + ["-o", str(folder), *publishers], env=ros_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(executor, lambda: all(p.get_subscription_count() >= 1 for p in publishers.values()),
                          timeout_s=60.0), "the recorder did not subscribe to every topic"
        for message in dynamic:
            publishers[tf.TOPIC_TF].publish(message)
            time.sleep(0.005)
        for publisher in publishers.values():
            assert publisher.wait_for_all_acked(Duration(seconds=10))
        time.sleep(0.5)  # the recorder's take, then its write (a bound, the counts below decide)
        recorder.send_signal(signal.SIGINT)
        _, stderr = recorder.communicate(timeout=60)
    finally:
        if recorder.poll() is None:
            terminate(recorder, 10.0)
    assert recorder.returncode == 0, stderr
    return folder / f"{folder.name}_0.mcap", {"description": description, "static": static, "dynamic": dynamic}


def test_foxglove_decodes_every_viewer_message_as_sent(viewer_bag):
    mcap_path, sent = viewer_bag
    decoded = decode_with_foxglove(mcap_path)
    by_topic: dict[str, list] = {}
    for message in decoded["messages"]:
        assert message["trailingBytes"] is False, message["topic"]
        by_topic.setdefault(message["topic"], []).append(message["message"])
    assert by_topic[tf.TOPIC_ROBOT_DESCRIPTION] == [{"data": sent["description"]}]
    assert by_topic[tf.TOPIC_TF_STATIC] == [_as_decoded(sent["static"])]
    assert by_topic[tf.TOPIC_TF] == [_as_decoded(m) for m in sent["dynamic"]]
    assert [t["child_frame_id"] for t in by_topic[tf.TOPIC_TF_STATIC][0]["transforms"]] == [
        "panda_link8", "panda_hand", "panda_grasptarget"]


def test_the_channels_carry_jazzys_type_hashes_and_the_offered_qos(viewer_bag):
    mcap_path, _ = viewer_bag
    channels = {c["topic"]: c for c in decode_with_foxglove(mcap_path, tf.TOPIC_TF)["channels"]}
    types = {tf.TOPIC_ROBOT_DESCRIPTION: "std_msgs/msg/String", tf.TOPIC_TF: "tf2_msgs/msg/TFMessage",
             tf.TOPIC_TF_STATIC: "tf2_msgs/msg/TFMessage"}
    assert sorted(channels) == sorted(types)
    for topic, type_name in types.items():
        channel = channels[topic]
        assert (channel["schemaName"], channel["schemaEncoding"], channel["messageEncoding"]) == \
            (type_name, "ros2msg", "cdr")
        assert channel["metadata"]["topic_type_hash"] == JAZZY.hash_rihs01(type_name)
        durability = "transient_local" if topic != tf.TOPIC_TF else "volatile"
        assert f"durability: {durability}" in channel["metadata"]["offered_qos_profiles"], topic
    # Foxglove parsed the whole dependency tree of TFMessage from the schema the recorder wrote:
    # the top-level definition (unnamed), then each dependency by its `MSG:` name.
    assert sorted(channels[tf.TOPIC_TF]["datatypes"]) == sorted([
        "", "geometry_msgs/TransformStamped", "std_msgs/Header", "builtin_interfaces/Time",
        "geometry_msgs/Transform", "geometry_msgs/Vector3", "geometry_msgs/Quaternion"])


def test_the_decoded_tf_composes_to_arm3s_link_frames(viewer_bag):
    """The last /tf as Foxglove decodes it, composed along the chain, is where PyBullet puts the
    tip's URDF frame at that q (a viewer drawing these frames draws the arm where it is)."""
    mcap_path, sent = viewer_bag
    last = decode_with_foxglove(mcap_path, tf.TOPIC_TF)["messages"][-1]["message"]["transforms"]
    position, rotation = np.zeros(3), np.eye(3)
    for t in last:  # base_link -> link1 -> link2 -> link3, in chain order
        x, y, z, w = (t["transform"]["rotation"][a] for a in "xyzw")
        step = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        position = position + rotation @ np.array([t["transform"]["translation"][a] for a in "xyz"])
        rotation = rotation @ step
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(ARM3_URDF_PATH), useFixedBase=True, physicsClientId=client)
        for j in range(3):
            pybullet.resetJointState(body, j, 0.1 * (TF_COUNT - 1) - 0.4 * j, physicsClientId=client)
        state = pybullet.getLinkState(body, 2, computeForwardKinematics=1, physicsClientId=client)
    finally:
        pybullet.disconnect(physicsClientId=client)
    assert [t["child_frame_id"] for t in last] == ["link1", "link2", "link3"]
    assert np.max(np.abs(position - state[4])) < 1e-6  # worldLinkFrame is single precision
