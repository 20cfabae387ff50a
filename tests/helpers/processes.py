"""Starting and ending the processes of a test: a node module with its log, a node through
`ros2 run`, and their ends (SIGINT as `ros2 launch` sends it, SIGKILL only past a deadline)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

RUN_TIMEOUT_S = 120.0  # wall, for a node refused at start-up (its imports take a few seconds)


def terminate(process: subprocess.Popen, timeout_s: float) -> None:
    """SIGTERM, then SIGKILL if the process has not exited within timeout_s."""
    process.terminate()
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def start_node(module: str, env: dict, log_dir: Path, *ros_args: str) -> subprocess.Popen:
    """`python -m MODULE --ros-args ROS_ARGS...`, stdout and stderr into log_dir/<module's last name>.log."""
    with open(Path(log_dir) / f"{module.rsplit('.', 1)[-1]}.log", "wb") as log:  # the child keeps its fd
        return subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args],
                                env=env, stdout=log, stderr=subprocess.STDOUT)


def stop_nodes(processes, timeout_s: float = 5.0) -> None:
    """SIGINT to every process still running, then wait for each (SIGKILL past timeout_s)."""
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=timeout_s)


def killpg_quietly(pid: int, sig: int) -> None:
    """A signal to a process group that may already be gone."""
    try:
        os.killpg(pid, sig)
    except ProcessLookupError:
        pass


def run_node(env: dict, package: str, executable: str, *parameters: str, stderr=subprocess.DEVNULL) -> subprocess.Popen:
    """`ros2 run PACKAGE EXECUTABLE --ros-args -p P...` in a process group of its own."""
    args = ["ros2", "run", package, executable, "--ros-args"]
    for parameter in parameters:
        args += ["-p", parameter]
    return subprocess.Popen(args, env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=stderr, text=True)


def stop_node(process: subprocess.Popen, timeout_s: float = 20.0) -> None:
    """SIGINT to a run_node's process group, SIGKILL past timeout_s."""
    try:
        killpg_quietly(process.pid, signal.SIGINT)
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        killpg_quietly(process.pid, signal.SIGKILL)
        process.wait()
