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
PAPER_YAML = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


@pytest.mark.parametrize("package, executable", EXECUTABLES)
def test_executables_are_in_the_ament_layout(package, executable):
    path = Path(get_package_prefix(package)) / "lib" / package / executable
    assert path.is_file() and os.access(path, os.X_OK)


def test_ros2_is_ours_only_where_no_other_exists():
    # env.sh appends our fallback folder to PATH only when no `ros2` was found before it.
    found = shutil.which("ros2")
    assert found is not None
    if "ros2cli-fallback" in found:
        assert os.environ["PATH"].split(os.pathsep).index(str(Path(found).parent)) == len(
            os.environ["PATH"].split(os.pathsep)) - 1


def _kill_group(pid: int, sig: int) -> None:
    try:
        os.killpg(pid, sig)
    except ProcessLookupError:
        pass  # the whole group has ended already


def _ros2(env, *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout)


def test_ros2_run_controller_and_tune_it_with_ros2_param(ros_env):
    controller = subprocess.Popen(["ros2", "run", "fxtsmc_controller", "controller", "--ros-args",
                                   "--params-file", str(PAPER_YAML)], env=ros_env, start_new_session=True,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        get = _ros2(ros_env, "param", "get", "/fxtsmc_controller", "k_s")
        assert get.returncode == 0, get.stderr
        assert get.stdout.strip() == "Double values are: array('d', [200.0, 100.0, 35.0])"
        accepted = _ros2(ros_env, "param", "set", "/fxtsmc_controller", "k_s", "[300.0, 100.0, 35.0]")
        assert accepted.stdout.strip() == "Set parameter successful"
        refused = _ros2(ros_env, "param", "set", "/fxtsmc_controller", "k_s", "[-1.0, 100.0, 35.0]")
        assert "Setting parameter failed: k_s:" in refused.stderr and ">= 0" in refused.stderr
        after = _ros2(ros_env, "param", "get", "/fxtsmc_controller", "k_s")
        assert after.stdout.strip() == "Double values are: array('d', [300.0, 100.0, 35.0])"  # unchanged
        read_only = _ros2(ros_env, "param", "set", "/fxtsmc_controller", "joints", "[a, b, c]")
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
        deadline = time.monotonic() + 60
        while "/fxtsmc_trajectory" not in nodes and time.monotonic() < deadline:
            nodes = _ros2(ros_env, "node", "list").stdout.split()
        assert "/fxtsmc_trajectory" in nodes
        run.send_signal(signal.SIGTERM)  # to `ros2` alone, as a supervisor would
        run.wait(timeout=20)
        time.sleep(0.5)
        assert subprocess.run(["pgrep", "-g", str(run.pid)], capture_output=True).stdout == b""
    finally:
        _kill_group(run.pid, signal.SIGKILL)
