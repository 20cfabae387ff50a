"""Intra-process delivery between nodes composed in one process (fxtsmc_node.intra_process), on
real rclpy and real DDS.

Two nodes spun by one LoopExecutor: a message the first publishes from a callback reaches the
second's subscription in the same wake (before spin_once returns), exactly once (its DDS copy
is dropped), while a reader of another participant gets every message over DDS, in order. With
the switch off the same message needs a later wake. In a process of its own whose participant
ignores its local endpoints (the composed graph's), no DDS copy comes at all: every form of
subscription (bytes, message, message info) and a late transient-local reader get each message
once, the matched counts include the local endpoints, and `ros2 topic info` still sees the
subscriptions. Through the graph: a composed bring-up records the same bytes on every loop topic
with it on and off, and a bad switch is one line.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from std_msgs.msg import Float64MultiArray

from fxtsmc_msgs_py import interface as fx
from fxtsmc_node.intra_process import IntraProcess
from fxtsmc_node.loop_executor import LoopExecutor
from helpers.cli import FXTSMC
from helpers.domains import fresh_domain_id
from helpers.waiting import spin_until

TOPIC = "/fxtsmc_intra_process_test"
COUNT = 200
DEADLINE_S = 60.0
LOOP_TOPICS = (fx.TOPIC_JOINT_STATES, fx.TOPIC_COMMANDS, fx.TOPIC_REFERENCE, fx.TOPIC_CLOCK, fx.TOPIC_DIAGNOSTICS)


@pytest.fixture
def two_participants():
    """(the composed process's context, an outside participant's context), one domain."""
    domain = fresh_domain_id()
    contexts = [rclpy.Context(), rclpy.Context()]
    for context in contexts:
        rclpy.init(context=context, domain_id=domain)
    yield contexts
    for context in contexts:
        rclpy.try_shutdown(context=context)


def _exchange(contexts, intra_process: bool):
    """COUNT messages published from a guard condition's callback of node `sender`: for each,
    whether `receiver` (same executor) had it when spin_once returned; then what the receiver
    and an outside reader received in all, and the executor."""
    inside, outside = contexts
    sender = rclpy.create_node("sender", context=inside)
    receiver = rclpy.create_node("receiver", context=inside)
    watcher = rclpy.create_node("watcher", context=outside)
    executor = LoopExecutor(context=inside, intra_process=intra_process)
    watcher_executor = SingleThreadedExecutor(context=outside)
    try:
        for node in (sender, receiver):
            executor.add_node(node)
        watcher_executor.add_node(watcher)
        received, outside_received = [], []
        receiver.create_subscription(Float64MultiArray, TOPIC, lambda raw: received.append(
            deserialize_message(raw, Float64MultiArray).data[0]), fx.LOOP_QOS, raw=True)
        watcher.create_subscription(Float64MultiArray, TOPIC, lambda msg: outside_received.append(msg.data[0]),
                                    fx.PUBLISHER_QOS)
        publisher = sender.create_publisher(Float64MultiArray, TOPIC, fx.PUBLISHER_QOS)
        assert spin_until(executor, lambda: publisher.get_subscription_count() == 2, DEADLINE_S)
        assert spin_until(watcher_executor, lambda: watcher.count_publishers(TOPIC) == 1, DEADLINE_S)
        value = [0.0]
        guard = sender.create_guard_condition(
            lambda: publisher.publish(serialize_message(Float64MultiArray(data=value))))
        in_the_same_wake = []
        for k in range(COUNT):
            value[0] = float(k)
            guard.trigger()
            executor.spin_once(timeout_sec=DEADLINE_S)
            in_the_same_wake.append(bool(received) and received[-1] == k)
            executor.spin_once(timeout_sec=0.0)  # the DDS copy, if it is there already
        spin_until(executor, lambda: False, 0.5)  # every DDS copy taken
        assert spin_until(watcher_executor, lambda: len(outside_received) >= COUNT, DEADLINE_S)
        return in_the_same_wake, received, outside_received, executor
    finally:
        executor.shutdown()
        watcher_executor.shutdown()
        for node in (sender, receiver, watcher):
            node.destroy_node()


def test_a_message_reaches_the_other_node_in_the_same_wake_once_and_every_outside_reader_in_order(two_participants):
    in_the_same_wake, received, outside_received, executor = _exchange(two_participants, intra_process=True)
    assert all(in_the_same_wake)
    assert received == [float(k) for k in range(COUNT)]  # each once: no DDS copy run again
    assert outside_received == [float(k) for k in range(COUNT)]
    assert executor.intra_process.delivered == COUNT
    assert 0 < executor.intra_process.copies_dropped <= COUNT


def test_with_it_off_a_message_waits_for_a_later_wake(two_participants):
    in_the_same_wake, received, outside_received, executor = _exchange(two_participants, intra_process=False)
    assert not any(in_the_same_wake)
    assert received[-1] == COUNT - 1 and outside_received == [float(k) for k in range(COUNT)]
    assert executor.intra_process is None


# The composed side of the next test, in a process of its own (the profile is read once per process).
COMPOSED_EXCHANGE = f"""
import json, sys
import rclpy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray, UInt32
from fxtsmc_msgs_py import interface as fx
from fxtsmc_node.dds_transport import init_rclpy
from fxtsmc_node.intra_process import IntraProcess
from fxtsmc_node.loop_executor import LoopExecutor
import time
def spin_until(executor, condition, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not condition() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return condition()
TOPIC, COUNT = {TOPIC!r}, {COUNT}
ignoring = init_rclpy(ignore_local_endpoints=True, args=[])
executor = LoopExecutor(intra_process=True, dds_ignores_local=ignoring)
sender, receiver = rclpy.create_node("sender"), rclpy.create_node("receiver")
for node in (sender, receiver):
    executor.add_node(node)
with executor.creating_nodes():  # as node_main creates the nodes: the plant publishes its first epoch
    epoch_publisher = sender.create_publisher(UInt32, TOPIC + "_epoch", fx.EPOCH_QOS)
    epoch_publisher.publish(UInt32(data=7))  # before its reader exists: DDS would keep it for a late reader
got = {{"raw": [], "object": [], "info": [], "epoch": [], "epoch_volatile": []}}
raw_subscription = receiver.create_subscription(Float64MultiArray, TOPIC, lambda raw: got["raw"].append(
    deserialize_message(raw, Float64MultiArray).data[0]), fx.LOOP_QOS, raw=True)
receiver.create_subscription(Float64MultiArray, TOPIC, lambda msg: got["object"].append(msg.data[0]), fx.PUBLISHER_QOS)
receiver.create_subscription(Float64MultiArray, TOPIC, lambda msg, info: got["info"].append(
    [msg.data[0], info["publication_sequence_number"] > 0]), fx.PUBLISHER_QOS)
receiver.create_subscription(UInt32, TOPIC + "_epoch", lambda msg: got["epoch"].append(msg.data), fx.EPOCH_QOS)
receiver.create_subscription(UInt32, TOPIC + "_epoch", lambda msg: got["epoch_volatile"].append(msg.data), 1)
publisher = sender.create_publisher(Float64MultiArray, TOPIC, fx.PUBLISHER_QOS)
assert spin_until(executor, lambda: publisher.get_subscription_count() == 4, 60.0)  # 3 here, 1 outside
value = [0.0]
guard = sender.create_guard_condition(lambda: publisher.publish(serialize_message(Float64MultiArray(data=value))))
in_the_same_wake = []
for k in range(COUNT):
    value[0] = float(k)
    guard.trigger()
    executor.spin_once(timeout_sec=60.0)
    in_the_same_wake.append(bool(got["raw"]) and got["raw"][-1] == k)
spin_until(executor, lambda: False, 0.5)  # a DDS copy, if one came
intra = executor.intra_process
print(json.dumps({{"ignoring": ignoring, "got": got, "in_the_same_wake": in_the_same_wake,
                  "delivered": intra.delivered, "copies_dropped": intra.copies_dropped,
                  "publishers_seen": raw_subscription.get_publisher_count()}}))
sys.stdout.flush()
input()  # until the outside reader has everything
"""


def test_a_participant_ignoring_its_local_endpoints_gets_no_copy_and_every_form_once(ros_env):
    rclpy.init(domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    watcher = rclpy.create_node("watcher")
    executor = SingleThreadedExecutor()
    executor.add_node(watcher)
    outside = []
    watcher.create_subscription(Float64MultiArray, TOPIC, lambda msg: outside.append(msg.data[0]), fx.PUBLISHER_QOS)
    composed = subprocess.Popen([sys.executable, "-c", COMPOSED_EXCHANGE], env=ros_env, stdin=subprocess.PIPE,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(executor, lambda: len(outside) >= COUNT or composed.poll() is not None, DEADLINE_S)
        subscriptions_seen = watcher.count_subscribers(TOPIC)  # what `ros2 topic info` counts
        report = json.loads(composed.stdout.readline() or "null")
        assert report is not None, composed.communicate(timeout=30)[1][-3000:]
        composed.communicate("\n", timeout=60)
    finally:
        composed.kill()
        executor.shutdown()
        watcher.destroy_node()
        rclpy.try_shutdown()
    assert report["ignoring"]
    assert all(report["in_the_same_wake"])
    sent = [float(k) for k in range(COUNT)]
    assert report["got"]["raw"] == sent and report["got"]["object"] == sent  # each once, bytes and message
    assert report["got"]["info"] == [[v, True] for v in sent]
    assert report["got"]["epoch"] == [7]  # the late transient-local reader's history, once
    assert report["got"]["epoch_volatile"] == []  # a volatile reader is owed none
    assert report["copies_dropped"] == 0 and report["delivered"] == 3 * COUNT + 1
    assert report["publishers_seen"] == 1  # the local publisher, which DDS no longer counts
    assert outside == sent
    assert subscriptions_seen == 4  # the three composed subscriptions and the watcher's


def _bag_messages(bag) -> dict[str, list[bytes]]:
    with Reader(bag) as reader:
        by_topic = {topic: [] for topic in LOOP_TOPICS}
        for connection, _, raw in reader.messages():
            if connection.topic in by_topic:
                by_topic[connection.topic].append(bytes(raw))
    return by_topic


def test_a_composed_bringup_records_the_same_bytes_with_it_on_and_off(ros_env, tmp_path):
    bags = {}
    for switch in ("on", "off"):
        bags[switch] = tmp_path / switch
        done = subprocess.run([*FXTSMC, "bringup", "--scenario", "paper68", "--control-rate", "1000",
                               "--physics-rate", "1000", "--duration", "10", "--output", str(bags[switch]), "--json",
                               "--domain", "auto"],
                              env={**ros_env, "FXTSMC_INTRA_PROCESS": switch}, capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr[-3000:]
        assert json.loads(done.stdout)["steps"] == 10000
    on, off = _bag_messages(bags["on"]), _bag_messages(bags["off"])
    assert len(on[fx.TOPIC_JOINT_STATES]) == 10001 and len(on[fx.TOPIC_COMMANDS]) == 10001
    for topic in LOOP_TOPICS:
        assert on[topic] == off[topic], topic


@pytest.mark.parametrize("switch, value, choices", [("FXTSMC_INTRA_PROCESS", "yes", "on, off"), (
    "FXTSMC_INTRA_OUTSIDE_WRITES", "later", "after_local, at_publish"), (
    "FXTSMC_INTRA_ANSWERS", "never", "in_callback, after_callback"), ("FXTSMC_GC", "off", "default, freeze")])
def test_a_bad_switch_is_one_line_and_exit_2(ros_env, switch, value, choices):
    done = subprocess.run([sys.executable, "-m", "fxtsmc_bringup.graph"], env={**ros_env, switch: value},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip() == f"fxtsmc_trajectory: {switch}: expected one of {choices}, got {value!r}"


class _Qos:
    depth = 1


class _Entity:
    """A publisher or subscription as IntraProcess reads one (no rclpy: its order of calls only)."""

    def __init__(self, topic: str, log: list) -> None:
        self.topic_name, self.msg_type, self.qos_profile, self.raw, self.log = topic, bytes, _Qos(), True, log

    def publish(self, message) -> None:  # a publisher's DDS write
        self.log.append(("dds", self.topic_name, message))

    def get_subscription_count(self) -> int:
        return 0

    get_publisher_count = get_subscription_count


class _Forms:
    takes_message_info = is_keep_all = is_transient_local = staticmethod(lambda _: False)
    matches = staticmethod(lambda publisher_qos, subscription_qos: True)


@pytest.mark.parametrize("after_local", [True, False])
def test_the_outside_copies_of_a_wake_are_written_after_its_local_work_in_order(after_local):
    """The plant's state, the controller's answer to it and the plant's use of it, in one wake:
    with outside_after_local the DDS writes of both come after all three, in publication order;
    at_publish, each at its publish. Outside a wake, a publish is written at once."""
    log = []
    state, command = _Entity("/joint_states", log), _Entity("/commands", log)
    controller, plant = _Entity("/joint_states", log), _Entity("/commands", log)
    intra = IntraProcess(_Forms, dds_ignores_local=True, outside_after_local=after_local)
    intra.connect([state, command], [controller, plant])

    def run_callback(subscription, message, info):
        log.append(("local", subscription.topic_name, message))
        if subscription is controller:
            command.publish(b"answer to " + message)

    intra.begin_wake()
    state.publish(b"s1")
    intra.run(run_callback)
    intra.end_wake()
    local = [("local", "/joint_states", b"s1"), ("local", "/commands", b"answer to s1")]
    writes = [("dds", "/joint_states", b"s1"), ("dds", "/commands", b"answer to s1")]
    assert log == (local + writes if after_local else [writes[0], local[0], writes[1], local[1]])
    log.clear()
    command.publish(b"outside a wake")
    assert log == [("dds", "/commands", b"outside a wake")]
