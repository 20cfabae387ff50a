"""`LoopExecutor`: rclpy's single-threaded executor contract with a lighter spin.

rclpy's SingleThreadedExecutor rebuilds its wait set in Python on every wake (filtering every
entity of every node through its callback group, entering a context manager per handle),
wraps each callback in a Task, triggers its own guard condition after each callback (so every
callback costs a second, empty wake), and creates an rcl timer for every timed wait. In a
lockstep graph that was about half of each node's CPU (docs/performance.md).

This executor keeps the entity lists until a node adds or destroys an entity (rclpy calls
`wake()` then), waits with the timeout given to rcl_wait itself, and runs each ready callback
inline, in rclpy's order: timers, subscriptions, guard conditions, clients, services, waitables
(QoS events). One message is taken per ready subscription per wake, as rclpy does, unless
`drain`: then every message it holds. With `batch_period_s` it also wakes at most that often,
so a watcher (a recorder, a monitor) takes the messages of a lockstep run in batches instead of
waking once per message; they wait in the reader's history meanwhile (its depth must cover the
period). QoS event handlers (incompatible QoS, lost messages: rare) join a timed wait at most
every EVENTS_PERIOD_S, which halves the cost of a wake; an event waits in rmw until then, and
a blocking wait always includes them.

With `intra_process` (fxtsmc_node.intra_process; the composed graph's), a message one of its nodes
publishes reaches the subscriptions of its other nodes in the same wake, after the callback that
published it; its DDS copy never comes (`dds_ignores_local`: the participant matches no local
endpoints) or is dropped when those subscriptions take it. With `outside_after_local` the
wake's DDS writes wait until its local deliveries are done. While local deliveries are pending
the next wait only polls. With `answers_in_callback`, a callback may run them from inside
itself (`answer_local`).

Single-threaded: callback groups are not consulted (every callback runs alone anyway), and a
callback that is a coroutine function is refused with TypeError (none of the suite's is).
Tasks from `create_task` (a client future's done callbacks) run after the callbacks.

The rclpy internals this needs (its C wait set, taking a message, firing a timer) are named
only in `rclpy_internals`, which pins the rclpy version they were written against.
"""

from __future__ import annotations

import contextlib
import inspect
import threading
import time

from rclpy import publisher as rclpy_publisher
from rclpy.exceptions import InvalidHandle
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.task import Task

from fxtsmc_node import rclpy_internals as internals
from fxtsmc_node.intra_process import IntraProcess

_BLOCK = -1  # rcl_wait: no timeout
EVENTS_PERIOD_S = 0.05  # wall; how often a timed wait also waits on QoS events
WATCHER_BATCH_PERIOD_S = 0.005  # wall; a watcher's wakes (5 messages per topic at 1 kHz)


def _timeout_ns(timeout_sec) -> int:
    """rcl_wait's timeout: None or negative blocks; 0 polls."""
    if timeout_sec is None or timeout_sec < 0:
        return _BLOCK
    return int(timeout_sec * 1e9)


class _Entities:
    """The waitable entities of a set of nodes, gathered once."""

    def __init__(self, nodes, executor_guards) -> None:
        self.timers, self.subscriptions, self.guards = [], [], []
        self.clients, self.services, self.waitables = [], [], []
        for node in nodes:
            self.timers.extend(node.timers)
            self.subscriptions.extend(node.subscriptions)
            self.guards.extend(node.guards)
            self.clients.extend(node.clients)
            self.services.extend(node.services)
            self.waitables.extend(node.waitables)
        self.executor_guards = [gc for gc in executor_guards if gc is not None]
        self.n_events = sum(w.get_num_entities().num_events for w in self.waitables)


class RclpyForms:
    """What fxtsmc_node.intra_process asks of rclpy's publishers and subscriptions."""

    takes_message_info = staticmethod(internals.takes_message_info)
    to_bytes = staticmethod(serialize_message)
    from_bytes = staticmethod(deserialize_message)

    @staticmethod
    def is_keep_all(subscription) -> bool:
        return subscription.qos_profile.history == HistoryPolicy.KEEP_ALL

    @staticmethod
    def is_transient_local(qos) -> bool:
        return qos.durability == DurabilityPolicy.TRANSIENT_LOCAL

    @staticmethod
    @contextlib.contextmanager
    def publications_seen(seen):
        """Within the block, every rclpy publication is also handed to `seen(publisher, message)`
        (nodes being created, not yet in an executor)."""
        original = rclpy_publisher.Publisher.publish

        def publish(publisher, message):
            seen(publisher, message)
            original(publisher, message)

        rclpy_publisher.Publisher.publish = publish
        try:
            yield
        finally:
            rclpy_publisher.Publisher.publish = original

    @staticmethod
    def matches(publisher_qos, subscription_qos) -> bool:
        """Whether DDS would match the two (request-offered: a reliable or transient-local
        reader needs a writer that offers as much)."""
        return not ((subscription_qos.reliability == ReliabilityPolicy.RELIABLE
                     and publisher_qos.reliability == ReliabilityPolicy.BEST_EFFORT)
                    or (subscription_qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
                        and publisher_qos.durability == DurabilityPolicy.VOLATILE))


def watcher_executor(**kwargs) -> "LoopExecutor":
    """The executor of a process that only watches the graph (recorder, bring-up monitor)."""
    return LoopExecutor(drain=True, batch_period_s=WATCHER_BATCH_PERIOD_S, **kwargs)


class LoopExecutor(Executor):
    """A single-threaded rclpy executor that spins with little Python per wake (see module)."""

    def __init__(self, *, context=None, drain: bool = False, batch_period_s: float = 0.0,
                 intra_process: bool = False, dds_ignores_local: bool = False,
                 outside_after_local: bool = False, answers_in_callback: bool = False) -> None:
        super().__init__(context=context)
        self.intra_process = IntraProcess(RclpyForms, dds_ignores_local=dds_ignores_local,
                                          outside_after_local=outside_after_local) if intra_process else None
        self._answers_in_callback = answers_in_callback and intra_process
        self._shut_down = False
        self._loop_tasks: list[Task] = []
        self._loop_tasks_lock = threading.Lock()
        self._drain = drain
        self._batch_period_s = batch_period_s
        self._woke_at = -float("inf")
        self._entities: _Entities | None = None
        self._events_at = -float("inf")  # when a wait last included the QoS events

    def creating_nodes(self):
        """A context in which to create the nodes this executor will spin: what they publish
        meanwhile that a late local reader is owed (transient local) is kept for its delivery
        (with `dds_ignores_local`, DDS no longer gives it to them)."""
        if self.intra_process is None or not self.intra_process.dds_ignores_local:
            return contextlib.nullcontext()
        return RclpyForms.publications_seen(self.intra_process.kept_before_connect)

    def wake(self) -> None:
        """An entity was added or destroyed (or the executor is asked to look again)."""
        self._entities = None
        super().wake()

    def add_node(self, node) -> bool:
        self._entities = None
        return super().add_node(node)

    def remove_node(self, node) -> None:
        self._entities = None
        super().remove_node(node)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._shut_down = True
        return super().shutdown(timeout_sec)

    def create_task(self, callback, *args, **kwargs) -> Task:
        """A task run once after the callbacks of a wake (rclpy's contract)."""
        task = Task(callback, args, kwargs, executor=self)
        with self._loop_tasks_lock:
            self._loop_tasks.append(task)
        Executor.wake(self)  # wake the spin; the entities are unchanged
        return task

    def spin_once(self, timeout_sec: float | None = None) -> None:
        """Wait up to `timeout_sec` (None: forever) and run every callback that is ready."""
        if self._shut_down:
            return
        context = self.context
        if not context.ok():
            raise ExternalShutdownException()
        now = time.monotonic()
        if self._batch_period_s:
            pause = self._woke_at + self._batch_period_s - now
            if pause > 0.0:
                time.sleep(pause if timeout_sec is None or timeout_sec < 0 else min(pause, timeout_sec))
                now = time.monotonic()
        timeout_ns = 0 if self.intra_process is not None and self.intra_process.pending else _timeout_ns(timeout_sec)
        with_events = timeout_ns == _BLOCK or now - self._events_at >= EVENTS_PERIOD_S
        try:
            wait_set, entities = self._wait_set(with_events)
        except InvalidHandle:  # an entity was destroyed without a wake(): gather them again
            self._entities = None
            wait_set, entities = self._wait_set(with_events)
        if with_events:
            self._events_at = now
        try:
            internals.wait(wait_set, timeout_ns)
            if self._shut_down:
                return
            if not context.ok():
                raise ExternalShutdownException()
            if self.intra_process is None:
                self._dispatch(entities, wait_set, with_events)
            else:
                self.intra_process.begin_wake()
                try:
                    self._dispatch(entities, wait_set, with_events)
                    self.intra_process.run(self._run_local)
                finally:
                    self.intra_process.end_wake()
            self._run_tasks()
        except Exception as error:
            if isinstance(error, ExternalShutdownException) or context.ok():
                raise
            raise ExternalShutdownException() from error  # the context went down under a call
        self._woke_at = time.monotonic()

    def spin_once_until_future_complete(self, future, timeout_sec=None) -> None:
        future.add_done_callback(lambda _: self.wake())
        self.spin_once(getattr(timeout_sec, "timeout", timeout_sec))

    def _wait_set(self, with_events: bool):
        if self._entities is None:
            nodes = self.get_nodes()
            self._entities = _Entities(nodes, internals.executor_guard_conditions(self))
            if self.intra_process is not None:
                self.intra_process.connect(
                    [publisher for node in nodes for publisher in node.publishers], self._entities.subscriptions)
        entities = self._entities
        wait_set = internals.wait_set(
            entities.subscriptions, entities.guards + entities.executor_guards, entities.timers,
            entities.clients, entities.services, entities.n_events if with_events else 0,
            self.context)
        if with_events:
            for waitable in entities.waitables:
                waitable.add_to_wait_set(wait_set)
        return wait_set, entities

    def _dispatch(self, entities: _Entities, wait_set, with_events: bool) -> None:
        ready = internals.ready_pointers(wait_set)
        # Waitables are asked while the wait set is alive (is_ready reads it).
        waitables = [w for w in entities.waitables if w.is_ready(wait_set)] if with_events else []
        for kind, group, run in (("timer", entities.timers, _run_timer),
                                 ("subscription", entities.subscriptions, self._run_subscription),
                                 ("guard_condition", entities.guards, _run_guard_condition),
                                 ("client", entities.clients, self._run_client),
                                 ("service", entities.services, _run_service)):
            pointers = ready[kind]
            if not pointers:
                continue
            for entity in group:
                try:
                    if internals.pointer(entity) in pointers:
                        run(entity)
                except InvalidHandle:  # destroyed by an earlier callback of this wake
                    continue
        for waitable in waitables:
            _run_to_completion(waitable.execute(waitable.take_data()))

    def answer_local(self) -> None:
        """From inside a callback: the local deliveries held now, run before it goes on (what
        its publications start in the other nodes of the process: the free-running plant's owed
        states each answered before the next is computed), when the executor delivers in-process
        and `answers_in_callback`; otherwise nothing (they run after the callback, as always). A
        callback that calls it must be ready to be called back from inside it."""
        if self._answers_in_callback:
            self.intra_process.run(self._run_local)

    def _run_subscription(self, sub) -> None:
        while True:
            taken = internals.take_message(sub)
            if taken is None:
                return
            if self.intra_process is not None and self.intra_process.is_copy(sub, taken[0]):
                continue  # the DDS copy of a message delivered in this process: taken, not run
            if internals.takes_message_info(sub):
                _no_coroutine(sub.callback(*taken))
            else:
                _no_coroutine(sub.callback(taken[0]))
            if not self._drain:
                return

    @staticmethod
    def _run_local(sub, message, info) -> None:
        """A message delivered in this process (intra_process), to its subscription's callback
        (with `info` when it takes the message info)."""
        try:
            _no_coroutine(sub.callback(message) if info is None else sub.callback(message, info))
        except InvalidHandle:  # destroyed meanwhile
            pass

    def _run_client(self, cli) -> None:
        header, response = internals.take_response(cli)
        if header is None:
            return
        try:
            future = cli.get_pending_request(header.request_id.sequence_number)
        except KeyError:  # the request was cancelled
            return
        internals.set_future_executor(future, self)
        future.set_result(response)

    def _run_tasks(self) -> None:
        """Tasks from create_task (e.g. a future's done callbacks), each run once."""
        with self._loop_tasks_lock:
            tasks, self._loop_tasks = self._loop_tasks, []
        for task in tasks:
            if not task.done():
                task()
        with self._loop_tasks_lock:  # a task that awaits something stays for the next wake
            self._loop_tasks[:0] = [t for t in tasks if not t.done()]


def _run_timer(tmr) -> None:
    if tmr.is_ready():  # rclpy checks too: a cancelled timer can show up ready
        internals.call_timer(tmr)
        _no_coroutine(tmr.callback())


def _run_guard_condition(gc) -> None:
    if gc.callback is not None:
        _no_coroutine(gc.callback())


def _run_service(srv) -> None:
    request, header = internals.take_request(srv)
    if header is not None:
        srv.send_response(_no_coroutine(srv.callback(request, srv.srv_type.Response())), header)


def _no_coroutine(result):
    """A callback's result, unless it is a coroutine (an async callback): TypeError."""
    if inspect.iscoroutine(result):
        result.close()
        raise TypeError("LoopExecutor runs plain callbacks; an async callback needs rclpy's executors "
                        "(FXTSMC_EXECUTOR=single)")
    return result


def _run_to_completion(coroutine) -> None:
    """Drive a coroutine that does not really wait (a waitable's execute)."""
    try:
        coroutine.send(None)
    except StopIteration:
        return
    raise RuntimeError("LoopExecutor: a waitable's execute() awaited something; not supported")
