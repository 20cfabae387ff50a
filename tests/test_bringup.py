"""`fxtsmc bringup` through real processes and real DDS: the same numbers as the in-process loop,
a bag the report reads back to the same numbers, and no orphans on a crash or a Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import textwrap

import pytest
import yaml
from conftest import fresh_domain_id

RATE = "1000"  # control = physics = 1 kHz: 10 000 lockstep steps, about half a minute here
METRIC_KEYS = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
               "settling_time_s")


def _processes_in_domain(domain: str) -> list[int]:
    """PIDs of live processes (not zombies) whose environment has ROS_DOMAIN_ID=domain."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environ = (entry / "environ").read_bytes().split(b"\0")
            state = (entry / "stat").read_text().split()[2]
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in environ and state != "Z":
            found.append(int(entry.name))
    return found


def _wait_for_no_processes(domain: str, timeout_s: float = 15.0) -> list[int]:
    deadline = time.monotonic() + timeout_s
    while (left := _processes_in_domain(domain)) and time.monotonic() < deadline:
        time.sleep(0.1)
    return left


def _bringup(env, *args, **popen):
    return subprocess.Popen([sys.executable, "-m", "fxtsmc_tools.cli", "bringup", "--scenario", "paper68", *args],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


@pytest.fixture(scope="module")
def paper68_run(tmp_path_factory):
    """One recorded lockstep bring-up of paper68 at 1 kHz: (live JSON, bag folder, stderr, env)."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    folder = tmp_path_factory.mktemp("bringup")
    bag = folder / "paper68-run"
    process = _bringup(env, "--control-rate", RATE, "--physics-rate", RATE, "--json", "-o", str(bag),
                       "--plots", str(folder / "figures"))
    try:
        out, err = process.communicate(timeout=600)
    finally:
        process.kill()
    assert process.returncode == 0, err[-3000:]
    return json.loads(out), bag, err, env


def test_bringup_gives_the_in_process_numbers_bit_for_bit(paper68_run):
    live, _, err, env = paper68_run
    simulate = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "simulate", "--scenario", "paper68",
                               "--control-rate", RATE, "--physics-rate", RATE, "--json"],
                              env=env, capture_output=True, text=True, timeout=300)
    in_process = json.loads(simulate.stdout)
    # Lockstep with the trajectory on the physics time grid: the same floats as the in-process
    # loop, so every metric is equal bit for bit.
    for key in METRIC_KEYS:
        assert live[key] == in_process[key], key
    assert live["steps"] == 10_000 and live["exit_codes"] == {"plant": 0, "controller": 0, "trajectory": 0,
                                                               "recorder": 0}
    assert "Traceback" not in err and "t =" in err  # the progress line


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
    simulate = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "simulate", "--scenario", "paper68",
                               "--law", "ntsm", "--control-rate", RATE, "--physics-rate", RATE, "--json"],
                              env=ros_env, capture_output=True, text=True, timeout=300)
    in_process = json.loads(simulate.stdout)
    assert live["report_matches_live"] is True
    for key in METRIC_KEYS:
        assert live[key] == in_process[key], key
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    assert parameters["fxtsmc_controller"]["ros__parameters"]["law"] == "ntsm"


def test_the_report_from_the_bag_equals_the_live_run(paper68_run):
    live, bag, _, env = paper68_run
    assert live["report_matches_live"] is True and len(live["figures"]) == 7
    report = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "report", str(bag), "--json"],
                            env=env, capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    result = json.loads(report.stdout)
    for key in METRIC_KEYS:
        assert result[key] == live[key], key
    # Every topic of the graph: states 0..10 000 and an answer to each (the answer to the
    # horizon state is recorded, never applied, and left out of the metrics); the references are
    # sent a step ahead, but none past the horizon, so one per state.
    counts = result["message_counts"]
    for topic in ("/fxtsmc_controller/diagnostics", "/effort_controller/commands", "/joint_states", "/reference",
                  "/clock", "/perturbation"):
        assert counts[topic] == 10_001, topic
    assert "/parameter_events" in counts
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    assert parameters["fxtsmc_controller"]["ros__parameters"]["k_s"] == [200.0, 100.0, 35.0]
    assert parameters["fxtsmc_plant"]["ros__parameters"]["scenario"] == "paper68"


def test_replaying_the_bag_reproduces_the_joint_state_stream(paper68_run):
    """Play /joint_states of the recorded run into a fresh graph with no controller (another
    domain): the same count, stamps and values as recorded."""
    _, bag, _, _ = paper68_run
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from fxtsmc_tools.bag.storage import open_bag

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
        while len(got) < int(sys.argv[1]) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        print(json.dumps([[m.header.stamp.sec, m.header.stamp.nanosec, list(m.name), list(m.position),
                           list(m.velocity), list(m.effort)] for m in got]))
    """)
    listener = subprocess.Popen([sys.executable, "-c", listener_code, str(len(recorded))], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The player's writer keeps the last 1000 (the recorded QoS) and the listener is a plain
        # rclpy node: play at twice the recorded pace, which it follows on a loaded machine too.
        play = subprocess.run([sys.executable, "-m", "fxtsmc_tools.bag", "play", str(bag), "--topics", "/joint_states",
                               "--rate", "2", "--wait-for-subscribers", "30"], env=env, capture_output=True,
                              text=True, timeout=300)
        assert play.returncode == 0, play.stderr
        out, err = listener.communicate(timeout=150)
    finally:
        listener.kill()
    replayed = [tuple(x) for x in json.loads(out)]
    assert len(replayed) == len(recorded) == 10_001
    assert replayed == [tuple(x) for x in recorded]


def test_report_bad_input_is_a_clear_error(paper68_run, tmp_path):
    _, bag, _, env = paper68_run

    def report(path) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "report", str(path)], env=env,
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


def test_a_dying_node_fails_the_bringup_and_leaves_no_orphans(ros_env):
    domain = ros_env["ROS_DOMAIN_ID"]
    process = _bringup(ros_env, "--control-rate", RATE, "--physics-rate", RATE, "--no-record")
    try:
        deadline = time.monotonic() + 120
        controller = []
        while not controller and time.monotonic() < deadline:
            controller = [pid for pid in _processes_in_domain(domain)
                          if b"controller_node" in Path(f"/proc/{pid}/cmdline").read_bytes()]
            time.sleep(0.2)
        assert controller, "the controller never started"
        time.sleep(3.0)  # mid-run
        os.kill(controller[0], signal.SIGKILL)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 3
    assert "controller exited with -9" in err and "every process it started is stopped" in err
    assert "Traceback" not in err
    assert _wait_for_no_processes(domain) == []


def test_ctrl_c_stops_every_process(ros_env):
    domain = ros_env["ROS_DOMAIN_ID"]
    process = _bringup(ros_env, "--control-rate", RATE, "--physics-rate", RATE, "--no-record")
    try:
        deadline = time.monotonic() + 120
        while len(_processes_in_domain(domain)) < 4 and time.monotonic() < deadline:
            time.sleep(0.2)
        time.sleep(3.0)
        process.send_signal(signal.SIGINT)
        out, err = process.communicate(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 130, err[-2000:]
    assert "interrupted" in err and "Traceback" not in err
    assert _wait_for_no_processes(domain) == []
