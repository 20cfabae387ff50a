"""Waiting for a condition: deadlines only bound a failure, a healthy wait ends when it holds."""

from __future__ import annotations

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
