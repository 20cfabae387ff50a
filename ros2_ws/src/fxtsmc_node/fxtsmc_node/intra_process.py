"""Intra-process delivery between nodes composed in one process, as rclcpp's intra-process
communication does it: a message one node publishes reaches the subscriptions of the other
nodes of the process on that topic directly, in the same wake of their executor, while every
subscriber elsewhere (a recorder, a monitor, `ros2 topic echo`, a viewer) still gets it over DDS,
unchanged and in order (the publisher still writes every message to DDS).

What is delivered: a publication on a topic (name and type) to each subscription of this
process on it whose QoS DDS would match (reliability, durability), in the form the
subscription takes (serialized bytes for a `raw=True` one, the message object otherwise). The
callbacks run in the order the messages were published, across topics (the plant's new epoch
before the state that follows it). Each subscription holds its messages not yet run with its own
QoS history (keep-last depth n: the newest n; keep-all: all), so the loop readers' depth 1 keeps
its meaning. A transient-local publisher's newest messages (its depth) reach a transient-local
subscription connected after they were published, as DDS gives them to a late reader; those a
node publishes while it is created (before the executor has it: the plant's first epoch) are
kept through `kept_before_connect`.

The DDS copy, two ways:
- `dds_ignores_local` (the composed process's, under fxtsmc's own Fast DDS profile:
  fxtsmc_node.dds_transport): the participant is told not to match its own endpoints
  (`fastdds.ignore_local_endpoints`, what rclcpp's `ignore_local_publications` asks of a
  reader), so no copy comes; every local pair is delivered here, and a publisher's matched
  subscription count (and a subscription's publisher count) adds the local ones DDS no longer
  counts. The subscriptions stay DDS readers, so `ros2 node info` and `ros2 topic info` see
  them as before.
- otherwise (another RMW, a Fast DDS profile of the user's own): the copy comes, and each
  subscription keeps, per local publisher, the messages delivered to it whose DDS copy has not
  come yet (the newest COPIES_KEPT); a message taken from DDS that equals one of them is that
  copy: dropped, with the older ones of that publisher (a keep-last reader may have dropped
  their copies). Here a subscription that takes the other form or the message info keeps DDS.

The outside copies, with `dds_ignores_local` (OUTSIDE_SWITCH): written after the wake's local
work (`begin_wake`, then `end_wake` once `run` has delivered what it could), in the order they
were published, so that the plant's state, the controller's answer and the plant's use of it
come before the DDS writes of all three; or at each publish ("at_publish", as before). A publish
outside a wake (node creation, a task, shutdown) is written at once.

Answers within a callback (ANSWER_SWITCH): a callback may ask the executor to run the local
deliveries held so far before it goes on (`LoopExecutor.answer_local`), so that what its
publication starts in the other nodes (the controller's answer to a state, and the plant's use of
it) happens before its next publication; "after_callback" keeps them for after the callback, as
every other delivery.

No rclpy import: the executor passes its nodes' publishers and subscriptions, and `forms`
(loop_executor.RclpyForms) says what rclpy knows of them.
"""

from __future__ import annotations

import collections
import itertools
import os
import time

SWITCH = "FXTSMC_INTRA_PROCESS"  # "off": every message over DDS, as between processes
CHOICES = ("on", "off")
OUTSIDE_SWITCH = "FXTSMC_INTRA_OUTSIDE_WRITES"  # when the outside copies are written (module docstring)
OUTSIDE_CHOICES = ("after_local", "at_publish")
ANSWER_SWITCH = "FXTSMC_INTRA_ANSWERS"  # whether a callback may have its publications answered in it
ANSWER_CHOICES = ("in_callback", "after_callback")
COPIES_KEPT = 64  # per local subscription and publisher: the DDS copies awaited, newest
BUDGET_S = 0.002  # wall: the longest run of local deliveries before the executor looks at DDS again


def switch_choice(switch: str, choices: tuple[str, ...]) -> str:
    """An environment switch's value (its first choice when unset); ValueError for another value."""
    choice = os.environ.get(switch, choices[0])
    if choice not in choices:
        raise ValueError(f"{switch}: expected one of {', '.join(choices)}, got {choice!r}")
    return choice


def enabled() -> bool:
    """Whether the switch leaves it on (the default); ValueError for another value."""
    return switch_choice(SWITCH, CHOICES) == "on"


def outside_after_local() -> bool:
    """Whether the outside copies wait for the wake's local work (the default); ValueError for
    another value."""
    return switch_choice(OUTSIDE_SWITCH, OUTSIDE_CHOICES) == "after_local"


def answers_in_callback() -> bool:
    """Whether a callback may run the local deliveries its publications start before it goes on
    (`IntraProcess.run` called from inside it: the free-running plant's catch-up, each state it
    owes answered before it computes the next; the default); ValueError for another value."""
    return switch_choice(ANSWER_SWITCH, ANSWER_CHOICES) == "in_callback"


class _Target:
    """A subscription of this process that messages are delivered to."""

    def __init__(self, subscription, depth: int | None, with_info: bool) -> None:
        self.subscription, self.depth, self.with_info = subscription, depth, with_info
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

    def __init__(self, forms, *, dds_ignores_local: bool = False, outside_after_local: bool = False) -> None:
        self.forms, self.dds_ignores_local = forms, dds_ignores_local
        self.outside_after_local = outside_after_local and dds_ignores_local
        self._outside: list | None = None  # in a wake that holds them: [(publisher, message)], publication order
        self._targets: dict[int, _Target] = {}  # id(subscription) -> its target
        self._queue: collections.deque[list] = collections.deque()  # [target, message, live], publication order
        self._kept: dict[int, collections.deque] = {}  # id(transient-local publisher) -> its newest messages
        self._pairs: set[tuple[int, int]] = set()  # (id(publisher), id(subscription)) connected so far
        self._sequence = itertools.count(1)
        self.delivered = self.copies_dropped = 0

    def connect(self, publishers, subscriptions) -> None:
        """Route `publishers` to the `subscriptions` on their topics (called again when the
        entities change: a publisher is wrapped once, its targets renewed)."""
        forms = self.forms
        by_id, by_topic = {}, {}
        for subscription in subscriptions:
            with_info = forms.takes_message_info(subscription)
            if with_info and not self.dds_ignores_local:
                continue  # DDS brings it, with its info
            depth = None if forms.is_keep_all(subscription) else max(1, subscription.qos_profile.depth)
            target = self._targets.get(id(subscription)) or _Target(subscription, depth, with_info)
            by_id[id(subscription)] = target
            by_topic.setdefault((subscription.topic_name, subscription.msg_type), []).append(target)
        self._targets = by_id
        publishers_of = collections.Counter()  # id(subscription) -> its local publishers
        pairs = set()
        for publisher in publishers:
            local = [target for target in by_topic.get((publisher.topic_name, publisher.msg_type), [])
                     if forms.matches(publisher.qos_profile, target.subscription.qos_profile)]
            if not hasattr(publisher, "_fxtsmc_dds_publish"):
                publisher._fxtsmc_dds_publish = publisher.publish
                publisher.publish = _LocalPublish(self, publisher)
                if self.dds_ignores_local and forms.is_transient_local(publisher.qos_profile):
                    self._kept_history(publisher)  # a late local reader's history: DDS no longer gives it
            publisher.publish.targets = local
            publisher.publish.keeps = id(publisher) in self._kept
            for target in local:
                pair = (id(publisher), id(target.subscription))
                pairs.add(pair)
                publishers_of[id(target.subscription)] += 1
                if (pair not in self._pairs and id(publisher) in self._kept
                        and forms.is_transient_local(target.subscription.qos_profile)):
                    for message in self._kept[id(publisher)]:  # a late reader's history (transient local)
                        self._hold(target, self._form(message, target))
            if self.dds_ignores_local:
                _count_local(publisher, "get_subscription_count", len(local))
        self._pairs = pairs
        if self.dds_ignores_local:
            for target in by_id.values():
                _count_local(target.subscription, "get_publisher_count", publishers_of[id(target.subscription)])

    def kept_before_connect(self, publisher, message) -> None:
        """A message published before `publisher` was connected: kept if it is transient local."""
        if self.forms.is_transient_local(publisher.qos_profile):
            self._kept_history(publisher).append(message)

    def _kept_history(self, publisher) -> collections.deque:
        if id(publisher) not in self._kept:
            self._kept[id(publisher)] = collections.deque(maxlen=max(1, publisher.qos_profile.depth))
        return self._kept[id(publisher)]

    def publish(self, publisher, message, targets) -> None:
        forms = {}
        for target in targets:
            if not self.dds_ignores_local:
                if isinstance(message, bytes) != bool(target.subscription.raw):
                    continue  # the subscription takes the other form: DDS brings it
                target.awaits(id(publisher)).append(message)
                self._hold(target, message)
                continue
            raw = bool(target.subscription.raw)
            if raw not in forms:
                forms[raw] = self._form(message, target)
            self._hold(target, forms[raw])
        kept = self._kept.get(id(publisher))
        if kept is not None:
            kept.append(message)
        self.write_outside(publisher, message)

    def write_outside(self, publisher, message) -> None:
        """The DDS write of a publication: held until `end_wake` in a wake that holds them."""
        if self._outside is not None:
            self._outside.append((publisher, message))
        else:
            publisher._fxtsmc_dds_publish(message)

    def begin_wake(self) -> None:
        """From here to `end_wake`, the outside copies are held (outside_after_local)."""
        if self.outside_after_local:
            self._outside = []

    def end_wake(self) -> None:
        """The outside copies held since `begin_wake`, written in publication order."""
        held, self._outside = self._outside, None
        for publisher, message in held or ():
            publisher._fxtsmc_dds_publish(message)

    def _form(self, message, target):
        """`message` in the form `target`'s subscription takes."""
        raw = bool(target.subscription.raw)
        if isinstance(message, bytes) == raw:
            return message
        if raw:
            return self.forms.to_bytes(message)
        return self.forms.from_bytes(message, target.subscription.msg_type)

    def _hold(self, target: _Target, message) -> None:
        if target.depth is not None and len(target.held) == target.depth:
            target.held.popleft()[2] = False  # keep-last: the oldest not run yet gives way
        entry = [target, message, True]
        target.held.append(entry)
        self._queue.append(entry)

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
        (messages published meanwhile included); `call(subscription, message, info)` runs a
        callback (the executor's; `info` is None unless it takes the message info). A
        subscription destroyed meanwhile gets nothing."""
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
            call(target.subscription, message, self._info() if target.with_info else None)
            if time.monotonic() > deadline:
                return

    def _info(self) -> dict:
        """rclpy's message info for a message handed over here: now, and a sequence of our own."""
        now, sequence = time.time_ns(), next(self._sequence)
        return {"source_timestamp": now, "received_timestamp": now,
                "publication_sequence_number": sequence, "reception_sequence_number": sequence}


def _count_local(entity, method: str, local: int) -> None:
    """`entity.method()` (a matched count) plus the `local` ones DDS does not count."""
    original = entity.__dict__.get("_fxtsmc_" + method) or getattr(entity, method)
    setattr(entity, "_fxtsmc_" + method, original)
    setattr(entity, method, lambda: original() + local)


class _LocalPublish:
    """A publisher's `publish`: DDS and the local subscriptions of its topic."""

    def __init__(self, intra: IntraProcess, publisher) -> None:
        self.intra, self.publisher, self.targets = intra, publisher, []
        self.keeps = False  # transient local under dds_ignores_local: its newest messages kept

    def __call__(self, message) -> None:
        if self.targets or self.keeps:
            self.intra.publish(self.publisher, message, self.targets)
        else:
            self.intra.write_outside(self.publisher, message)
