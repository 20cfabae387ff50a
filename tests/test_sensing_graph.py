"""Realistic sensing through the ROS graph: real processes, real DDS (localhost, a domain of its
own), as tests/test_graph_lockstep.py (whose helpers and readiness rules this module uses).

The plant quantises q with an encoder of 2^20 counts and has Coulomb friction; the controller
estimates q̇ by filtered differences. The lockstep graph must still be the in-process loop with
the same options, bit for bit: the published q is the loop's q_sensed, the published velocity its
true q̇, the applied torque and the controller's s and k its own. The warm-up's states (stamps
from 1000 s) go through the estimator too, so the run from t = 0 is correct only if the plant's
reset (a new epoch) resets the estimate: an estimate kept across it would refuse t = 0 as older.
"""

import time

import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from conftest import spin_until
from fxtsmc_msgs_py import interface as fx
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_tools.closed_loop import run_closed_loop
from test_graph_lockstep import (DEADLINE_S, EPOCH_HEARD, JOINTS, PAPER_YAML, REFERENCE, TIMEOUT_S, WARM_UP_NS, call,
                                 start, stop, wait_for_log, warm_up)

CONTROL_HZ, PHYSICS_HZ = 1000.0, 10000.0  # the study's rates
DURATION_S = 0.3  # 300 control steps, out of the initial error's transient (friction acts throughout)
COUNTS = 2**20
FRICTION_NM = (10.0, 8.0, 5.0)  # 1 % of arm3's effort limits, the study's
FILTER_HZ = 250.0  # the controller's default cutoff, set explicitly


def test_lockstep_graph_with_encoder_friction_and_filtered_differences_is_the_in_process_loop(
        probe, ros_env, tmp_path):
    node, executor = probe
    states, diagnostics = {}, {}
    diagnostics_sub = node.create_subscription(
        Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
        lambda m: diagnostics.setdefault(fx.time_to_ns(fx.decode_blocks(m)["t"][0]), m), fx.STREAM_QOS)
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: states.setdefault(fx.ns_from_stamp(m.header.stamp), m), fx.STREAM_QOS)
    state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)  # warm-up only
    reference_pub = node.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
    processes = []
    try:
        wall_start = time.monotonic()
        processes.append(start("fxtsmc_controller.controller_node", ros_env, tmp_path,
                               "--params-file", str(PAPER_YAML), "-p", "velocity_source:=filtered_difference",
                               "-p", f"velocity_filter_hz:={FILTER_HZ}"))
        processes.append(start("fxtsmc_sim.trajectory_node", ros_env, tmp_path,
                               "-p", f"time_grid_hz:={PHYSICS_HZ}", "-p", f"window_s:={1 / CONTROL_HZ}"))
        processes.append(start("fxtsmc_sim.plant_node", ros_env, tmp_path,
                               "-p", "scenario:=paper68", "-p", f"physics_rate_hz:={PHYSICS_HZ}",
                               "-p", f"control_rate_hz:={CONTROL_HZ}", "-p", f"duration_s:={DURATION_S}",
                               "-p", f"clock_rate_hz:={CONTROL_HZ}", "-p", "autostart:=false",
                               "-p", "min_subscribers:=2", "-p", f"encoder_counts_per_rev:={COUNTS}",
                               "-p", f"coulomb_friction:={list(FRICTION_NM)}"))
        assert spin_until(executor, lambda: state_pub.get_subscription_count() >= 2
                          and reference_pub.get_subscription_count() >= 1
                          and diagnostics_sub.get_publisher_count() >= 1, DEADLINE_S)

        def publish(t_ns):
            reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
            state_pub.publish(fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), t_ns))

        warm_up(executor, publish, lambda: [{ns for ns in diagnostics if ns >= WARM_UP_NS}])
        wait_for_log(executor, tmp_path / "controller_node.log", EPOCH_HEARD + "0")
        reset = call(executor, node.create_client(Trigger, "/fxtsmc_plant/reset"), Trigger.Request())
        assert reset.success and reset.message.endswith("(epoch 1)"), reset.message
        call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request())
        final_ns = fx.time_to_ns(DURATION_S)
        assert spin_until(executor, lambda: final_ns in states and final_ns in diagnostics, TIMEOUT_S), (
            f"the run did not reach {DURATION_S} s; got {len(states)} states, {len(diagnostics)} diagnostics")
        wall_s = time.monotonic() - wall_start
    finally:
        stop(processes)
    for heard in (states, diagnostics):  # the warm-up's
        for ns in [ns for ns in heard if ns >= WARM_UP_NS]:
            del heard[ns]
    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=CONTROL_HZ, physics_rate_hz=PHYSICS_HZ,
                           duration_s=DURATION_S, encoder_counts_per_rev=COUNTS, coulomb_friction=FRICTION_NM,
                           velocity_filter_hz=FILTER_HZ)
    stamps = [fx.time_to_ns(k / CONTROL_HZ) for k in range(tape.t.size + 1)]
    assert sorted(states) == stamps
    graph = [fx.joint_state_from_msg(states[ns], JOINTS) for ns in stamps]
    q = np.array([sample.q for sample in graph[:-1]])
    q_dot = np.array([sample.q_dot for sample in graph[:-1]])
    effort = np.array([sample.effort for sample in graph[1:]])
    print(f"\nsensing lockstep {DURATION_S} s in {wall_s:.2f} s wall; max |Δq| = {np.max(np.abs(q - tape.q_sensed)):.3g}")
    delta = 2 * np.pi / COUNTS
    assert np.allclose(q / delta, np.round(q / delta), rtol=0, atol=1e-6)  # the encoder's counts were published
    assert not np.array_equal(tape.q_sensed, tape.q)  # and they are not the true q
    assert np.array_equal(q, tape.q_sensed) and np.array_equal(q_dot, tape.q_dot)
    assert np.array_equal(effort, tape.tau)
    assert sorted(diagnostics) == stamps
    blocks = [fx.decode_blocks(diagnostics[ns]) for ns in stamps[:-1]]
    assert np.array_equal(np.array([b["s"] for b in blocks]), tape.s)
    assert np.array_equal(np.array([b["k"][0] for b in blocks]), tape.k)
    # ė in the diagnostics is the estimate's: q̇_sensed − q̇_d
    assert np.array_equal(np.array([b["e_dot"] for b in blocks]), tape.q_dot_sensed - tape.q_dot_d)
    assert all(b["bad_joint_states"][0] == 0.0 for b in blocks)


def test_a_velocity_filter_at_or_above_nyquist_ends_the_controller_in_one_line(ros_env):
    """The cross-field rule at start-up: filtered_difference at 600 Hz with the default 1 ms period."""
    import signal
    import subprocess

    from test_node_parameters import RUN_TIMEOUT_S, _run_node, os_killpg

    run = _run_node(ros_env, "fxtsmc_controller", "controller", "velocity_source:=filtered_difference",
                    "velocity_filter_hz:=600.0", stderr=subprocess.PIPE)
    try:
        _, stderr = run.communicate(timeout=RUN_TIMEOUT_S)
    finally:
        os_killpg(run.pid, signal.SIGKILL)
    assert run.returncode == 2, stderr
    assert stderr.splitlines() == [
        "fxtsmc_controller: parameter refused: velocity_filter_hz: must be a number > 0 and below the Nyquist "
        "frequency of the control rate, 1/(2 control_period_s) = 500 Hz, got 600.0"], stderr
