"""`ros2 bag record`: raw (serialized) subscriptions written untouched into a rosbag2 MCAP bag.

Topics are discovered every polling period, so topics that appear later are recorded too. Each
subscription's QoS is adapted to the publishers' offers (rosbag2's adapt_request_to_offers),
the offers are stored as the channel's offered_qos_profiles, the type hash comes from the
publishers (RIHS01). log_time is the DDS reception time, publish_time the source timestamp.
SIGINT and SIGTERM finish the bag once the messages already queued are taken; a SIGKILL loses
at most the open chunk (see storage).
"""

from __future__ import annotations

import functools
import re
import sys
import time
from dataclasses import dataclass

import rclpy
from rclpy.node import Node

from fxtsmc_node.loop_executor import watcher_executor
from fxtsmc_node.node_main import ignore_signals, stop_on_signals
from fxtsmc_bag import layout, ros
from fxtsmc_bag.storage import CHUNK_BYTES, BagWriter, TopicInfo

RECORDER_DEPTH = 1000  # subscription history: rosbag2 asks 10; Python callbacks need slack
PROGRESS_PERIOD_S = 1.0
HOUSEKEEPING_PERIOD_S = 0.1  # how often a chunk older than CHUNK_MAX_AGE_S is closed
PROGRESS_PERIOD_NO_TTY_S = 2.0
DRAIN_QUIET_S = 0.2  # at stop: this long without a message means the queues are empty
DRAIN_LIMIT_S = 5.0  # at stop: the longest the recorder goes on taking messages


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record (rosbag2's -a, TOPIC..., -e, -x, --include-hidden-topics)."""

    names: tuple[str, ...] = ()
    all: bool = False
    regex: str = ""
    exclude_regex: str = ""
    include_hidden: bool = False

    def wants(self, topic: str) -> bool:
        if self.exclude_regex and re.fullmatch(self.exclude_regex, topic):
            return False
        if topic in self.names:
            return True
        if not self.include_hidden and is_hidden(topic):
            return False
        return self.all or bool(self.regex and re.fullmatch(self.regex, topic))


def is_hidden(topic: str) -> bool:
    """ROS hides names with a segment starting with `_`."""
    return any(part.startswith("_") for part in topic.split("/"))


def progress_line(topic_count: int, message_count: int, rate_hz: float) -> str:
    return f"Recording: {topic_count} topics, {message_count} messages, {rate_hz:.1f} msg/s"


def record(folder: str, selection: TopicSelection, *, polling_interval_s: float = 0.1,
           chunk_bytes: int = CHUNK_BYTES) -> int:
    """Record until SIGINT/SIGTERM; the exit code."""
    writer = BagWriter(folder, chunk_bytes=chunk_bytes)
    stop = stop_on_signals()
    try:
        ros.init_without_signal_handlers()
        node = RecorderNode(writer, selection, polling_interval_s)
        executor = watcher_executor()
        executor.add_node(node)
        try:
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
            take_what_arrived(executor, node)
        finally:
            executor.remove_node(node)
            node.destroy_node()
            node.end_progress()
    finally:  # whatever happened, the bag is finished
        information = writer.close()
        rclpy.try_shutdown()
        ignore_signals()
        print(summary_text(information, folder), file=sys.stderr, flush=True)
    return 0


def take_what_arrived(executor, node: "RecorderNode") -> None:
    """After the stop signal: take what the subscriptions hold (a recorder lagging the graph has
    up to RECORDER_DEPTH messages per topic queued), and only that. Done when every topic has
    reached a message received after the signal, or DRAIN_QUIET_S passes with nothing new, or
    at DRAIN_LIMIT_S."""
    node.stopped_at_ns = time.time_ns()
    give_up_at = time.monotonic() + DRAIN_LIMIT_S
    quiet_since, count = time.monotonic(), node.writer.message_count
    while (time.monotonic() - quiet_since < DRAIN_QUIET_S and time.monotonic() < give_up_at
           and not node.caught_up >= set(node.writer.topics)):
        executor.spin_once(timeout_sec=0.01)
        if node.writer.message_count != count:
            quiet_since, count = time.monotonic(), node.writer.message_count


def summary_text(information: dict, folder: str) -> str:
    lines = [f"[INFO] [rosbag2_recorder]: Recording stopped. Bag: {folder}, "
             f"{information['message_count']} messages"]
    for topic in information["topics_with_message_count"]:
        meta = topic["topic_metadata"]
        lines.append(f"[INFO] [rosbag2_recorder]: Topic: {meta['name']} | Type: {meta['type']} "
                     f"| Count: {topic['message_count']}")
    return "\n".join(lines)


class RecorderNode(Node):
    """The recording node: discovery timer, one raw subscription per topic, progress."""

    def __init__(self, writer: BagWriter, selection: TopicSelection, polling_interval_s: float):
        super().__init__("rosbag2_recorder", start_parameter_services=False)
        self.writer = writer
        self.selection = selection
        self._recorded: dict[str, object] = {}
        self._skipped: set[str] = set()
        self.stopped_at_ns: int | None = None  # system time of the stop signal (take_what_arrived)
        self.caught_up: set[str] = set()  # topics that reached a message received after it
        self._tty = sys.stderr.isatty()
        self._progress_at = time.monotonic()
        self._progress_count = 0
        self.create_timer(polling_interval_s, self._on_discovery)
        self.create_timer(HOUSEKEEPING_PERIOD_S, self._on_housekeeping)
        # rosbag2's line; here it also says SIGINT/SIGTERM already finish the bag.
        self.get_logger().info("Listening for topics...")
        self._on_discovery()

    def _on_discovery(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._recorded or topic in self._skipped or not self.selection.wants(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if publishers:
                self._subscribe(topic, types[0], publishers)

    def _subscribe(self, topic: str, type_name: str, publishers: list) -> None:
        log = self.get_logger()
        try:
            msg_class = ros.message_class(type_name)
            definition = layout.full_message_definition(type_name, layout.read_installed_msg)
        except (LookupError, layout.LayoutError) as error:
            log.warning(f"Topic '{topic}' not recorded: {error}")
            self._skipped.add(topic)
            return
        offers = [ros.qos_dict(p.qos_profile) for p in publishers]
        hashes = [layout.type_hash_string(p.topic_type_hash.version, p.topic_type_hash.value)
                  for p in publishers]
        self.writer.add_topic(TopicInfo(
            name=topic, type=type_name, offered_qos_profiles=tuple(offers),
            type_description_hash=next((h for h in hashes if h), "") or layout.installed_type_hash(type_name),
            definition=definition))
        request = {**layout.subscription_qos_for_offers(offers), "depth": RECORDER_DEPTH}
        if request["reliability"] == "reliable":  # keep-all: a keep-all writer waits for us rather than
            request["history"] = "keep_all"     # losing what we lag on (fxtsmc_msgs_py.interface)
        self._recorded[topic] = self.create_subscription(
            msg_class, topic, functools.partial(self._on_message, topic), ros.qos_profile(request),
            raw=True)
        log.info(f"Subscribed to topic '{topic}'")

    def _on_message(self, topic: str, data: bytes, info: dict) -> None:
        received = info.get("received_timestamp") or time.time_ns()
        if self.stopped_at_ns is not None and received > self.stopped_at_ns:
            self.caught_up.add(topic)  # its queue is drained: this one came after the stop
            return
        self.writer.write(topic, data, received, info.get("source_timestamp") or received)

    def _on_housekeeping(self) -> None:
        self.writer.flush_stale_chunk()
        now = time.monotonic()
        period = PROGRESS_PERIOD_S if self._tty else PROGRESS_PERIOD_NO_TTY_S
        if now - self._progress_at < period:
            return
        count = self.writer.message_count
        line = progress_line(len(self.writer.topics), count,
                             (count - self._progress_count) / (now - self._progress_at))
        self._progress_at, self._progress_count = now, count
        sys.stderr.write(f"\r{line}\x1b[K" if self._tty else line + "\n")
        sys.stderr.flush()

    def end_progress(self) -> None:
        if self._tty:
            sys.stderr.write("\n")
