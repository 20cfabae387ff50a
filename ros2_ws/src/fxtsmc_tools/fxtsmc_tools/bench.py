"""`make bench`: throughput of the in-process closed loop against bare PyBullet stepping of the
same robot, measured side by side in one run (interleaved rounds, median), as ratios.

Floors: (a) `stepSimulation` alone; (b) the least a torque loop must do per step:
set the torques, step, read the joint states. Writes bench.json beside the printout.
"""

from __future__ import annotations

import json
import platform
import statistics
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
    Path("bench.json").write_text(json.dumps(result, indent=2) + "\n")
    print("wrote bench.json")
    return 0


if __name__ == "__main__":
    np.seterr(all="raise")
    sys.exit(main())
