"""The standard `main()` of the suite's nodes (the ros2/examples skeleton).

The nodes spin LoopExecutor (fxtsmc_msgs_py.loop_executor: rclpy's executor contract with a
lighter spin). FXTSMC_EXECUTOR=single spins rclpy's SingleThreadedExecutor instead, and
FXTSMC_EXECUTOR=events rclpy's C++ EventsExecutor (rclpy.experimental), spun with spin_once (its
spin() did not dispatch here, rclpy 7.1.6); in our lockstep run that one lost loop messages
(the plant had to republish states), see docs/performance.md.
"""

from __future__ import annotations

import os

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

from fxtsmc_msgs_py.loop_executor import LoopExecutor

EXECUTORS = {"events": EventsExecutor, "loop": LoopExecutor, "single": SingleThreadedExecutor}
DEFAULT_EXECUTOR = "loop"
SPIN_TIMEOUT_S = 0.1  # wall; how often the loop looks at rclpy.ok() when nothing happens


def make_executor():
    """The executor the nodes spin: LoopExecutor, or the one FXTSMC_EXECUTOR names."""
    choice = os.environ.get("FXTSMC_EXECUTOR", DEFAULT_EXECUTOR)
    if choice not in EXECUTORS:
        raise ValueError(f"FXTSMC_EXECUTOR: expected one of {sorted(EXECUTORS)}, got {choice!r}")
    return EXECUTORS[choice]()


def spin_node(node_class, args=None) -> None:
    """Create the node, spin it until Ctrl-C or SIGTERM, and shut down cleanly."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:
        if rclpy.ok():
            raise
        # SIGTERM shut the context down while spin() was building its wait set: a clean stop.
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
