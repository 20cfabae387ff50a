"""`fxtsmc bringup` through real processes and real DDS: the same numbers as the in-process loop,
a bag the report reads back to the same numbers, and no orphans on a crash or a Ctrl-C.

The recorded run is `make demo`'s configuration (lockstep, control 1 kHz, physics 10 kHz, the
whole 10 s). Nothing waits a fixed time: a crash or a Ctrl-C "mid-run" is sent once a probe
hears the plant's /clock past MID_RUN_S of sim time, i.e. by the run's own clock.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import textwrap

import pytest
import yaml
from helpers.domains import fresh_domain_id
from helpers.cli import FXTSMC

RATE = "1000"  # control = physics = 1 kHz: 10 000 lockstep steps, about half a minute here
DEMO_RATES = ("--control-rate", "1000", "--physics-rate", "10000")  # the Makefile's `demo`
STEPS = 10_000  # paper68's 10 s at 1 kHz control
MID_RUN_S = 0.5  # sim time: the run has started and is far from its 10 s horizon
DEADLINE_S = 120.0  # wall, for one wait (bounds a failure only)
LONG_RUN_S = 120.0  # sim time of the runs a test stops mid-way (never reached)
METRIC_KEYS = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
               "settling_time_s")


def _tagged(env: dict) -> tuple[dict, str]:
    """env with a tag of its own, which every process the bring-up starts inherits: the orphan
    checks look for that tag, not for the domain, which a concurrent test run elsewhere on the
    machine may draw too (conftest.fresh_domain_id: 100 domains)."""
    tag = f"FXTSMC_TEST_RUN={os.getpid()}-{time.monotonic_ns()}"
    name, value = tag.split("=")
    return dict(env, **{name: value}), tag


def _processes_with(entry: str) -> list[int]:
    """PIDs of live processes (not zombies) whose environment has `entry` (NAME=value)."""
    found, entry_bytes = [], entry.encode()
    for process in Path("/proc").iterdir():
        if not process.name.isdigit() or int(process.name) == os.getpid():
            continue
        try:
            environ = (process / "environ").read_bytes().split(b"\0")
            state = (process / "stat").read_text().split()[2]
        except OSError:
            continue
        if entry_bytes in environ and state != "Z":
            found.append(int(process.name))
    return found


def _wait_for_no_processes(entry: str, timeout_s: float = 15.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while (left := _processes_with(entry)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def _wait_for_sim_time(env, t_s: float, process: subprocess.Popen, timeout_s: float = DEADLINE_S) -> int:
    """Spin a probe in env's domain until the plant's /clock reaches t_s (or the bring-up
    exits, or the deadline); the last clock heard, in ns."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock

    from fxtsmc_msgs_py import interface as fx

    heard = [-1]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(env["ROS_DOMAIN_ID"]))
    try:
        node = rclpy.create_node("fxtsmc_test_clock_probe", context=context)
        node.create_subscription(Clock, fx.TOPIC_CLOCK, lambda m: heard.append(fx.ns_from_stamp(m.clock)),
                                 fx.STREAM_QOS)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        deadline = time.monotonic() + timeout_s
        while heard[-1] < fx.time_to_ns(t_s) and process.poll() is None and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        executor.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return heard[-1]


def _bringup(env, *args, **popen):
    return subprocess.Popen([*FXTSMC, "bringup", "--scenario", "paper68", *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


@pytest.fixture(scope="module")
def paper68_run(tmp_path_factory):
    """One recorded lockstep bring-up of paper68 as `make demo` runs it (control 1 kHz, physics
    10 kHz): (live JSON, bag folder, stderr, env)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    folder = tmp_path_factory.mktemp("bringup")
    bag = folder / "paper68-run"
    process = _bringup(env, *DEMO_RATES, "--json", "-o", str(bag), "--plots", str(folder / "figures"))
    try:
        out, err = process.communicate(timeout=600)
    finally:
        process.kill()
    assert process.returncode == 0, err[-3000:]
    return json.loads(out), bag, err, env


def test_bringup_gives_the_in_process_numbers_bit_for_bit(paper68_run):
    """`make demo`'s run prints the metrics `fxtsmc simulate` prints at the same rates."""
    live, _, err, env = paper68_run
    simulate = subprocess.run([*FXTSMC, "simulate", "--scenario", "paper68",
                               *DEMO_RATES, "--json"], env=env, capture_output=True, text=True, timeout=300)
    assert simulate.returncode == 0, simulate.stderr
    in_process = json.loads(simulate.stdout)
    # Lockstep with the trajectory on the physics time grid: the same floats as the in-process
    # loop, so every metric is equal bit for bit.
    for key in METRIC_KEYS:
        assert live[key] == in_process[key], key
    assert (live["control_rate_hz"], live["physics_rate_hz"]) == (1000.0, 10000.0)
    assert live["steps"] == STEPS and live["exit_codes"] == {"graph": 0, "recorder": 0}  # the nodes composed
    assert "Traceback" not in err and "t =" in err  # the progress line


def test_the_start_up_is_timed_by_phase(paper68_run):
    """`startup_s`: from the command's process start to the first control step, in phases that
    follow each other (printed once on stderr)."""
    live, _, err, _ = paper68_run
    phases = live["startup_phases"]
    assert list(phases)[0] == "python+imports" and list(phases)[-1] == "first step"
    assert {"nodes up", "parameters"} <= set(phases)
    assert all(seconds >= 0.0 for seconds in phases.values()) and phases["python+imports"] > 0.0
    # wall time: from the same start to every process stopped, the start-up and the run inside it
    assert 0.0 < live["startup_s"] < live["wall_time_s"] and 0.0 < live["run_wall_time_s"] < live["wall_time_s"]
    assert sum(phases.values()) <= live["startup_s"] + 1e-9
    assert len(re.findall(r"^start-up \d+\.\d\d s: python\+imports \d", err, re.M)) == 1


def test_the_demo_run_holds_the_in_process_floats_bit_for_bit(paper68_run):
    """Every state, torque and law term of `make demo`'s run, read back from its bag, equals
    `run_closed_loop` at the same rates as a float: q, q̇ and the applied τ (/joint_states),
    s and k (the controller's diagnostics), over the whole 10 s."""
    import numpy as np
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_sim.scenarios import get_scenario
    from fxtsmc_bag.storage import open_bag

    _, bag, _, _ = paper68_run
    states, diagnostics = {}, {}  # stamp -> the first message with it (a republished state keeps its stamp)
    for message in open_bag(str(bag)).messages([fx.TOPIC_JOINT_STATES, fx.TOPIC_DIAGNOSTICS]):
        if message.topic == fx.TOPIC_JOINT_STATES:
            msg = deserialize_message(message.data, JointState)
            states.setdefault(fx.ns_from_stamp(msg.header.stamp), msg)
        else:
            blocks = fx.decode_blocks(deserialize_message(message.data, Float64MultiArray))
            diagnostics.setdefault(fx.time_to_ns(float(blocks["t"][0])), blocks)
    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=1000.0, physics_rate_hz=10000.0)
    stamps = [fx.time_to_ns(k / 1000.0) for k in range(STEPS + 1)]  # states 0..10 000, the last at the horizon
    assert tape.t.size == STEPS and sorted(states) == stamps and sorted(diagnostics) == stamps
    graph = [fx.joint_state_from_msg(states[ns], ("joint1", "joint2", "joint3")) for ns in stamps]
    assert np.array_equal([sample.q for sample in graph[:-1]], tape.q)
    assert np.array_equal([sample.q_dot for sample in graph[:-1]], tape.q_dot)
    assert np.array_equal([sample.effort for sample in graph[1:]], tape.tau)  # τ applied over step k
    blocks = [diagnostics[ns] for ns in stamps[:-1]]
    assert np.array_equal([b["s"] for b in blocks], tape.s)
    assert np.array_equal([b["k"][0] for b in blocks], tape.k)
    assert np.array_equal([b["tau"] for b in blocks], tape.tau)  # the command each state got
    assert all(b["theorem_ok"][0] == 1.0 and b["bad_joint_states"][0] == 0.0 for b in blocks)


def test_a_comparison_law_through_the_graph_matches_the_in_process_tables(ros_env, tmp_path):
    """`--law ntsm`: the node builds the exact-model law and gets q̈_d through /reference; the
    tables read back from the bag equal `fxtsmc simulate --law ntsm` bit for bit."""
    bag = tmp_path / "ntsm-run"
    process = _bringup(ros_env, "--law", "ntsm", "--control-rate", RATE, "--physics-rate", RATE, "--json",
                       "-o", str(bag), "--plots", str(tmp_path / "figures"))
    try:
        out, err = process.communicate(timeout=600)
    finally:
        process.kill()
    assert process.returncode == 0, err[-3000:]
    live = json.loads(out)
    simulate = subprocess.run([*FXTSMC, "simulate", "--scenario", "paper68",
                               "--law", "ntsm", "--control-rate", RATE, "--physics-rate", RATE, "--json"],
                              env=ros_env, capture_output=True, text=True, timeout=300)
    in_process = json.loads(simulate.stdout)
    assert live["report_matches_live"] is True
    for key in METRIC_KEYS:
        assert live[key] == in_process[key], key
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    assert parameters["fxtsmc_controller"]["ros__parameters"]["law"] == "ntsm"


def test_the_report_from_the_bag_equals_the_live_run(paper68_run):
    live, bag, err, env = paper68_run
    assert live["report_matches_live"] is True and len(live["figures"]) == 7
    report = subprocess.run([*FXTSMC, "report", str(bag), "--json"],
                            env=env, capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    result = json.loads(report.stdout)
    for key in METRIC_KEYS:
        assert result[key] == live[key], key
    # Every topic of the graph: states 0..10 000 and an answer to each (the answer to the
    # horizon state is recorded, never applied, and left out of the metrics); the reference and
    # τ_p in windows holding one point per state, none past the horizon; /clock at the plant's
    # clock_rate_hz (100 Hz: every 10th state, the last one among them). (A state the plant
    # republishes, when no answer came within its republish_timeout_s, adds one of each; the
    # stamps are checked in test_the_demo_run_holds_the_in_process_floats_bit_for_bit.)
    from rclpy.serialization import deserialize_message
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory

    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_bag.storage import open_bag

    counts = result["message_counts"]
    republished = "republishing" in err
    points = {"/reference": 0, "/perturbation": 0}  # in all the windows of each
    for message in open_bag(str(bag)).messages(list(points)):
        points[message.topic] += (len(deserialize_message(message.data, JointTrajectory).points)
                                  if message.topic == "/reference" else
                                  fx.decode_blocks(deserialize_message(message.data, Float64MultiArray))["t"].size)
    for topic, count in points.items():
        assert count == STEPS + 1 or (count > STEPS + 1 and republished), (topic, count)
    assert counts["/reference"] < STEPS // 50 and counts["/perturbation"] == STEPS // 10 + 1  # windows
    for topic in ("/fxtsmc_controller/diagnostics", "/effort_controller/commands", "/joint_states"):
        assert counts[topic] == STEPS + 1 or (counts[topic] > STEPS + 1 and republished), (topic, counts[topic])
    assert counts["/clock"] == STEPS // 10 + 1 or (counts["/clock"] > STEPS // 10 + 1 and republished), counts["/clock"]
    assert "/parameter_events" in counts
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    assert parameters["fxtsmc_controller"]["ros__parameters"]["k_s"] == [200.0, 100.0, 35.0]
    assert parameters["fxtsmc_plant"]["ros__parameters"]["scenario"] == "paper68"


def test_replaying_the_bag_reproduces_the_joint_state_stream(paper68_run, tmp_path):
    """Play /joint_states of the recorded run into a fresh graph with no controller (another
    domain): the same count, stamps and values as recorded."""
    _, bag, err, _ = paper68_run
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from fxtsmc_bag.storage import open_bag

    def fields(msg):
        return (msg.header.stamp.sec, msg.header.stamp.nanosec, list(msg.name), list(msg.position),
                list(msg.velocity), list(msg.effort))

    recorded = [fields(deserialize_message(m.data, JointState)) for m in open_bag(str(bag)).messages(["/joint_states"])]
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    listener_code = textwrap.dedent("""
        import json, sys, time, rclpy
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        rclpy.init()
        node = rclpy.create_node("replay_listener")
        got = []
        node.create_subscription(JointState, "/joint_states", got.append,
                                 QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE))
        deadline = time.monotonic() + 120
        offered = []
        while len(got) < int(sys.argv[1]) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            offered = offered or [p.qos_profile.durability.name
                                  for p in node.get_publishers_info_by_topic("/joint_states")]
        print(json.dumps({"offered": offered, "messages": [
            [m.header.stamp.sec, m.header.stamp.nanosec, list(m.name), list(m.position), list(m.velocity),
             list(m.effort)] for m in got]}))
    """)
    listener = subprocess.Popen([sys.executable, "-c", listener_code, str(len(recorded))], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # At twice the recorded pace. The player's writer would keep the last 10 (rosbag2's
        # default history): a listener starved for 5 ms on a loaded machine then misses what it
        # had not acknowledged (message 7 019 of 10 001, once). As rosbag2 allows, the history is
        # overridden to hold the whole bag, transient local: every message stays for the listener
        # (the durability, unlike the history, is what the listener sees offered). The player then
        # waits for the listener to acknowledge them all (once, under a busy process on both cores,
        # 3 622 were not acknowledged 1 s after the last one was sent, and went with the player).
        overrides = tmp_path / "qos_overrides.yaml"
        overrides.write_text(f"/joint_states: {{history: keep_last, depth: {len(recorded)}, "
                             f"durability: transient_local}}\n")
        play = subprocess.run([sys.executable, "-m", "fxtsmc_bag", "play", str(bag), "--topics", "/joint_states",
                               "--rate", "2", "--wait-for-subscribers", "30", "--qos-profile-overrides-path",
                               str(overrides), "--wait-for-all-acked", "120000"], env=env, capture_output=True,
                              text=True, timeout=300)
        assert play.returncode == 0, play.stderr
        out, err = listener.communicate(timeout=150)
    finally:
        listener.kill()
    heard = json.loads(out)
    assert heard["offered"] == ["TRANSIENT_LOCAL"]  # the override, as DDS offers it
    replayed = [tuple(x) for x in heard["messages"]]
    assert len(recorded) == STEPS + 1 or (len(recorded) > STEPS + 1 and "republishing" in err)  # see above
    assert replayed == [tuple(x) for x in recorded]


def test_report_bad_input_is_a_clear_error(paper68_run, tmp_path):
    _, bag, _, env = paper68_run

    def report(path) -> subprocess.CompletedProcess:
        return subprocess.run([*FXTSMC, "report", str(path)], env=env,
                              capture_output=True, text=True, timeout=120)

    missing = report(tmp_path / "nope")
    assert missing.returncode == 2 and "does not exist" in missing.stderr
    truncated = tmp_path / "truncated"
    truncated.mkdir()
    mcap = next(bag.glob("*.mcap"))
    (truncated / mcap.name).write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    (truncated / "metadata.yaml").write_text((bag / "metadata.yaml").read_text())
    cut = report(truncated)
    assert cut.returncode == 2 and "reindex" in cut.stderr
    garbage = tmp_path / "garbage"
    garbage.mkdir()
    (garbage / "garbage_0.mcap").write_bytes(b"not a bag" * 100)
    assert report(garbage).returncode == 2
    for result in (missing, cut, report(garbage)):
        assert "Traceback" not in result.stderr and result.stderr.startswith("fxtsmc report: error:")


@pytest.mark.parametrize("options, victim, module", [(("--separate",), "controller", b"controller_node"),
                                                     ((), "graph", b"fxtsmc_bringup.graph")], ids=["separate", "composed"])
def test_a_dying_node_fails_the_bringup_and_leaves_no_orphans(ros_env, options, victim, module):
    env, tag = _tagged(ros_env)
    # a horizon far past the kill: on a quiet machine 10 s of sim time at 1 kHz pass in a few seconds
    process = _bringup(env, "--control-rate", RATE, "--physics-rate", RATE, "--no-record", "--duration", str(LONG_RUN_S),
                       *options)
    try:
        deadline = time.monotonic() + DEADLINE_S
        found = []
        while not found and time.monotonic() < deadline and process.poll() is None:
            found = [pid for pid in _processes_with(tag) if module in Path(f"/proc/{pid}/cmdline").read_bytes()]
            time.sleep(0.2)  # polling
        assert found, f"the {victim} process never started"
        mid_run_ns = _wait_for_sim_time(ros_env, MID_RUN_S, process)
        assert MID_RUN_S <= mid_run_ns / 1e9 < LONG_RUN_S and process.poll() is None, (mid_run_ns, process.poll())
        os.kill(found[0], signal.SIGKILL)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 3
    assert f"{victim} exited with -9" in err and "every process it started is stopped" in err
    assert "Traceback" not in err
    assert _wait_for_no_processes(tag) == []


@pytest.mark.parametrize("options, processes", [(("--separate",), 4), ((), 2)], ids=["separate", "composed"])
def test_ctrl_c_stops_every_process(ros_env, options, processes):
    env, tag = _tagged(ros_env)
    process = _bringup(env, "--control-rate", RATE, "--physics-rate", RATE, "--no-record", "--duration", str(LONG_RUN_S),
                       *options)
    try:
        mid_run_ns = _wait_for_sim_time(ros_env, MID_RUN_S, process)
        assert MID_RUN_S <= mid_run_ns / 1e9 < LONG_RUN_S and process.poll() is None, (mid_run_ns, process.poll())
        assert len(_processes_with(tag)) == processes  # the bring-up and its three nodes, or the one graph
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 130, err[-2000:]
    assert "interrupted" in err and "Traceback" not in err
    assert _wait_for_no_processes(tag) == []
