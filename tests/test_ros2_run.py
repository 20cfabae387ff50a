"""The packages as ROS sees them: executables found through the ament index with `ros2 run`,
and the controller's gains read and tuned with `ros2 param`, all as real processes."""

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from ament_index_python.packages import get_package_prefix

EXECUTABLES = [("fxtsmc_sim", "plant"), ("fxtsmc_sim", "trajectory"), ("fxtsmc_controller", "controller")]
ROOT = Path(__file__).resolve().parents[1]
PAPER_YAML = ROOT / "config" / "paper.yaml"
ENV_SH = ROOT / "env.sh"
FALLBACK = ROOT / "ros2_ws" / "install" / "ros2cli-fallback"
NODE_TIMEOUT = "30"  # s, --timeout of ros2param's verbs (an int there): how long to look for the node
STARTUP_DEADLINE_S = 120.0  # wall; bounds a node that never comes up, a healthy one takes seconds


@pytest.mark.parametrize("package, executable", EXECUTABLES)
def test_executables_are_in_the_ament_layout(package, executable):
    path = Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK)


def _sourced(path_entries: list[str]) -> tuple[str, list[str]]:
    """`source env.sh` in a fresh bash whose PATH is path_entries: (`command -v ros2`, PATH after)."""
    script = f'source "{ENV_SH}" >/dev/null && command -v ros2 && printf "%s\\n" "$PATH"'
    env = dict(os.environ, PATH=os.pathsep.join(path_entries))
    result = subprocess.run(["bash", "-c", script], env=env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    found, path = result.stdout.splitlines()
    return found, path.split(os.pathsep)


def _path_without_any_ros2() -> list[str]:
    """This process's PATH less every folder that holds a `ros2` (ours included)."""
    return [entry for entry in os.environ["PATH"].split(os.pathsep)
            if entry and not os.access(os.path.join(entry, "ros2"), os.X_OK)]


def test_ros2_is_ours_only_where_no_other_exists(tmp_path):
    """env.sh appends our fallback folder to PATH only when no `ros2` was found before it."""
    # No other ros2: ours, once, at the very end of PATH.
    found, path = _sourced(_path_without_any_ros2())
    assert found == str(FALLBACK / "ros2")
    assert path[-1] == str(FALLBACK) and path.count(str(FALLBACK)) == 1
    # Another ros2 (a stub standing in for a full ROS 2 install) earlier on PATH: it stays the
    # one found, and ours is not added at all.
    other = tmp_path / "opt_ros_jazzy_bin"
    other.mkdir()
    (other / "ros2").write_text("#!/bin/sh\necho real ros2\n")
    (other / "ros2").chmod(0o755)
    found, path = _sourced([str(other), *_path_without_any_ros2()])
    assert found == str(other / "ros2")
    assert not any("ros2cli-fallback" in entry for entry in path)
    # And the environment these tests run in is one of the two.
    which = shutil.which("ros2")
    assert which is not None
    if "ros2cli-fallback" in which:
        assert os.environ["PATH"].split(os.pathsep)[-1] == str(Path(which).parent)


def _kill_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except ProcessLookupError:
        pass  # the whole group has ended already


def _ros2(env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout)


def _param(env, verb: str, *args: str) -> subprocess.CompletedProcess:
    """`ros2 param VERB ARGS --timeout NODE_TIMEOUT`: each CLI process must discover the node anew."""
    return _ros2(env, "param", verb, *args, "--timeout", NODE_TIMEOUT)


def _wait_for_parameter(env, node: str, name: str) -> subprocess.CompletedProcess:
    """`ros2 param get NODE NAME`, repeated until it answers or STARTUP_DEADLINE_S passes: the
    node's process may still be starting, or its parameter services still being discovered."""
    deadline = time.monotonic() + STARTUP_DEADLINE_S
    while True:
        result = _param(env, "get", node, name)
        if result.returncode == 0 or time.monotonic() > deadline:
            return result


def test_ros2_run_controller_and_tune_it_with_ros2_param(ros_env):
    controller = subprocess.Popen(["ros2", "run", "fxtsmc_controller", "controller", "--ros-args",
                                   "--params-file", str(PAPER_YAML)], env=ros_env, start_new_session=True,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        get = _wait_for_parameter(ros_env, "/fxtsmc_controller", "k_s")
        assert get.returncode == 0, get.stderr
        assert get.stdout.strip() == "Double values are: [200.0, 100.0, 35.0]"
        accepted = _param(ros_env, "set", "/fxtsmc_controller", "k_s", "[300.0, 100.0, 35.0]")
        assert accepted.stdout.strip() == "Set parameter successful"
        refused = _param(ros_env, "set", "/fxtsmc_controller", "k_s", "[-1.0, 100.0, 35.0]")
        assert "Setting parameter failed: k_s:" in refused.stderr and ">= 0" in refused.stderr
        after = _param(ros_env, "get", "/fxtsmc_controller", "k_s")
        assert after.stdout.strip() == "Double values are: [300.0, 100.0, 35.0]"  # unchanged
        read_only = _param(ros_env, "set", "/fxtsmc_controller", "joints", "[a, b, c]")
        assert "Setting parameter failed" in read_only.stderr
    finally:
        _kill_group(controller.pid, signal.SIGINT)  # Ctrl-C at a terminal: the whole group
        try:
            controller.wait(timeout=20)
        finally:
            _kill_group(controller.pid, signal.SIGKILL)
    assert controller.returncode == 0


def test_sigterm_to_ros2_run_stops_the_node_too(ros_env):
    run = subprocess.Popen(["ros2", "run", "fxtsmc_sim", "trajectory"], env=ros_env, start_new_session=True,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        nodes = []
        deadline = time.monotonic() + STARTUP_DEADLINE_S
        while "/fxtsmc_trajectory" not in nodes and time.monotonic() < deadline:
            nodes = _ros2(ros_env, "node", "list").stdout.split()
        assert "/fxtsmc_trajectory" in nodes
        run.send_signal(signal.SIGTERM)  # to `ros2` alone, as a supervisor would
        run.wait(timeout=20)
        deadline = time.monotonic() + 20  # wall; the node's clean shutdown takes well under 1 s
        while (left := subprocess.run(["pgrep", "-g", str(run.pid)], capture_output=True).stdout) and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        assert left == b""  # the node ended too, not left behind as an orphan
    finally:
        _kill_group(run.pid, signal.SIGKILL)
