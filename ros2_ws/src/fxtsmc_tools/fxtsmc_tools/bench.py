"""`make bench`: throughputs measured side by side in one run, each as a ratio to its floor.

1. The in-process closed loop against bare PyBullet stepping of the same robot (interleaved
   rounds, median). Floors: (a) `stepSimulation` alone; (b) the least a torque loop must do
   per step: set the torques, step, read the joint states.
2. The lockstep ROS graph (plant, trajectory, controller processes; one state and one command
   per step) against a bare DDS ping-pong between two processes (one round trip per step).
3. The recorder: throughput (messages/s, MB/s) recording the graph at its full rate, with its
   drop count; then 10 minutes of the graph's traffic at that rate (published by
   fxtsmc_tools.traffic, sped up), with the recorder's memory as the bag grows and the report's
   peak memory on that bag against a small one.
Writes bench.json beside the printout.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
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


RECORDED_GRAPH_S = 10.0  # sim seconds of the real graph, recorded (the report needs 9.6 s)
RECORDING_MINUTES = float(os.environ.get("FXTSMC_BENCH_RECORDING_MINUTES", "10"))  # of graph traffic
TRAFFIC_SPEEDUP = 3.0  # published this much faster than the graph runs (the bag is the same)


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def _run_measuring_peak_rss(argv: list[str], env: dict) -> tuple[float, str]:
    process = subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    output = process.stdout.read()
    _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(argv[:4])} failed with {process.returncode}")
    return usage.ru_maxrss / 1024, output.decode()


def _recorder_section(env: dict, workdir: Path) -> dict:
    from fxtsmc_tools.bag.storage import open_bag
    from fxtsmc_tools.bringup import BringupPlan, run_bringup
    from fxtsmc_tools.processes import ProcessGroup
    from fxtsmc_tools.traffic import TOPICS

    # (a) The real graph, recorded at its full rate.
    graph_bag = workdir / "graph"
    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=RECORDED_GRAPH_S,
                       control_rate_hz=RATE_HZ, physics_rate_hz=RATE_HZ, bag_dir=graph_bag)
    code, run = run_bringup(plan)
    if code != 0:
        raise RuntimeError(f"recorded bring-up failed: {run.get('error')}")
    bag = open_bag(str(graph_bag))
    expected = {topic: run["steps"] + 1 for topic in TOPICS}  # states 0..N and an answer to each
    counts = bag.counts
    graph = {
        "messages_per_s": sum(counts[t] for t in TOPICS) / run["run_wall_time_s"],
        "mb_per_s": bag.size_bytes / 1e6 / run["run_wall_time_s"],
        "dropped": sum(max(expected[t] - counts.get(t, 0), 0) for t in TOPICS),
        "steps_per_s": run["steps"] / run["run_wall_time_s"],
    }
    # (b) Ten minutes of that traffic; the recorder's memory sampled as the bag grows.
    steps = int(RECORDING_MINUTES * 60 * graph["steps_per_s"])
    big_bag = workdir / "ten_minutes"
    samples = []
    with ProcessGroup(env) as group:
        recorder = group.start("recorder", [sys.executable, "-m", "fxtsmc_tools.bag", "record", "-s", "mcap",
                                            "-o", str(big_bag), *TOPICS],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        traffic = subprocess.Popen([sys.executable, "-m", "fxtsmc_tools.traffic", "--steps", str(steps),
                                    "--rate", str(TRAFFIC_SPEEDUP * graph["steps_per_s"])],
                                   env=env, stdout=subprocess.PIPE, text=True)
        while traffic.poll() is None:  # (bytes of the bag on disk, recorder memory)
            written = sum(f.stat().st_size for f in big_bag.glob("*.mcap")) if big_bag.is_dir() else 0
            samples.append((written, _rss_mb(recorder.process.pid)))
            time.sleep(1.0)
        if traffic.returncode != 0:
            raise RuntimeError("the traffic publisher failed")
        time.sleep(1.0)
        group.stop(["recorder"])
    big = open_bag(str(big_bag))
    final_bytes = samples[-1][0]
    at_tenth = next(mb for written, mb in samples if written >= 0.1 * final_bytes)
    rss = [mb for _, mb in samples]
    report_cmd = [sys.executable, "-m", "fxtsmc_tools.report", "--json"]
    small_report_mb, _ = _run_measuring_peak_rss([*report_cmd, str(graph_bag)], env)
    big_report_mb, _ = _run_measuring_peak_rss([*report_cmd, str(big_bag)], env)
    return {
        "graph": graph,
        "ten_minutes": {
            "steps": steps, "messages": big.message_count, "bag_mb": big.size_bytes / 1e6,
            "dropped": sum(max(steps - big.counts.get(t, 0), 0) for t in TOPICS),
            "recorder_rss_mb_at_10_percent": at_tenth, "recorder_rss_mb_at_end": rss[-1],
            "recorder_rss_mb_peak": max(rss),
            "report_peak_rss_mb": big_report_mb,
        },
        "small_bag": {"messages": bag.message_count, "report_peak_rss_mb": small_report_mb},
    }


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
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-"))
    try:
        recorder = _recorder_section(env, workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    result["recorder"] = recorder
    graph, big, small = recorder["graph"], recorder["ten_minutes"], recorder["small_bag"]
    print(f"recorder on the lockstep graph ({RECORDED_GRAPH_S:g} s at {RATE_HZ:g} Hz, 6 topics)")
    print(f"  {graph['messages_per_s']:10.0f} messages/s  {graph['mb_per_s']:6.2f} MB/s  dropped {graph['dropped']}")
    print(f"recorder and report on {RECORDING_MINUTES:g} minutes of that traffic ({big['steps']} steps, "
          f"{big['messages']} messages, {big['bag_mb']:.0f} MB, published {TRAFFIC_SPEEDUP:g}x faster)")
    print(f"  dropped {big['dropped']}; recorder memory {big['recorder_rss_mb_at_10_percent']:.0f} MB at 10 % of "
          f"the bag, {big['recorder_rss_mb_at_end']:.0f} MB at the end (peak {big['recorder_rss_mb_peak']:.0f} MB)")
    print(f"  report peak memory {big['report_peak_rss_mb']:.0f} MB on it, {small['report_peak_rss_mb']:.0f} MB "
          f"on a {small['messages']}-message bag")
    Path("bench.json").write_text(json.dumps(result, indent=2) + "\n")
    print("wrote bench.json")
    return 0


if __name__ == "__main__":
    np.seterr(all="raise")
    sys.exit(main())
