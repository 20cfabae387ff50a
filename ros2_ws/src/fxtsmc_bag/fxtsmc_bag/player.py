"""`ros2 bag play`: republish a bag's serialized messages with their recorded timing and QoS.

Messages go out in log-time order; message k is sent at wall time
`start + delay + (t_k - t_first - start_offset) / rate`. Each topic's publisher offers the
recorded QoS (rosbag2's adapt_offer_to_recorded_offers), or the one `--qos-profile-overrides-path`
gives it (`layout.qos_overrides`). `--clock HZ` publishes the playback
time on /clock (rosgraph_msgs/Clock, KeepLast(1) best effort, like rclcpp::ClockQoS).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import rclpy
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from fxtsmc_node.node_main import stop_on_signals
from fxtsmc_bag import layout, ros
from fxtsmc_bag.storage import Bag, BagError, BagMessage

DEFAULT_CLOCK_HZ = 40.0  # rosbag2's --clock without a value
WAIT_FOR_ALL_ACKED_MS = 1000  # at the end, per publisher, unless told (rosbag2's default: no wait)
ACK_POLL_S = 0.1  # a wait for acks looks at the stop request this often
MATCH_SETTLE_S = 0.5  # after --wait-for-subscribers sees them: the subscribers' side of the match
_NS = 1_000_000_000


@dataclass(frozen=True)
class PlayOptions:
    rate: float = 1.0
    topics: tuple[str, ...] = ()
    loop: bool = False
    clock_hz: float = 0.0  # 0: no /clock
    start_offset_s: float = 0.0
    delay_s: float = 0.0
    wait_for_subscribers_s: float = 0.0  # fxtsmc extension: wait until every topic has one
    qos_overrides: dict = field(default_factory=dict)  # topic -> QoS profile (metadata v9 form)
    wait_for_all_acked_ms: int = WAIT_FOR_ALL_ACKED_MS  # per reliable publisher at the end; 0: until acked


def scheduled(messages: Iterable[BagMessage], *, first_ns: int, start_offset_s: float,
              rate: float) -> Iterator[tuple[float, BagMessage]]:
    """(seconds after playback start, message) for messages at or after the start offset."""
    skip_until = first_ns + int(start_offset_s * _NS)
    for message in messages:
        if message.log_time_ns >= skip_until:
            yield (message.log_time_ns - skip_until) / _NS / rate, message


def check_topics(bag: Bag, topics: Iterable[str]) -> None:
    """BagError for requested topics the bag does not hold."""
    missing = sorted(set(topics) - {t.name for t in bag.topics})
    if missing:
        raise BagError(f"Topic(s) {', '.join(missing)} not in bag {bag.folder}; "
                       f"it holds {', '.join(sorted(t.name for t in bag.topics)) or 'no topics'}.")


def play(bag: Bag, options: PlayOptions) -> int:
    """Play until the bag ends (or forever with loop); SIGINT/SIGTERM stop it. The exit code."""
    check_topics(bag, options.topics)
    chosen = [t for t in bag.topics if not options.topics or t.name in options.topics]
    classes = {}
    for topic in chosen:  # fail before touching DDS if a type is missing
        try:
            classes[topic.name] = ros.message_class(topic.type)
        except (LookupError, layout.LayoutError) as error:
            raise BagError(f"cannot play topic {topic.name}: {error}") from None
    stop = stop_on_signals()
    ros.init_without_signal_handlers()
    node = Node("rosbag2_player", start_parameter_services=False)
    try:
        publishers = {
            t.name: node.create_publisher(
                classes[t.name], t.name,
                ros.qos_profile(options.qos_overrides.get(t.name)
                                or layout.publisher_qos_for_recording(list(t.offered_qos_profiles))))
            for t in chosen}
        clock = _clock_publisher(node) if options.clock_hz > 0 else None
        _wait_for_subscribers(publishers, options.wait_for_subscribers_s, stop)
        if stop.wait(options.delay_s):
            return 0
        while not stop.is_set():
            sent = _play_once(bag, options, publishers, clock, stop)
            node.get_logger().info(f"Played {sent} messages")
            if not options.loop or sent == 0:
                break
        _wait_for_acks(publishers, options.wait_for_all_acked_ms, stop)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def _wait_for_acks(publishers: dict, timeout_ms: int, stop) -> None:
    """Give reliable subscribers the last messages before the publishers go away (rosbag2's
    --wait-for-all-acked): up to `timeout_ms` per publisher, 0 until every one is acknowledged;
    a stop request ends the wait."""
    for publisher in publishers.values():
        deadline = None if timeout_ms == 0 else time.monotonic() + timeout_ms / 1000.0
        while not stop.is_set():
            left = ACK_POLL_S if deadline is None else min(ACK_POLL_S, deadline - time.monotonic())
            if publisher.wait_for_all_acked(Duration(seconds=max(0.0, left))) or \
                    (deadline is not None and time.monotonic() >= deadline):
                break


def _wait_for_subscribers(publishers: dict, timeout_s: float, stop) -> None:
    """Until every publisher has a matched subscription, or `timeout_s` passes; then
    MATCH_SETTLE_S more, since a publisher sees a subscription before the subscription has
    matched it back, and a reliable reader drops what comes from a writer it has not matched
    (without it the replay test's listener once missed the first 35 messages)."""
    if timeout_s <= 0.0:
        return
    deadline = time.monotonic() + timeout_s
    while any(p.get_subscription_count() == 0 for p in publishers.values()) and \
            time.monotonic() < deadline and not stop.wait(0.02):
        pass
    stop.wait(MATCH_SETTLE_S)


def _clock_publisher(node: Node):
    from rosgraph_msgs.msg import Clock

    return node.create_publisher(Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))


def _publish_clock(publisher, time_ns: int) -> None:
    from rosgraph_msgs.msg import Clock

    message = Clock()
    message.clock.sec, message.clock.nanosec = divmod(time_ns, _NS)
    publisher.publish(message)


def _play_once(bag: Bag, options: PlayOptions, publishers: dict, clock, stop) -> int:
    """One pass through the bag; the number of messages published."""
    first_ns = bag.start_ns + int(options.start_offset_s * _NS)
    clock_period_s = 1.0 / options.clock_hz if clock else None
    start = time.monotonic()
    next_clock_s = 0.0
    sent = 0
    messages = bag.messages(list(publishers))
    for due_s, message in scheduled(messages, first_ns=bag.start_ns,
                                    start_offset_s=options.start_offset_s, rate=options.rate):
        while True:
            now_s = time.monotonic() - start
            if clock and next_clock_s <= now_s:
                _publish_clock(clock, first_ns + int(now_s * options.rate * _NS))
                next_clock_s += clock_period_s
                continue
            wait_s = due_s - now_s
            if clock:
                wait_s = min(wait_s, next_clock_s - now_s)
            if wait_s <= 0:
                break
            if stop.wait(wait_s):
                return sent
        publishers[message.topic].publish(message.data)
        sent += 1
    return sent
