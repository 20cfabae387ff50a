"""LoopExecutor: rclpy's executor contract with a lighter spin, on real rclpy and real DDS.

Every entity kind a node of the suite uses is dispatched (subscriptions, timers, services,
clients, guard conditions), entities created or destroyed while spinning are picked up, a
shut-down context ends the spin, and a watcher executor takes what queued in one wake. The
nodes' other executor, rclpy's SingleThreadedExecutor (FXTSMC_EXECUTOR=single), runs a bring-up.
"""

import json
import subprocess
import time

import pytest
import rclpy
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helpers.domains import fresh_domain_id
from fxtsmc_msgs_py import interface as fx
from fxtsmc_node.loop_executor import LoopExecutor, watcher_executor
from helpers.cli import FXTSMC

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
    # Reliable: a sample is acknowledged once it is in the reader's history (depth 1000), so
    # all 50 wait there, none taken yet, before the one wake.
    assert publisher.wait_for_all_acked(Duration(seconds=TIMEOUT_S))
    assert received == []
    executor.spin_once(timeout_sec=TIMEOUT_S)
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


# Hz, control = physics: 4 800 lockstep steps (about 15 s here, half of 1 kHz's); it tracks to
# 2e-4..4e-4 rad RMSE, where 200 Hz saturates every joint and loses the reference.
SINGLE_RATE = "500"
METRIC_KEYS = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm",
               "peak_torque_steady_nm", "settling_time_s")


def _fxtsmc(env, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*FXTSMC, *args, "--scenario", "paper68",
                           "--control-rate", SINGLE_RATE, "--physics-rate", SINGLE_RATE,
                           "--duration", "9.6", "--json"],
                          env=env, capture_output=True, text=True, timeout=600)


def test_nodes_spun_by_rclpys_single_threaded_executor_give_the_same_numbers(ros_env):
    """FXTSMC_EXECUTOR=single: a lockstep bring-up whose nodes spin rclpy's SingleThreadedExecutor
    gives `simulate`'s metrics bit for bit, as the default LoopExecutor does (test_bringup)."""
    # The variable reaches every node: one it does not know stops them, naming it; rclpy's
    # EventsExecutor (which lost loop messages, docs/performance.md) is no longer a choice.
    refused = _fxtsmc(dict(ros_env, FXTSMC_EXECUTOR="events"), "bringup", "--no-record")
    assert refused.returncode == 3, refused.stderr[-3000:]
    assert "FXTSMC_EXECUTOR: expected one of ['loop', 'single'], got 'events'" in refused.stderr

    run = _fxtsmc(dict(ros_env, FXTSMC_EXECUTOR="single"), "bringup", "--no-record")
    assert run.returncode == 0, run.stderr[-3000:]
    live = json.loads(run.stdout)
    assert live["steps"] == 4800 and live["exit_codes"] == {"graph": 0}  # the nodes composed, one executor
    in_process = json.loads(_fxtsmc(ros_env, "simulate").stdout)
    for key in METRIC_KEYS:
        assert live[key] == in_process[key], key
    assert max(in_process["rmse_position_rad"]) < 1e-3  # a run that tracks, not a saturated one
