"""A bag of `fxtsmc bringup` read message by message by each independent reader installed:
mcap_ros2's DecoderFactory, and rosbags both ways (AnyReader with the bag's own definitions,
Reader with the Jazzy typestore). Each decoded message must equal what our own reader gives
(fxtsmc_bag with rclpy's deserialize_message), field by field and floats bit for bit.

Bags recorded before issue 15 end each /reference message with 4 bytes past its last field
(serialize_message's size; a publish of the message sends it without them), which rosbags
refuses. The README's python block reads those too; the test runs it, exactly as printed, on
the new bag and on a copy written in the old form.

The bag comes from a lockstep run of paper68 for DURATION_S at 1 kHz control and physics, through
run_bringup (`fxtsmc bringup` refuses runs shorter than the metric windows); the whole file takes
about 9 s here.
"""

from __future__ import annotations

import os
import re
import struct
from collections import defaultdict
from pathlib import Path

import pytest
from helpers.domains import fresh_domain_id
from helpers.waiting import spin_until

from fxtsmc_msgs_py import interface as fx

BAGS_PAGE = Path(__file__).resolve().parents[1] / "docs" / "bags.md"  # what the README's Bags section became
DURATION_S = 0.5  # sim time: 500 lockstep steps, so 500 to 501 messages (or points) on every loop topic
CONTROL_RATE_HZ = 1000.0
LOOP_TOPICS = (fx.TOPIC_JOINT_STATES, fx.TOPIC_REFERENCE, fx.TOPIC_COMMANDS, fx.TOPIC_DIAGNOSTICS,
               fx.TOPIC_PERTURBATION, fx.TOPIC_CLOCK)
# rmw_fastrtps' serialize_message sizes a point's empty float64 `effort` as if it were aligned to 8:
# 4 bytes past time_from_start (tests/test_wire.py::test_cdr_padding_is_where_rclpy_leaves_bytes_unset),
# which the bags before issue 15 held. rosbags 0.11.9 refuses more than 3 bytes past a message.
OLD_REFERENCE_EXTRA_BYTES = 4
SIZE_MISMATCH = "CDR message size mismatch for 'trajectory_msgs/msg/JointTrajectory'"


@pytest.fixture(scope="module")
def bringup_bag(tmp_path_factory) -> Path:
    """The bag folder of one recorded lockstep bring-up of paper68 (DURATION_S, 1 kHz, 1 kHz)."""
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    bag = tmp_path_factory.mktemp("readers") / "paper68"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=DURATION_S,
                       control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=CONTROL_RATE_HZ, bag_dir=bag)
    run = run_bringup(plan, env=env)
    result = run.facts
    assert run.outcome is Outcome.DONE, result.get("error")
    return bag


@pytest.fixture(scope="module")
def ours(bringup_bag) -> dict[str, list]:
    """topic -> [(log time ns, raw bytes, message)] in log-time order, read by our own reader."""
    from rclpy.serialization import deserialize_message

    from fxtsmc_bag.ros import message_class
    from fxtsmc_bag.storage import open_bag

    bag = open_bag(str(bringup_bag))
    classes = {topic.name: message_class(topic.type) for topic in bag.topics}
    by_topic = defaultdict(list)
    for message in bag.messages():
        by_topic[message.topic].append(
            (message.log_time_ns, message.data, deserialize_message(message.data, classes[message.topic])))
    return dict(by_topic)


def plain(value, like):
    """`value` (a message, or part of one, decoded by any reader) as nested dicts and lists, with
    the fields that `like` (the same part decoded by rclpy) names. A float becomes its 8 bytes, so
    that equality means bit for bit (-0.0, NaN). A sequence of the wrong length becomes a marker
    that cannot equal `like`'s own."""
    if hasattr(like, "get_fields_and_field_types"):
        return {name: plain(getattr(value, name), getattr(like, name)) for name in like.get_fields_and_field_types()}
    if isinstance(like, str):
        return str(value)
    if isinstance(like, bytes):  # rclpy's octet: bytes of length 1; other readers give an int
        return bytes(value) if isinstance(value, bytes) else bytes([int(value)])
    if isinstance(like, bool):
        return bool(value)
    if isinstance(like, int):
        return int(value)
    if isinstance(like, float):
        return struct.pack("<d", value)
    if len(value) != len(like):  # array.array, list or numpy array in rclpy; list, bytes or numpy elsewhere
        return ("length", len(value))
    return [plain(v, l) for v, l in zip(value, like)]


def assert_same_messages(topic: str, decoded: list, expected: list) -> None:
    """`decoded`, [(log time ns, message)] of one topic from another reader, equals our reader's."""
    assert len(decoded) == len(expected), topic
    for k, ((log_time_ns, message), (our_log_time_ns, _, our_message)) in enumerate(zip(decoded, expected)):
        assert log_time_ns == our_log_time_ns, (topic, k)
        assert plain(message, our_message) == plain(our_message, our_message), (topic, k)


def readme_snippet() -> str:
    """The one python block of the Bags section (docs/bags.md)."""
    text = BAGS_PAGE.read_text()
    section = text[text.index("\n## Bags\n"):]
    section = section[:section.find("\n## ", 1) % (len(section) + 1)]  # to the next section, or the end
    blocks = re.findall(r"\n```python\n(.*?)\n```\n", section, flags=re.S)
    assert len(blocks) == 1, f"docs/bags.md's Bags section has {len(blocks)} python blocks, not one (reading with rosbags)"
    return blocks[0]


def test_our_reader_decodes_every_loop_topic(ours):
    # one message (a point, in the windows of /reference and /perturbation) per lockstep step on
    # each loop topic, and the state at the horizon too: 500 steps of 1 ms, with the answer to the
    # horizon state possibly after the recorder stopped; /clock at 100 Hz, the horizon a tick
    steps = round(DURATION_S * CONTROL_RATE_HZ)
    points = {fx.TOPIC_REFERENCE: lambda m: len(m.points),
              fx.TOPIC_PERTURBATION: lambda m: fx.decode_blocks(m)["t"].size}
    for topic in LOOP_TOPICS:
        count = sum(points.get(topic, lambda m: 1)(message) for _, _, message in ours.get(topic, ()))
        if topic == fx.TOPIC_CLOCK:
            assert count == steps // 10 + 1, topic
        else:
            assert steps <= count <= steps + 1, topic


def test_mcap_ros2_decodes_every_message_to_our_values(bringup_bag, ours):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory  # mcap_ros2.reader is deprecated in 0.6.0

    (path,) = bringup_bag.glob("*.mcap")
    decoded = defaultdict(list)
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, message, ros_msg in reader.iter_decoded_messages(log_time_order=True):
            decoded[channel.topic].append((message.log_time, ros_msg))
    assert decoded.keys() == ours.keys()
    for topic, expected in ours.items():
        assert_same_messages(topic, decoded[topic], expected)


def _rosbags_decoded(reader, deserialize) -> tuple[dict, dict]:
    """(topic -> [(log time ns, message)], topic -> [error text]) for every message of a rosbags
    reader, decoded by deserialize(raw, msgtype) from the raw bytes, nothing cut off."""
    decoded, refused = defaultdict(list), defaultdict(list)
    for connection, log_time_ns, raw in reader.messages():
        try:
            decoded[connection.topic].append((log_time_ns, deserialize(raw, connection.msgtype)))
        except Exception as error:  # noqa: BLE001 (the test looks at which and why)
            refused[connection.topic].append(str(error))
    return decoded, refused


def test_rosbags_anyreader_decodes_every_message_to_our_values(bringup_bag, ours):
    """AnyReader with the types from the bag's own schemas (its default for a rosbag2 bag)."""
    from rosbags.highlevel import AnyReader

    with AnyReader([bringup_bag]) as reader:
        decoded, refused = _rosbags_decoded(reader, reader.deserialize)
    assert not refused
    for topic, expected in ours.items():
        assert_same_messages(topic, decoded[topic], expected)


def test_rosbags_jazzy_typestore_decodes_every_message_to_our_values(bringup_bag, ours):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bringup_bag) as reader:
        decoded, refused = _rosbags_decoded(reader, typestore.deserialize_cdr)
    assert not refused
    for topic, expected in ours.items():
        assert_same_messages(topic, decoded[topic], expected)


def test_every_reference_ends_with_its_last_field(ours):
    from rclpy.serialization import serialize_message

    from fxtsmc_msgs_py.wire import cdr_padding

    for k, (_, raw, message) in enumerate(ours[fx.TOPIC_REFERENCE]):
        _, end = cdr_padding(message)  # where the last point's time_from_start, the last field, ends
        assert len(raw) == end, k
        if len(message.points) == 1:  # as the bags before issue 15 held them, less their extra bytes
            assert end == len(serialize_message(message)) - OLD_REFERENCE_EXTRA_BYTES, k


@pytest.fixture(scope="module")
def old_form_bag(bringup_bag, ours, tmp_path_factory) -> Path:
    """The bag rewritten as bags were before issue 15: 4 zero bytes after every /reference."""
    from fxtsmc_bag.storage import BagWriter, open_bag

    folder = tmp_path_factory.mktemp("old-form") / "paper68"
    bag = open_bag(str(bringup_bag))
    writer = BagWriter(str(folder))
    for topic in bag.topics:
        writer.add_topic(topic)
    for message in bag.messages():
        extra = bytes(OLD_REFERENCE_EXTRA_BYTES) if message.topic == fx.TOPIC_REFERENCE else b""
        writer.write(message.topic, message.data + extra, message.log_time_ns, message.publish_time_ns)
    writer.close()
    return folder


def test_rosbags_refuses_the_old_references(old_form_bag, ours):
    from rosbags.highlevel import AnyReader

    with AnyReader([old_form_bag]) as reader:
        _, refused = _rosbags_decoded(reader, reader.deserialize)
    assert refused.keys() == {fx.TOPIC_REFERENCE}
    assert refused[fx.TOPIC_REFERENCE] == [SIZE_MISMATCH + "."] * len(ours[fx.TOPIC_REFERENCE])


@pytest.mark.parametrize("form", ["new", "old"])
def test_the_readmes_rosbags_snippet_reads_every_message_to_our_values(bringup_bag, old_form_bag, ours, form):
    namespace: dict = {}
    exec(compile(readme_snippet(), f"{BAGS_PAGE}, Bags", "exec"), namespace)
    decoded = defaultdict(list)
    for topic, log_time_ns, message in namespace["read_bag"](bringup_bag if form == "new" else old_form_bag):
        decoded[topic].append((log_time_ns, message))
    assert decoded.keys() == ours.keys()
    for topic, expected in ours.items():
        assert_same_messages(topic, decoded[topic], expected)


def test_a_reference_published_as_a_message_goes_out_without_the_4_bytes(probe):
    """rclpy's publish(message) through rmw_fastrtps sends the message's own length, as the
    nodes' templates do (fxtsmc_msgs_py.wire), which rosbags accepts."""
    from rclpy.serialization import serialize_message
    from rosbags.typesys import Stores, get_typestore
    from trajectory_msgs.msg import JointTrajectory

    from fxtsmc_msgs_py.wire import cdr_padding

    node, executor = probe
    message = fx.reference_msg(("joint1", "joint2", "joint3"), [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [0.0] * 3, 10**9)
    received = []
    node.create_subscription(JointTrajectory, "/fxtsmc_test_reference_bytes", received.append, 10, raw=True)
    publisher = node.create_publisher(JointTrajectory, "/fxtsmc_test_reference_bytes", 10)

    def heard() -> bool:  # published again until it arrives (the first may precede the match)
        if not received:
            publisher.publish(message)
        return bool(received)

    assert spin_until(executor, heard, timeout_s=30.0)
    _, end = cdr_padding(message)
    assert len(received[0]) == end == len(serialize_message(message)) - OLD_REFERENCE_EXTRA_BYTES
    typestore = get_typestore(Stores.ROS2_JAZZY)
    decoded = typestore.deserialize_cdr(received[0], "trajectory_msgs/msg/JointTrajectory")
    assert plain(decoded, message) == plain(message, message)
