"""Intra-process delivery between nodes composed in one process, as rclcpp's intra-process
communication does it: a message one node publishes reaches the subscriptions of the other
nodes of the process on that topic directly, in the same wake of their executor, while every
subscriber elsewhere (a recorder, a monitor, `ros2 topic echo`, a viewer) still gets it over DDS,
unchanged and in order (the publisher still writes every message to DDS).

What is delivered: a publication on a topic (name and type) that a subscription of this
process reads, in the form the subscription takes (serialized bytes for a `raw=True` one, the
message object otherwise); a publisher and a subscription that disagree on the form, or a
subscription whose callback takes the message info, keep DDS. The callbacks run in the order
the messages were published, across topics (the plant's new epoch before the state that
follows it). Each subscription holds its messages not yet run with its own QoS history
(keep-last depth n: the newest n; keep-all: all), so the loop readers' depth 1 keeps its meaning.

The DDS copy: the subscriptions stay DDS readers (`ros2 node info` and `ros2 topic info` see
them as before), so each message delivered here comes again over DDS. rclcpp drops it with the
reader's `ignore_local_publications`; rclpy cannot set that option, so each subscription keeps,
per local publisher, the messages delivered to it whose DDS copy has not come yet (the newest
COPIES_KEPT), and a message taken from DDS that equals one of them is that copy: dropped, with
the older ones of that publisher (a keep-last reader may have dropped their copies). A message
from another process that is byte for byte one still in flight here is dropped the same way;
the loop's messages carry their stamps, so that message would be a repetition of one delivered.

No rclpy import: the executor passes its nodes' publishers and subscriptions.
"""

from __future__ import annotations

import collections
import os
import time

SWITCH = "FXTSMC_INTRA_PROCESS"  # "off": every message over DDS, as between processes
CHOICES = ("on", "off")
COPIES_KEPT = 64  # per local subscription and publisher: the DDS copies awaited, newest
BUDGET_S = 0.002  # wall: the longest run of local deliveries before the executor looks at DDS again


def enabled() -> bool:
    """Whether the switch leaves it on (the default); ValueError for another value."""
    choice = os.environ.get(SWITCH, "on")
    if choice not in CHOICES:
        raise ValueError(f"{SWITCH}: expected one of {', '.join(CHOICES)}, got {choice!r}")
    return choice == "on"


class _Target:
    """A subscription of this process that messages are delivered to."""

    def __init__(self, subscription, depth: int | None) -> None:
        self.subscription, self.depth = subscription, depth
        self.held = collections.deque()  # its entries of the queue not run yet, oldest first
        self.copies: dict[int, collections.deque] = {}  # publisher id -> messages whose DDS copy is awaited

    def awaits(self, publisher_id: int) -> collections.deque:
        if publisher_id not in self.copies:
            self.copies[publisher_id] = collections.deque(maxlen=COPIES_KEPT)
        return self.copies[publisher_id]

    def is_copy(self, message) -> bool:
        """Whether `message`, taken from DDS, is the copy of one delivered here (then forgotten,
        with the older ones of its publisher)."""
        for awaited in self.copies.values():
            for i, sent in enumerate(awaited):
                if type(sent) is type(message) and sent == message:
                    for _ in range(i + 1):
                        awaited.popleft()
                    return True
        return False


class IntraProcess:
    """The local deliveries of one executor's nodes (see module)."""

    def __init__(self) -> None:
        self._targets: dict[int, _Target] = {}  # id(subscription) -> its target
        self._queue: collections.deque[list] = collections.deque()  # [target, message, live], publication order
        self.delivered = self.copies_dropped = 0

    def connect(self, publishers, subscriptions, *, takes_message_info, is_keep_all) -> None:
        """Route `publishers` to the `subscriptions` on their topics (called again when the
        entities change: a publisher is wrapped once, its targets renewed)."""
        by_id, by_topic = {}, {}
        for subscription in subscriptions:
            if takes_message_info(subscription):
                continue
            depth = None if is_keep_all(subscription) else max(1, subscription.qos_profile.depth)
            target = self._targets.get(id(subscription)) or _Target(subscription, depth)
            by_id[id(subscription)] = target
            by_topic.setdefault((subscription.topic_name, subscription.msg_type), []).append(target)
        self._targets = by_id
        for publisher in publishers:
            local = by_topic.get((publisher.topic_name, publisher.msg_type), [])
            if not hasattr(publisher, "_fxtsmc_dds_publish"):
                publisher._fxtsmc_dds_publish = publisher.publish
                publisher.publish = _LocalPublish(self, publisher)
            publisher.publish.targets = local

    def publish(self, publisher, message, targets) -> None:
        for target in targets:
            if isinstance(message, bytes) != bool(target.subscription.raw):
                continue  # the subscription takes the other form: DDS brings it
            target.awaits(id(publisher)).append(message)
            if target.depth is not None and len(target.held) == target.depth:
                target.held.popleft()[2] = False  # keep-last: the oldest not run yet gives way
            entry = [target, message, True]
            target.held.append(entry)
            self._queue.append(entry)
        publisher._fxtsmc_dds_publish(message)

    @property
    def pending(self) -> bool:
        return bool(self._queue)

    def is_copy(self, subscription, message) -> bool:
        """Whether a message taken from DDS by `subscription` is the copy of a local delivery."""
        target = self._targets.get(id(subscription))
        if target is None or not target.copies or not target.is_copy(message):
            return False
        self.copies_dropped += 1
        return True

    def run(self, call) -> None:
        """Deliver what is held, in publication order, until nothing is or BUDGET_S has passed
        (messages published meanwhile included); `call(subscription, message)` runs a callback
        (the executor's). A subscription destroyed meanwhile gets nothing."""
        deadline = time.monotonic() + BUDGET_S
        while self._queue:
            target, message, live = entry = self._queue.popleft()
            if not live:
                continue
            target.held.popleft()  # this entry: the oldest of its subscription's
            entry[2] = False
            if self._targets.get(id(target.subscription)) is not target:
                continue
            self.delivered += 1
            call(target.subscription, message)
            if time.monotonic() > deadline:
                return


class _LocalPublish:
    """A publisher's `publish`: DDS and the local subscriptions of its topic."""

    def __init__(self, intra: IntraProcess, publisher) -> None:
        self.intra, self.publisher, self.targets = intra, publisher, []

    def __call__(self, message) -> None:
        if self.targets:
            self.intra.publish(self.publisher, message, self.targets)
        else:
            self.publisher._fxtsmc_dds_publish(message)
