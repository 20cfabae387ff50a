"""Intra-process delivery between nodes composed in one process (fxtsmc_node.intra_process), on
real rclpy and real DDS.

Two nodes spun by one LoopExecutor: a message the first publishes from a callback reaches the
second's subscription in the same wake (before spin_once returns), exactly once (its DDS copy
is dropped), while a reader of another participant gets every message over DDS, in order. With
the switch off the same message needs a later wake. Through the graph: a composed bring-up
records the same bytes on every loop topic with it on and off, and a bad switch is one line.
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


def test_a_bad_switch_is_one_line_and_exit_2(ros_env):
    done = subprocess.run([sys.executable, "-m", "fxtsmc_bringup.graph"], env={**ros_env, "FXTSMC_INTRA_PROCESS": "yes"},
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.strip() == "fxtsmc_trajectory: FXTSMC_INTRA_PROCESS: expected one of on, off, got 'yes'"
