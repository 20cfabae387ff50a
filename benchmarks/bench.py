"""`make bench` (`python benchmarks/bench.py`): throughputs measured side by side in one run, each as a ratio to its limit.

Every figure is the median of interleaved rounds (drift in machine load hits all alike); the
machine is shared, so compare ratios, not absolute rates, and across commits only bench.json
files from similar loads. Every run of the graph is the user's own command, `fxtsmc bringup
... --json` as a subprocess (benchmarks/bringup_command.py), and each graph figure is printed
twice: over the steady window (`run_wall_time_s`: the plant's start call to the controller's
last answer) and over the command as a whole (process start to exit, start-up and shut-down
included), the latter being what a user waits for.

(a) The in-process closed loop (paper68, 3-DOF, control 1 kHz) against bare PyBullet stepping
    of the same robot at the same physics rate (1 kHz and 10 kHz), all in simulated seconds per
    wall second. Limits: (1) `stepSimulation` alone; (2) the physics I/O the loop's semantics
    need at every physics step (set the torques τ + τ_p − Dq̇, step, read the joint states for
    the next step's q̇), with no law, reference or τ_p computed. Ratios without a target (the
    old ≥ 0.5 × bare stepSimulation is retired: the loop's own I/O caps it at 0.43-0.47).
(b) One law evaluation (`control_torque`, n = 3) against a numpy floor for the same n: the
    numpy calls a bit-exact evaluation of (4)-(9) cannot avoid, on preallocated (n,) arrays:
    tanh, log, exp for e and again for s, and the dot products e·e, ė·ė, s·s (9 calls).
(e) The cost per step against n, n = 3 (paper68) and n = 7 (iiwa7), control = physics = 1 kHz:
    in-process (benchmarks/bench_ndof.py), printed after (b); through the graph (the unrecorded
    runs of (c), steady window), printed after (c).
(c) The lockstep ROS graph, 10 s of paper68, control 1 kHz, with the three nodes composed in one
    process (bring-up's default) and with a process per node (--separate), in interleaved rounds
    with a bare DDS ping-pong (benchmarks/dds_pingpong.py: two processes, the nodes' executor,
    serialized Float64MultiArray, one round trip per exchange), the limit the targets use; and
    the same ping-pong with both nodes in one process, the floor of the composed graph.
    Physics 1 kHz: graph steps/s against ping-pong round trips/s, target ≥ 0.7; per DDS delivery
    too (deliveries per step counted from a recorded run's bag and the unrecorded run's
    subscribers). Physics 10 kHz (the demo's rates): graph step time against the ping-pong
    round trip + (a)'s in-process control step at physics 10 kHz + 100 µs, target step ≤ sum.
(f) Start-up of the demo's command (1 kHz / 10 kHz), recorded and not: process start to the
    first control step, bring-up's `startup_s` (a labelled fallback while its --json has none),
    target ≤ 1.5 s.
(g) The demo's own run: 10 s of paper68 recorded at 1 kHz / 10 kHz, start-up included (the
    command's wall time and bring-up's printed wall_time_s), target < 10 s; `make demo` in all
    (build done, bags and figures it writes removed afterwards), target < 20 s.
(h) The gap between the bench's steady 1 kHz / 1 kHz unrecorded figure and what the demo's
    run gives over its whole wall time (1 kHz / 10 kHz, recorded, steps over bring-up's
    wall_time_s, start-up and shut-down included; until issue 16 the progress line divided
    by about that): the runs side by side and the factor each difference accounts for.
(d) The recorder on the lockstep graph: messages/s recorded against the graph's message rate
    (its 6 topics as the graph publishes them, traffic.published_per_step_run, over the steady
    window), with the drop count, on the recorded 1 kHz / 1 kHz run of
    (c); then minutes of that traffic (benchmarks/traffic.py, sped up) with the recorder's
    memory as the bag grows and the report's peak memory on that bag against a small one.
(i) Free-running (issue 17): `fxtsmc bringup --mode free --real-time-factor F` for FREE_S of
    paper68, control 1 kHz, physics 10 kHz, recorded, at real time composed and separate and at
    half real time composed, in interleaved rounds with the machine's floor (an empty Python
    loop sleeping to 1 kHz deadlines): the plant's own figures (real-time factor achieved, late
    ticks and the latest, late commands, watchdog trips, command latency p50/p99/p99.9/max)
    against the targets, the latency against the delay study's budget, and the position RMSE
    over [2, 10] s and the settling time against the lockstep run's of (c). The composed run at
    real time of the last round is kept as free_run.json (the delay study's `--jitter` file).
(j) The pinned arithmetic's cost (docs/portable_numbers.md; benchmarks/bench_arithmetic.py): the
    law's µs per call and the in-process loop's control steps/s, pinned and with the machine's own
    kernels, each a process of its own (both are read at process start), interleaved, medians.
Printed in the order a, b, e, j, c, e, f, g, h, d, i. Writes bench.json beside the printout. Not installed: run from a source tree (`make bench`),
with the built packages on the path (`source env.sh`). Fewer rounds for a quick look:
FXTSMC_BENCH_ROUNDS (a, b, e; 5), FXTSMC_BENCH_GRAPH_ROUNDS (c, e, f, g, h; 3),
FXTSMC_BENCH_DEMO_RUNS (`make demo`; 1), FXTSMC_BENCH_RECORDING_MINUTES (d; 10, at least the steps
of one graph run), FXTSMC_BENCH_FREE_ROUNDS (i; 3). FXTSMC_BENCH_ONLY=free runs (i) alone (with
one lockstep run for its RMSE reference); FXTSMC_BENCH_ONLY=arithmetic runs (j) alone;
FXTSMC_BENCH_ONLY=viewers runs (k) alone (benchmarks/bench_viewers.py: the recorded lockstep graph
with /tf at 100 Hz and off, steps/s and the bag's size per sim second).
(l) Intra-process delivery in the composed graph on and off, against the in-process loop, lockstep
and free-running at real time (benchmarks/bench_intra_process.py), printed last;
FXTSMC_BENCH_ONLY=intra runs it alone.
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
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.plant import PyBulletPlant, pybullet
from fxtsmc_robots.robots import ARM3_ROBOT
from fxtsmc_sim.scenarios import get_scenario

BENCHMARKS = Path(__file__).resolve().parent  # this folder: the other harnesses run as scripts

CONTROL_RATE_HZ = 1000.0
PHYSICS_RATES_HZ = (1000.0, 10000.0)
SIM_S_PER_ROUND = 1.0
ROUNDS = int(os.environ.get("FXTSMC_BENCH_ROUNDS", "5"))
LAW_CALLS = 5000


def _bare_sim_s_per_wall_s(physics_rate_hz: float, *, with_io: bool) -> float:
    """Bare PyBullet on the paper68 arm: simulated seconds per wall second."""
    robot = get_scenario("paper68").robot
    n_steps = int(SIM_S_PER_ROUND * physics_rate_hz)
    with PyBulletPlant.of_robot(robot, physics_rate_hz) as plant:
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


PINGPONG_COUNT = 3000
GRAPH_S = 10.0  # sim seconds of every graph run: the demo's 10 s (the CLI's runs cover 9.6 s at least)
GRAPH_ROUNDS = int(os.environ.get("FXTSMC_BENCH_GRAPH_ROUNDS", "3"))
DEMO_RUNS = int(os.environ.get("FXTSMC_BENCH_DEMO_RUNS", "1"))
# The graph runs of one round, control 1 kHz in all: name -> (scenario, physics rate Hz, recorded,
# a process per node); the others are bring-up's default, the three nodes composed in one process.
GRAPH_RUNS = {
    "1k/1k": ("paper68", 1000.0, False, False),
    "1k/10k": ("paper68", 10000.0, False, False),
    "1k/1k rec": ("paper68", 1000.0, True, False),
    "1k/10k rec": ("paper68", 10000.0, True, False),  # what `make demo` runs
    "iiwa7 1k/1k": ("iiwa7", 1000.0, False, False),
    "1k/1k sep": ("paper68", 1000.0, False, True),
    "1k/10k sep": ("paper68", 10000.0, False, True),
    "iiwa7 1k/1k sep": ("iiwa7", 1000.0, False, True),
}
DEMO_RUN = "1k/10k rec"
LAYOUTS = {"composed": "", "separate": " sep"}  # the run names' suffix of each
PINGPONG_RATIO_TARGET = 0.7  # graph steps/s over ping-pong round trips/s at physics 1 kHz
STEP_SLACK_US = 100.0  # at physics 10 kHz: graph step ≤ round trip + in-process step + this
STARTUP_TARGET_S = 1.5
DEMO_WALL_TARGET_S = 10.0
MAKE_DEMO_TARGET_S = 20.0
REPOSITORY = BENCHMARKS.parent


def _nodes_executor() -> str:
    from fxtsmc_node.node_main import DEFAULT_EXECUTOR

    return os.environ.get("FXTSMC_EXECUTOR", DEFAULT_EXECUTOR)


def _pingpong_round_trips_per_s(env: dict, one_process: bool = False) -> float:
    """Round trips/s of the bare ping-pong: two processes, or (one_process) both nodes in one
    process under one executor, the floor of nodes composed in one process."""
    from fxtsmc_bringup.processes import ProcessGroup

    module = [sys.executable, str(BENCHMARKS / "dds_pingpong.py")]
    executor = ["--executor", _nodes_executor()]  # the nodes' executor
    with ProcessGroup(env) as group:
        if not one_process:
            group.start("pong", [*module, "pong", *executor])
        ping = subprocess.run([*module, "both" if one_process else "ping", "--count", str(PINGPONG_COUNT),
                               *executor], env=env, capture_output=True, text=True, timeout=300)
    if ping.returncode != 0:
        raise RuntimeError(f"ping-pong failed: {ping.stderr.strip()}")
    return json.loads(ping.stdout)["round_trips_per_s"]


def _graph_run(name: str, env: dict, bag_dir: Path | None) -> dict:
    """One `fxtsmc bringup ... --json` run of GRAPH_RUNS[name]: its result dict, with the
    figures the bench compares under "figures"."""
    from bringup_command import bringup_argv, run_bringup_command

    scenario, physics_rate_hz, _, separate = GRAPH_RUNS[name]
    run = run_bringup_command(bringup_argv(scenario, CONTROL_RATE_HZ, physics_rate_hz, GRAPH_S, bag_dir, separate),
                              env)
    steps, command = run["steps"], run["command"]
    run["figures"] = {
        "steady_steps_per_s": steps / run["run_wall_time_s"],  # the plant's start call to the last answer
        "in_all_steps_per_s": steps / run["wall_time_s"],  # over bring-up's wall time, start-up included
        "command_steps_per_s": steps / command["wall_s"],  # process start to exit
        "run_wall_time_s": run["run_wall_time_s"], "wall_time_s": run["wall_time_s"],
        "command_wall_s": command["wall_s"], "startup_s": command["startup_s"],
        "shutdown_s": command["shutdown_s"],
    }
    return run


def _graph_rounds(env: dict, workdir: Path) -> dict:
    """GRAPH_ROUNDS interleaved rounds of the ping-pong and every GRAPH_RUNS run (the order of
    the runs rotated each round); {name: {"median", "rounds", "last_run"}}: the medians of each
    figure, every round's figures, and the last run's result dict (its bag kept, if recorded)."""
    pingpong, pingpong_one, samples, last = [], [], {name: [] for name in GRAPH_RUNS}, {}
    names = list(GRAPH_RUNS)
    for k in range(GRAPH_ROUNDS):
        pingpong.append(_pingpong_round_trips_per_s(env))
        pingpong_one.append(_pingpong_round_trips_per_s(env, one_process=True))
        for name in names[k % len(names):] + names[:k % len(names)]:
            recorded = GRAPH_RUNS[name][2]
            bag_dir = workdir / f"{name.replace('/', '_').replace(' ', '_')}-{k}" if recorded else None
            last[name] = _graph_run(name, env, bag_dir)
            samples[name].append(last[name]["figures"])
            print(f"    round {k + 1}/{GRAPH_ROUNDS} {name:12s} steady {last[name]['figures']['steady_steps_per_s']:5.0f}"
                  f" steps/s, command {last[name]['figures']['command_wall_s']:5.1f} s", flush=True)
    sources = {run["command"]["startup_source"] for run in last.values()}

    def median(rows: list[dict], key: str) -> float | None:
        values = [row[key] for row in rows if row[key] is not None]
        return statistics.median(values) if values else None

    runs = {name: {"median": {key: median(rows, key) for key in rows[0]}, "rounds": rows, "last_run": last[name]}
            for name, rows in samples.items()}
    return {"pingpong_round_trips_per_s": statistics.median(pingpong), "pingpong_rounds": pingpong,
            "pingpong_one_process_round_trips_per_s": statistics.median(pingpong_one),
            "pingpong_one_process_rounds": pingpong_one,
            "executor": _nodes_executor(), "runs": runs,
            "startup_source": "bring-up" if sources == {"bring-up"} else "fallback"}


def _deliveries_per_step(unrecorded: dict, recorded: dict) -> float:
    """DDS deliveries (a message reaching one subscriber) per step of the unrecorded graph: the
    messages per topic in the recorded run's bag times the unrecorded run's subscribers."""
    from fxtsmc_bag.storage import open_bag

    counts = open_bag(recorded["bag"]).counts
    return sum(counts.get(topic, 0) * subscribers for topic, subscribers in unrecorded["subscribers"].items()
               ) / recorded["steps"]


def _make_demo(env: dict) -> dict:
    """`make demo` as a subprocess, timed; the bag folders it writes are removed again."""
    bags = REPOSITORY / "bags"
    before = set(bags.iterdir()) if bags.is_dir() else set()
    started = time.perf_counter()
    demo = subprocess.run(["make", "demo"], cwd=REPOSITORY, env=env, capture_output=True, text=True, timeout=600)
    wall_s = time.perf_counter() - started
    for made in (set(bags.iterdir()) if bags.is_dir() else set()) - before:
        shutil.rmtree(made, ignore_errors=True)
    if demo.returncode != 0:
        raise RuntimeError(f"make demo exited with {demo.returncode}: {demo.stderr.strip()[-500:]}")
    return {"wall_s": wall_s}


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


def _recorder_section(env: dict, run: dict) -> dict:
    """(d) on `run`, a recorded lockstep run's result dict (its bag kept)."""
    from fxtsmc_bag.storage import open_bag
    from fxtsmc_bringup.processes import ProcessGroup
    from traffic import TOPICS, published_per_step_run

    # (a) The real graph, recorded at its full rate.
    graph_bag = Path(run["bag"])
    bag = open_bag(str(graph_bag))
    expected = published_per_step_run(run["steps"])  # states 0..N and an answer to each
    counts = bag.counts
    graph = {  # published (the graph's rule, traffic.py's too); recorded: in the bag
        "messages_per_s": sum(expected.values()) / run["run_wall_time_s"],
        "recorded_messages_per_s": sum(counts.get(t, 0) for t in TOPICS) / run["run_wall_time_s"],
        "run_wall_time_s": run["run_wall_time_s"], "command_wall_s": run["command"]["wall_s"],
        "mb_per_s": bag.size_bytes / 1e6 / run["run_wall_time_s"],
        "dropped": sum(max(expected[t] - counts.get(t, 0), 0) for t in TOPICS),
        "steps_per_s": run["steps"] / run["run_wall_time_s"],
    }
    # (b) Ten minutes of that traffic; the recorder's memory sampled as the bag grows.
    # at least the run's own steps: the report needs the metric windows (9.6 s) of sim time
    steps = max(int(RECORDING_MINUTES * 60 * graph["steps_per_s"]), run["steps"])
    big_bag = graph_bag.parent / "ten_minutes"
    samples = []
    with ProcessGroup(env) as group:
        recorder = group.start("recorder", [sys.executable, "-m", "fxtsmc_bag", "record", "-s", "mcap",
                                            "-o", str(big_bag), *TOPICS],
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        traffic_started = time.perf_counter()
        traffic = subprocess.Popen([sys.executable, str(BENCHMARKS / "traffic.py"), "--steps", str(steps),
                                    "--rate", str(TRAFFIC_SPEEDUP * graph["steps_per_s"])],
                                   env=env, stdout=subprocess.PIPE, text=True)
        published = []
        while traffic.poll() is None:  # (bytes of the bag on disk, recorder memory)
            written = sum(f.stat().st_size for f in big_bag.glob("*.mcap")) if big_bag.is_dir() else 0
            samples.append((written, _rss_mb(recorder.process.pid)))
            time.sleep(1.0)
        traffic_wall_s = time.perf_counter() - traffic_started
        if traffic.returncode != 0:
            raise RuntimeError("the traffic publisher failed")
        published = json.loads(traffic.stdout.read())["published"]
        traffic.stdout.close()
        time.sleep(1.0)
        group.stop(["recorder"])
    big = open_bag(str(big_bag))
    final_bytes = samples[-1][0]
    at_tenth = next(mb for written, mb in samples if written >= 0.1 * final_bytes)
    rss = [mb for _, mb in samples]
    report_cmd = [sys.executable, "-m", "fxtsmc_tools.cli", "report", "--json"]
    small_report_mb, _ = _run_measuring_peak_rss([*report_cmd, str(graph_bag)], env)
    big_report_mb, _ = _run_measuring_peak_rss([*report_cmd, str(big_bag)], env)
    return {
        "graph": graph,
        "ten_minutes": {
            "steps": steps, "messages": big.message_count, "bag_mb": big.size_bytes / 1e6,
            "recorded_messages_per_s": big.message_count / traffic_wall_s,
            "dropped": sum(max(published[t] - big.counts.get(t, 0), 0) for t in TOPICS),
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


def _target(met: bool, by: str) -> str:
    return "met" if met else f"**not met**, {by}"


def _print_graph(result: dict) -> None:
    """(c), (e) through the graph, (f), (g), (h) from result["graph"] and result["in_process"]."""
    graph = result["graph"]
    runs = {name: run["median"] for name, run in graph["runs"].items()}
    rt_per_s, rt_one_per_s = graph["pingpong_round_trips_per_s"], graph["pingpong_one_process_round_trips_per_s"]
    print(f"(c) lockstep ROS graph, `fxtsmc bringup --json` (executor {graph['executor']}), {GRAPH_S:g} s of "
          f"paper68, control {CONTROL_RATE_HZ:g} Hz, median of {GRAPH_ROUNDS} interleaved rounds; steady = "
          "run_wall_time_s (start call to last answer), command = process start to exit")
    print(f"  limit, bare DDS ping-pong (2 processes, same executor, serialized Float64MultiArray, {PINGPONG_COUNT} "
          f"round trips): {rt_per_s:.0f} round trips/s; the same with both nodes in one process: "
          f"{rt_one_per_s:.0f} round trips/s")
    for layout, suffix in LAYOUTS.items():
        c, t = graph[layout]["physics_1k"], graph[layout]["physics_10k"]
        one, ten = runs[f"1k/1k{suffix}"], runs[f"1k/10k{suffix}"]
        what = "the three nodes in one process (default)" if layout == "composed" else "a process per node (--separate)"
        print(f"  {what}:")
        print(f"    physics 1 kHz, not recorded: steady {c['steps_per_s']:6.0f} steps/s; the command as a whole "
              f"{one['command_steps_per_s']:.0f} steps/s ({one['command_wall_s']:.1f} s)")
        print(f"      ratio to the 2-process ping-pong {c['ratio_vs_pingpong']:.3f} (target ≥ {PINGPONG_RATIO_TARGET}: "
              f"{_target(c['ratio_vs_pingpong'] >= PINGPONG_RATIO_TARGET, f'{PINGPONG_RATIO_TARGET / c["ratio_vs_pingpong"]:.2f}x short')}); "
              f"to the one-process ping-pong {c['ratio_vs_one_process_pingpong']:.3f}")
        print(f"      per DDS delivery (a message reaching one subscriber): {c['deliveries_per_step']:.2f} per step, "
              f"{c['deliveries_per_s']:.0f}/s; the ping-pong 2 per round trip, {2 * rt_per_s:.0f}/s   "
              f"ratio {c['deliveries_ratio_vs_pingpong']:.3f}")
        print(f"    physics 10 kHz, not recorded: steady {ten['steady_steps_per_s']:6.0f} steps/s; the command as a "
              f"whole {ten['command_steps_per_s']:.0f} steps/s ({ten['command_wall_s']:.1f} s)")
        print(f"      graph step {t['step_us']:.0f} µs against ping-pong round trip {t['round_trip_us']:.0f} µs + "
              f"in-process step (a) {t['in_process_step_us']:.0f} µs + {STEP_SLACK_US:g} µs = {t['limit_us']:.0f} µs   "
              f"margin {t['margin_us']:+.0f} µs (target step ≤ sum: "
              f"{_target(t['margin_us'] >= 0, f'{-t['margin_us']:.0f} µs over')})")
        e = graph[layout]["ndof"]
        print(f"    (e) through the graph (control = physics = 1 kHz, not recorded, steady window): "
              + ", ".join(f"n = {n} ({row['scenario']}) {row['steps_per_s']:.0f} steps/s, {row['us_per_step']:.0f} "
                          "µs/step" for n, row in e.items() if n != "3_to_7"))
        print(f"      n = 3 -> 7: graph µs per step x{e['3_to_7']['us_per_step_ratio']:.2f} "
              f"({e['3_to_7']['us_per_step_added']:+.0f} µs); the commands as a whole {one['command_wall_s']:.1f} s "
              f"-> {runs[f'iiwa7 1k/1k{suffix}']['command_wall_s']:.1f} s; in-process closed loop (e) above")
    f = graph["startup"]
    print(f"(f) start-up, `fxtsmc bringup --scenario paper68 --control-rate 1000 --physics-rate 10000 --duration 10 "
          f"--json [--no-record]`, median of {GRAPH_ROUNDS}")
    if f["source"] != "bring-up":
        print("  FALLBACK (bring-up's --json has no startup_s yet): process start to the plant's start call, "
              "= when the bench reads bring-up's final progress line − run_wall_time_s")
    for label, key in (("not recorded", "1k/10k"), ("recorded", DEMO_RUN)):
        startup = runs[key]["startup_s"]
        print(f"  {label:12s}: start-up {startup:5.2f} s (target ≤ {STARTUP_TARGET_S:g} s: "
              f"{_target(startup <= STARTUP_TARGET_S, f'{startup - STARTUP_TARGET_S:.2f} s over')}); "
              f"shut-down after the last step {runs[key]['shutdown_s']:.2f} s")
    g, demo = graph["demo"], runs[DEMO_RUN]
    print(f"(g) the demo's own run: {GRAPH_S:g} s of paper68 recorded, control 1 kHz, physics 10 kHz, median of "
          f"{GRAPH_ROUNDS}")
    print(f"  the command, process start to exit: {demo['command_wall_s']:5.2f} s (target < {DEMO_WALL_TARGET_S:g} s: "
          f"{_target(demo['command_wall_s'] < DEMO_WALL_TARGET_S, f'{demo['command_wall_s'] - DEMO_WALL_TARGET_S:.2f} s over')})")
    print(f"  bring-up's printed wall time (wall_time_s): {demo['wall_time_s']:5.2f} s (target < {DEMO_WALL_TARGET_S:g} s: "
          f"{_target(demo['wall_time_s'] < DEMO_WALL_TARGET_S, f'{demo['wall_time_s'] - DEMO_WALL_TARGET_S:.2f} s over')})"
          f"; steady window {demo['run_wall_time_s']:.2f} s")
    made = g["make_demo_s"]
    print(f"  `make demo` in all (build done, with --plots): {statistics.median(made):5.2f} s, "
          f"{'median of ' if len(made) > 1 else ''}{len(made)} run{'s' if len(made) > 1 else ''} "
          f"(target < {MAKE_DEMO_TARGET_S:g} s: "
          f"{_target(statistics.median(made) < MAKE_DEMO_TARGET_S, f'{statistics.median(made) - MAKE_DEMO_TARGET_S:.2f} s over')})")
    h = graph["gap"]
    print("(h) the gap: the steady 1 kHz / 1 kHz unrecorded rate against the demo's over its wall time "
          "(1 kHz / 10 kHz recorded, steps / wall_time_s: start-up and shut-down included); steps/s, "
          "medians of the runs above")
    print(f"  {'control/physics':16s} {'steady':>8s} {'in all':>9s} {'command':>8s} {'start-up':>9s}   µs per step "
          "(steady)")
    for name in ("1k/1k", "1k/10k", "1k/1k rec", "1k/10k rec", "1k/1k sep", "1k/10k sep"):
        r = runs[name]
        print(f"  {name:16s} {r['steady_steps_per_s']:8.0f} {r['in_all_steps_per_s']:9.0f} "
              f"{r['command_steps_per_s']:8.0f} {r['startup_s']:8.2f}s   {1e6 / r['steady_steps_per_s']:8.0f}")
    print(f"  {h['from']:.0f} -> {h['to']:.0f} steps/s (x{h['to'] / h['from']:.2f}) = "
          + " x ".join(f"{factor:.2f} {what}" for what, factor in h["factors"].items()))
    print("  per step: " + ", ".join(f"{what} {us:+.0f} µs" for what, us in h["added_us"].items()))


def _graph_section(env: dict, workdir: Path, in_process: dict) -> dict:
    rounds = _graph_rounds(env, workdir)
    runs = {name: run["median"] for name, run in rounds["runs"].items()}
    last = {name: run["last_run"] for name, run in rounds["runs"].items()}
    rt_per_s = rounds["pingpong_round_trips_per_s"]
    rt_one_per_s = rounds["pingpong_one_process_round_trips_per_s"]
    steady = {name: run["steady_steps_per_s"] for name, run in runs.items()}
    in_process_us = in_process["physics_10000_hz"]["closed_loop_us_per_control_step"]
    for layout, suffix in LAYOUTS.items():
        one, ten, iiwa = (f"{name}{suffix}" for name in ("1k/1k", "1k/10k", "iiwa7 1k/1k"))
        deliveries = _deliveries_per_step(last[one], last["1k/1k rec"])
        step_us, round_trip_us = 1e6 / steady[ten], 1e6 / rt_per_s
        limit_us = round_trip_us + in_process_us + STEP_SLACK_US
        ndof = {"3": {"scenario": "paper68", "steps_per_s": steady[one], "us_per_step": 1e6 / steady[one]},
                "7": {"scenario": "iiwa7", "steps_per_s": steady[iiwa], "us_per_step": 1e6 / steady[iiwa]}}
        ndof["3_to_7"] = {"us_per_step_ratio": ndof["7"]["us_per_step"] / ndof["3"]["us_per_step"],
                          "us_per_step_added": ndof["7"]["us_per_step"] - ndof["3"]["us_per_step"]}
        rounds[layout] = {
            "physics_1k": {"steps_per_s": steady[one], "ratio_vs_pingpong": steady[one] / rt_per_s,
                           "ratio_vs_one_process_pingpong": steady[one] / rt_one_per_s,
                           "target_ratio": PINGPONG_RATIO_TARGET, "deliveries_per_step": deliveries,
                           "deliveries_per_s": steady[one] * deliveries,
                           "deliveries_ratio_vs_pingpong": steady[one] * deliveries / (2 * rt_per_s)},
            "physics_10k": {"step_us": step_us, "round_trip_us": round_trip_us, "in_process_step_us": in_process_us,
                            "slack_us": STEP_SLACK_US, "limit_us": limit_us, "margin_us": limit_us - step_us},
            "ndof": ndof}
    rounds["startup"] = {"source": rounds.pop("startup_source"), "target_s": STARTUP_TARGET_S,
                         "not_recorded_s": runs["1k/10k"]["startup_s"], "recorded_s": runs[DEMO_RUN]["startup_s"]}
    rounds["demo"] = {"command_wall_s": runs[DEMO_RUN]["command_wall_s"],
                      "wall_time_s": runs[DEMO_RUN]["wall_time_s"], "target_s": DEMO_WALL_TARGET_S,
                      "make_demo_s": [_make_demo(env)["wall_s"] for _ in range(DEMO_RUNS)],
                      "make_demo_target_s": MAKE_DEMO_TARGET_S}
    # The gap as a chain: each factor changes one thing; their product is the whole ratio.
    to = runs[DEMO_RUN]["in_all_steps_per_s"]
    rounds["gap"] = {
        "from": steady["1k/1k"], "to": to,
        "factors": {"physics 10 kHz": steady["1k/10k"] / steady["1k/1k"],
                    "recording": steady["1k/10k rec"] / steady["1k/10k"],
                    "start-up and shut-down": to / steady["1k/10k rec"]},
        "added_us": {"physics 10 kHz": 1e6 / steady["1k/10k"] - 1e6 / steady["1k/1k"],
                     "recording (at 10 kHz)": 1e6 / steady["1k/10k rec"] - 1e6 / steady["1k/10k"],
                     "recording (at 1 kHz)": 1e6 / steady["1k/1k rec"] - 1e6 / steady["1k/1k"],
                     "start-up spread over the run": 1e6 / to - 1e6 / steady["1k/10k rec"]}}
    return rounds


FREE_S = 20.0  # sim seconds of a free run (the issue's 20 s)
FREE_ROUNDS = int(os.environ.get("FXTSMC_BENCH_FREE_ROUNDS", "3"))
# name -> (a process per node, real-time factor, switching): the issue's configuration in both
# layouts; half real time, where the composed graph has two milliseconds of wall time per control
# step; and real time with the implicit variant, which the delay study finds insensitive to delay
FREE_RUNS = {"composed x1": (False, 1.0, "explicit"), "separate x1": (True, 1.0, "explicit"),
             "composed x0.5": (False, 0.5, "explicit"), "composed x1 implicit": (False, 1.0, "implicit")}
FREE_TARGETS = {"real_time_factor": 0.99, "late_ticks": 0.001, "max_tick_lateness_s": 0.005, "late_commands": 0.01,
                "watchdog_trips": 0, "rmse_ratio": 3.0, "settling_time_s": 1.0}
# The delay study (docs/delay.md, paper68 at 1 kHz / 10 kHz): the paper's law, explicit, keeps its
# RMSE within 3x of lockstep's up to 7 physics steps (0.7 ms) of command delay, within 1e-3 rad up to
# 15 (1.5 ms).
DELAY_BUDGET_S = {"rmse within 3x of lockstep": 7e-4, "tracking within 1e-3 rad": 1.5e-3}
FLOOR_TICKS = 20_000


def _tick_floor() -> dict:
    """The machine's own floor for a 1 kHz loop in Python: an empty loop sleeping to absolute
    deadlines (time.sleep, clock_nanosleep), how late each wake is."""
    late = np.empty(FLOOR_TICKS)
    start = time.monotonic() + 0.01
    for k in range(FLOOR_TICKS):
        due = start + k * 1e-3
        if (pause := due - time.monotonic()) > 0:
            time.sleep(pause)
        late[k] = time.monotonic() - due
    return {"ticks": FLOOR_TICKS, "late_ticks": float(np.mean(late > 1e-3)), "max_lateness_s": float(late.max()),
            **{f"lateness_{name}_s": float(np.percentile(late, q)) for name, q in (("p50", 50), ("p99", 99),
                                                                                    ("p999", 99.9))}}


def _lockstep_reference(env: dict, workdir: Path, switching: str) -> dict:
    """The lockstep run (the demo's: 10 s recorded, 1 kHz / 10 kHz) of the paper's law sampled as
    `switching` says: the RMSE a free run is compared with."""
    from bringup_command import bringup_argv, run_bringup_command

    bag_dir = workdir / f"lockstep-{switching}"
    run = run_bringup_command(bringup_argv("paper68", CONTROL_RATE_HZ, 10000.0, GRAPH_S, bag_dir,
                                           switching=switching), env)
    shutil.rmtree(bag_dir, ignore_errors=True)
    return run


def _free_section(env: dict, workdir: Path, lockstep: dict) -> dict:
    """FREE_ROUNDS interleaved rounds of every FREE_RUNS run and of the tick floor; every run's
    figures, their medians, and the targets (see the module's (i)). `lockstep`: {switching: the
    lockstep run of that variant}; the variants missing are run here."""
    from bringup_command import bringup_argv, run_bringup_command

    for switching in {row[2] for row in FREE_RUNS.values()} - set(lockstep):
        lockstep[switching] = _lockstep_reference(env, workdir, switching)
    keys = ("real_time_factor", "late_ticks", "max_tick_lateness_s", "late_commands", "watchdog_trips")
    runs, floors = {name: [] for name in FREE_RUNS}, []
    stopped = {name: [] for name in FREE_RUNS}  # the runs the protective stop ended: its line
    names = list(FREE_RUNS)
    for k in range(FREE_ROUNDS):
        floors.append(_tick_floor())
        for name in names[k % len(names):] + names[:k % len(names)]:
            separate, factor, switching = FREE_RUNS[name]
            bag_dir = workdir / f"free-{name.replace(' ', '_')}-{k}"
            try:
                argv = bringup_argv("paper68", CONTROL_RATE_HZ, 10000.0, FREE_S, bag_dir, separate,
                                    real_time_factor=factor, switching=switching)
                run = run_bringup_command(argv, env)
            except RuntimeError as error:  # a run the protective stop ended (exit 4) is an outcome, kept
                if " exited with 4:" not in str(error):
                    raise
                stopped[name].append(str(error).splitlines()[-1])
                print(f"    round {k + 1}/{FREE_ROUNDS} {name:14s} {stopped[name][-1]}", flush=True)
                continue
            finally:
                shutil.rmtree(bag_dir, ignore_errors=True)
            run.pop("startup_phases", None)
            runs[name].append(run)
            if name == "composed x1":
                Path("free_run.json").write_text(json.dumps(run, indent=2) + "\n")
            latency = run["command_latency_s"]
            print(f"    round {k + 1}/{FREE_ROUNDS} {name:14s} real time x {run['real_time_factor']:.4f}, late ticks "
                  f"{run['late_ticks']:.3%} (latest {run['max_tick_lateness_s'] * 1e3:.1f} ms), late commands "
                  f"{run['late_commands']:.2%}, latency p50 {latency['p50'] * 1e3:.2f} p99 {latency['p99'] * 1e3:.2f} "
                  f"p99.9 {latency['p999'] * 1e3:.2f} max {latency['max'] * 1e3:.2f} ms", flush=True)
    section = {"lockstep": {switching: {"rmse_position_rad": run["rmse_position_rad"],
                                        "settling_time_s": run["settling_time_s"]} for switching, run in lockstep.items()},
               "targets": FREE_TARGETS, "delay_budget_s": DELAY_BUDGET_S,
               "tick_floor": {"median": {key: statistics.median(f[key] for f in floors) for key in floors[0]},
                              "rounds": floors}, "runs": {}}
    for name, rows in runs.items():
        if not rows:
            section["runs"][name] = {"median": None, "runs": [], "stopped": stopped[name]}
            continue
        median = {key: statistics.median(row[key] for row in rows) for key in keys}
        median["command_latency_s"] = {q: statistics.median(row["command_latency_s"][q] for row in rows)
                                       for q in ("p50", "p99", "p999", "max")}
        median["rmse_position_rad"] = [statistics.median(row["rmse_position_rad"][i] for row in rows)
                                       for i in range(len(rows[0]["rmse_position_rad"]))]
        settling = [row["settling_time_s"] for row in rows]
        median["settling_time_s"] = None if None in settling else statistics.median(settling)
        reference = lockstep[FREE_RUNS[name][2]]["rmse_position_rad"]
        median["rmse_ratio"] = max(f / l for f, l in zip(median["rmse_position_rad"], reference))
        section["runs"][name] = {"median": median, "runs": rows, "stopped": stopped[name]}
    return section


def _print_free(section: dict) -> None:
    t = section["targets"]
    print(f"(i) free-running, `fxtsmc bringup --mode free --real-time-factor F --json`, {FREE_S:g} s of paper68 "
          f"recorded, control {CONTROL_RATE_HZ:g} Hz, physics 10 kHz, median of {FREE_ROUNDS} interleaved rounds")
    floor = section["tick_floor"]["median"]
    print(f"  the machine's floor, an empty Python loop sleeping to 1 kHz deadlines ({floor['ticks']} ticks): late "
          f"p50 {floor['lateness_p50_s'] * 1e6:.0f} µs, p99 {floor['lateness_p99_s'] * 1e6:.0f} µs, p99.9 "
          f"{floor['lateness_p999_s'] * 1e6:.0f} µs, max {floor['max_lateness_s'] * 1e3:.1f} ms; ticks more than "
          f"1 ms late {floor['late_ticks']:.3%}")
    budget = ", ".join(f"{what} {s * 1e3:.1f} ms" for what, s in section["delay_budget_s"].items())
    for name, run in section["runs"].items():
        m = run["median"]
        lockstep = section["lockstep"][FREE_RUNS[name][2]]
        stopped = run.get("stopped", [])
        print(f"  {name}:" + (f" ended by the protective stop in {len(stopped)} of {len(stopped) + len(run['runs'])} "
                              f"rounds ({'; '.join(stopped)}); the medians of the others" if stopped else ""))
        if m is None:
            continue
        latency = {q: v * 1e3 for q, v in m["command_latency_s"].items()}
        print(f"    real-time factor {m['real_time_factor']:.4f} of {FREE_RUNS[name][1]:g} (target ≥ "
              f"{t['real_time_factor']} of it: {_target(m['real_time_factor'] >= t['real_time_factor'] * FREE_RUNS[name][1], 'short')})")
        print(f"    late ticks {m['late_ticks']:.3%} (target ≤ {t['late_ticks']:.1%}: "
              f"{_target(m['late_ticks'] <= t['late_ticks'], f'x{m['late_ticks'] / t['late_ticks']:.1f}')}); "
              f"the latest {m['max_tick_lateness_s'] * 1e3:.1f} ms (target ≤ {t['max_tick_lateness_s'] * 1e3:g} ms: "
              f"{_target(m['max_tick_lateness_s'] <= t['max_tick_lateness_s'], f'x{m['max_tick_lateness_s'] / t['max_tick_lateness_s']:.1f}')})")
        print(f"    late commands (after the next state) {m['late_commands']:.2%} (target ≤ {t['late_commands']:.0%}: "
              f"{_target(m['late_commands'] <= t['late_commands'], f'x{m['late_commands'] / t['late_commands']:.1f}')}); "
              f"watchdog trips {m['watchdog_trips']:g} (target 0: {_target(m['watchdog_trips'] == 0, 'tripped')})")
        print(f"    command latency p50 {latency['p50']:.3f} ms, p99 {latency['p99']:.3f}, p99.9 {latency['p999']:.3f}, "
              f"max {latency['max']:.3f} ms; the delay study's budget: {budget}")
        settling = m["settling_time_s"]
        print("    position RMSE over [2, 10] s " + ", ".join(f"{x:.2e}" for x in m["rmse_position_rad"])
              + f" rad against lockstep's ({FREE_RUNS[name][2]}) " + ", ".join(f"{x:.2e}" for x in lockstep["rmse_position_rad"])
              + f": x{m['rmse_ratio']:.2f} at most (target ≤ {t['rmse_ratio']:g}: "
              f"{_target(m['rmse_ratio'] <= t['rmse_ratio'], f'x{m['rmse_ratio'] / t['rmse_ratio']:.2f}')}); settling "
              + ("never" if settling is None else f"{settling:.3f} s") + f" (target ≤ {t['settling_time_s']:g} s: "
              + _target(settling is not None and settling <= t["settling_time_s"], "late") + ")")


def _save(result: dict) -> None:
    """bench.json as far as measured (a late failure keeps the sections before it)."""
    Path("bench.json").write_text(json.dumps(result, indent=2) + "\n")


def main() -> int:
    result = {
        "machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                    "processor": platform.processor() or platform.machine(),
                    "load_average_at_start": os.getloadavg()},
        "setup": {"scenario": "paper68", "control_rate_hz": CONTROL_RATE_HZ,
                  "physics_rates_hz": PHYSICS_RATES_HZ,
                  "sim_s_per_round": SIM_S_PER_ROUND, "rounds": ROUNDS, "graph_rounds": GRAPH_ROUNDS,
                  "graph_s": GRAPH_S, "graph_runs": GRAPH_RUNS, "make_demo_runs": DEMO_RUNS,
                  "recording_minutes": RECORDING_MINUTES},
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

    ndof = measure_ndof_scaling(rounds=ROUNDS)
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

    from bench_arithmetic import measure_arithmetic, print_arithmetic

    arithmetic = result["arithmetic"] = measure_arithmetic(ROUNDS)
    print_arithmetic(arithmetic)

    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.update(env)
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-"))
    try:
        print(f"graph runs: {GRAPH_ROUNDS} rounds of the ping-pong and {', '.join(GRAPH_RUNS)}", flush=True)
        result["graph"] = _graph_section(env, workdir, loop)
        _save(result)
        _print_graph(result)
        recorder = result["recorder"] = _recorder_section(env, result["graph"]["runs"]["1k/1k rec"]["last_run"])
        _save(result)
        print(f"free runs: {FREE_ROUNDS} rounds of {', '.join(FREE_RUNS)}", flush=True)
        result["free"] = _free_section(env, workdir, {"explicit": result["graph"]["runs"][DEMO_RUN]["last_run"]})
        _save(result)
        from bench_intra_process import measure_intra_process

        result["intra_process"] = measure_intra_process(env, _tick_floor)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    graph, big, small = recorder["graph"], recorder["ten_minutes"], recorder["small_bag"]
    print(f"(d) recorder on the lockstep graph (the last recorded run of (c): {GRAPH_S:g} s of paper68, control "
          f"{CONTROL_RATE_HZ:g} Hz, physics 1 kHz, 6 topics: 3 a step, /clock and /perturbation every 10th, "
          "/reference every 100th)")
    print(f"  recorded {graph['recorded_messages_per_s']:8.0f} messages/s  {graph['mb_per_s']:6.2f} MB/s  "
          f"dropped {graph['dropped']}")
    print(f"  limit, the graph's message rate {graph['messages_per_s']:8.0f} messages/s (lockstep: the "
          "recorder cannot fall behind without dropping)   "
          f"ratio {graph['recorded_messages_per_s'] / graph['messages_per_s']:.3f}")
    print(f"  that run: steady window {graph['run_wall_time_s']:.1f} s, the command {graph['command_wall_s']:.1f} s "
          f"(start-up and shut-down included)")
    print(f"recorder and report on {RECORDING_MINUTES:g} minutes of that traffic ({big['steps']} steps, "
          f"{big['messages']} messages, {big['bag_mb']:.0f} MB, published {TRAFFIC_SPEEDUP:g}x faster)")
    recorded = big["recorded_messages_per_s"]
    print(f"  recorded {recorded:8.0f} messages/s against the graph's {graph['messages_per_s']:.0f}: "
          f"ratio {recorded / graph['messages_per_s']:.2f}")
    print(f"  dropped {big['dropped']}; recorder memory {big['recorder_rss_mb_at_10_percent']:.0f} MB at 10 % of "
          f"the bag, {big['recorder_rss_mb_at_end']:.0f} MB at the end (peak {big['recorder_rss_mb_peak']:.0f} MB)")
    print(f"  report peak memory {big['report_peak_rss_mb']:.0f} MB on it, {small['report_peak_rss_mb']:.0f} MB "
          f"on a {small['messages']}-message bag")
    _print_free(result["free"])
    from bench_intra_process import print_intra_process

    print_intra_process(result["intra_process"])
    result["machine"]["load_average_at_end"] = os.getloadavg()
    _save(result)
    print("wrote bench.json")
    return 0


def free_only() -> int:
    """FXTSMC_BENCH_ONLY=free: (i) alone, after one lockstep run of the demo's for its reference."""
    result = {"machine": {"python": sys.version.split()[0], "platform": platform.platform(),
                          "load_average_at_start": os.getloadavg()}}
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    os.environ.update(env)
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-"))
    try:
        result["free"] = _free_section(env, workdir, {})
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    _print_free(result["free"])
    result["machine"]["load_average_at_end"] = os.getloadavg()
    Path("bench_free.json").write_text(json.dumps(result, indent=2) + "\n")
    print("wrote bench_free.json")
    return 0


def section_only(measure, show, json_name: str) -> int:
    """One graph section alone (FXTSMC_BENCH_ONLY): measured in a local domain, printed, written."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    section = measure(env)
    show(section)
    Path(json_name).write_text(json.dumps(section, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    np.seterr(all="raise")
    only = os.environ.get("FXTSMC_BENCH_ONLY")
    if only == "viewers":
        from bench_viewers import measure_viewers, print_viewers

        sys.exit(section_only(measure_viewers, print_viewers, "bench_viewers.json"))
    if only == "intra":
        from bench_intra_process import measure_intra_process, print_intra_process

        sys.exit(section_only(lambda env: measure_intra_process(env, _tick_floor), print_intra_process,
                              "bench_intra_process.json"))
    if only == "arithmetic":
        from bench_arithmetic import measure_arithmetic, print_arithmetic

        print_arithmetic(measure_arithmetic(ROUNDS))
        sys.exit(0)
    sys.exit(free_only() if only == "free" else main())
