"""The wheel-only `ros2` verbs (fxtsmc_ros2cli): pure helpers first, then real processes
over real DDS against tests/ros2cli_demo_node.py: what varies from run to run (the /demo count,
`topic hz --duration`, an fxtsmc extension) and `ros2 run` of a package of our own. What Jazzy's
ros2cli prints for each verb is compared in tests/test_ros2cli_jazzy.py, against its recording."""

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers.processes import terminate
from fxtsmc_ros2cli.param import parameters_from_file
from fxtsmc_ros2cli.topic import RateMeter, message_to_csv, message_to_yaml

DEMO_NODE = Path(__file__).with_name("ros2cli_demo_node.py")
CLI_TIMEOUT_S = 60.0  # per CLI process; discovery alone can take up to Fast DDS's 3 s announcement period
NODE_TIMEOUT = "20"  # s, the param verbs' --timeout (ros2param's, an int): how long to look for the node
STARTUP_DEADLINE_S = 120.0  # wall; bounds a demo node that never comes up (a healthy one: seconds)


def ros2(env: dict, *args: str, timeout: float = CLI_TIMEOUT_S) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fxtsmc_ros2cli", *args], env=env,
                          capture_output=True, text=True, timeout=timeout)


def param(env: dict, verb: str, *args: str) -> subprocess.CompletedProcess:
    """`ros2 param VERB ARGS --timeout NODE_TIMEOUT`: each CLI process discovers the node anew,
    which on a loaded machine may take longer than the verbs' default 5 s."""
    return ros2(env, "param", verb, *args, "--timeout", NODE_TIMEOUT)


def ros2_listing(env: dict, expected_line: str, *args: str, attempts: int = 3) -> subprocess.CompletedProcess:
    """A listing verb, retried like ros2cli's own launch tests do (retry_on_failure): without a
    daemon, a fresh process may miss a participant whose next announcement is still to come."""
    for _ in range(attempts):
        result = ros2(env, *args)
        if result.returncode != 0 or expected_line in result.stdout.splitlines():
            break
    return result


@pytest.fixture
def demo_node(ros_env):
    """tests/ros2cli_demo_node.py running in the test's domain; the env to reach it."""
    process = subprocess.Popen([sys.executable, str(DEMO_NODE)], env=ros_env,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        # Repeated until the node has started and its parameter services are discovered.
        deadline = time.monotonic() + STARTUP_DEADLINE_S
        while (ready := param(ros_env, "get", "/demo_node", "count")).returncode != 0 and \
                time.monotonic() < deadline:
            pass
        assert ready.returncode == 0, (ready.stdout, ready.stderr)
        yield ros_env
    finally:
        terminate(process, 5)


# --- pure helpers, no ROS graph -------------------------------------------------------------

def test_message_yaml_and_csv_match_rosidl_runtime_py_layout():
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    state = JointState(name=["base", "elbow"], position=[0.5, -1.0])
    assert message_to_yaml(state) == (
        "header:\n  stamp:\n    sec: 0\n    nanosec: 0\n  frame_id: ''\n"
        "name:\n- base\n- elbow\nposition:\n- 0.5\n- -1.0\nvelocity: []\neffort: []\n"
    )
    assert message_to_csv(state) == "0,0,,base,elbow,0.5,-1.0,,"
    # Truncation appends '...' as one more element (rosidl_runtime_py's _convert_value).
    long = Float64MultiArray(data=[1.0, 2.0, 3.0, 4.0])
    assert message_to_yaml(long, truncate_length=2).endswith("data:\n- 1.0\n- 2.0\n- '...'\n")


def test_params_file_selects_node_section_and_wildcard(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("/**:\n  ros__parameters:\n    count: 7\n    gains: [0.0]\n"
                    "demo_node:\n  ros__parameters:\n    gains: [1.0, 2.0]\n    nested: {depth: 2}\n"
                    "other:\n  ros__parameters:\n    count: 9\n")
    by_name = {p.name: p for p in parameters_from_file(str(path), "/demo_node", use_wildcard=True)}
    assert sorted(by_name) == ["count", "gains", "nested.depth"]
    assert list(by_name["gains"].value.double_array_value) == [1.0, 2.0]  # node section wins over /**
    assert by_name["count"].value.integer_value == 7
    assert sorted(p.name for p in parameters_from_file(str(path), "/demo_node", use_wildcard=False)) == \
        ["gains", "nested.depth"]
    with pytest.raises(RuntimeError, match="Param file does not contain parameters for /missing"):
        parameters_from_file(str(path), "/missing", use_wildcard=False)


def test_rate_meter_reports_once_per_second_of_messages():
    meter = RateMeter(window_size=10000)
    reports = []
    for k in range(151):  # 3 s of messages at 50 Hz
        meter.on_message(k * 20_000_000)
        reports.append(meter.report())
    lines = [r for r in reports if r]
    assert len(lines) == 2  # the first second only primes the meter, as in ros2topic hz
    assert lines[0].startswith("average rate: 50.000\n\tmin: 0.020s max: 0.020s std dev: 0.00000s window: ")


# --- real processes, real DDS ---------------------------------------------------------------

def test_graph_and_topic_verbs_against_a_live_node(demo_node):
    env = demo_node
    result = ros2_listing(env, "/demo_node", "node", "list")
    assert result.returncode == 0
    assert "/demo_node" in result.stdout.splitlines()
    assert not any(line.startswith("/_ros2cli_") for line in result.stdout.splitlines())  # hidden

    result = ros2_listing(env, "/demo [std_msgs/msg/Float64]", "topic", "list", "-t")
    assert "/demo [std_msgs/msg/Float64]" in result.stdout.splitlines()

    result = ros2(env, "topic", "echo", "/demo", "--once")
    assert result.returncode == 0, result.stderr
    assert re.fullmatch(r"data: \d+\.\d+\n---\n", result.stdout)

    result = ros2(env, "topic", "hz", "/demo", "--duration", "7")
    assert result.returncode == 0, result.stderr
    rates = [float(r) for r in re.findall(r"^average rate: (\d+\.\d{3})$", result.stdout, re.MULTILINE)]
    assert rates, result.stdout
    assert all(25.0 < rate < 75.0 for rate in rates)  # the demo node publishes at 50 Hz; loose on purpose


def test_missing_node_topic_and_package_fail_cleanly(ros_env):
    result = ros2(ros_env, "param", "get", "/no_such_node", "gains", "--timeout", "1")
    assert (result.returncode, result.stderr) == (1, "Node not found\n")

    result = ros2(ros_env, "topic", "echo", "/no_such_topic", "--timeout", "1")
    assert result.returncode == 1
    assert result.stderr == "Could not determine the type for the passed topic\n"

    result = ros2(ros_env, "run", "no_such_package", "plant")
    assert (result.returncode, result.stderr) == (1, "Package 'no_such_package' not found\n")
    result = ros2(ros_env, "run", "fxtsmc_tools", "no_such_executable")
    assert (result.returncode, result.stderr) == (1, "No executable found\n")


def test_run_executes_from_package_lib_with_its_arguments_and_exit_code(ros_env, tmp_path):
    """A package of our own in an extra ament prefix: `<prefix>/lib/<pkg>/<exe>`."""
    (tmp_path / "share/ament_index/resource_index/packages").mkdir(parents=True)
    (tmp_path / "share/ament_index/resource_index/packages/demo_pkg").touch()
    executable = tmp_path / "lib/demo_pkg/hello"
    executable.parent.mkdir(parents=True)
    executable.write_text('#!/bin/sh\necho "hello $*"\nexit 3\n')
    executable.chmod(0o755)
    env = dict(ros_env, AMENT_PREFIX_PATH=os.pathsep.join([str(tmp_path), ros_env.get("AMENT_PREFIX_PATH", "")]))
    result = ros2(env, "run", "demo_pkg", "hello", "a", "--ros-args", "-p", "x:=1")
    assert (result.returncode, result.stdout) == (3, "hello a --ros-args -p x:=1\n")


def test_help_for_every_verb():
    env = dict(os.environ)
    for verb in (["run"], ["node", "list"], ["topic", "list"], ["topic", "echo"], ["topic", "hz"],
                 *(["param", v] for v in ("get", "set", "list", "describe", "dump", "load"))):
        result = ros2(env, *verb, "--help")
        assert result.returncode == 0 and result.stdout.startswith(f"usage: ros2 {' '.join(verb)}"), verb
