"""The graph's traffic without the graph, for recorder and report benchmarks.

    python benchmarks/traffic.py --steps N --rate STEPS_PER_S

Per step it publishes what one lockstep step of the graph publishes, with the same types,
sizes and QoS: /joint_states, /effort_controller/commands and /fxtsmc_controller/diagnostics at
every step, /clock and a /perturbation window every 10th, a /reference window of 100 points
every 100th (values from a seeded generator, sim time k/1000 s). It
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
from fxtsmc_node.dds_transport import init_rclpy

JOINTS = ("joint1", "joint2", "joint3")
TOPICS = {
    fx.TOPIC_CLOCK: Clock, fx.TOPIC_PERTURBATION: Float64MultiArray, fx.TOPIC_JOINT_STATES: JointState,
    fx.TOPIC_REFERENCE: JointTrajectory, fx.TOPIC_COMMANDS: Float64MultiArray,
    fx.TOPIC_DIAGNOSTICS: Float64MultiArray,
}


CLOCK_EVERY, WINDOW_POINTS = 10, 100  # the plant's 100 Hz clock at 1 kHz, the trajectory's 0.1 s windows


def published_per_step_run(steps: int) -> dict[str, int]:
    """Messages per topic of a lockstep run of `steps` steps as the graph publishes them (states
    0..steps and an answer to each; a tick and a τ_p window every CLOCK_EVERY states; reference
    windows of WINDOW_POINTS points); step_messages follows the same rule."""
    states = steps + 1
    return {fx.TOPIC_JOINT_STATES: states, fx.TOPIC_COMMANDS: states, fx.TOPIC_DIAGNOSTICS: states,
            fx.TOPIC_CLOCK: -(-states // CLOCK_EVERY), fx.TOPIC_PERTURBATION: -(-states // CLOCK_EVERY),
            fx.TOPIC_REFERENCE: -(-states // WINDOW_POINTS)}


def step_messages(k: int, rng: np.random.Generator) -> dict:
    """The messages of lockstep step k (sim time k ms): a state, its command and diagnostics;
    every CLOCK_EVERY steps a /clock tick and the τ_p window to the next; every WINDOW_POINTS
    steps a reference window."""
    t_ns = k * 1_000_000
    x = rng.normal(size=(6, 3))
    diagnostics = fx.diagnostics_msg(t=t_ns / 1e9, e=x[0], e_dot=x[1], s=x[2], tau=x[3], k=1.0, theorem_ok=1.0,
                                     law="fxtsmc", switching="explicit",
                                     commands=float(k), bad_joint_states=0.0, bad_references=0.0,
                                     unreferenced_states=0.0, gain_updates=0.0)
    messages = {
        fx.TOPIC_JOINT_STATES: fx.joint_state_msg(JOINTS, x[0], x[1], x[3], t_ns),
        fx.TOPIC_COMMANDS: fx.command_msg(x[3], t_ns),
        fx.TOPIC_DIAGNOSTICS: diagnostics,
    }
    if k % CLOCK_EVERY == 0:
        times = [t_ns + j * 1_000_000 for j in range(CLOCK_EVERY)]
        messages[fx.TOPIC_CLOCK] = fx.clock_msg(t_ns)
        messages[fx.TOPIC_PERTURBATION] = fx.blocks_msg(fx.perturbation_blocks(times, rng.normal(size=(CLOCK_EVERY, 3))))
    if k % WINDOW_POINTS == 0:
        times = [t_ns + j * 1_000_000 for j in range(WINDOW_POINTS)]
        messages[fx.TOPIC_REFERENCE] = fx.reference_window_msg(JOINTS, times, *rng.normal(size=(3, WINDOW_POINTS, 3)))
    return messages


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="traffic", description=__doc__.strip().splitlines()[0])
    parser.add_argument("--steps", type=int, required=True)
    parser.add_argument("--rate", type=float, required=True, help="steps per wall second")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=60.0, help="wait for subscribers at most S seconds")
    args = parser.parse_args(argv)
    init_rclpy()
    node = rclpy.create_node("fxtsmc_traffic")
    publishers = {topic: node.create_publisher(kind, topic, fx.PUBLISHER_QOS) for topic, kind in TOPICS.items()}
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
    print(json.dumps({"steps": args.steps, "published": published_per_step_run(args.steps - 1),
                      "elapsed_s": elapsed}))
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
