"""A bare DDS ping-pong between two processes: the floor for a lockstep ROS graph.

    python benchmarks/dds_pingpong.py pong                 # echoes /fxtsmc_ping to /fxtsmc_pong
    python benchmarks/dds_pingpong.py ping --count 2000    # prints round trips per second
    python benchmarks/dds_pingpong.py both --count 2000    # both nodes in one process, one executor

Messages are std_msgs/Float64MultiArray with one value per joint, as the effort commands; QoS
reliable, depth 1, as a lockstep exchange needs. They go as serialized bytes (raw
subscriptions, the pong echoes the bytes it takes), as the nodes send theirs
(fxtsmc_msgs_py.wire); `--payload objects` sends and takes rclpy message objects instead.
Each side spins the executor the nodes spin (`--executor loop`, fxtsmc_msgs_py's
LoopExecutor, the default as in fxtsmc_node.node_main; `single` for rclpy's
SingleThreadedExecutor), so the figure is what rclpy over this RMW can do per exchange with that executor.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray

from fxtsmc_msgs_py import wire
from fxtsmc_node.dds_transport import init_rclpy
from fxtsmc_node.node_main import DEFAULT_EXECUTOR, EXECUTORS

PING, PONG = "/fxtsmc_ping", "/fxtsmc_pong"
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE)


PAYLOADS = ("serialized", "objects")


def pong_node(payload: str) -> Node:
    """The node that echoes each ping as a pong."""
    node = Node("fxtsmc_pong")
    publisher = node.create_publisher(Float64MultiArray, PONG, QOS)
    node.create_subscription(Float64MultiArray, PING, publisher.publish, QOS, raw=payload == "serialized")
    return node


def pong(executor_name: str, payload: str) -> int:
    node = pong_node(payload)
    executor = EXECUTORS[executor_name]()
    executor.add_node(node)
    try:
        while rclpy.ok():  # EventsExecutor.spin() did not dispatch here; spin_once does
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    return 0


def ping(count: int, n_values: int, timeout_s: float, executor_name: str, payload: str,
         with_pong: bool = False) -> int:
    """The round trips; with_pong: the pong node in this process too, spun by the same executor
    (the limit of nodes composed in one process)."""
    node = Node("fxtsmc_ping")
    publisher = node.create_publisher(Float64MultiArray, PING, QOS)
    replies = []
    serialized = payload == "serialized"
    node.create_subscription(Float64MultiArray, PONG, replies.append if serialized else
                             lambda msg: replies.append(msg.data[0]), QOS, raw=serialized)
    executor = EXECUTORS[executor_name]()
    executor.add_node(node)
    if with_pong:
        executor.add_node(pong_node(payload))
    deadline = time.monotonic() + timeout_s
    while publisher.get_subscription_count() < 1 or node.count_publishers(PONG) < 1:
        if time.monotonic() > deadline:
            print("dds_pingpong: no pong process answered", file=sys.stderr)
            return 1
        executor.spin_once(timeout_sec=0.05)
    message = Float64MultiArray(data=[0.0] * n_values)

    def exchange(k: int) -> None:
        if serialized:  # the bytes of a command, as the controller sends one
            expected = sent = wire.command_bytes([float(k)] + [0.0] * (n_values - 1))
        else:
            message.data[0] = expected = float(k)
            sent = message
        publisher.publish(sent)
        while not replies or replies[-1] != expected:
            executor.spin_once(timeout_sec=1.0)
            if time.monotonic() > deadline:
                raise TimeoutError(f"no reply to ping {k}")

    try:
        for k in range(min(100, count)):  # warm-up: the first exchanges complete matching
            exchange(-1 - k)
        start = time.perf_counter()
        for k in range(count):
            exchange(k)
        elapsed = time.perf_counter() - start
    except TimeoutError as error:
        print(f"dds_pingpong: {error}", file=sys.stderr)
        return 1
    print(json.dumps({"round_trips": count, "elapsed_s": elapsed, "round_trips_per_s": count / elapsed}))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="dds_pingpong", description=__doc__.strip().splitlines()[0])
    parser.add_argument("role", choices=("ping", "pong", "both"), help="both: ping and pong in this process")
    parser.add_argument("--count", type=int, default=2000)
    parser.add_argument("--values", type=int, default=3, help="doubles per message (default 3)")
    parser.add_argument("--executor", choices=tuple(EXECUTORS), default=DEFAULT_EXECUTOR,
                        help=f"executor on both sides (default {DEFAULT_EXECUTOR}, as the nodes)")
    parser.add_argument("--timeout", type=float, default=60.0, help="give up after S seconds")
    parser.add_argument("--payload", choices=PAYLOADS, default=PAYLOADS[0],
                        help="serialized bytes (default, as the nodes) or rclpy message objects")
    args = parser.parse_args(argv)
    init_rclpy()
    try:
        if args.role == "pong":
            return pong(args.executor, args.payload)
        return ping(args.count, args.values, args.timeout, args.executor, args.payload, with_pong=args.role == "both")
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
