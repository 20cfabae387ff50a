"""How the in-process cost grows with the number of joints: arm3 (n = 3) against iiwa7 (n = 7).

`measure_ndof_scaling()` measures both robots side by side in one call, by the method of
bench.py: the in-process closed loop (control = physics = RATE_HZ) and bare PyBullet
stepping of the same robot (set the torques, step, read the joint states), in interleaved
rounds, medians; the time per step spent outside PyBullet (the law, the reference, the
perturbation and the tape) is 1/closed_loop − 1/bare_step. Self-contained: bench.py wires it in.

    python benchmarks/bench_ndof.py       # prints the table and the JSON
"""

from __future__ import annotations

import json
import statistics
import sys
import time

from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.plant import PyBulletPlant, pybullet
from fxtsmc_sim.scenarios import get_scenario

RATE_HZ = 1000.0
DURATION_S = 2.0
ROUNDS = 5
SCENARIO_OF_N = {3: "paper68", 7: "iiwa7"}  # arm3, iiwa7


def _bare_step_io_per_s(scenario_name: str, n_steps: int) -> float:
    """Torque + stepSimulation + joint-state read, the least a torque loop does per step."""
    scenario = get_scenario(scenario_name)
    robot = scenario.robot
    with PyBulletPlant.of_robot(robot, RATE_HZ) as plant:
        plant.reset(scenario.q0, scenario.q_dot0)
        body, joints, cid = plant._body, plant._joints, plant._client
        forces = [0.0] * len(joints)
        start = time.perf_counter()
        for _ in range(n_steps):
            pybullet.setJointMotorControlArray(body, joints, pybullet.TORQUE_CONTROL, forces=forces,
                                               physicsClientId=cid)
            pybullet.stepSimulation(physicsClientId=cid)
            pybullet.getJointStates(body, joints, physicsClientId=cid)
        return n_steps / (time.perf_counter() - start)


def _closed_loop_steps_per_s(scenario_name: str, n_steps: int) -> float:
    start = time.perf_counter()
    run_closed_loop(scenario=get_scenario(scenario_name), control_rate_hz=RATE_HZ, physics_rate_hz=RATE_HZ,
                    duration_s=n_steps / RATE_HZ)
    return n_steps / (time.perf_counter() - start)


def measure_ndof_scaling(rounds: int = ROUNDS, duration_s: float = DURATION_S) -> dict:
    """{n: {"closed_loop_steps_per_s", "law_us_per_step", "bare_step_per_s"}} for n = 3 and 7.

    Medians over `rounds` interleaved rounds of duration_s · RATE_HZ steps each (both robots in
    every round, so drift in machine load hits both alike); bare_step_per_s is torque + step +
    read; law_us_per_step = 1e6 (1/closed_loop − 1/bare_step), µs.
    """
    n_steps = int(round(duration_s * RATE_HZ))
    samples = {n: {"closed_loop": [], "bare": []} for n in SCENARIO_OF_N}
    for _ in range(rounds):
        for n, name in SCENARIO_OF_N.items():
            samples[n]["closed_loop"].append(_closed_loop_steps_per_s(name, n_steps))
            samples[n]["bare"].append(_bare_step_io_per_s(name, n_steps))
    result = {}
    for n, measured in samples.items():
        loop, bare = statistics.median(measured["closed_loop"]), statistics.median(measured["bare"])
        result[n] = {"closed_loop_steps_per_s": loop, "law_us_per_step": 1e6 * (1.0 / loop - 1.0 / bare),
                     "bare_step_per_s": bare}
    return result


def main() -> int:
    result = measure_ndof_scaling()
    print(f"in-process cost against n ({RATE_HZ:g} Hz, median of {ROUNDS} interleaved rounds of "
          f"{int(DURATION_S * RATE_HZ)} steps)")
    print(f"  {'n':>2s} {'scenario':<9s} {'closed loop [steps/s]':>22s} {'bare step [steps/s]':>20s} "
          f"{'outside PyBullet [µs/step]':>27s}")
    for n, row in result.items():
        print(f"  {n:>2d} {SCENARIO_OF_N[n]:<9s} {row['closed_loop_steps_per_s']:22.0f} "
              f"{row['bare_step_per_s']:20.0f} {row['law_us_per_step']:27.1f}")
    print(json.dumps({str(n): row for n, row in result.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
