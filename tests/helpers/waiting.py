"""Waiting for a condition: deadlines only bound a failure, a healthy wait ends when it holds."""

from __future__ import annotations

import contextlib
import threading
import time

POLL_S = 0.05  # between two looks at a condition that nothing signals


def wait_until(condition, timeout_s: float = 30.0) -> bool:
    """Poll condition() until it holds or the deadline passes; condition()'s last answer."""
    deadline = time.monotonic() + timeout_s
    while not condition():
        if time.monotonic() > deadline:
            return bool(condition())
        time.sleep(POLL_S)
    return True


def spin_until(executor, done, timeout_s: float = 120.0, spin_s: float = 0.02) -> bool:
    """Spin an rclpy executor until done() or the deadline; done()'s last answer."""
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=spin_s)
    return done()


@contextlib.contextmanager
def listening(context, msg_type, topic: str, qos, on_message):
    """A subscription of a node of its own, spun in a thread for the `with` block: a reader that
    takes every message as it comes while the test waits on a browser or a subprocess (a
    keep-last reader that is not spun drops the oldest once its depth is full)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node("fxtsmc_test_listener", context=context)
    node.create_subscription(msg_type, topic, on_message, qos)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    stop = threading.Event()

    def spin() -> None:
        while not stop.is_set():
            executor.spin_once(timeout_sec=POLL_S)

    thread = threading.Thread(target=spin, daemon=True)
    thread.start()
    try:
        yield node
    finally:
        stop.set()
        thread.join(timeout=5.0)
        executor.shutdown()
        node.destroy_node()

