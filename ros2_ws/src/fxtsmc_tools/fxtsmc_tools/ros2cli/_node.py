"""A short-lived, hidden CLI node (ros2cli's DirectNode) and the graph look-ups the verbs share."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator
from typing import NamedTuple

HIDDEN_PREFIX = "_"
# ros2cli's DirectNode spins 0.5 s, but ros2cli normally asks its daemon, which already holds the
# graph. Without a daemon, Fast DDS finds a running participant either at once or at that
# participant's next announcement, up to its 3 s period later (measured here: ~40 % of starts).
DEFAULT_SPIN_TIME_S = 3.5  # listing verbs: how long to collect the graph
DEFAULT_NODE_TIMEOUT_S = 5.0  # verbs on a named node or topic: the longest wait for it to appear


class NodeName(NamedTuple):
    name: str
    namespace: str
    full_name: str


def add_spin_time_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--spin-time", type=float, default=DEFAULT_SPIN_TIME_S,
                        help="Spin time to wait for discovery (in seconds)")


def add_node_arguments(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    """NODE positional, --include-hidden-nodes and --timeout, as ros2param's verbs have them."""
    parser.add_argument("node_name", nargs="?" if optional else None, help="Name of the ROS node")
    parser.add_argument("--include-hidden-nodes", action="store_true",
                        help="Consider hidden nodes as well")
    parser.add_argument("--timeout", metavar="N", type=float, default=DEFAULT_NODE_TIMEOUT_S,
                        help="Wait for N seconds until node becomes available "
                             "(default %(default)s sec)")


@contextlib.contextmanager
def cli_node(spin_time_s: float = 0.0) -> Iterator:
    """An rclpy node named `_ros2cli_<pid>` (hidden), alive for the duration of the block."""
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from fxtsmc_msgs_py.dds_transport import init_rclpy

    # SIGINT is a KeyboardInterrupt (main() turns it into ros2cli's exit code), even where the
    # shell started us with it ignored (rclpy's own handler would shut the context down under a
    # running wait instead).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    init_rclpy(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"{HIDDEN_PREFIX}ros2cli_{os.getpid()}", start_parameter_services=False)
    try:
        deadline = time.monotonic() + spin_time_s
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=max(0.0, deadline - time.monotonic()))
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def absolute_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def is_hidden(name: str) -> bool:
    return any(part.startswith(HIDDEN_PREFIX) for part in name.split("/"))


def node_names(node, *, include_hidden: bool = False) -> list[NodeName]:
    return [
        NodeName(name, namespace, namespace.rstrip("/") + "/" + name)
        for name, namespace in node.get_node_names_and_namespaces()
        if include_hidden or (name and not name.startswith(HIDDEN_PREFIX))
    ]


def wait_for(predicate: Callable[[], bool], timeout_s: float, period_s: float = 0.05) -> bool:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() >= deadline:
            return False
        time.sleep(period_s)
    return True


def wait_for_node(node, full_name: str, *, include_hidden: bool, timeout_s: float) -> bool:
    return wait_for(
        lambda: full_name in {n.full_name for n in node_names(node, include_hidden=include_hidden)},
        timeout_s,
    )
