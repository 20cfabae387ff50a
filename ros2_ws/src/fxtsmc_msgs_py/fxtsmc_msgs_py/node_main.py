"""The standard `main()` of the suite's nodes (the ros2/examples skeleton)."""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException


def spin_node(node_class, args=None) -> None:
    """Create the node, spin it until Ctrl-C or SIGTERM, and shut down cleanly."""
    rclpy.init(args=args)
    node = None
    try:
        node = node_class()
        rclpy.spin(node)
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
