"""`fxtsmc bringup` through real processes and real DDS: the same numbers as the in-process loop,
a bag the report reads back to the same numbers, and no orphans on a crash or a Ctrl-C."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

RATE = "1000"  # control = physics = 1 kHz: 10 000 lockstep steps, about half a minute here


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


def test_bringup_matches_in_process_and_the_bag_reads_back(ros_env, tmp_path):
    bag = tmp_path / "paper68-run"
    process = _bringup(ros_env, "--control-rate", RATE, "--physics-rate", RATE, "--json", "-o", str(bag),
                       "--plots", str(tmp_path / "figures"))
    try:
        out, err = process.communicate(timeout=600)
    finally:
        process.kill()
    assert process.returncode == 0, err[-3000:]
    live = json.loads(out)
    simulate = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "simulate", "--scenario", "paper68",
                               "--control-rate", RATE, "--physics-rate", RATE, "--json"],
                              env=ros_env, capture_output=True, text=True, timeout=300)
    in_process = json.loads(simulate.stdout)
    # Lockstep with the trajectory on the physics time grid: the same floats as the in-process
    # loop, so every metric is equal bit for bit.
    for key in ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
                "settling_time_s"):
        assert live[key] == in_process[key], key
    assert live["steps"] == 10_000 and live["exit_codes"] == {"plant": 0, "controller": 0, "trajectory": 0,
                                                               "recorder": 0}
    assert live["report_matches_live"] is True and len(live["figures"]) == 7
    # The bag: every topic of the graph, one diagnostics message per step, the parameters in force.
    report = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "report", str(bag), "--json"],
                            env=ros_env, capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr
    counts = json.loads(report.stdout)["message_counts"]
    # States 0..10 000 and an answer to each; the answer to the horizon state is not applied.
    assert counts["/fxtsmc_controller/diagnostics"] == 10_001
    assert counts["/effort_controller/commands"] == 10_001
    assert counts["/joint_states"] == 10_001
    assert counts["/reference"] == 10_001 and counts["/clock"] == 10_001 and counts["/perturbation"] == 10_001
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    assert parameters["fxtsmc_controller"]["ros__parameters"]["k_s"] == [200.0, 100.0, 35.0]
    assert "stdout" not in err and "Traceback" not in err
    assert "t =" in err  # the progress line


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
