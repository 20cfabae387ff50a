"""The parameters of the plant and the trajectory node: one table each (fxtsmc_sim.node_parameters,
through fxtsmc_node.parameter_table, the mechanism the controller shares), every run-time set
either applied or refused with a reason, read-only ones refused as read-only, and a bad
parameter at start-up ending a node with one line on stderr and exit code 2.

The pure checks are tested without ROS. The rest runs real processes on real DDS (localhost, a
domain of their own): `ros2 param set` with our CLI (as tests/test_ros2_run.py) for what a user
types, the standard SetParameters service from an rclpy probe where a run needs many sets, and
the probe's own topics to see that an accepted set took effect. Waits are polls with deadlines
(a deadline bounds a failure only); the one measured interval is the free plant's pace.
"""

import math
import signal
import subprocess
import time

import numpy as np
import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32
from trajectory_msgs.msg import JointTrajectory

from helpers.numbers import refusal
from helpers.processes import RUN_TIMEOUT_S, killpg_quietly as os_killpg, run_node as _run_node, stop_node as _stop
from helpers.ros2 import assert_param_refused as _assert_refused, ros2_param as _param
from helpers.waiting import spin_until
from fxtsmc_controller.parameters import PARAMETERS as CONTROLLER_PARAMETERS
from fxtsmc_msgs_py import interface as fx
from fxtsmc_node.parameter_table import ParameterSpec, check_value, check_values, descriptor
from fxtsmc_sim.node_parameters import (
    PLANT_PARAMETERS, TRAJECTORY_PARAMETERS, mode_rule, plant_rates_rule, scenario_conflict,
)
from fxtsmc_sim.robot_source import source_problem
from fxtsmc_sim.scenarios import SCENARIOS

DEADLINE_S = 120.0  # wall, bounds one wait for a failure only; a healthy one takes seconds
PLANT = "/fxtsmc_plant"
TRAJECTORY = "/fxtsmc_trajectory"


# ------------------------------------------------------------------ the tables, without ROS

@pytest.mark.parametrize("table", [PLANT_PARAMETERS, TRAJECTORY_PARAMETERS, CONTROLLER_PARAMETERS])
def test_every_table_declares_each_name_once_and_its_defaults_pass_its_own_checks(table):
    names = [spec.name for spec in table]
    assert len(names) == len(set(names))
    assert all(isinstance(spec, ParameterSpec) and spec.description for spec in table)
    if table is not CONTROLLER_PARAMETERS:  # the controller's arrays are checked by Gains
        assert isinstance(check_values(table, {s.name: s.default for s in table}), dict)
    for spec in table:  # a float default for a float
        if spec.type == "double":
            assert isinstance(spec.default, float), spec.name


def test_read_only_is_what_a_running_node_could_not_honour():
    plant_read_only = {s.name for s in PLANT_PARAMETERS if s.read_only}
    assert plant_read_only == {"scenario", "urdf", "robot_description", "robot_description_root", "physics_rate_hz", "control_rate_hz", "mode",
                               "duration_s", "clock_rate_hz", "tf_rate_hz", "min_subscribers", "autostart",
                               "encoder_counts_per_rev", "coulomb_friction"}  # the plant's sensors and friction
    assert {s.name for s in TRAJECTORY_PARAMETERS if s.read_only} == {
        "scenario", "urdf", "robot_description", "robot_description_root", "time_grid_hz", "control_rate_hz"}


def test_with_a_urdf_the_scenario_reads_the_robots_name_and_takes_no_other():
    """The pure rules behind declare_scenario_table (the nodes' refusals: tests/test_urdf_graph.py)."""
    assert source_problem("", "") is None and source_problem("/a/panda.urdf", None) is None
    assert source_problem("/a/panda.urdf", "<robot/>").startswith("urdf, robot_description: give the robot one way")
    assert source_problem("<robot/>", "").startswith("urdf: expected a URDF file's path")
    assert source_problem("", "/a/panda.urdf").startswith("robot_description: expected the URDF's XML text")
    assert source_problem("", "<robot/>", "/") is None  # the folder of robot_description's meshes
    assert source_problem("/a/panda.urdf", "", "/").startswith(
        "robot_description_root: the folder robot_description's meshes resolve from, given without robot_description")
    assert source_problem("", "<robot/>", "/no/such/folder") == \
        "robot_description_root: /no/such/folder: no such folder"
    assert scenario_conflict("panda", "panda", "urdf") is None
    assert scenario_conflict("paper68", "panda", "urdf").startswith(
        "scenario: 'paper68' conflicts with urdf, whose robot 'panda' has its own scenario")
    for table in (PLANT_PARAMETERS, TRAJECTORY_PARAMETERS):  # the description says how it reads
        assert "with urdf or robot_description given it reads the robot's name" in {
            s.name: s for s in table}["scenario"].description


def test_descriptors_come_from_the_table():
    specs = {s.name: s for s in PLANT_PARAMETERS}
    mode = descriptor(specs["mode"])
    assert mode.read_only and mode.type == ParameterType.PARAMETER_STRING
    assert "one of lockstep, free" in mode.additional_constraints and "read-only" in mode.additional_constraints
    watchdog = descriptor(specs["watchdog_timeout_s"])
    assert not watchdog.read_only and watchdog.type == ParameterType.PARAMETER_DOUBLE
    assert "in (0, inf]" in watchdog.additional_constraints and "units s" in watchdog.additional_constraints
    assert descriptor(specs["min_subscribers"]).type == ParameterType.PARAMETER_INTEGER
    # Dynamic typing everywhere: a wrong type reaches our check, which names the parameter.
    assert all(descriptor(s).dynamic_typing for s in (*PLANT_PARAMETERS, *TRAJECTORY_PARAMETERS))


@pytest.mark.parametrize("name, value, message", [
    ("real_time_factor", -1.0, "real_time_factor: must be a finite number in (0, 100] sim s per wall s, got -1.0"),
    ("real_time_factor", 0.0, "real_time_factor: must be a finite number in (0, 100]"),
    ("real_time_factor", math.nan, "real_time_factor: must be a finite number in (0, 100]"),
    ("real_time_factor", 101.0, "real_time_factor: must be a finite number in (0, 100] sim s per wall s, got 101.0"),
    ("watchdog_timeout_s", math.nan, "watchdog_timeout_s: must be a finite number > 0 s"),
    ("watchdog_timeout_s", math.inf, "watchdog_timeout_s: must be a finite number > 0 s"),
    ("watchdog_timeout_s", "0.1", "watchdog_timeout_s: must be a real number, got '0.1'"),
    ("watchdog_timeout_s", True, "watchdog_timeout_s: must be a real number, got True"),
    ("duration_s", -5.0, "duration_s: must be a finite number >= 0 s, got -5.0"),
    ("scenario", "nope", "scenario: must be one of paper68, paper69, iiwa7, got 'nope'"),
    ("mode", 5, "mode: must be a string, got 5"),
    ("perturbation", 1, "perturbation: must be true or false, got 1"),
    ("min_subscribers", -1, "min_subscribers: must be an integer >= 0, got -1"),
    ("min_subscribers", 1.5, "min_subscribers: must be an integer, got 1.5"),
])
def test_bad_plant_values_are_refused_naming_the_parameter_and_the_rule(name, value, message):
    spec = {s.name: s for s in PLANT_PARAMETERS}[name]
    assert check_value(spec, value).startswith(message)
    assert refusal(check_values, PLANT_PARAMETERS, {name: value}).startswith(message)


def test_good_values_pass_and_come_out_as_the_node_uses_them():
    checked = check_values(PLANT_PARAMETERS, {"physics_rate_hz": 10000, "mode": "free", "perturbation": False,
                                              "use_sim_time": "not ours"})
    assert checked == {"physics_rate_hz": 10000.0, "mode": "free", "perturbation": False}
    assert isinstance(checked["physics_rate_hz"], float)  # `-p physics_rate_hz:=10000` is an integer
    window = {s.name: s for s in TRAJECTORY_PARAMETERS}["window_s"]
    assert check_value(window, 0.5) is None and check_value(window, 0.0).startswith("window_s: must be a finite number > 0")
    array = ParameterSpec("k", "double_array", (1.0,), "", (0.0, math.inf), "an array")
    assert check_value(array, [1, 2.5, math.inf]) is None
    assert check_value(array, [1.0, -1.0]) == "k: every entry must be >= 0, got [1.0, -1.0]"
    assert check_value(array, [1.0, math.nan]).startswith("k: every entry must be >= 0")


def test_cross_field_rules():
    assert plant_rates_rule(1000.0, 10000.0) == 10
    assert refusal(plant_rates_rule, 300.0, 1000.0).startswith("physics_rate_hz, control_rate_hz: ")
    assert "whole multiple" in refusal(plant_rates_rule, 300.0, 1000.0)
    # The run-time parameters of the other stepping mode would do nothing: refused.
    assert mode_rule("watchdog_timeout_s", "free") is None and mode_rule("real_time_factor", "free") is None
    assert mode_rule("republish_timeout_s", "lockstep") is None and mode_rule("perturbation", "lockstep") is None
    assert refusal(mode_rule, "watchdog_timeout_s", "lockstep") == (
        "watchdog_timeout_s: acts in free mode only, and this plant runs lockstep (mode is read-only)")
    assert refusal(mode_rule, "republish_timeout_s", "free").startswith("republish_timeout_s: acts in lockstep mode only")
    # The trajectory's point times: the plant's floats, step · (1/physics rate), as in-process.
    from fxtsmc_sim.trajectory_node import point_times

    in_process = np.arange(1200) * 10 * (1.0 / 10000.0)  # closed_loop: arange(m) · substeps · time_step
    assert point_times(200, 1000, 1000.0, 10000.0).tobytes() == in_process[200:].tobytes()
    assert point_times(3, 2, 1000.0, 0.0).tolist() == [3 * (1.0 / 1000.0), 4 * (1.0 / 1000.0)]  # no grid
    assert set(SCENARIOS) == set({s.name: s for s in PLANT_PARAMETERS}["scenario"].choices)


# ------------------------------------------------------------------ processes

def _set(node, executor, target: str, name: str, value):
    """One parameter through the standard SetParameters service: its SetParametersResult."""
    client = node.create_client(SetParameters, f"{target}/set_parameters")
    assert client.wait_for_service(timeout_sec=DEADLINE_S), f"{target} has no parameter service"
    future = client.call_async(SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()]))
    assert spin_until(executor, future.done), f"{target}/set_parameters did not answer"
    node.destroy_client(client)
    return future.result().results[0]


@pytest.mark.parametrize("package, executable, parameter, line", [
    ("fxtsmc_sim", "plant", "scenario:=nope",
     "fxtsmc_plant: parameter refused: scenario: must be one of paper68, paper69, iiwa7, got 'nope'"),
    ("fxtsmc_sim", "plant", "physics_rate_hz:=-1000.0",
     "fxtsmc_plant: parameter refused: physics_rate_hz: must be a finite number > 0 Hz, got -1000.0"),
    ("fxtsmc_sim", "plant", "control_rate_hz:=300.0",
     "fxtsmc_plant: parameter refused: physics_rate_hz, control_rate_hz: physics rate (1000 Hz) must be a "
     "whole multiple of the control rate (300 Hz)"),
    ("fxtsmc_sim", "plant", "mode:=fast",
     "fxtsmc_plant: parameter refused: mode: must be one of lockstep, free, got 'fast'"),
    ("fxtsmc_sim", "trajectory", "window_s:=-1.0",
     "fxtsmc_trajectory: parameter refused: window_s: must be a finite number > 0 s, got -1.0"),
    ("fxtsmc_controller", "controller", "law:=pid",
     "fxtsmc_controller: parameter refused: law: must be one of "),
    ("fxtsmc_sim", "plant", "encoder_counts_per_rev:=-1",
     "fxtsmc_plant: parameter refused: encoder_counts_per_rev: must be an integer >= 0, got -1"),
    ("fxtsmc_sim", "plant", "encoder_counts_per_rev:=1.5",
     "fxtsmc_plant: parameter refused: encoder_counts_per_rev: must be an integer, got 1.5"),
    ("fxtsmc_sim", "plant", "coulomb_friction:=[1.0,2.0]",
     "fxtsmc_plant: parameter refused: coulomb_friction: needs one value (every joint) or one per joint (3), got 2"),
    ("fxtsmc_sim", "plant", "coulomb_friction:=[1.0,-2.0,3.0]",
     "fxtsmc_plant: parameter refused: coulomb_friction: every entry must be >= 0, got [1.0, -2.0, 3.0]"),
    ("fxtsmc_sim", "plant", "coulomb_friction:=[.nan]",
     "fxtsmc_plant: parameter refused: coulomb_friction: every entry must be >= 0, got [nan]"),
    ("fxtsmc_controller", "controller", "velocity_source:=tacho",
     "fxtsmc_controller: parameter refused: velocity_source: must be one of measured, filtered_difference, "
     "got 'tacho'"),
    ("fxtsmc_controller", "controller", "velocity_filter_hz:=-5.0",
     "fxtsmc_controller: parameter refused: velocity_filter_hz: must be a finite number > 0 Hz, got -5.0"),
])
def test_a_bad_parameter_at_start_up_is_one_line_and_exit_2(ros_env, package, executable, parameter, line):
    run = _run_node(ros_env, package, executable, parameter, stderr=subprocess.PIPE)
    try:
        _, stderr = run.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        os_killpg(run.pid, signal.SIGKILL)
    assert run.returncode == 2, stderr
    assert len(stderr.splitlines()) == 1 and stderr.startswith(line), stderr  # no traceback


def test_trajectory_node_applies_window_and_horizon_and_refuses_the_rest(ros_env, probe):
    node, executor = probe
    run = _run_node(ros_env, "fxtsmc_sim", "trajectory")
    try:
        windows = []  # (first point's stamp, point count) of each /reference message
        node.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE,
                                 lambda msg: windows.append((fx.ns_from_stamp(msg.header.stamp), len(msg.points))),
                                 fx.REFERENCE_QOS)
        clock = node.create_publisher(Clock, fx.TOPIC_CLOCK, fx.LOOP_QOS)
        s = 1_000_000_000

        def tick(t_ns: int, last_stamp_ns: int | None = None) -> None:
            """A clock tick, and the wait for the last window it brings: the node keeps one tick
            (LOOP_QOS), so the next goes out only once this one was taken; windows come in order."""
            clock.publish(fx.clock_msg(t_ns))
            if last_stamp_ns is not None:
                assert spin_until(executor, lambda: last_stamp_ns in [w[0] for w in windows]), (
                    f"no window from {last_stamp_ns} ns")

        # Readiness by a first answer: ticks 1 s apart (each past the points sent: windows from it).
        t_ns = s
        while not spin_until(executor, lambda: windows, 0.25):
            assert run.poll() is None, f"the node ended with {run.returncode}"
            t_ns += s
            clock.publish(fx.clock_msg(t_ns))
        # The defaults (window_s 0.1 s at 1 kHz): a first tick brings two windows of 100 points.
        assert spin_until(executor, lambda: t_ns + s // 10 in [w[0] for w in windows])  # the last tick's second
        windows.clear()
        tick(100 * s, last_stamp_ns=100 * s + s // 10)
        tick(100 * s + s // 20)  # 50 ms on: inside the points sent, nothing
        tick(100 * s + s // 10, last_stamp_ns=100 * s + s // 5)  # 100 ms on: the next window
        assert windows == [(100 * s, 100), (100 * s + s // 10, 100), (100 * s + s // 5, 100)]
        # window_s applied (by `ros2 param set`, as a user types it): windows of 500 points.
        accepted = _param(ros_env, "set", TRAJECTORY, "window_s", "0.5")
        assert accepted.stdout.strip() == "Set parameter successful", accepted
        windows.clear()
        tick(200 * s, last_stamp_ns=200 * s + s // 2)
        assert windows == [(200 * s, 500), (200 * s + s // 2, 500)]
        # horizon_s applied: no point past it (300.2 s: one window of 201 points, and no more).
        assert _set(node, executor, TRAJECTORY, "horizon_s", 300.2).successful
        windows.clear()
        tick(300 * s, last_stamp_ns=300 * s)
        tick(301 * s)
        assert _set(node, executor, TRAJECTORY, "horizon_s", 0.0).successful
        tick(400 * s, last_stamp_ns=400 * s + s // 2)  # must come next
        assert windows == [(300 * s, 201), (400 * s, 500), (400 * s + s // 2, 500)]
        # Refusals name the parameter and the rule; read-only ones are refused as read-only.
        _assert_refused(ros_env, TRAJECTORY, "window_s", "0.0", "window_s: must be a finite number > 0 s, got 0.0")
        _assert_refused(ros_env, TRAJECTORY, "scenario", "nope", "read-only parameter: scenario")
        for name, value, reason in [("window_s", "soon", "window_s: must be a real number, got 'soon'"),
                                    ("horizon_s", -5.0, "horizon_s: must be a finite number >= 0 s"),
                                    ("time_grid_hz", 10000.0, "Trying to set a read-only parameter: time_grid_hz"),
                                    ("control_rate_hz", 500.0,
                                     "Trying to set a read-only parameter: control_rate_hz")]:
            result = _set(node, executor, TRAJECTORY, name, value)
            assert not result.successful and reason in result.reason, result
        # And the window refused changed nothing: still 500 points. (Back to 4 s after 400 s: time
        # goes back only under a new reset epoch, announced as the plant's ~/reset does.)
        epoch = node.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
        assert spin_until(executor, lambda: epoch.get_subscription_count() >= 1)
        epoch.publish(UInt32(data=1))
        assert epoch.wait_for_all_acked(Duration(seconds=DEADLINE_S))
        windows.clear()
        tick(4 * s, last_stamp_ns=4 * s + s // 2)
        assert windows == [(4 * s, 500), (4 * s + s // 2, 500)]
    finally:
        _stop(run)


def test_lockstep_plant_applies_the_republish_timeout_and_refuses_the_rest(ros_env, probe):
    node, executor = probe
    # No controller answers: the plant republishes state 0 every republish_timeout_s.
    run = _run_node(ros_env, "fxtsmc_sim", "plant", "republish_timeout_s:=0.2")
    try:
        received = []
        node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, lambda msg: received.append(time.monotonic()),
                                 fx.LOOP_QOS)
        node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.LOOP_QOS)  # the handshake wants one
        assert spin_until(executor, lambda: len(received) >= 4), run.poll()
        fast = [b - a for a, b in zip(received[1:], received[2:])]
        # Applied: the next republications come 3 s apart (never sooner: the plant waits that long).
        assert _set(node, executor, PLANT, "republish_timeout_s", 3.0).successful
        count = len(received)
        assert spin_until(executor, lambda: len(received) >= count + 3)
        slow = [b - a for a, b in zip(received[count:], received[count + 1:])]
        assert min(slow) >= 3.0 and max(fast) < 3.0, (fast, slow)
        # Refusals: the lines of the issue, each with its reason, the value unchanged.
        _assert_refused(ros_env, PLANT, "mode", "free", "Trying to set a read-only parameter: mode")
        _assert_refused(ros_env, PLANT, "real_time_factor", "-1.0",
                        "real_time_factor: must be a finite number in (0, 100] sim s per wall s, got -1.0")
        for name, value, reason in [
            ("scenario", "nope", "Trying to set a read-only parameter: scenario"),
            ("duration_s", -5.0, "Trying to set a read-only parameter: duration_s"),
            ("physics_rate_hz", 10000.0, "Trying to set a read-only parameter: physics_rate_hz"),
            ("republish_timeout_s", 0.0, "republish_timeout_s: must be a finite number > 0 s, got 0.0"),
            ("perturbation", "off", "perturbation: must be true or false, got 'off'"),
            ("watchdog_timeout_s", 1.0, "watchdog_timeout_s: acts in free mode only, and this plant runs lockstep"),
            ("real_time_factor", 0.5, "real_time_factor: acts in free mode only"),
        ]:
            result = _set(node, executor, PLANT, name, value)
            assert not result.successful and reason in result.reason, (name, result)
    finally:
        _stop(run)


def _sim_rate(executor, stamps: list, wall_s: float) -> float:
    """Sim seconds per wall second over the next wall_s of /joint_states stamps."""
    start = len(stamps)
    spin_until(executor, lambda: False, wall_s)
    window = stamps[start:]
    assert len(window) >= 2, "no states during the measurement"
    return (window[-1][1] - window[0][1]) / 1e9 / (window[-1][0] - window[0][0])


def test_free_plant_applies_watchdog_pace_and_perturbation(ros_env, probe):
    node, executor = probe
    # 100 Hz physics and control: an easy pace on a loaded machine; the watchdog first never trips.
    run = _run_node(ros_env, "fxtsmc_sim", "plant", "mode:=free", "physics_rate_hz:=100.0",
                    "control_rate_hz:=100.0", "watchdog_timeout_s:=3600.0", "real_time_factor:=1.0")
    try:
        states, perturbations = [], []
        node.create_subscription(
            JointState, fx.TOPIC_JOINT_STATES,
            lambda msg: states.append((time.monotonic(), fx.ns_from_stamp(msg.header.stamp), list(msg.effort))),
            fx.STREAM_QOS)
        node.create_subscription(Float64MultiArray, fx.TOPIC_PERTURBATION,
                                 lambda msg: perturbations.append(list(msg.data[1:])), fx.STREAM_QOS)  # [t, τ_p]
        commands = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.LOOP_QOS)
        torque = [1.0, 1.0, 1.0]  # N·m, within every effort limit
        # A torque is held once a state shows it applied (the command resent until then).
        while not spin_until(executor, lambda: states and states[-1][2] == torque, 0.25):
            assert run.poll() is None, f"the node ended with {run.returncode}"
            commands.publish(Float64MultiArray(data=torque))
        held = len(states)
        assert spin_until(executor, lambda: len(states) >= held + 20)
        assert all(effort == torque for _, _, effort in states[held:])  # no command since: held, no trip
        # watchdog_timeout_s applied: the held torque is zeroed at the next tick past 0.05 s.
        assert _set(node, executor, PLANT, "watchdog_timeout_s", 0.05).successful
        assert spin_until(executor, lambda: states[-1][2] == [0.0, 0.0, 0.0])
        # real_time_factor applied: the sim time runs at the new pace (a ratio of 20 set, more than
        # 4 asserted: the slow pace is exact, the fast one may fall short on a loaded machine).
        assert _set(node, executor, PLANT, "real_time_factor", 0.05).successful
        slow = _sim_rate(executor, states, 4.0)
        assert _set(node, executor, PLANT, "real_time_factor", 1.0).successful
        fast = _sim_rate(executor, states, 2.0)
        assert slow < 0.1 and fast > 4 * slow, (slow, fast)
        # perturbation applied: τ_p published as zeros from the next step on, and back again.
        assert any(any(v != 0.0 for v in tau_p) for tau_p in perturbations)
        assert _set(node, executor, PLANT, "perturbation", False).successful
        assert spin_until(executor, lambda: perturbations[-1] == [0.0, 0.0, 0.0])
        count = len(perturbations)
        assert spin_until(executor, lambda: len(perturbations) >= count + 10)
        assert all(tau_p == [0.0, 0.0, 0.0] for tau_p in perturbations[count:])
        assert _set(node, executor, PLANT, "perturbation", True).successful
        assert spin_until(executor, lambda: any(v != 0.0 for v in perturbations[-1]))
        # In free mode the lockstep timeout would do nothing: refused.
        result = _set(node, executor, PLANT, "republish_timeout_s", 1.0)
        assert not result.successful and "acts in lockstep mode only" in result.reason
    finally:
        _stop(run)
