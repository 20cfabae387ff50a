"""A short-lived, hidden CLI node (ros2cli's DirectNode) and the graph look-ups the verbs share."""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator
from typing import NamedTuple

from fxtsmc_node.dds_transport import init_rclpy

HIDDEN_PREFIX = "_"
# ros2cli's DirectNode spins 0.5 s, but ros2cli normally asks its daemon, which already holds the
# graph. Without a daemon, Fast DDS finds a running participant either at once or at that
# participant's next announcement: every 1 s with this project's profile (fxtsmc_loopback.xml;
# measured here, 20 starts beside a running graph: all nodes within 0.01-1.25 s), every 3 s with
# Fast DDS's default (give --spin-time 3.5 for such participants; README, ros2 without a daemon).
DEFAULT_SPIN_TIME_S = 1.5  # listing verbs: how long to collect the graph
DIRECT_SPIN_TIME_S = 0.5  # ros2cli's DirectNode: `topic hz` spins this long, then waits for its topic
DEFAULT_NODE_TIMEOUT_S = 5  # verbs on a named node or topic: the longest wait for it to appear (ros2cli: 1 s,
# with its daemon, which knows the node already)


class NodeName(NamedTuple):
    name: str
    namespace: str
    full_name: str


def add_strategy_arguments(parser: argparse.ArgumentParser, *, daemon: bool = True,
                           spin_time_s: float = DEFAULT_SPIN_TIME_S) -> None:
    """--spin-time, -s and --no-daemon, first, as ros2cli's verbs take them (there is no daemon
    here: --no-daemon is what always happens)."""
    parser.add_argument("--spin-time", type=float, default=spin_time_s,
                        help="Spin time in seconds to wait for discovery (default %(default)s; there is "
                             "no daemon to ask)")
    parser.add_argument("-s", "--use-sim-time", action="store_true", help="Enable ROS simulation time")
    if daemon:
        parser.add_argument("--no-daemon", action="store_true",
                            help="Do not spawn nor use an already running daemon (there is none here)")


def add_hidden_nodes_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--include-hidden-nodes", action="store_true", help="Consider hidden nodes as well")


def add_node_timeout_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--timeout", metavar="N", type=int, default=DEFAULT_NODE_TIMEOUT_S,
                        help="Wait for N seconds until node becomes available (default %(default)s sec)")


@contextlib.contextmanager
def cli_node(spin_time_s: float = 0.0, use_sim_time: bool = False) -> Iterator:
    """An rclpy node named `_ros2cli_<pid>` (hidden), alive for the duration of the block."""
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    # SIGINT is a KeyboardInterrupt (main() turns it into ros2cli's exit code), even where the
    # shell started us with it ignored (rclpy's own handler would shut the context down under a
    # running wait instead).
    signal.signal(signal.SIGINT, signal.default_int_handler)
    init_rclpy(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(f"{HIDDEN_PREFIX}ros2cli_{os.getpid()}", start_parameter_services=False,
                             parameter_overrides=[Parameter("use_sim_time", value=use_sim_time)])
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
