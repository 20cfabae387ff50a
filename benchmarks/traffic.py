"""The graph's traffic without the graph, for recorder and report benchmarks.

    python benchmarks/traffic.py --steps N --rate STEPS_PER_S

Per step it publishes what one lockstep step of the graph publishes, with the same types,
sizes and QoS: /clock, /perturbation, /joint_states, /reference, /effort_controller/commands
and /fxtsmc_controller/diagnostics (values from a seeded generator, sim time k/1000 s). It
waits until each topic has a subscriber, paces itself at `--rate` steps per wall second, and
prints the counts it published as one JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np
import rclpy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.dds_transport import init_rclpy

JOINTS = ("joint1", "joint2", "joint3")
TOPICS = {
    fx.TOPIC_CLOCK: Clock, fx.TOPIC_PERTURBATION: Float64MultiArray, fx.TOPIC_JOINT_STATES: JointState,
    fx.TOPIC_REFERENCE: JointTrajectory, fx.TOPIC_COMMANDS: Float64MultiArray,
    fx.TOPIC_DIAGNOSTICS: Float64MultiArray,
}


def step_messages(k: int, rng: np.random.Generator) -> dict:
    """The six messages of lockstep step k (sim time k ms)."""
    t_ns = k * 1_000_000
    x = rng.normal(size=(6, 3))
    diagnostics = fx.diagnostics_msg(t=t_ns / 1e9, e=x[0], e_dot=x[1], s=x[2], tau=x[3], k=1.0, theorem_ok=1.0,
                                     law="fxtsmc", switching="explicit",
                                     commands=float(k), bad_joint_states=0.0, bad_references=0.0,
                                     gain_updates=0.0)
    return {
        fx.TOPIC_CLOCK: fx.clock_msg(t_ns),
        fx.TOPIC_PERTURBATION: fx.perturbation_msg(x[4], t_ns),
        fx.TOPIC_JOINT_STATES: fx.joint_state_msg(JOINTS, x[0], x[1], x[3], t_ns),
        fx.TOPIC_REFERENCE: fx.reference_msg(JOINTS, x[0], x[1], x[5], t_ns),
        fx.TOPIC_COMMANDS: fx.command_msg(x[3], t_ns),
        fx.TOPIC_DIAGNOSTICS: diagnostics,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="traffic", description=__doc__.strip().splitlines()[0])
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--rate", type=float, required=True, help="steps per wall second")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0, help="wait for subscribers at most S seconds")
    args = parser.parse_args(argv)
    init_rclpy()
    node = rclpy.create_node("fxtsmc_traffic")
    publishers = {topic: node.create_publisher(kind, topic, fx.STREAM_QOS) for topic, kind in TOPICS.items()}
    deadline = time.monotonic() + args.timeout
    while any(p.get_subscription_count() == 0 for p in publishers.values()):
        if time.monotonic() > deadline:
            print("traffic: no subscriber on every topic", file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    time.sleep(1.0)  # the subscribers' side of discovery
    rng = np.random.default_rng(args.seed)
    start = time.monotonic()
    for k in range(args.steps):
        for topic, message in step_messages(k, rng).items():
            publishers[topic].publish(message)
        ahead = start + (k + 1) / args.rate - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
    elapsed = time.monotonic() - start
    time.sleep(1.0)  # let reliable delivery finish before the publishers go away
    print(json.dumps({"steps": args.steps, "published": {topic: args.steps for topic in TOPICS},
                      "elapsed_s": elapsed}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
