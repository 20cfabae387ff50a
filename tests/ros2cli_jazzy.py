"""What Jazzy's ros2cli prints, as test data: one session of `ros2` commands (STEPS) against our
nodes (tests/ros2cli_demo_node.py and the controller with config/paper.yaml), each command's
stdout, stderr and exit code recorded in tests/data/ros2cli_jazzy.yaml, which
tests/test_ros2cli_jazzy.py replays against the wheel-only `ros2` (fxtsmc_ros2cli).

Recorded with the real ros2cli first on PATH (ros2/ros2cli and ros2/rosidl_runtime_py, branch
jazzy, installed from their sources into a scratch venv outside this repository; never into the
project), its daemon started before the first command and stopped after the last:

    source env.sh
    ROS_DOMAIN_ID=177 python tests/ros2cli_jazzy.py --ros2 /path/to/venv/bin/ros2 \
        --out tests/data/ros2cli_jazzy.yaml

(with the environment that real `ros2` needs, e.g. that venv's ROS libraries on
LD_LIBRARY_PATH). The nodes run with this checkout's Python; only `ros2` is the real one.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).with_name("data")
RECORDING = DATA / "ros2cli_jazzy.yaml"
DEMO_NODE = Path(__file__).with_name("ros2cli_demo_node.py")
NODES = {"/demo_node": [str(DEMO_NODE)],
         "/fxtsmc_controller": ["-m", "fxtsmc_controller.controller_node", "--ros-args", "--params-file",
                                str(ROOT / "config" / "paper.yaml")]}
COMMAND_TIMEOUT_S = 60.0
INTERRUPT_AFTER_S = 4.0  # `topic hz` runs until Ctrl-C: it gets a SIGINT after this long
STARTUP_DEADLINE_S = 120.0

# (id, argv after `ros2`, kind): "exact" compares stdout, stderr and exit code; "listing" too,
# retried by the replay while a node is still being discovered; "interrupted" gets a SIGINT
# after INTERRUPT_AFTER_S and compares with every number replaced (rates and times vary).
# {data} is tests/data. In order: the set and load steps change the demo node for those after.
STEPS = (
    ("run_missing_package", ["run", "no_such_package", "plant"], "exact"),
    ("run_missing_executable", ["run", "fxtsmc_tools", "no_such_executable"], "exact"),
    ("node_list", ["node", "list"], "listing"),
    ("node_list_count", ["node", "list", "--count-nodes"], "listing"),
    ("param_get_double_array", ["param", "get", "/demo_node", "gains"], "exact"),
    ("param_get_integer", ["param", "get", "/demo_node", "count"], "exact"),
    ("param_get_string", ["param", "get", "/demo_node", "robot_name"], "exact"),
    ("param_get_bool", ["param", "get", "/demo_node", "enabled"], "exact"),
    ("param_get_string_array", ["param", "get", "/demo_node", "joints"], "exact"),
    ("param_get_integer_array", ["param", "get", "/demo_node", "limits"], "exact"),
    ("param_get_hide_type", ["param", "get", "/demo_node", "gains", "--hide-type"], "exact"),
    ("param_get_relative_name", ["param", "get", "demo_node", "count", "--hide-type"], "exact"),
    ("param_get_double", ["param", "get", "/fxtsmc_controller", "control_period_s"], "exact"),
    ("param_get_controller_gains", ["param", "get", "/fxtsmc_controller", "k_s"], "exact"),
    ("param_get_not_set", ["param", "get", "/demo_node", "no_such_parameter"], "exact"),
    ("param_get_missing_node", ["param", "get", "/no_such_node", "gains", "--timeout", "1"], "exact"),
    ("param_list_node", ["param", "list", "/demo_node"], "exact"),
    ("param_list_types", ["param", "list", "/demo_node", "--param-type"], "exact"),
    ("param_list_prefixes", ["param", "list", "/demo_node", "--param-prefixes", "g", "co"], "exact"),
    ("param_list_filter", ["param", "list", "/demo_node", "--filter", "(g|co).*"], "exact"),
    ("param_list_all", ["param", "list"], "listing"),
    ("param_describe", ["param", "describe", "/demo_node", "gains", "robot_name", "count"], "exact"),
    ("param_describe_controller", ["param", "describe", "/fxtsmc_controller", "k_s", "switching"], "exact"),
    ("param_dump", ["param", "dump", "/demo_node"], "exact"),
    ("param_dump_controller", ["param", "dump", "/fxtsmc_controller"], "exact"),
    ("param_set", ["param", "set", "/demo_node", "gains", "[1.0, 2.0]"], "exact"),
    ("param_get_after_set", ["param", "get", "/demo_node", "gains"], "exact"),
    ("param_set_refused", ["param", "set", "/demo_node", "gains", "[-1.0, 2.0]"], "exact"),
    ("param_set_read_only", ["param", "set", "/demo_node", "robot_name", "other"], "exact"),
    ("param_set_wrong_type", ["param", "set", "/demo_node", "gains", "[1, 2]"], "exact"),
    ("param_set_pairs", ["param", "set", "/demo_node", "gains", "[5.0]", "count", "8"], "exact"),
    ("param_set_odd", ["param", "set", "/demo_node", "gains"], "exact"),
    ("param_set_controller", ["param", "set", "/fxtsmc_controller", "k_s", "[300.0, 100.0, 35.0]"], "exact"),
    ("param_set_controller_refused", ["param", "set", "/fxtsmc_controller", "k_s", "[-1.0, 100.0, 35.0]"],
     "exact"),
    ("param_set_count", ["param", "set", "/demo_node", "count", "8"], "exact"),
    ("param_load_no_wildcard", ["param", "load", "/demo_node", "{data}/ros2cli_demo_params.yaml",
                                "--no-use-wildcard"], "exact"),
    ("param_get_after_no_wildcard", ["param", "get", "/demo_node", "count"], "exact"),
    ("param_load", ["param", "load", "/demo_node", "{data}/ros2cli_demo_params.yaml"], "exact"),
    ("param_get_after_load", ["param", "get", "/demo_node", "gains"], "exact"),
    ("param_load_wildcard", ["param", "load", "/demo_node", "{data}/ros2cli_demo_params.yaml", "--use-wildcard"],
     "exact"),
    ("param_get_after_wildcard", ["param", "get", "/demo_node", "count"], "exact"),
    ("topic_list", ["topic", "list"], "listing"),
    ("topic_list_types", ["topic", "list", "-t"], "listing"),
    ("topic_list_count", ["topic", "list", "-c"], "listing"),
    ("topic_list_verbose", ["topic", "list", "-v"], "listing"),
    ("topic_echo", ["topic", "echo", "/demo_state", "--once"], "exact"),
    ("topic_echo_type", ["topic", "echo", "/demo_state", "sensor_msgs/msg/JointState", "--once"], "exact"),
    ("topic_echo_field_float64_sequence", ["topic", "echo", "/demo_state", "--once", "--field", "position"],
     "exact"),
    ("topic_echo_field_empty_sequence", ["topic", "echo", "/demo_state", "--once", "--field", "velocity"],
     "exact"),
    ("topic_echo_field_strings", ["topic", "echo", "/demo_state", "--once", "--field", "name"], "exact"),
    ("topic_echo_field_message", ["topic", "echo", "/demo_state", "--once", "--field", "header"], "exact"),
    ("topic_echo_field_integer", ["topic", "echo", "/demo_state", "--once", "--field", "header.stamp.sec"],
     "exact"),
    ("topic_echo_field_string", ["topic", "echo", "/demo_state", "--once", "--field", "header.frame_id"], "exact"),
    ("topic_echo_csv", ["topic", "echo", "/demo_state", "--once", "--csv"], "exact"),
    ("topic_echo_flow_style", ["topic", "echo", "/demo_state", "--once", "--flow-style"], "exact"),
    ("topic_echo_truncate", ["topic", "echo", "/demo_state", "--once", "-l", "2"], "exact"),
    ("topic_echo_nested_messages", ["topic", "echo", "/demo_array", "--once"], "exact"),
    ("topic_echo_field_message_sequence", ["topic", "echo", "/demo_array", "--once", "--field", "layout.dim"],
     "exact"),
    ("topic_echo_field_nested_message", ["topic", "echo", "/demo_array", "--once", "--field", "layout"], "exact"),
    ("topic_echo_field_data", ["topic", "echo", "/demo_array", "--once", "--field", "data"], "exact"),
    ("topic_echo_array_csv", ["topic", "echo", "/demo_array", "--once", "--csv"], "exact"),
    ("topic_echo_no_arrays", ["topic", "echo", "/demo_state", "--once", "--no-arr"], "exact"),
    ("topic_echo_no_strings", ["topic", "echo", "/demo_state", "--once", "--no-str"], "exact"),
    ("topic_echo_filter", ["topic", "echo", "/demo_state", "--once", "--field", "header.stamp", "--filter",
                           "m.sec == 12 and m.nanosec > 0"], "exact"),
    ("topic_echo_csv_truncate", ["topic", "echo", "/demo_state", "--once", "--csv", "-l", "2"], "exact"),
    ("topic_echo_csv_no_arrays", ["topic", "echo", "/demo_state", "--once", "--csv", "--no-arr", "--no-str"],
     "exact"),
    ("topic_echo_fixed_array", ["topic", "echo", "/demo_pose", "--once", "-l", "4"], "exact"),
    ("topic_echo_fixed_array_no_arr", ["topic", "echo", "/demo_pose", "--once", "--no-arr"], "exact"),
    ("topic_echo_field_fixed_array", ["topic", "echo", "/demo_pose", "--once", "--field", "covariance"], "exact"),
    ("topic_echo_nested_no_arr", ["topic", "echo", "/demo_array", "--once", "--no-arr"], "exact"),
    ("topic_echo_raw", ["topic", "echo", "/demo_array", "--once", "--raw"], "exact"),
    ("topic_echo_qos", ["topic", "echo", "/demo_state", "--once", "--qos-reliability", "reliable",
                        "--qos-depth", "5", "--field", "header.frame_id"], "exact"),
    ("topic_echo_mixed_qos", ["topic", "echo", "/demo_mixed", "--once", "--field", "data", "--filter",
                              "m == 'best effort'"], "exact"),
    ("topic_echo_invalid_field", ["topic", "echo", "/demo_state", "--once", "--field", "nope"], "exact"),
    ("topic_echo_empty_field", ["topic", "echo", "/demo_state", "--once", "--field", "."], "exact"),
    ("topic_echo_invalid_type", ["topic", "echo", "/demo_state", "no_such_pkg/msg/Nothing", "--once"], "exact"),
    ("topic_echo_missing_topic", ["topic", "echo", "/no_such_topic", "--timeout", "1"], "exact"),
    ("topic_hz", ["topic", "hz", "/demo"], "interrupted"),
    ("topic_hz_window", ["topic", "hz", "/demo", "--window", "5"], "interrupted"),
    ("topic_hz_filter", ["topic", "hz", "/demo", "--filter", "m.data > 0"], "interrupted"),
)


def command_argv(step_argv: list[str]) -> list[str]:
    return [part.replace("{data}", str(DATA)) for part in step_argv]


def run_command(ros2: list[str], argv: list[str], kind: str, env: dict,
                interrupt_after_s: float = INTERRUPT_AFTER_S) -> dict:
    """One command: {"exit": code, "stdout": text, "stderr": text}; an "interrupted" one gets
    its SIGINT after interrupt_after_s."""
    if kind != "interrupted":
        done = subprocess.run([*ros2, *command_argv(argv)], env=env, cwd=ROOT, capture_output=True, text=True,
                              timeout=COMMAND_TIMEOUT_S)
        return {"exit": done.returncode, "stdout": done.stdout, "stderr": done.stderr}
    process = subprocess.Popen([*ros2, *command_argv(argv)], env=env, cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(interrupt_after_s)
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C at a terminal: the whole group
    stdout, stderr = process.communicate(timeout=COMMAND_TIMEOUT_S)
    return {"exit": process.returncode, "stdout": stdout, "stderr": stderr}


def start_nodes(env: dict) -> list[subprocess.Popen]:
    return [subprocess.Popen([sys.executable, *argv], env=env, cwd=ROOT, stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL) for argv in NODES.values()]


def stop_nodes(processes: list[subprocess.Popen]) -> None:
    for process in processes:
        process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=20)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def wait_until_listed(ros2: list[str], env: dict) -> None:
    """Until `ros2 node list` names every node of NODES (the nodes started, and discovered)."""
    deadline = time.monotonic() + STARTUP_DEADLINE_S
    while time.monotonic() < deadline:
        listed = subprocess.run([*ros2, "node", "list"], env=env, capture_output=True, text=True,
                                timeout=COMMAND_TIMEOUT_S).stdout.split()
        if set(NODES) <= set(listed):
            return
        time.sleep(0.5)
    raise RuntimeError(f"{sorted(NODES)} not listed within {STARTUP_DEADLINE_S:g} s")


def record(ros2: str, out: Path) -> None:
    env = dict(os.environ)
    interpreter = Path(ros2).read_text().splitlines()[0].removeprefix("#!").strip()  # the real ros2cli's Python
    version = subprocess.run([interpreter, "-c", "import importlib.metadata as m; print('ros2cli', "
                              "m.version('ros2cli'), 'rosidl_runtime_py', m.version('rosidl_runtime_py'))"],
                             capture_output=True, text=True, env=env)
    subprocess.run([ros2, "daemon", "start"], env=env, check=True, capture_output=True)
    processes = start_nodes(env)
    try:
        wait_until_listed([ros2], env)
        steps = [{"id": step_id, "argv": argv, "kind": kind, **run_command([ros2], argv, kind, env)}
                 for step_id, argv, kind in STEPS]
    finally:
        stop_nodes(processes)
        subprocess.run([ros2, "daemon", "stop"], env=env, capture_output=True)
    header = (f"# Jazzy's ros2cli ({version.stdout.strip()}, from source, branch jazzy), recorded by\n"
              f"#   ROS_DOMAIN_ID={env.get('ROS_DOMAIN_ID', '0')} python tests/ros2cli_jazzy.py --ros2 REAL_ROS2 "
              f"--out {out.relative_to(ROOT) if out.is_relative_to(ROOT) else out}\n"
              "# (tests/ros2cli_jazzy.py says how); each step is `ros2 ARGV` ({data}: tests/data), its daemon running.\n")
    out.write_text(header + yaml.safe_dump({"steps": steps}, sort_keys=False, allow_unicode=True, width=100))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ros2", default=shutil.which("ros2"), help="the real ros2 (default: the one on PATH)")
    parser.add_argument("--out", type=Path, default=RECORDING)
    args = parser.parse_args()
    record(args.ros2, args.out.resolve())


if __name__ == "__main__":
    main()
