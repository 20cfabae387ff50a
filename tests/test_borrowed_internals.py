"""The library internals the suite borrows still exist and behave as their owner modules say
(docs/architecture.md, "Borrowed internals"). Each owner module names the library version it was written against; this test
fails loudly when the installed version is another (or constraints.txt pins another), and checks
every borrowed name, its signature where Python can read one, and its behaviour.

Owners: fxtsmc_node/rclpy_internals.py (rclpy's C wait set, take, timer call, the executor's
guard conditions, a future's executor), fxtsmc_studies/scipy_internals.py (RK45's error-norm
hook), fxtsmc_arithmetic/numpy_internals.py (numpy's enabled dispatch levels) and
fxtsmc_bringup/viser_internals.py (websockets' serve, which viser calls, wrapped by the view's gate). mcap's chunk flush needs none: Writer.flush is public in the pinned mcap.
"""

import importlib.metadata
import inspect
import pathlib
import time

import numpy as np
import pytest

CONSTRAINTS = pathlib.Path(__file__).resolve().parents[1] / "constraints.txt"
TIMEOUT_S = 20.0


def pinned(distribution: str) -> str:
    """The version constraints.txt pins for `distribution`."""
    for line in CONSTRAINTS.read_text().splitlines():
        name, _, version = line.partition("==")
        if name.strip().lower() == distribution.lower():
            return version.strip()
    raise AssertionError(f"{distribution} is not pinned in {CONSTRAINTS}")


def check_version(owner) -> None:
    installed = importlib.metadata.version(owner.DISTRIBUTION)
    assert owner.WRITTEN_AGAINST == pinned(owner.DISTRIBUTION), (
        f"{owner.__name__} was written against {owner.DISTRIBUTION} {owner.WRITTEN_AGAINST}, but "
        f"constraints.txt pins {pinned(owner.DISTRIBUTION)}: re-check every borrowed name, then "
        f"update WRITTEN_AGAINST")
    assert installed == owner.WRITTEN_AGAINST, (
        f"{owner.__name__} was written against {owner.DISTRIBUTION} {owner.WRITTEN_AGAINST}; "
        f"{installed} is installed: re-check every borrowed name it uses")


# --- numpy ---------------------------------------------------------------------------------

def test_numpy_is_the_version_numpy_internals_was_written_against():
    from fxtsmc_arithmetic import numpy_internals
    check_version(numpy_internals)


def test_numpys_cpu_features_answer_for_the_levels_a_process_starts_with(tmp_path):
    # The same dict answers per process: the levels numpy enabled under the environment it was
    # imported with (here a child process each, since numpy reads it once).
    import os
    import subprocess
    import sys

    from fxtsmc_arithmetic import numpy_internals, pinning

    probe = "from fxtsmc_arithmetic.numpy_internals import enabled_x86_levels as f; print(','.join(f()))"
    levels = {}
    for setting in ("X86_V2", None):
        env = {k: v for k, v in os.environ.items() if k != pinning.NUMPY_VARIABLE}
        if setting:
            env[pinning.NUMPY_VARIABLE] = setting
        out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
        levels[setting] = out.stdout.strip().split(",")
    assert levels["X86_V2"] == ["X86_V2"]
    assert set(levels[None]) <= set(numpy_internals.X86_LEVELS) and levels[None][0] == "X86_V2"


# --- scipy ---------------------------------------------------------------------------------

def test_scipy_is_the_version_scipy_internals_was_written_against():
    from fxtsmc_studies import scipy_internals
    check_version(scipy_internals)


def test_rk45_error_norm_hook_has_the_borrowed_signatures():
    from scipy.integrate import RK45

    from fxtsmc_studies.scipy_internals import BORROWED
    for name, parameters in BORROWED.items():
        method = getattr(RK45, name, None)
        assert callable(method), f"scipy's RK45 no longer has {name}"
        assert tuple(inspect.signature(method).parameters)[1:] == parameters, name


def test_rk45_step_calls_the_hook_with_its_error_scale_and_uses_its_norm():
    from scipy.integrate import RK45

    from fxtsmc_studies.scipy_internals import MaxNormRK45

    def fun(t, y):
        return np.array([y[1], -50.0 * y[0] - 0.3 * y[1]])

    calls = []

    class Spy(MaxNormRK45):
        def _estimate_error_norm(self, K, h, scale):
            y_old = self.y.copy()
            norm = super()._estimate_error_norm(K, h, scale)
            calls.append((K.copy(), h, scale.copy(), y_old, norm))
            return norm

    rtol, atol = 1e-3, 1e-6
    solver = Spy(fun, 0.0, np.array([1.0, 0.0]), 1.0, rtol=rtol, atol=atol, max_step=0.01)
    for _ in range(20):
        y_old = solver.y.copy()
        n_calls = len(calls)
        solver.step()
        assert solver.status == "running"
        assert len(calls) > n_calls, "RK45.step() no longer calls _estimate_error_norm"
        K, h, scale, y_seen, norm = calls[-1]  # the accepted attempt
        np.testing.assert_array_equal(y_seen, y_old)
        # the error scale scipy passes: atol + max(|y|, |y_new|)·rtol
        np.testing.assert_array_equal(scale, atol + np.maximum(np.abs(y_old), np.abs(solver.y)) * rtol)
        # _estimate_error is the embedded error K.T·E·h, and the norm is its max over the state
        error = solver._estimate_error(K, h)
        np.testing.assert_array_equal(error, np.dot(K.T, RK45.E) * h)
        assert norm == float(np.max(np.abs(error / scale))) and norm < 1.0
    assert solver.attempts == len(calls)


# --- rclpy ---------------------------------------------------------------------------------

def test_rclpy_is_the_version_rclpy_internals_was_written_against():
    from fxtsmc_node import rclpy_internals
    check_version(rclpy_internals)


def test_rclpy_c_layer_has_the_borrowed_names():
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
    from rclpy.subscription import Subscription
    from rclpy.task import Future

    from fxtsmc_node import rclpy_internals
    for method in rclpy_internals.WAIT_SET_METHODS:
        assert callable(getattr(_rclpy.WaitSet, method, None)), f"_rclpy.WaitSet.{method} is gone"
    for cls, method in ((_rclpy.Subscription, "take_message"), (_rclpy.Timer, "call_timer"),
                        (_rclpy.Timer, "is_timer_ready"), (_rclpy.Client, "take_response"),
                        (_rclpy.Service, "service_take_request")):
        assert callable(getattr(cls, method, None)), f"_rclpy.{cls.__name__}.{method} is gone"
    assert [m.name for m in Subscription.CallbackType] == ["MessageOnly", "WithMessageInfo"]
    assert tuple(inspect.signature(Future._set_executor).parameters) == ("self", "executor")


@pytest.fixture
def node():
    import rclpy

    from helpers.domains import fresh_domain_id
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=fresh_domain_id())
    node = rclpy.create_node("borrowed_internals", context=context)
    yield node
    node.destroy_node()
    rclpy.try_shutdown(context=context)


def wait_for(node, ready, *, subscriptions=(), guards=(), timers=(), clients=(), services=()):
    """Wait (polling rcl_wait through the borrowed wait set) until `ready(pointers)`."""
    from fxtsmc_node import rclpy_internals as internals
    deadline = time.monotonic() + TIMEOUT_S
    while time.monotonic() < deadline:
        ws = internals.wait_set(list(subscriptions), list(guards), list(timers), list(clients),
                                list(services), 0, node.context)
        internals.wait(ws, int(0.05e9))
        pointers = internals.ready_pointers(ws)
        assert set(pointers) == set(internals.WAIT_SET_KINDS)
        if ready(pointers):
            return pointers
    raise AssertionError("nothing became ready")


def test_wait_set_take_message_and_callback_type_behave(node):
    from std_msgs.msg import Float64MultiArray

    from fxtsmc_node import rclpy_internals as internals
    one_arg = node.create_subscription(Float64MultiArray, "/borrowed", lambda msg: None, 10)
    two_args = node.create_subscription(Float64MultiArray, "/borrowed", lambda msg, info: None, 10,
                                        raw=True)
    assert not internals.takes_message_info(one_arg)
    assert internals.takes_message_info(two_args)
    publisher = node.create_publisher(Float64MultiArray, "/borrowed", 10)
    deadline = time.monotonic() + TIMEOUT_S
    while one_arg.get_publisher_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.01)
    publisher.publish(Float64MultiArray(data=[1.5, -2.0]))
    wait_for(node, lambda p: internals.pointer(one_arg) in p["subscription"]
             and internals.pointer(two_args) in p["subscription"], subscriptions=(one_arg, two_args))
    message, info = internals.take_message(one_arg)
    assert list(message.data) == [1.5, -2.0] and "source_timestamp" in info
    raw, _ = internals.take_message(two_args)
    assert isinstance(raw, bytes)
    assert internals.take_message(one_arg) is None  # empty: None


def test_guard_conditions_and_timer_call_behave(node):
    from rclpy.executors import Executor

    from fxtsmc_node import rclpy_internals as internals
    executor = Executor(context=node.context)
    guards = internals.executor_guard_conditions(executor)
    assert len(guards) == 2 and all(g is not None and g.handle is not None for g in guards)
    executor.wake()  # triggers the first
    pointers = wait_for(node, lambda p: p["guard_condition"], guards=guards)
    assert pointers["guard_condition"] == [internals.pointer(guards[0])]
    executor.shutdown()
    assert internals.executor_guard_conditions(executor) == (None, None)

    timer = node.create_timer(0.2, lambda: None)
    wait_for(node, lambda p: internals.pointer(timer) in p["timer"], timers=(timer,))
    assert timer.is_ready()
    internals.call_timer(timer)
    assert not timer.is_ready()  # called: the next period has started
    node.destroy_timer(timer)


def test_service_request_client_response_and_future_executor_behave(node):
    from rclpy.task import Future
    from std_srvs.srv import Trigger

    from fxtsmc_node import rclpy_internals as internals
    from fxtsmc_node.loop_executor import LoopExecutor
    service = node.create_service(Trigger, "/borrowed_trigger", lambda request, response: response)
    client = node.create_client(Trigger, "/borrowed_trigger")
    assert client.wait_for_service(timeout_sec=TIMEOUT_S)
    future = client.call_async(Trigger.Request())
    wait_for(node, lambda p: internals.pointer(service) in p["service"], services=(service,))
    request, header = internals.take_request(service)
    assert isinstance(request, Trigger.Request) and header is not None
    service.send_response(Trigger.Response(success=True, message="ok"), header)
    wait_for(node, lambda p: internals.pointer(client) in p["client"], clients=(client,))
    header, response = internals.take_response(client)
    assert response.message == "ok"
    assert client.get_pending_request(header.request_id.sequence_number) is future
    assert internals.take_response(client) == (None, None)

    # a future given an executor schedules its done callbacks as that executor's tasks
    executor = LoopExecutor(context=node.context)
    done = []
    future = Future()
    future.add_done_callback(lambda f: done.append(f.result()))
    internals.set_future_executor(future, executor)
    future.set_result(7)
    assert done == []  # not run inline
    executor.spin_once(timeout_sec=0)  # tasks run after the (here no) callbacks
    assert done == [7]
    executor.shutdown()


# --- viser ---------------------------------------------------------------------------------

def test_viser_is_the_version_viser_internals_was_written_against():
    from fxtsmc_bringup import viser_internals
    check_version(viser_internals)


def test_viser_serves_through_websockets_serve_with_a_process_request():
    """viser_internals wraps websockets.asyncio.server.serve: viser must still call it, by that
    name, with a process_request (its HTTP file server); the gate's own test is tests/test_view.py."""
    import viser.infra._infra as infra

    source = inspect.getsource(infra)
    assert "websockets.asyncio.server.serve(" in source and "process_request=" in source
