"""Realistic sensing through the ROS graph: real processes, real DDS (localhost, a domain of its
own), as tests/test_graph_lockstep.py (whose helpers and readiness rules this module uses).

The plant quantises q with an encoder of 2^20 counts and has Coulomb friction; the controller
estimates q̇ by filtered differences. The lockstep graph must still be the in-process loop with
the same options, bit for bit: the published q is the loop's q_sensed, the published velocity its
true q̇, the applied torque and the controller's s and k its own. The warm-up's states (stamps
from 1000 s) go through the estimator too, so the run from t = 0 is correct only if the plant's
reset (a new epoch) resets the estimate: an estimate kept across it would refuse t = 0 as older.
"""

import numpy as np

from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.closed_loop import run_closed_loop
from helpers.graph import RATE_HZ, lockstep_run, recorded_arrays

CONTROL_HZ, PHYSICS_HZ = RATE_HZ, 10000.0  # the study's rates (lockstep_run's control rate)
DURATION_S = 0.3  # 300 control steps, out of the initial error's transient (friction acts throughout)
COUNTS = 2**20
FRICTION_NM = (10.0, 8.0, 5.0)  # 1 % of arm3's effort limits, the study's
FILTER_HZ = 250.0  # the controller's default cutoff, set explicitly


def test_lockstep_graph_with_encoder_friction_and_filtered_differences_is_the_in_process_loop(
        probe, ros_env, tmp_path):
    states, diagnostics, wall_s = lockstep_run(
        probe, ros_env, tmp_path, physics_rate_hz=PHYSICS_HZ, window_s=1 / CONTROL_HZ, clock_rate_hz=CONTROL_HZ,
        duration_s=DURATION_S,
        controller_args=("-p", "velocity_source:=filtered_difference", "-p", f"velocity_filter_hz:={FILTER_HZ}"),
        plant_args=("-p", f"encoder_counts_per_rev:={COUNTS}", "-p", f"coulomb_friction:={list(FRICTION_NM)}"))
    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=CONTROL_HZ, physics_rate_hz=PHYSICS_HZ,
                           duration_s=DURATION_S, encoder_counts_per_rev=COUNTS, coulomb_friction=FRICTION_NM,
                           velocity_filter_hz=FILTER_HZ)
    q, q_dot, effort, blocks = recorded_arrays(states, diagnostics, tape.t.size)
    print(f"\nsensing lockstep {DURATION_S} s in {wall_s:.2f} s wall; "
          f"max |Δq| = {np.max(np.abs(q - tape.q_sensed)):.3g}")
    delta = 2 * np.pi / COUNTS
    assert np.allclose(q / delta, np.round(q / delta), rtol=0, atol=1e-6)  # the encoder's counts were published
    assert not np.array_equal(tape.q_sensed, tape.q)  # and they are not the true q
    assert np.array_equal(q, tape.q_sensed) and np.array_equal(q_dot, tape.q_dot)
    assert np.array_equal(effort, tape.tau)
    assert np.array_equal(np.array([b["s"] for b in blocks]), tape.s)
    assert np.array_equal(np.array([b["k"][0] for b in blocks]), tape.k)
    # ė in the diagnostics is the estimate's: q̇_sensed − q̇_d
    assert np.array_equal(np.array([b["e_dot"] for b in blocks]), tape.q_dot_sensed - tape.q_dot_d)
    assert all(b["bad_joint_states"][0] == 0.0 for b in blocks)


def test_a_control_period_that_would_put_the_filter_above_nyquist_is_refused_at_run_time(ros_env):
    """With filtered_difference at 250 Hz, control_period_s 2 ms (Nyquist 250 Hz) is refused with
    the reason, 1.5 ms (333 Hz) accepted; the cutoff itself is read-only."""
    from helpers.processes import run_node as _run_node, stop_node as _stop
    from helpers.ros2 import assert_param_refused as _assert_refused, ros2_param as _param

    run = _run_node(ros_env, "fxtsmc_controller", "controller", "velocity_source:=filtered_difference",
                    "velocity_filter_hz:=250.0")
    try:
        _assert_refused(ros_env, "/fxtsmc_controller", "control_period_s", "0.002",
                        "control_period_s: 0.002 s puts the Nyquist frequency at or below velocity_filter_hz "
                        "(250 Hz, read-only)")
        accepted = _param(ros_env, "set", "/fxtsmc_controller", "control_period_s", "0.0015")
        assert accepted.returncode == 0 and "Set parameter successful" in accepted.stdout, accepted
        _assert_refused(ros_env, "/fxtsmc_controller", "velocity_filter_hz", "100.0",
                        "Trying to set a read-only parameter: velocity_filter_hz")
    finally:
        _stop(run)


def test_a_velocity_filter_at_or_above_nyquist_ends_the_controller_in_one_line(ros_env):
    """The cross-field rule at start-up: filtered_difference at 600 Hz with the default 1 ms period."""
    import signal
    import subprocess

    from helpers.processes import RUN_TIMEOUT_S, killpg_quietly as os_killpg, run_node as _run_node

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
