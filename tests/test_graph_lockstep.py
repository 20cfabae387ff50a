"""The ROS graph through real processes and real DDS (localhost, a domain of its own).

The plant, trajectory and controller nodes run as subprocesses; an rclpy node in the test
listens and talks to them. The lockstep run must reproduce `run_closed_loop` exactly: the same
float operations happen in the same order, and float64 survives the messages unchanged.

No test waits a fixed time for the graph to be ready or for something not to happen. Matching
is read where it decides delivery, on the writer's side: a probe's publisher counts the
subscriptions it has matched, and the plant starts only once its /joint_states writer has
matched `min_subscribers` readers. Where the writer is in another process (the controller's
diagnostics and commands, the trajectory's references), readiness is a first message: the
probe sends inputs at stamps outside the test's until it hears an answer, then waits for the
answer to the last one sent, so nothing of that warm-up is still in flight (one writer to one
reader, reliable: delivered in order). The warm-up's stamps are later than the test's, so a
node then needs a new reset epoch (the stamp rule, interface.StampRule) to take the test's
stamps as a new run: the probe publishes one (waiting until the node has acknowledged it) where
it plays the plant, and calls the plant's ~/reset where the plant runs. Absence is read from the
node's own counters (the controller's diagnostics count its commands) or from a later message
that must come next.
Deadlines only bound a failure; the one fixed wait is the nodes' warning throttle (a second
warning from the same line is logged only WARN_PERIOD_S after the first).
"""

import math
import signal
import time

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from helpers.waiting import spin_until
from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_msgs_py import interface as fx
from fxtsmc_node import rclpy_internals as internals
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.scenarios import get_scenario
from helpers.graph import (
    DEADLINE_S, DURATION_S, JOINTS, PAPER_YAML, RATE_HZ, REFERENCE, THEOREM_WARNING, WARM_UP_NS, announce_epoch, call,
    get_double_array, lockstep_run, log_lines, past_the_warning_throttle, points_ns, recorded_arrays, set_parameter,
    start, stop, wait_for_log, warm_up)


@pytest.mark.parametrize("physics_rate_hz, window_s, clock_rate_hz, switching, delay_steps", [
    (RATE_HZ, 0.1, 100.0, "explicit", 0), (10 * RATE_HZ, 1.0 / RATE_HZ, RATE_HZ, "explicit", 0),
    (RATE_HZ, 0.1, 100.0, "implicit_integral", 0), (10 * RATE_HZ, 0.1, 100.0, "explicit", 25)],
    ids=["physics-1kHz-windows-of-100", "physics-10kHz-one-point-windows-a-tick-per-state",
         "implicit-integral-its-state-reset-with-the-plant", "a-command-delay-injected-as-the-in-process-one"])
def test_lockstep_graph_reproduces_the_in_process_loop(probe, ros_env, tmp_path, physics_rate_hz, window_s,
                                                       clock_rate_hz, switching, delay_steps):
    """implicit_integral: the warm-up's states are integrated too, and the plant's ~/reset (epoch 1)
    starts a new run, the law afresh: only then does the graph equal the in-process run. The plant's
    command_delay_steps (fault injection) is run_closed_loop's: 25 physics steps, 2.5 control periods."""
    from fxtsmc_controller.laws import law_for_robot
    from fxtsmc_controller.sampled_law import Switching

    states, diagnostics, wall_s = lockstep_run(probe, ros_env, tmp_path, physics_rate_hz=physics_rate_hz,
                                               window_s=window_s, clock_rate_hz=clock_rate_hz,
                                               controller_args=("-p", f"switching:={switching}"),
                                               plant_args=("-p", f"command_delay_steps:={delay_steps}"))
    scenario = get_scenario("paper68")
    tape = run_closed_loop(scenario=scenario, control_rate_hz=RATE_HZ, physics_rate_hz=physics_rate_hz,
                           duration_s=DURATION_S, controller=law_for_robot(scenario.robot, switching=Switching(switching)),
                           command_delay_steps=delay_steps)
    q, q_dot, effort, blocks = recorded_arrays(states, diagnostics, tape.t.size)
    print(f"\nlockstep {DURATION_S} s at {RATE_HZ:g} Hz (physics {physics_rate_hz:g} Hz) in {wall_s:.2f} s wall (start-up included); max |Δq| = "
          f"{np.max(np.abs(q - tape.q)):.3g} rad, max |Δq̇| = {np.max(np.abs(q_dot - tape.q_dot)):.3g} rad/s")
    # The same float operations in the same order: bit for bit.
    assert np.array_equal(q, tape.q) and np.array_equal(q_dot, tape.q_dot)
    if delay_steps % round(physics_rate_hz / RATE_HZ) == 0:  # else a delayed command takes over within a period:
        assert np.array_equal(effort, tape.tau)  # the tape holds the torque of its first physics step, a state the last
    # The controller's diagnostics: one per state answered, the law's own terms.
    assert np.array_equal(np.array([b["s"] for b in blocks]), tape.s)
    assert np.array_equal(np.array([b["k"][0] for b in blocks]), tape.k)
    assert all(b["theorem_ok"][0] == 1.0 and b["bad_joint_states"][0] == 0.0 for b in blocks)
    assert blocks[-1]["commands"][0] >= tape.t.size


def test_live_gain_set_is_validated_and_applied_at_the_next_step(controller):
    executor, set_client = controller.executor, controller.set_client
    accepted = set_parameter(executor, set_client, "k_s", [300.0, 100.0, 35.0])
    assert accepted.successful, accepted.reason
    assert get_double_array(executor, controller.get_client, "k_s") == [300.0, 100.0, 35.0]
    for bad, rule in (([math.nan, 100.0, 35.0], "finite"), ([300.0, 100.0], "one entry per joint"),
                      ([-300.0, 100.0, 35.0], ">= 0"), ("300", "list of real numbers"),
                      (300.0, "list of real numbers")):
        result = set_parameter(executor, set_client, "k_s", bad)
        assert not result.successful and result.reason.startswith("k_s:") and rule in result.reason, (
            bad, result.reason)
    assert get_double_array(executor, controller.get_client, "k_s") == [300.0, 100.0, 35.0]
    assert set_parameter(executor, set_client, "k_s", [300, 100, 35]).successful  # ints read as floats
    assert get_double_array(executor, controller.get_client, "k_s") == [300.0, 100.0, 35.0]
    read_only = set_parameter(executor, set_client, "joints", ["a", "b", "c"])
    assert not read_only.successful and "joints" in read_only.reason
    # Outside Theorem 1 (condition (10): λ_s > 1/tanh(1) ≈ 1.313) is accepted and flagged.
    assert set_parameter(executor, set_client, "lambda_s", [1.0, 1.0, 1.0]).successful
    tau, answers_ns, blocks = controller.step(1_000_000)
    expected = control_torque(np.zeros(3), np.zeros(3), *REFERENCE.sample(0.001)[:2],
                              Gains(k_s=[300.0, 100.0, 35.0], lambda_s=[1.0, 1.0, 1.0]),
                              np.array([1000.0, 800.0, 500.0]))
    assert answers_ns == 1_000_000 and np.array_equal(tau, expected.tau)
    assert blocks["gain_updates"][0] == 1.0 and blocks["theorem_ok"][0] == 0.0
    lines = wait_for_log(executor, controller.log, THEOREM_WARNING)  # the first: the start-up gains meet it
    assert len(lines) == 1 and "lambda_s: condition (10) needs every entry > 1/tanh(1) = 1.3130, got [1.0, 1.0, 1.0]" \
        in lines[0], lines


def test_law_and_switching_set_at_run_time_take_effect_at_the_next_step(controller):
    """`ros2 param set /fxtsmc_controller law|switching ...` (the SetParameters service it calls):
    validated with a reason, and the step right after the set runs the new law, whose name the
    diagnostics' labels carry from that step on (law=NAME, switching=NAME)."""
    from fxtsmc_controller.comparison_laws import ComputedTorquePD
    from fxtsmc_controller.sampled_law import Switching, sampled_control_torque
    from fxtsmc_robots.arm3 import ARM3, Arm3Model

    executor, set_client = controller.executor, controller.set_client
    limit = np.array([1000.0, 800.0, 500.0])
    state = dict(q=(0.1, -0.2, 1.4), q_dot=(0.5, 0.0, -0.3))

    def expected(t_ns, law):
        return law(np.array(state["q"]), np.array(state["q_dot"]), REFERENCE.sample(t_ns / 1e9)).tau

    tau, _, blocks = controller.step(1_000_000, **state)
    paper = lambda q, q_dot, ref: control_torque(q, q_dot, ref[0], ref[1], Gains(), limit)  # noqa: E731
    assert np.array_equal(tau, expected(1_000_000, paper))
    assert blocks["law"] == "fxtsmc" and blocks["switching"] == "explicit"
    labels = [dim.label for dim in controller.diagnostics[-1].layout.dim]
    assert "law=fxtsmc" in labels and "switching=explicit" in labels
    for name, bad, rule in (("law", "pid", "law: must be one of"), ("switching", "smooth", "switching: must be one of"),
                            ("control_period_s", -1.0, "control_period_s: must be a finite number > 0"),
                            ("boundary_width", "wide", "boundary_width: must be a real number"),
                            ("inertia_bound", [0.1, -0.2, 0.3], "inertia_bound: every entry must be finite and > 0")):
        result = set_parameter(executor, set_client, name, bad)
        assert not result.successful and result.reason.startswith(rule), (name, result.reason)
    assert set_parameter(executor, set_client, "law", "computed_torque").successful
    tau, answers_ns, blocks = controller.step(2_000_000, **state)
    assert answers_ns == 2_000_000 and blocks["law"] == "computed_torque" and blocks["switching"] == "explicit"
    assert np.array_equal(tau, expected(2_000_000, ComputedTorquePD(Arm3Model(ARM3), limit)))
    assert set_parameter(executor, set_client, "law", "fxtsmc").successful
    assert set_parameter(executor, set_client, "switching", "implicit").successful
    assert set_parameter(executor, set_client, "control_period_s", 0.002).successful
    tau, _, blocks = controller.step(3_000_000, **state)
    implicit = Switching("implicit", period_s=0.002)
    assert blocks["law"] == "fxtsmc" and blocks["switching"] == "implicit"
    assert np.array_equal(tau, expected(3_000_000, lambda q, q_dot, ref: sampled_control_torque(
        q, q_dot, ref[0], ref[1], Gains(), limit, implicit)))
    assert blocks["gain_updates"][0] == 2.0  # one swap per step that followed sets


@pytest.mark.parametrize("controller_args", [("-p", "lambda_e:=[1.5, 1.5, 1.5]")])
def test_gains_outside_theorem_1_at_start_are_accepted_flagged_and_warned(controller):
    """λ_e = 1.5 < 1.5/tanh(1) ≈ 1.970, condition (6): the node starts, runs the law with
    those gains (s depends on λ_e), flags every answer theorem_ok = 0 and says which condition
    fails."""
    lines = wait_for_log(controller.executor, controller.log, THEOREM_WARNING)
    assert len(lines) == 1 and ("lambda_e: condition (6) needs every entry > 1.5/tanh(1) = 1.9696, "
                                "got [1.5, 1.5, 1.5]") in lines[0], lines
    assert "condition (10)" not in lines[0]  # λ_s = 2 meets it
    q_d, q_dot_d = REFERENCE.sample(0.001)[:2]
    q, q_dot = q_d + np.array([1e-3, -2e-3, 5e-4]), q_dot_d  # near the reference: τ not saturated
    tau, answers_ns, blocks = controller.step(1_000_000, q=tuple(q), q_dot=tuple(q_dot))
    limit = np.array([1000.0, 800.0, 500.0])
    expected = control_torque(q, q_dot, q_d, q_dot_d, Gains(lambda_e=[1.5, 1.5, 1.5]), limit)
    paper = control_torque(q, q_dot, q_d, q_dot_d, Gains(), limit)
    assert not np.array_equal(expected.s, paper.s) and not np.array_equal(expected.tau, paper.tau)
    assert answers_ns == 1_000_000 and np.array_equal(tau, expected.tau) and np.array_equal(blocks["s"], expected.s)
    assert blocks["theorem_ok"][0] == 0.0 and blocks["gain_updates"][0] == 0.0


def test_controller_refuses_bad_joint_states_and_answers_good_ones(controller):
    """Each refused state: no command (the controller's own count of commands, in its
    diagnostics, does not move), bad_joint_states + 1, a warning with the reason. The next
    good state is answered."""
    executor, ms = controller.executor, 1_000_000

    def state(t_ns, **fields):
        msg = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), t_ns)
        for name, value in fields.items():
            setattr(msg, name, value)
        return msg

    cases = ((state(ms, velocity=[0.0, 0.0]), "joint_states.velocity: expected shape (3,), got (2,)"),
             (state(2 * ms, position=[0.0, math.nan, 0.0]), "joint_states.position: every entry must be finite"),
             (state(3 * ms, name=["joint1", "joint2", "wrist"]), "(unknown: ['wrist'])"))
    for refused, (message, reason) in enumerate(cases, start=1):
        if refused > 1:
            past_the_warning_throttle(executor)
        t_ns = fx.ns_from_stamp(message.header.stamp)
        # Its reference first: a state taken by mistake would be answered.
        controller.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
        controller.state_pub.publish(message)
        # The warning says the controller has taken it (the next state cannot overwrite it).
        lines = wait_for_log(executor, controller.log, "joint state refused: ", count=refused)
        assert len(lines) == refused and reason in lines[-1], (reason, lines)
        tau, answers_ns, blocks = controller.step(t_ns)
        assert answers_ns == t_ns and np.all(np.isfinite(tau)) and np.array_equal(blocks["tau"], tau)
        assert blocks["bad_joint_states"][0] == refused, (reason, blocks["bad_joint_states"])
        assert blocks["commands"][0] == controller.commands_before + refused  # none for the refused one
        assert [fx.command_from_msg(m, 3)[1] for m in controller.commands] == [k * ms for k in range(1, refused + 1)]
        assert blocks["theorem_ok"][0] == 1.0 and blocks["bad_references"][0] == 0.0


def test_plant_refuses_bad_commands_and_resets(probe, ros_env, tmp_path):
    """A bad command while a non-zero torque is held: the step goes on with the torque held,
    the plant counts and warns. A late answer is ignored (no step; the state is republished).
    A reset is explicit: reset epoch 0 from the start, and ~/reset publishes epoch 1, which is in
    every reader before the new run's state 0 comes (the probe looks, as a node that sees time
    go back does)."""
    node, executor = probe
    states, epochs, epoch_of_state = [], [], []  # epoch_of_state: the newest epoch when each state came
    epoch_sub = node.create_subscription(UInt32, fx.TOPIC_EPOCH, lambda m: epochs.append(m.data), fx.EPOCH_QOS)

    def on_state(msg):
        pending = internals.take_latest(epoch_sub)
        if pending is not None:
            epochs.append(pending.data)
        states.append(msg)
        epoch_of_state.append(epochs[-1] if epochs else None)

    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, on_state, fx.STREAM_QOS)
    command_pub = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)
    log = tmp_path / "plant_node.log"
    ms = 1_000_000

    def sent(t_ns):
        return [m for m in states if fx.ns_from_stamp(m.header.stamp) == t_ns]

    def state_at(t_ns, copies: int = 1):
        """The state stamped t_ns (waiting for `copies` of it); every copy is the same, and no
        later state came (lockstep: one step per answer)."""
        assert spin_until(executor, lambda: len(sent(t_ns)) >= copies, DEADLINE_S), (
            t_ns, [fx.ns_from_stamp(m.header.stamp) for m in states])
        fields = {(tuple(m.position), tuple(m.velocity), tuple(m.effort)) for m in sent(t_ns)}
        assert len(fields) == 1 and max(fx.ns_from_stamp(m.header.stamp) for m in states) == t_ns
        return sent(t_ns)[0]

    # republish_timeout_s 0.5 s (the default): how the plant shows it is still waiting.
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "duration_s:=1.0")
    try:
        # State 0 goes out once the plant's writer has matched this probe's reader (its only
        # subscriber); the probe's command writer must have matched the plant's reader.
        assert spin_until(executor, lambda: states and command_pub.get_subscription_count(), DEADLINE_S)
        assert list(state_at(0).effort) == [0.0, 0.0, 0.0]
        command_pub.publish(fx.command_msg([1.0, 2.0, 2000.0], answers_ns=0))
        assert list(state_at(ms).effort) == [1.0, 2.0, 500.0]  # saturated to the URDF limit
        command_pub.publish(fx.command_msg([5.0, 6.0, 7.0], answers_ns=999))  # a late answer: no step
        assert list(state_at(ms, copies=2).effort) == [1.0, 2.0, 500.0]
        # Refused while 1, 2, 500 N·m are held: held (zeroing would show 0), counted, warned.
        command_pub.publish(Float64MultiArray(data=[math.nan, 0.0, 0.0]))  # unlabelled: the answer
        assert list(state_at(2 * ms).effort) == [1.0, 2.0, 500.0]
        lines = wait_for_log(executor, log, "command refused")
        assert "command refused (1 so far), torque held: command: every entry must be finite, got [nan, 0.0, 0.0]" in \
            lines[0], lines
        past_the_warning_throttle(executor)
        command_pub.publish(fx.command_msg([1.0, 2.0], answers_ns=2 * ms))  # wrong length
        assert list(state_at(3 * ms).effort) == [1.0, 2.0, 500.0]
        lines = wait_for_log(executor, log, "command refused", count=2)
        assert "command refused (2 so far), torque held: command: expected shape (3,), got (2,)" in lines[1], lines
        command_pub.publish(fx.command_msg([-3.0, 0.5, 0.0], answers_ns=3 * ms))  # and a good one is taken
        assert list(state_at(4 * ms).effort) == [-3.0, 0.5, 0.0]
        # The probe's epoch reader has matched the plant's writer (epoch 0 came): ~/reset waits for it.
        assert spin_until(executor, lambda: epochs, DEADLINE_S) and epochs == [0]
        first_run = len(states)
        reset = call(executor, node.create_client(Trigger, "/fxtsmc_plant/reset"), Trigger.Request())
        assert reset.success and reset.message == "paper68 reset to t = 0 (epoch 1)", reset.message
        assert spin_until(executor, lambda: fx.ns_from_stamp(states[-1].header.stamp) == 0, DEADLINE_S)
        assert list(states[-1].position) == get_scenario("paper68").q0.tolist()
        new_run = next(k for k in range(first_run, len(states)) if fx.ns_from_stamp(states[k].header.stamp) == 0)
        assert set(epoch_of_state[:first_run]) == {0} and set(epoch_of_state[new_run:]) == {1}, epoch_of_state
    finally:
        stop([process])
    assert len(log_lines(log, "command refused")) == 2


def test_free_running_plant_holds_commands_and_its_watchdog_zeroes_them(probe, ros_env, tmp_path):
    """Held while commands are fresh, zeroed once none came for watchdog_timeout_s, held again
    when commands come back; a command answering a state older than that is never applied. The zeroing
    is timed against the probe's own send time of the command: the plant takes it after it was
    sent and publishes the zeroed state after it zeroed, so the gap is a lower bound on any
    machine."""
    node, executor = probe
    states = []  # (wall time received, JointState)
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: states.append((time.monotonic(), m)), fx.STREAM_QOS)
    command_pub = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)
    watchdog_s = 1.0  # long against a physics tick (5 ms wall here), so the hold shows on a loaded machine too
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "mode:=free",
                    "-p", "real_time_factor:=0.2", "-p", f"watchdog_timeout_s:={watchdog_s}")
    try:
        assert spin_until(executor, lambda: states and command_pub.get_subscription_count(), DEADLINE_S)
        sent_at = time.monotonic()
        command_pub.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))  # unlabelled, as ros2_control
        held = lambda: any(list(m.effort) == [1.0, 2.0, 3.0] for _, m in states)  # noqa: E731
        assert spin_until(executor, held, DEADLINE_S)
        first_held = next(i for i, (_, m) in enumerate(states) if list(m.effort) == [1.0, 2.0, 3.0])
        zeroed = lambda: any(list(m.effort) == [0.0, 0.0, 0.0] for _, m in states[first_held:])  # noqa: E731
        assert spin_until(executor, zeroed, DEADLINE_S)
        zeroed_at = next(at for at, m in states[first_held:] if list(m.effort) == [0.0, 0.0, 0.0])
        assert zeroed_at - sent_at > watchdog_s  # held (zero-order hold) for the watchdog's time, then zeroed
        stamps = [fx.ns_from_stamp(m.header.stamp) for _, m in states]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # sim time advances
        # A command answering a state published more than watchdog_s ago is never applied ...
        old_ns = fx.ns_from_stamp(states[first_held][1].header.stamp)
        command_pub.publish(fx.command_msg([4.0, 5.0, 6.0], answers_ns=old_ns))
        wait_for_log(executor, tmp_path / "plant_node.log", "not applied: its state was published more than")
        assert all(list(m.effort) != [4.0, 5.0, 6.0] for _, m in states)
        # ... and the run recovers when commands come back: held again.
        command_pub.publish(Float64MultiArray(data=[1.5, 2.5, 3.5]))
        assert spin_until(executor, lambda: list(states[-1][1].effort) == [1.5, 2.5, 3.5], DEADLINE_S)
    finally:
        stop([process])
    log = (tmp_path / "plant_node.log").read_text()
    assert "torque zeroed by the watchdog (watchdog trips so far: 1)" in log


def test_free_running_plant_runs_past_the_scenario_horizon_until_stopped(probe, ros_env, tmp_path):
    """Free mode with no duration_s has no horizon (paper68's is 10 s): at 20 × real time the
    states pass 12 s of sim time; SIGINT (Ctrl-C) then stops it cleanly, with exit code 0."""
    node, executor = probe
    stamps = []
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: stamps.append(fx.ns_from_stamp(m.header.stamp)), fx.STREAM_QOS)
    node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)  # the plant starts once matched
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "mode:=free", "-p", "real_time_factor:=20.0")
    try:
        assert spin_until(executor, lambda: stamps and stamps[-1] > 12_000_000_000, DEADLINE_S)
        assert process.poll() is None
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(timeout=DEADLINE_S) == 0


def test_trajectory_sends_windows_ahead_and_again_on_a_repeated_tick(probe, ros_env, tmp_path):
    """window_s: at a tick t, windows of the reference go out until the points sent reach
    t + window_s (none past horizon_s); a republished tick brings the points from t on again;
    a reset (a new epoch, announced by the probe as the plant does) starts afresh. Every point is
    the scenario's reference at its grid time, bit for bit."""
    node, executor = probe
    references = []
    node.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, references.append, fx.STREAM_QOS)
    clock_pub = node.create_publisher(Clock, fx.TOPIC_CLOCK, fx.STREAM_QOS)
    epoch_pub = node.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
    process = start("fxtsmc_sim.trajectory_node", ros_env, tmp_path,
                    "-p", f"time_grid_hz:={RATE_HZ}", "-p", "window_s:=0.001")
    set_client = node.create_client(SetParameters, "/fxtsmc_trajectory/set_parameters")
    ms = 1_000_000

    def windows(messages):  # the point times of each message
        return [points_ns(m) for m in messages]

    try:
        assert spin_until(executor, lambda: clock_pub.get_subscription_count() >= 1, DEADLINE_S)
        # Warm-up ticks from 1000 s on, 1 ms apart, windows of one point: the first tick brings two,
        # each later one the point 1 ms after it.
        warm_up(executor, lambda t_ns: clock_pub.publish(fx.clock_msg(t_ns)),
                lambda: [{w[0] - ms for w in windows(references) if w[0] >= WARM_UP_NS + ms}])
        warm = len(references)
        for name, value in (("window_s", 0.002), ("horizon_s", 0.005)):  # applied from the next tick
            assert set_parameter(executor, set_client, name, value).successful
        # (epoch announced first, tick) -> the windows it must bring, in order: a new epoch and back
        # to 0 (a first tick), a tick inside the points sent, the next, the same tick republished,
        # a tick past the horizon (nothing), a reset, and a last tick whose windows show that
        # nothing unexpected came before them (one writer: delivered in order).
        sequence = ((1, 0, [[0, ms], [2 * ms, 3 * ms]]), (None, ms, []), (None, 2 * ms, [[4 * ms, 5 * ms]]),
                    (None, 2 * ms, [[2 * ms, 3 * ms, 4 * ms, 5 * ms]]), (None, 3 * ms, []),
                    (2, 0, [[0, ms], [2 * ms, 3 * ms]]), (None, 2 * ms, [[4 * ms, 5 * ms]]))
        expected = warm
        for epoch, tick_ns, brings in sequence:
            if epoch is not None:
                announce_epoch(executor, epoch_pub, epoch)
            clock_pub.publish(fx.clock_msg(tick_ns))
            expected += len(brings)
            if brings:
                assert spin_until(executor, lambda: len(references) >= expected, DEADLINE_S), tick_ns
        assert windows(references[warm:]) == [w for _, _, brings in sequence for w in brings]
        for msg in references:  # each point the scenario's reference at its grid time, bit for bit
            for point, t_ns in zip(msg.points, points_ns(msg)):
                sample = REFERENCE.sample(round(t_ns * RATE_HZ / 1e9) * (1.0 / RATE_HZ))
                assert list(point.positions) == sample.q_d.tolist()
                assert list(point.velocities) == sample.q_dot_d.tolist()
                assert list(point.accelerations) == sample.q_ddot_d.tolist()
    finally:
        stop([process])


def test_the_controller_evaluates_the_reference_at_joint_states_off_the_control_grid(probe, ros_env, tmp_path):
    """A plant that is not ours (gz_ros2_control, mujoco, hardware): joint states at its own
    times, a /clock at 100 Hz. The trajectory node serves windows from the clock; the controller
    answers every state with the law at the reference interpolated at the state's own time
    (equal, to rounding, to the reference itself there), counts and warns about a state no
    reference covers, and makes a state past the points held wait for the next window."""
    node, executor = probe
    diagnostics = []
    diagnostics_sub = node.create_subscription(
        Float64MultiArray, fx.TOPIC_DIAGNOSTICS, lambda m: diagnostics.append(fx.decode_blocks(m)), fx.STREAM_QOS)
    windows = []
    node.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, lambda m: windows.append(points_ns(m)),
                             fx.STREAM_QOS)
    state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)
    clock_pub = node.create_publisher(Clock, fx.TOPIC_CLOCK, fx.STREAM_QOS)
    epoch_pub = node.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
    limit = np.array([1000.0, 800.0, 500.0])  # config/paper.yaml's torque_limit
    processes = [start("fxtsmc_controller.controller_node", ros_env, tmp_path, "--params-file", str(PAPER_YAML)),
                 start("fxtsmc_sim.trajectory_node", ros_env, tmp_path)]  # defaults: windows of 0.1 s at 1 kHz
    ms = 1_000_000

    def state(t_ns, offset=(1e-3, -2e-3, 5e-4)):
        """A state near the reference at t_ns (τ not saturated: every term of the law shows)."""
        q_d, q_dot_d = REFERENCE.sample(t_ns / 1e9)[:2]
        return q_d + np.array(offset), q_dot_d

    def publish(t_ns):
        state_pub.publish(fx.joint_state_msg(JOINTS, *state(t_ns), np.zeros(3), t_ns))

    def answered():
        return {fx.time_to_ns(b["t"][0]) for b in diagnostics}

    try:
        assert spin_until(executor, lambda: state_pub.get_subscription_count() >= 1
                          and clock_pub.get_subscription_count() >= 1
                          and diagnostics_sub.get_publisher_count() >= 1, DEADLINE_S)
        # Warm-up: ticks and states at the same times from 1000 s on, until the controller answers
        # (the trajectory's windows have reached it), then a new epoch: the test's run from 5 s.
        warm_up(executor, lambda t_ns: (clock_pub.publish(fx.clock_msg(t_ns)), publish(t_ns)),
                lambda: [{ns for ns in answered() if ns >= WARM_UP_NS}])
        announce_epoch(executor, epoch_pub, 1)
        unreferenced = diagnostics[-1]["unreferenced_states"][0]  # the warm-up's (a state may beat its window)
        diagnostics.clear()
        clock_pub.publish(fx.clock_msg(5000 * ms))  # windows from 5 s to 5.2 s
        assert spin_until(executor, lambda: any(w[0] == 5100 * ms for w in windows), DEADLINE_S)
        past_the_warning_throttle(executor)  # a warm-up warning does not hide this one
        publish(4995 * ms)  # before the first point held: no command, counted, warned
        wait_for_log(executor, tmp_path / "controller_node.log",
                     "no command for the state at t = 4.995000000 s: the reference held starts later, at "
                     "t = 5.000000000 s")
        # States every 1.37 ms from 5.0003 s: none on the 1 kHz grid. Each answered at its time.
        times = [5000 * ms + 300_000 + k * 1_370_000 for k in range(40)]
        for t_ns in times:
            publish(t_ns)
            assert spin_until(executor, lambda: t_ns in answered(), DEADLINE_S), t_ns
        by_time = {fx.time_to_ns(b["t"][0]): b for b in diagnostics}
        for t_ns in times:
            expected = control_torque(*state(t_ns), *REFERENCE.sample(t_ns / 1e9)[:2], Gains(), limit).tau
            assert np.allclose(by_time[t_ns]["tau"], expected, rtol=1e-9, atol=1e-9), t_ns
            q_d = state(t_ns)[0] - by_time[t_ns]["e"]  # the reference the controller used
            assert np.max(np.abs(q_d - REFERENCE.sample(t_ns / 1e9).q_d)) < 1e-12
        assert by_time[times[-1]]["unreferenced_states"][0] == unreferenced + 1
        assert by_time[times[-1]]["bad_references"][0] == 0
        # Past the points held (5.2 s): the state waits for the window the next tick brings (the
        # controller never extrapolates), and is answered at its own time from it.
        late_ns = 5250 * ms + 123
        publish(late_ns)
        clock_pub.publish(fx.clock_msg(5250 * ms))
        assert spin_until(executor, lambda: late_ns in answered(), DEADLINE_S)
        late = next(b for b in diagnostics if fx.time_to_ns(b["t"][0]) == late_ns)
        assert np.max(np.abs(state(late_ns)[0] - late["e"] - REFERENCE.sample(late_ns / 1e9).q_d)) < 1e-12
        assert late["unreferenced_states"][0] == unreferenced + 1
    finally:
        stop(processes)


@pytest.mark.parametrize("controller_args", [("-p", "switching:=implicit_integral")])
def test_the_integral_variant_keeps_its_state_in_the_node(controller):
    """implicit_integral in the controller node: the states are answered as the in-process law
    object answers them, bit for bit, its integral advancing once per state; a republished stamp
    gets its command again and is not integrated twice (the next state still equals the law that
    saw each state once); a k_s set at run time carries the integral torque over, bumpless
    (IntegralLaw.take_integral_from), from the step after the set."""
    from fxtsmc_controller.laws import make_law
    from fxtsmc_controller.sampled_law import Switching

    executor, limit = controller.executor, np.array([1000.0, 800.0, 500.0])
    law = make_law("fxtsmc", gains=Gains(), torque_limit=limit, switching=Switching("implicit_integral"))
    offset = np.array([2e-4, -3e-4, 1e-4])  # near the reference: inside the layer, the integral runs

    def state_at(t_ns):
        q_d, q_dot_d = REFERENCE.sample(t_ns / 1e9)[:2]
        return q_d + offset, q_dot_d

    def answer(t_ns):
        q, q_dot = state_at(t_ns)
        return controller.step(t_ns, q=tuple(q), q_dot=tuple(q_dot))[0]

    def expected(t_ns, in_process):
        q, q_dot = state_at(t_ns)
        return in_process(q, q_dot, REFERENCE.sample(t_ns / 1e9)).tau

    for k in range(1, 5):
        assert np.array_equal(answer(k * 1_000_000), expected(k * 1_000_000, law)), k
    assert np.all(law.integral.x != 0.0)
    sent = len(controller.commands)
    q, q_dot = state_at(4_000_000)
    controller.publish(4_000_000, q=tuple(q), q_dot=tuple(q_dot))  # the plant republishing state 4
    assert spin_until(executor, lambda: len(controller.commands) > sent, DEADLINE_S)
    assert controller.commands[-1].data.tolist() == controller.commands[-2].data.tolist()  # sent again as it was
    assert np.array_equal(answer(5_000_000), expected(5_000_000, law))  # state 4 integrated once
    assert set_parameter(executor, controller.set_client, "k_s", [300.0, 100.0, 35.0]).successful
    retuned = make_law("fxtsmc", gains=Gains(k_s=[300.0, 100.0, 35.0]), torque_limit=limit,
                       switching=Switching("implicit_integral"))
    retuned.take_integral_from(law)
    assert np.array_equal(answer(6_000_000), expected(6_000_000, retuned))
    assert np.array_equal(answer(7_000_000), expected(7_000_000, retuned))
