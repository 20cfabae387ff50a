"""`make bench` (`python benchmarks/bench.py`): throughputs measured side by side in one run, each as a ratio to its limit.

Every figure is the median of interleaved rounds (drift in machine load hits all alike); the
machine is shared, so compare ratios, not absolute rates, and across commits only bench.json
files from similar loads.

(a) The in-process closed loop (paper68, 3-DOF, control 1 kHz) against bare PyBullet stepping
    of the same robot at the same physics rate (1 kHz and 10 kHz), all in simulated seconds per
    wall second. Limits: (1) `stepSimulation` alone; (2) the physics I/O the loop's semantics
    need at every physics step (set the torques τ + τ_p − Dq̇, step, read the joint states for
    the next step's q̇), with no law, reference or τ_p computed.
(b) One law evaluation (`control_torque`, n = 3) against a numpy floor for the same n: the
    numpy calls a bit-exact evaluation of (4)-(9) cannot avoid, on preallocated (n,) arrays:
    tanh, log, exp for e and again for s, and the dot products e·e, ė·ė, s·s (9 calls).
(c) The lockstep ROS graph (plant, trajectory, controller processes; per control step one
    state to the controller, one command back, and off that path a clock tick to the
    trajectory node and the controller, the next step's reference, τ_p and diagnostics)
    against a bare DDS ping-pong between two processes with the same executor and, as the
    nodes, serialized messages (one round trip per exchange); also per DDS delivery (one
    message reaching one subscriber: the graph makes several per step, the ping-pong two per
    round trip), and 10 s of paper68 unrecorded.
(d) The recorder on the lockstep graph: messages/s recorded against the graph's message rate
    (its 6 topics × steps / wall time), with the drop count and the wall time of 10 s of paper68
    at 1 kHz; then minutes of that traffic (benchmarks/traffic.py, sped up) with the recorder's
    memory as the bag grows and the report's peak memory on that bag against a small one.
Writes bench.json beside the printout. Not installed: run from a source tree (`make bench`),
with the built packages on the path (`source env.sh`).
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

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_tools.closed_loop import run_closed_loop
from fxtsmc_sim.plant import PyBulletPlant, pybullet
from fxtsmc_robots.robots import ARM3_ROBOT
from fxtsmc_sim.scenarios import get_scenario

BENCHMARKS = Path(__file__).resolve().parent  # this folder: the other harnesses run as scripts

CONTROL_RATE_HZ = 1000.0
RATE_HZ = CONTROL_RATE_HZ  # the graph sections run control = physics = 1 kHz
PHYSICS_RATES_HZ = (1000.0, 10000.0)
SIM_S_PER_ROUND = 1.0
ROUNDS = 5
LAW_CALLS = 5000


def _bare_sim_s_per_wall_s(physics_rate_hz: float, *, with_io: bool) -> float:
    """Bare PyBullet on the paper68 arm: simulated seconds per wall second."""
    robot = get_scenario("paper68").robot
    n_steps = int(SIM_S_PER_ROUND * physics_rate_hz)
    with PyBulletPlant(urdf_path=robot.urdf_path, joint_names=robot.joint_names,
                       physics_rate_hz=physics_rate_hz, damping=robot.damping) as plant:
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
        return SIM_S_PER_ROUND / (time.perf_counter() - start)


def _closed_loop_sim_s_per_wall_s(physics_rate_hz: float) -> float:
    start = time.perf_counter()
    run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=CONTROL_RATE_HZ,
                    physics_rate_hz=physics_rate_hz, duration_s=SIM_S_PER_ROUND)
    return SIM_S_PER_ROUND / (time.perf_counter() - start)


def _law_us(rng: np.random.Generator) -> float:
    """µs per control_torque call with the paper's gains and limits, n = 3."""
    gains, limit = Gains(), np.asarray(ARM3_ROBOT.effort_limits, dtype=float)
    inputs = [rng.normal(size=(LAW_CALLS, 3)) * scale for scale in (0.01, 0.1, 0.01, 0.1)]
    rows = [[x[i] for x in inputs] for i in range(LAW_CALLS)]
    start = time.perf_counter()
    for q, q_dot, q_d, q_dot_d in rows:
        control_torque(q, q_dot, q_d, q_dot_d, gains, limit)
    return 1e6 * (time.perf_counter() - start) / LAW_CALLS


def _numpy_floor_us(rng: np.random.Generator) -> float:
    """µs for the 9 numpy calls a bit-exact law needs (see (b) above), n = 3, no Python glue."""
    x, y, out = rng.normal(size=3), np.abs(rng.normal(size=3)) + 0.1, np.empty(3)
    start = time.perf_counter()
    for _ in range(LAW_CALLS):
        np.tanh(x, out=out), np.log(y, out=out), np.exp(x, out=out)
        np.tanh(x, out=out), np.log(y, out=out), np.exp(x, out=out)
        x @ x, y @ y, x @ y
    return 1e6 * (time.perf_counter() - start) / LAW_CALLS


GRAPH_DURATION_S = 3.0  # lockstep at RATE_HZ: 3000 exchanges
PINGPONG_COUNT = 3000


def _nodes_executor() -> str:
    from fxtsmc_msgs_py.node_main import DEFAULT_EXECUTOR

    return os.environ.get("FXTSMC_EXECUTOR", DEFAULT_EXECUTOR)


def _pingpong_round_trips_per_s(env: dict) -> float:
    from fxtsmc_tools.processes import ProcessGroup

    module = [sys.executable, str(BENCHMARKS / "dds_pingpong.py")]
    executor = ["--executor", _nodes_executor()]  # the nodes' executor
    with ProcessGroup(env) as group:
        group.start("pong", [*module, "pong", *executor])
        ping = subprocess.run([*module, "ping", "--count", str(PINGPONG_COUNT), *executor], env=env,
                              capture_output=True,
                              text=True, timeout=300)
    if ping.returncode != 0:
        raise RuntimeError(f"ping-pong failed: {ping.stderr.strip()}")
    return json.loads(ping.stdout)["round_trips_per_s"]


def _lockstep_graph(duration_s: float = GRAPH_DURATION_S) -> dict:
    """An unrecorded lockstep run: steps/s and DDS deliveries per step."""
    from fxtsmc_tools.bringup import RECORDED_TOPICS, BringupPlan, run_bringup

    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=duration_s,
                       control_rate_hz=RATE_HZ, physics_rate_hz=RATE_HZ, bag_dir=None)
    code, result = run_bringup(plan)
    if code != 0:
        raise RuntimeError(f"bring-up failed: {result.get('error')}")
    # Every topic but /parameter_events carries one message per step to each subscriber.
    per_step = [t for t in RECORDED_TOPICS if t != "/parameter_events"]
    # Rate from the plant's start to the last answered state (start-up and discovery excluded).
    return {"steps_per_s": result["steps"] / result["run_wall_time_s"], "run_wall_time_s": result["run_wall_time_s"],
            "deliveries_per_step": sum(result["subscribers"][t] for t in per_step)}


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
    from traffic import TOPICS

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
    graph = {  # published: states 0..N and an answer to each, on every topic; recorded: in the bag
        "messages_per_s": sum(expected.values()) / run["run_wall_time_s"],
        "recorded_messages_per_s": sum(counts.get(t, 0) for t in TOPICS) / run["run_wall_time_s"],
        "run_wall_time_s": run["run_wall_time_s"],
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
        traffic_started = time.perf_counter()
        traffic = subprocess.Popen([sys.executable, str(BENCHMARKS / "traffic.py"), "--steps", str(steps),
                                    "--rate", str(TRAFFIC_SPEEDUP * graph["steps_per_s"])],
                                   env=env, stdout=subprocess.PIPE, text=True)
        while traffic.poll() is None:  # (bytes of the bag on disk, recorder memory)
            written = sum(f.stat().st_size for f in big_bag.glob("*.mcap")) if big_bag.is_dir() else 0
            samples.append((written, _rss_mb(recorder.process.pid)))
            time.sleep(1.0)
        traffic_wall_s = time.perf_counter() - traffic_started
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
            "recorded_messages_per_s": big.message_count / traffic_wall_s,
            "dropped": sum(max(steps - big.counts.get(t, 0), 0) for t in TOPICS),
            "recorder_rss_mb_at_10_percent": at_tenth, "recorder_rss_mb_at_end": rss[-1],
            "recorder_rss_mb_peak": max(rss),
            "report_peak_rss_mb": big_report_mb,
        },
        "small_bag": {"messages": bag.message_count, "report_peak_rss_mb": small_report_mb},
    }


def _in_process_section() -> dict:
    samples = {}
    for _ in range(ROUNDS):  # interleaved
        for rate in PHYSICS_RATES_HZ:
            for name, measure in (("closed_loop", lambda: _closed_loop_sim_s_per_wall_s(rate)),
                                  ("bare_step", lambda: _bare_sim_s_per_wall_s(rate, with_io=False)),
                                  ("bare_step_io", lambda: _bare_sim_s_per_wall_s(rate, with_io=True))):
                samples.setdefault(f"{name}@{rate:g}", []).append(measure())
    median = {key: statistics.median(values) for key, values in samples.items()}
    section = {}
    for rate in PHYSICS_RATES_HZ:
        loop, step, io = (median[f"{name}@{rate:g}"] for name in ("closed_loop", "bare_step", "bare_step_io"))
        section[f"physics_{rate:g}_hz"] = {
            "sim_s_per_wall_s": {"closed_loop": loop, "bare_step": step, "bare_step_io": io},
            "ratio_vs_bare_step": loop / step, "ratio_vs_bare_step_io": loop / io,
            "closed_loop_us_per_control_step": 1e6 / (loop * CONTROL_RATE_HZ),
            "bare_step_us_per_physics_step": 1e6 / (step * rate),
            "bare_step_io_us_per_physics_step": 1e6 / (io * rate),
        }
    return section


def _law_section() -> dict:
    rng = np.random.default_rng(0)
    law, floor = [], []
    for _ in range(ROUNDS):
        law.append(_law_us(rng))
        floor.append(_numpy_floor_us(rng))
    law_us, floor_us = statistics.median(law), statistics.median(floor)
    return {"n": 3, "law_us": law_us, "numpy_floor_us": floor_us, "ratio_floor_over_law": floor_us / law_us}


def main() -> int:
    result = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "load_average_at_start": os.getloadavg()},
        "setup": {"scenario": "paper68", "control_rate_hz": CONTROL_RATE_HZ,
                  "physics_rates_hz": PHYSICS_RATES_HZ,
                  "sim_s_per_round": SIM_S_PER_ROUND, "rounds": ROUNDS},
    }
    loop = result["in_process"] = _in_process_section()
    print(f"(a) in-process closed loop, paper68 (3-DOF), control {CONTROL_RATE_HZ:g} Hz; "
          "simulated s per wall s, "
          f"median of {ROUNDS} interleaved rounds of {SIM_S_PER_ROUND:g} sim s")
    for rate in PHYSICS_RATES_HZ:
        r = loop[f"physics_{rate:g}_hz"]
        v = r["sim_s_per_wall_s"]
        print(f"  physics {rate:g} Hz: closed loop {v['closed_loop']:7.2f}  "
              f"({r['closed_loop_us_per_control_step']:.1f} µs "
              f"per control step)")
        print(f"    limit 1, bare stepSimulation          {v['bare_step']:7.2f}   "
              f"ratio {r['ratio_vs_bare_step']:.3f}"
              f"   ({r['bare_step_us_per_physics_step']:.2f} µs per physics step)")
        print(f"    limit 2, set τ + step + read q, q̇     {v['bare_step_io']:7.2f}   "
              f"ratio {r['ratio_vs_bare_step_io']:.3f}"
              f"   ({r['bare_step_io_us_per_physics_step']:.2f} µs per physics step)")
    law = result["law"] = _law_section()
    print(f"(b) law evaluation, control_torque, n = {law['n']}: {law['law_us']:.1f} µs per call")
    print("    limit, numpy floor (tanh, log, exp for e and for s + 3 dot products on preallocated (n,) "
          f"arrays): "
          f"{law['numpy_floor_us']:.1f} µs   ratio floor/law {law['ratio_floor_over_law']:.3f}")

    from bench_ndof import SCENARIO_OF_N, measure_ndof_scaling

    ndof = measure_ndof_scaling()
    result["ndof"] = {str(n): row for n, row in ndof.items()}
    print("(e) in-process cost against n (control = physics = 1 kHz): closed loop, bare torque + step + "
          "read of the same robot, and the time outside PyBullet")
    for n, row in ndof.items():
        print(f"  n = {n} ({SCENARIO_OF_N[n]}): {row['closed_loop_steps_per_s']:7.0f} steps/s, bare "
              f"{row['bare_step_per_s']:7.0f} steps/s, outside PyBullet {row['law_us_per_step']:6.1f} µs/step")
    three, seven = ndof[3], ndof[7]
    print(f"  n = 3 -> 7: closed loop x{seven['closed_loop_steps_per_s'] / three['closed_loop_steps_per_s']:.2f}, "
          f"bare step x{seven['bare_step_per_s'] / three['bare_step_per_s']:.2f}, "
          f"outside PyBullet x{seven['law_us_per_step'] / three['law_us_per_step']:.2f}")

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.update(env)
    pingpong, runs = [], []
    for _ in range(2):  # interleaved
        pingpong.append(_pingpong_round_trips_per_s(env))
        runs.append(_lockstep_graph())
    pingpong = statistics.median(pingpong)
    graph = statistics.median([run["steps_per_s"] for run in runs])
    deliveries = runs[-1]["deliveries_per_step"]
    result["graph"] = {"lockstep_steps_per_s": graph, "sim_s_per_wall_s": graph / RATE_HZ,
                       "dds_pingpong_round_trips_per_s": pingpong, "ratio_vs_pingpong": graph / pingpong,
                       "deliveries_per_step": deliveries,
                       "deliveries_per_s": graph * deliveries, "pingpong_deliveries_per_s": 2 * pingpong,
                       "deliveries_ratio_vs_pingpong": graph * deliveries / (2 * pingpong),
                       "executor": _nodes_executor()}
    print(f"(c) lockstep ROS graph (3 processes, paper68, {RATE_HZ:g} Hz, {GRAPH_DURATION_S:g} s after "
          f"start-up, executor {_nodes_executor()}), median of 2 interleaved rounds")
    print(f"  lockstep graph                      {graph:10.0f} steps/s  "
          f"({graph / RATE_HZ:.2f} sim s per wall s)")
    print(f"  limit, bare DDS ping-pong (2 processes, same executor, serialized, {PINGPONG_COUNT} round trips) "
          f"{pingpong:.0f} round trips/s   ratio {graph / pingpong:.3f}")
    print(f"  per DDS delivery (a message reaching one subscriber): the graph makes {deliveries} per step, "
          f"{graph * deliveries:.0f}/s; the ping-pong 2 per round trip, {2 * pingpong:.0f}/s   "
          f"ratio {graph * deliveries / (2 * pingpong):.3f}")
    unrecorded = result["graph"]["ten_s_unrecorded"] = _lockstep_graph(RECORDED_GRAPH_S)
    print(f"  {RECORDED_GRAPH_S:g} s of paper68 at {RATE_HZ:g} Hz through the graph, not recorded: "
          f"{unrecorded['run_wall_time_s']:.1f} s wall (target < {RECORDED_GRAPH_S:g} s)")
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-"))
    try:
        recorder = _recorder_section(env, workdir)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    result["recorder"] = recorder
    graph, big, small = recorder["graph"], recorder["ten_minutes"], recorder["small_bag"]
    print(f"(d) recorder on the lockstep graph ({RECORDED_GRAPH_S:g} s of paper68 at {RATE_HZ:g} Hz, "
          "6 topics)")
    print(f"  recorded {graph['recorded_messages_per_s']:8.0f} messages/s  {graph['mb_per_s']:6.2f} MB/s  "
          f"dropped {graph['dropped']}")
    print(f"  limit, the graph's message rate {graph['messages_per_s']:8.0f} messages/s (lockstep: the "
          "recorder cannot fall behind without dropping)   "
          f"ratio {graph['recorded_messages_per_s'] / graph['messages_per_s']:.3f}")
    print(f"  10 s of paper68 at 1 kHz through the recorded graph: {graph['run_wall_time_s']:.1f} s wall "
          f"(target < 10 s; {RECORDED_GRAPH_S / graph['run_wall_time_s']:.2f} sim s per wall s)")
    print(f"recorder and report on {RECORDING_MINUTES:g} minutes of that traffic ({big['steps']} steps, "
          f"{big['messages']} messages, {big['bag_mb']:.0f} MB, published {TRAFFIC_SPEEDUP:g}x faster)")
    recorded = big["recorded_messages_per_s"]
    print(f"  recorded {recorded:8.0f} messages/s against the graph's {graph['messages_per_s']:.0f}: "
          f"ratio {recorded / graph['messages_per_s']:.2f}")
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
