"""`make bench`: throughputs measured side by side in one run, each as a ratio to its floor.

1. The in-process closed loop against bare PyBullet stepping of the same robot (interleaved
   rounds, median). Floors: (a) `stepSimulation` alone; (b) the least a torque loop must do
   per step: set the torques, step, read the joint states.
2. The lockstep ROS graph (plant, trajectory, controller processes; one state and one command
   per step) against a bare DDS ping-pong between two processes (one round trip per step).
Writes bench.json beside the printout.
"""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from fxtsmc_sim.closed_loop import run_closed_loop
from fxtsmc_sim.plant import PyBulletPlant, pybullet
from fxtsmc_sim.scenarios import get_scenario

RATE_HZ = 1000.0
DURATION_S = 2.0
ROUNDS = 5


def _bare_pybullet_steps_per_s(n_steps: int, *, with_io: bool) -> float:
    robot = get_scenario("paper68").robot
    with PyBulletPlant(urdf_path=robot.urdf_path, joint_names=robot.joint_names, physics_rate_hz=RATE_HZ,
                       damping=robot.damping) as plant:
        body, joints, cid = plant._body, plant._joints, plant._client
        forces = [0.0] * len(joints)
        start = time.perf_counter()
        for _ in range(n_steps):
            if with_io:
                pybullet.setJointMotorControlArray(body, joints, pybullet.TORQUE_CONTROL, forces=forces,
                                                   physicsClientId=cid)
            pybullet.stepSimulation(physicsClientId=cid)
            if with_io:
                pybullet.getJointStates(body, joints, physicsClientId=cid)
        return n_steps / (time.perf_counter() - start)


def _closed_loop_steps_per_s(n_steps: int) -> float:
    start = time.perf_counter()
    run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=RATE_HZ, physics_rate_hz=RATE_HZ,
                    duration_s=n_steps / RATE_HZ)
    return n_steps / (time.perf_counter() - start)


GRAPH_DURATION_S = 3.0  # lockstep at RATE_HZ: 3000 exchanges
PINGPONG_COUNT = 3000


def _pingpong_round_trips_per_s(env: dict) -> float:
    from fxtsmc_tools.processes import ProcessGroup

    module = [sys.executable, "-m", "fxtsmc_tools.dds_pingpong"]
    with ProcessGroup(env) as group:
        group.start("pong", [*module, "pong"])
        ping = subprocess.run([*module, "ping", "--count", str(PINGPONG_COUNT)], env=env, capture_output=True,
                              text=True, timeout=300)
    if ping.returncode != 0:
        raise RuntimeError(f"ping-pong failed: {ping.stderr.strip()}")
    return json.loads(ping.stdout)["round_trips_per_s"]


def _lockstep_graph_steps_per_s() -> float:
    from fxtsmc_tools.bringup import BringupPlan, run_bringup

    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=GRAPH_DURATION_S,
                       control_rate_hz=RATE_HZ, physics_rate_hz=RATE_HZ, bag_dir=None)
    code, result = run_bringup(plan)
    if code != 0:
        raise RuntimeError(f"bring-up failed: {result.get('error')}")
    # From the plant's start to the last answered state (start-up and discovery excluded).
    return result["steps"] / result["run_wall_time_s"]


def main() -> int:
    n_steps = int(DURATION_S * RATE_HZ)
    samples = {"closed_loop": [], "bare_step": [], "bare_step_io": []}
    for _ in range(ROUNDS):  # interleaved, so drift in machine load hits all alike
        samples["closed_loop"].append(_closed_loop_steps_per_s(n_steps))
        samples["bare_step"].append(_bare_pybullet_steps_per_s(n_steps, with_io=False))
        samples["bare_step_io"].append(_bare_pybullet_steps_per_s(n_steps, with_io=True))
    median = {name: statistics.median(values) for name, values in samples.items()}
    result = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine()},
        "setup": {"scenario": "paper68", "rate_hz": RATE_HZ, "steps_per_round": n_steps, "rounds": ROUNDS},
        "steps_per_s": median,
        "ratios": {
            "closed_loop_vs_bare_step": median["closed_loop"] / median["bare_step"],
            "closed_loop_vs_bare_step_io": median["closed_loop"] / median["bare_step_io"],
        },
        "law_us_per_step_estimate": 1e6 * (1 / median["closed_loop"] - 1 / median["bare_step_io"]),
    }
    print(f"in-process closed loop (paper68, 3-DOF, {RATE_HZ:g} Hz), median of {ROUNDS} interleaved rounds "
          f"of {n_steps} steps")
    print(f"  closed loop                         {median['closed_loop']:10.0f} steps/s")
    print(f"  bare PyBullet: stepSimulation only  {median['bare_step']:10.0f} steps/s   "
          f"ratio {result['ratios']['closed_loop_vs_bare_step']:.3f}")
    print(f"  bare PyBullet: torque + step + read {median['bare_step_io']:10.0f} steps/s   "
          f"ratio {result['ratios']['closed_loop_vs_bare_step_io']:.3f}")
    print(f"  time per step spent outside PyBullet: {result['law_us_per_step_estimate']:.1f} µs")

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.update(env)
    pingpong = _pingpong_round_trips_per_s(env)
    graph = _lockstep_graph_steps_per_s()
    result["steps_per_s"].update(lockstep_graph=graph, dds_pingpong_round_trips=pingpong)
    result["ratios"]["lockstep_graph_vs_dds_pingpong"] = graph / pingpong
    print(f"lockstep ROS graph (3 processes, paper68, {RATE_HZ:g} Hz, {GRAPH_DURATION_S:g} s after start-up) "
          f"vs bare DDS ping-pong (2 processes, {PINGPONG_COUNT} round trips)")
    print(f"  lockstep graph                      {graph:10.0f} steps/s")
    print(f"  DDS ping-pong                       {pingpong:10.0f} round trips/s   "
          f"ratio {result['ratios']['lockstep_graph_vs_dds_pingpong']:.3f}")
    Path("bench.json").write_text(json.dumps(result, indent=2) + "\n")
    print("wrote bench.json")
    return 0


if __name__ == "__main__":
    np.seterr(all="raise")
    sys.exit(main())
