"""LoopExecutor: rclpy's executor contract with a lighter spin, on real rclpy and real DDS.

Every entity kind a node of the suite uses is dispatched (subscriptions, timers, services,
clients, guard conditions), entities created or destroyed while spinning are picked up, a
shut-down context ends the spin, and a watcher executor takes what queued in one wake.
"""

import time

import pytest
import rclpy
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from conftest import fresh_domain_id
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.loop_executor import LoopExecutor, watcher_executor

TIMEOUT_S = 20.0


@pytest.fixture
def context():
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=fresh_domain_id())
    yield context
    rclpy.try_shutdown(context=context)


@pytest.fixture
def spun(context):
    """make(name, executor_class) -> (node, executor spinning it), cleaned up afterwards."""
    made = []

    def make(name: str, executor_class=LoopExecutor):
        node = rclpy.create_node(name, context=context)
        executor = executor_class(context=context)
        executor.add_node(node)
        made.append((node, executor))
        return node, executor

    yield make
    for node, executor in made:
        executor.shutdown()
        node.destroy_node()


def spin_until(executor, done, timeout_s: float = TIMEOUT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return done()


def matched(executor, publisher, subscription) -> None:
    assert spin_until(executor, lambda: publisher.get_subscription_count() and subscription.get_publisher_count())


def test_subscriptions_timers_guard_conditions_services_and_clients_are_dispatched(spun):
    node, executor = spun("loop_executor_test")
    received, ticks, triggered = [], [], []
    publisher = node.create_publisher(Float64MultiArray, "/loop_test", fx.STREAM_QOS)
    subscription = node.create_subscription(Float64MultiArray, "/loop_test",
                                            lambda m: received.append(m.data[0]), fx.STREAM_QOS)
    node.create_timer(0.01, lambda: ticks.append(1))
    guard = node.create_guard_condition(lambda: triggered.append(1))
    node.create_service(Trigger, "/loop_test_service",
                        lambda request, response: setattr(response, "message", "answered") or response)
    client = node.create_client(Trigger, "/loop_test_service")
    matched(executor, publisher, subscription)
    for value in range(5):
        publisher.publish(Float64MultiArray(data=[float(value)]))
    assert spin_until(executor, lambda: len(received) == 5)
    assert received == [0.0, 1.0, 2.0, 3.0, 4.0]  # in order, none twice
    assert spin_until(executor, lambda: len(ticks) >= 3)
    guard.trigger()
    assert spin_until(executor, lambda: triggered)
    assert spin_until(executor, client.service_is_ready)
    future = client.call_async(Trigger.Request())
    assert spin_until(executor, future.done)
    assert future.result().message == "answered"


def test_entities_created_and_destroyed_while_spinning_are_picked_up(spun):
    node, executor = spun("loop_executor_changes")
    executor.spin_once(timeout_sec=0.0)  # entities gathered once
    late, dropped = [], []
    publisher = node.create_publisher(Float64MultiArray, "/loop_late", fx.STREAM_QOS)
    subscription = node.create_subscription(Float64MultiArray, "/loop_late", lambda m: late.append(m), fx.STREAM_QOS)

    def destroy_itself(message):  # a callback that destroys its own subscription
        dropped.append(message)
        node.destroy_subscription(doomed)

    doomed = node.create_subscription(Float64MultiArray, "/loop_late", destroy_itself, fx.STREAM_QOS)
    matched(executor, publisher, subscription)
    assert spin_until(executor, lambda: doomed.get_publisher_count())
    publisher.publish(Float64MultiArray(data=[1.0]))
    assert spin_until(executor, lambda: late and dropped)
    publisher.publish(Float64MultiArray(data=[2.0]))
    assert spin_until(executor, lambda: len(late) == 2)
    assert len(dropped) == 1  # destroyed: it takes nothing more, and nothing raised


def test_a_watcher_takes_what_queued_in_one_wake(spun):
    node, executor = spun("loop_executor_watcher", watcher_executor)
    received = []
    publisher = node.create_publisher(Float64MultiArray, "/loop_watch", fx.STREAM_QOS)
    subscription = node.create_subscription(Float64MultiArray, "/loop_watch",
                                            lambda m: received.append(m.data[0]), fx.STREAM_QOS)
    matched(executor, publisher, subscription)
    for value in range(50):
        publisher.publish(Float64MultiArray(data=[float(value)]))
    time.sleep(0.5)  # the messages reach the reader's history before the wake
    executor.spin_once(timeout_sec=1.0)
    assert received == [float(v) for v in range(50)]  # all of them, in order, in one wake


def test_a_context_shut_down_ends_the_spin(spun, context):
    node, executor = spun("loop_executor_shutdown")
    node.create_timer(0.01, lambda: rclpy.shutdown(context=context))
    with pytest.raises(ExternalShutdownException):
        spin_until(executor, lambda: False, 5.0)


def test_an_async_callback_is_refused_with_a_reason(spun):
    node, executor = spun("loop_executor_async")

    async def tick():
        pass

    node.create_timer(0.01, tick)
    with pytest.raises(TypeError, match="async callback"):
        spin_until(executor, lambda: False, 5.0)


def test_an_error_from_a_call_the_shutdown_cut_short_is_a_shutdown(spun, context):
    """Ctrl-C shuts the context down under whatever rclpy call is running; what that call then
    raises is the shutdown, not a failure of the node."""
    node, executor = spun("loop_executor_cut_short")

    def shut_down_mid_call():
        rclpy.shutdown(context=context)
        raise RuntimeError("a call on a context that went away")

    node.create_timer(0.01, shut_down_mid_call)
    with pytest.raises(ExternalShutdownException):
        spin_until(executor, lambda: False, 5.0)


def test_an_error_of_a_callback_on_a_live_context_propagates(spun):
    node, executor = spun("loop_executor_error")

    def fail():
        raise RuntimeError("the node's own bug")

    node.create_timer(0.01, fail)
    with pytest.raises(RuntimeError, match="own bug"):
        spin_until(executor, lambda: False, 5.0)
