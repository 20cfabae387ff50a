"""The standard `main()` of the suite's nodes (the ros2/examples skeleton).

The nodes spin LoopExecutor (fxtsmc_msgs_py.loop_executor: rclpy's executor contract with a
lighter spin). FXTSMC_EXECUTOR=single spins rclpy's SingleThreadedExecutor instead. (rclpy's
C++ EventsExecutor lost loop messages in our lockstep run and is not offered: docs/performance.md.)
"""

from __future__ import annotations

import os
import sys

import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from fxtsmc_msgs_py.loop_executor import LoopExecutor
from fxtsmc_msgs_py.parameter_table import ParameterError

EXECUTORS = {"loop": LoopExecutor, "single": SingleThreadedExecutor}
DEFAULT_EXECUTOR = "loop"
SPIN_TIMEOUT_S = 0.1  # wall; how often the loop looks at rclpy.ok() when nothing happens
EXIT_BAD_PARAMETER = 2  # a parameter refused at start-up (as a command-line usage error)


def make_executor():
    """The executor the nodes spin: LoopExecutor, or the one FXTSMC_EXECUTOR names."""
    choice = os.environ.get("FXTSMC_EXECUTOR", DEFAULT_EXECUTOR)
    if choice not in EXECUTORS:
        raise ValueError(f"FXTSMC_EXECUTOR: expected one of {sorted(EXECUTORS)}, got {choice!r}")
    return EXECUTORS[choice]()


def spin_node(node_class, args=None) -> None:
    """Create the node, spin it until Ctrl-C or SIGTERM, and shut down cleanly. A parameter
    refused at start-up (ParameterError, or rclpy's own refusal while declaring) ends the
    process with one line on stderr and exit code 2."""
    rclpy.init(args=args)
    node = None
    refused = None
    try:
        node = node_class()
        executor = make_executor()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (ParameterError, ParameterException) as error:
        refused = error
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
    if refused is not None:
        print(f"{getattr(node_class, 'NODE_NAME', node_class.__name__)}: parameter refused: {refused}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETER)
