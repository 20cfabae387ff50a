"""The rclpy internals `LoopExecutor` and the nodes borrow: the one module that names them
(docs/architecture.md, "Borrowed internals"). The nodes take one: a message taken at a moment of their choosing
(`take_latest`: the plant's reset epoch, read before a stamp is judged; interface.StampRule).

Written against ros-rclpy 7.1.6 (Jazzy), the version pinned in constraints.txt;
tests/test_borrowed_internals.py fails if the installed rclpy is another version or any name
below is gone or behaves differently. rclpy (Jazzy) has no public wait set, no public way to
take a message, a request or a response, or to fire a timer outside its own executors, so an
executor of one's own has to use its C layer (`_rclpy`) as rclpy's executors do.

What is public and used directly elsewhere: `Executor.context`, `Executor.wake`,
`Executor.create_task` (overridden), `Node.timers` etc., `entity.handle`, `Timer.is_ready`,
`Client.get_pending_request`, `Service.send_response`, the `Waitable` interface.
"""

from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

DISTRIBUTION = "ros-rclpy"
WRITTEN_AGAINST = "7.1.6"

WAIT_SET_KINDS = ("timer", "subscription", "guard_condition", "client", "service")
# The C wait set's methods used here; the test checks that each exists.
WAIT_SET_METHODS = ("add_subscription", "add_guard_condition", "add_timer", "add_client",
                    "add_service", "wait", "get_ready_entities")


def wait_set(subscriptions, guards, timers, clients, services, n_events: int, context):
    """An rcl wait set holding the handles of these entities (and room for `n_events` QoS
    events, added by the waitables themselves), for `context`. Raises InvalidHandle for an
    entity destroyed meanwhile."""
    ws = _rclpy.WaitSet(len(subscriptions), len(guards), len(timers), len(clients),
                        len(services), n_events, context.handle)
    for add, group in ((ws.add_subscription, subscriptions), (ws.add_guard_condition, guards),
                       (ws.add_timer, timers), (ws.add_client, clients),
                       (ws.add_service, services)):
        for entity in group:
            add(entity.handle)
    return ws


def wait(ws, timeout_ns: int) -> None:
    """rcl_wait on `ws`: -1 blocks, 0 polls."""
    ws.wait(timeout_ns)


def ready_pointers(ws) -> dict[str, list[int]]:
    """For each kind of entity, the rcl pointers of those the wait found ready."""
    return {kind: ws.get_ready_entities(kind) for kind in WAIT_SET_KINDS}


def pointer(entity) -> int:
    """The rcl pointer of an entity, as `ready_pointers` lists it (InvalidHandle once destroyed)."""
    return entity.handle.pointer


def executor_guard_conditions(executor) -> tuple:
    """The executor's own guard conditions: the one `wake()` triggers and rclpy's SIGINT one
    (None once the executor is shut down)."""
    return executor._guard, executor._sigint_gc


def takes_message_info(subscription) -> bool:
    """Whether rclpy found the subscription's callback to take (message, MessageInfo)."""
    return subscription._callback_type is Subscription.CallbackType.WithMessageInfo


def take_message(subscription):
    """(message, MessageInfo dict) taken from the subscription's reader, or None if empty."""
    return subscription.handle.take_message(subscription.msg_type, subscription.raw)


def take_latest(subscription):
    """The newest message the subscription's reader holds, taken now without waiting (every
    older one is taken too and dropped), or None if it holds none. The executor then finds none
    of them; a subscription read this way keeps its callback for what comes later."""
    latest = None
    while (taken := take_message(subscription)) is not None:
        latest = taken[0]
    return latest


def call_timer(timer) -> None:
    """Mark the timer called (rcl_timer_call): its next period starts."""
    timer.handle.call_timer()


def take_response(client):
    """(header, response) taken from the client, (None, None) if nothing was there."""
    return client.handle.take_response(client.srv_type.Response)


def take_request(service):
    """(request, header) taken from the service, (None, None) if nothing was there."""
    return service.handle.service_take_request(service.srv_type.Request)


def set_future_executor(future, executor) -> None:
    """Let the future schedule its done callbacks as tasks of `executor` (as rclpy's executors
    do for a client's future before setting its result)."""
    future._set_executor(executor)
