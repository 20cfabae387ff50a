"""Stamps (issue 15): the one stamp rule of the loop's nodes (interface.StampRule), by itself and
through real processes over real DDS.

A stamp before t = 0 is refused; so is one older than the last handled unless the plant's reset
epoch changed (the plant publishes one, 0 at its start, + 1 at every ~/reset, and waits until
every reader has acknowledged it before the new run's first state); the same stamp again is the
plant republishing a state whose command was lost, answered with the same command bytes. The
nodes are started and driven as in tests/test_graph_lockstep.py (its helpers; readiness by a
first answer, absence read from the nodes' own counters or from a later message that must come
next, deadlines that only bound a failure, the warning throttle the one fixed wait).
"""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from helpers.waiting import spin_until
from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.closed_loop import run_closed_loop
from helpers.graph import (
    DEADLINE_S, EPOCH_HEARD, JOINTS, PAPER_YAML, REFERENCE, TIMEOUT_S, WARM_UP_NS, ControllerDriver, announce_epoch,
    call, past_the_warning_throttle, set_parameter, start, stop, wait_for_log, warm_up,
)

MS = 1_000_000  # ns
LIMIT = np.array([1000.0, 800.0, 500.0])  # N·m, config/paper.yaml's torque_limit
STATE_REFUSED = "joint state refused: "  # controller_node._refuse_state
REFERENCE_REFUSED = "reference refused: "  # controller_node._refuse_reference
TICK_REFUSED = "clock tick refused "  # trajectory_node._on_clock
NEGATIVE_STAMP = Time(sec=-1, nanosec=500_000_000)  # -0.5 s: int32 seconds, as any publisher may send


def test_the_stamp_rule_looks_at_the_epoch_only_when_time_does_not_advance():
    pending, takes = [], []

    def take_epoch():  # a node's: the newest epoch its reader still holds, to `heard`
        takes.append(len(takes))
        if pending:
            rule.heard(pending.pop())

    rule = fx.StampRule(take_epoch)
    assert rule.verdict(0) == fx.NEXT and len(takes) == 1  # a run's first stamp: the epoch in force
    rule.handled(0)
    assert rule.verdict(MS) == fx.NEXT and len(takes) == 1
    rule.handled(MS)
    assert rule.verdict(MS) == fx.REPEAT  # the plant republishing
    assert rule.verdict(0) == fx.OLDER and "older than the last one handled (0.001000000 s)" in rule.reason(0, fx.OLDER)
    assert rule.verdict(-1) == fx.NEGATIVE and rule.reason(-1, fx.NEGATIVE) == "stamp -0.000000001 s is before t = 0"
    pending.append(1)  # a reset epoch waiting in the node's reader
    assert rule.verdict(2 * MS) == fx.NEXT and pending == [1]  # time advances: not looked at
    rule.handled(2 * MS)
    assert rule.verdict(0) == fx.NEW_RUN and pending == [] and rule.run_epoch == 1 and rule.last_ns is None
    assert rule.verdict(0) == fx.NEXT
    rule.handled(0)
    assert rule.heard(2) and not rule.heard(2)  # the callback ran before an old run's message still queued
    assert rule.verdict(MS) == fx.NEXT  # still the old run: a new one starts only when time goes back
    rule.handled(MS)
    assert rule.verdict(0) == fx.NEW_RUN and rule.run_epoch == 2


@pytest.fixture
def controller(probe, ros_env, tmp_path):
    """A controller process with the probe as its plant and trajectory (ControllerDriver: after
    its warm-up, reset epoch 1 is announced, so the test's stamps are a new run)."""
    process = start("fxtsmc_controller.controller_node", ros_env, tmp_path)
    try:
        yield ControllerDriver(*probe, tmp_path / "controller_node.log")
    finally:
        stop([process])


def answered(controller) -> list[int]:
    """The stamps the commands heard so far answer."""
    return [fx.command_from_msg(m, 3)[1] for m in controller.commands]


def stamped(message, stamp: Time):
    message.header.stamp = stamp
    return message


def test_controller_refuses_negative_and_older_stamps(controller):
    """An older state whose reference the controller holds, and a negative state with its
    reference: no command, bad_joint_states + 1 each, a warning naming the reason. A negative
    or older reference is refused likewise (bad_references)."""
    executor, log = controller.executor, controller.log
    # The reference at 3 ms first, so that a state at 3 ms taken by mistake would be answered.
    controller.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(0.003), 3 * MS))
    _, answers_ns, _ = controller.step(5 * MS)
    assert answers_ns == 5 * MS
    controller.state_pub.publish(fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), 3 * MS))
    lines = wait_for_log(executor, log, STATE_REFUSED)  # taken (the next state cannot overwrite it)
    assert ("stamp 0.003000000 s is older than the last one handled (0.005000000 s), and the plant's reset "
            "epoch has not changed (1)") in lines[0], lines
    past_the_warning_throttle(executor)
    zeros = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), 0)
    controller.reference_pub.publish(stamped(fx.reference_msg(JOINTS, *REFERENCE.sample(0.0), 0), NEGATIVE_STAMP))
    controller.state_pub.publish(stamped(zeros, NEGATIVE_STAMP))
    for refused in (STATE_REFUSED, REFERENCE_REFUSED):
        lines = wait_for_log(executor, log, refused, count=2 if refused == STATE_REFUSED else 1)
        assert "stamp -0.500000000 s is before t = 0" in lines[-1], lines
    _, answers_ns, blocks = controller.step(6 * MS)
    assert answers_ns == 6 * MS and answered(controller) == [5 * MS, 6 * MS]
    assert blocks["bad_joint_states"][0] == 2 and blocks["bad_references"][0] == 1
    assert blocks["commands"][0] == controller.commands_before + 2
    past_the_warning_throttle(executor)
    controller.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(0.004), 4 * MS))
    lines = wait_for_log(executor, log, REFERENCE_REFUSED, count=2)
    assert "stamp 0.004000000 s is older than the last one handled (0.006000000 s)" in lines[-1], lines
    _, answers_ns, blocks = controller.step(7 * MS)
    assert answers_ns == 7 * MS and blocks["bad_references"][0] == 2 and blocks["bad_joint_states"][0] == 2


def near_the_reference(t_ns: int) -> dict:
    """A state close to the reference at t_ns: τ is not saturated, so every gain shows in it."""
    q_d, q_dot_d = REFERENCE.sample(t_ns / 1e9)[:2]
    return dict(q=tuple(q_d + np.array([1e-3, -2e-3, 5e-4])), q_dot=tuple(q_dot_d))


def test_a_republished_state_gets_the_same_command_bytes_without_running_the_law(probe, controller):
    """The plant republishes a state whose command was lost: the same bytes come back. The law
    is not run again: gains set in between would change τ, and they apply only at the next
    state; no diagnostics for the repeat (`commands` counts it). The same stamp with other
    values is no republication: refused."""
    node, executor = probe
    raw_commands = []
    node.create_subscription(Float64MultiArray, fx.TOPIC_COMMANDS, raw_commands.append, fx.STREAM_QOS, raw=True)

    def raw_answers(t_ns):
        return [raw for raw in raw_commands if wire.command_from_bytes(raw, 3)[1] == t_ns]

    t_ns = 0
    while not raw_commands:  # readiness of this reader by a first answer
        t_ns += MS
        controller.step(t_ns, **near_the_reference(t_ns))
        spin_until(executor, lambda: raw_commands, 0.25)
    t_ns += MS
    state = near_the_reference(t_ns)
    tau, _, _ = controller.step(t_ns, **state)
    assert spin_until(executor, lambda: raw_answers(t_ns), DEADLINE_S)
    (first,) = raw_answers(t_ns)
    new_gains = Gains(k_s=[300.0, 100.0, 35.0])
    q_d, q_dot_d = REFERENCE.sample(t_ns / 1e9)[:2]
    q, q_dot = np.array(state["q"]), np.array(state["q_dot"])
    assert np.array_equal(tau, control_torque(q, q_dot, q_d, q_dot_d, Gains(), LIMIT).tau)
    assert not np.array_equal(tau, control_torque(q, q_dot, q_d, q_dot_d, new_gains, LIMIT).tau)
    assert set_parameter(executor, controller.set_client, "k_s", [300.0, 100.0, 35.0]).successful
    commands, diagnostics = len(controller.commands), len(controller.diagnostics)
    controller.state_pub.publish(fx.joint_state_msg(JOINTS, state["q"], state["q_dot"], np.zeros(3), t_ns))
    assert spin_until(executor, lambda: len(raw_answers(t_ns)) == 2, DEADLINE_S), "no answer to the republished state"
    assert raw_answers(t_ns)[1] == first  # byte for byte
    wait_for_log(executor, controller.log, "command sent again (1 so far)")
    other = dict(state, q=tuple(np.array(state["q"]) + 1e-3))
    controller.state_pub.publish(fx.joint_state_msg(JOINTS, other["q"], other["q_dot"], np.zeros(3), t_ns))
    lines = wait_for_log(executor, controller.log, STATE_REFUSED)
    assert f"stamp {t_ns / 1e9:.9f} s is the last one answered, but its positions or velocities differ" in lines[0]
    next_ns = t_ns + MS
    tau, answers_ns, blocks = controller.step(next_ns, **near_the_reference(next_ns))
    assert answers_ns == next_ns and len(controller.commands) == commands + 2  # the repeat, this answer
    assert len(controller.diagnostics) == diagnostics + 1  # none for the repeat
    assert blocks["commands"][0] == controller.commands_before + next_ns // MS + 1  # one per answer, and the repeat
    assert blocks["gain_updates"][0] == 1 and blocks["bad_joint_states"][0] == 1
    q_d, q_dot_d = REFERENCE.sample(next_ns / 1e9)[:2]
    after = near_the_reference(next_ns)
    assert np.array_equal(tau, control_torque(np.array(after["q"]), np.array(after["q_dot"]), q_d, q_dot_d,
                                              new_gains, LIMIT).tau)


RESET_DURATION_S = 0.3  # 300 lockstep steps: the reset falls inside the first run
RESET_AFTER_NS = 20 * MS  # the first run has gone this far when ~/reset is called


def test_a_plant_reset_starts_controller_and_trajectory_from_t_0_and_the_run_repeats_bit_for_bit(
        probe, ros_env, tmp_path):
    """Lockstep graph, reference sent ahead; ~/reset in the middle of a run: the controller and
    the trajectory start again from t = 0 (their logs say so), nothing is refused on the way,
    and the run after the reset is the in-process loop's, bit for bit, as the first one was."""
    node, executor = probe
    states, diagnostics = [], []
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,  # the plant's (not the probe's warm-up)
                             lambda m: fx.ns_from_stamp(m.header.stamp) < WARM_UP_NS and states.append(m), fx.STREAM_QOS)
    diagnostics_sub = node.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
                                               lambda m: diagnostics.append(fx.decode_blocks(m)), fx.STREAM_QOS)
    state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)  # warm-up only
    reference_pub = node.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
    reset_client = node.create_client(Trigger, "/fxtsmc_plant/reset")
    rate = 1000.0
    processes = []
    try:
        processes.append(start("fxtsmc_controller.controller_node", ros_env, tmp_path, "--params-file", str(PAPER_YAML)))
        processes.append(start("fxtsmc_sim.trajectory_node", ros_env, tmp_path,
                               "-p", f"time_grid_hz:={rate}"))
        processes.append(start("fxtsmc_sim.plant_node", ros_env, tmp_path,
                               "-p", "scenario:=paper68", "-p", f"physics_rate_hz:={rate}", "-p", f"control_rate_hz:={rate}",
                               "-p", f"duration_s:={RESET_DURATION_S}", "-p", "autostart:=false",
                               "-p", "min_subscribers:=2"))
        assert spin_until(executor, lambda: state_pub.get_subscription_count() >= 2
                          and reference_pub.get_subscription_count() >= 1
                          and diagnostics_sub.get_publisher_count() >= 1, DEADLINE_S)

        def publish(t_ns):
            reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
            state_pub.publish(fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), t_ns))

        warm_up(executor, publish, lambda: [{ns for ns in (fx.time_to_ns(b["t"][0]) for b in diagnostics)
                                             if ns >= WARM_UP_NS}])
        for name in ("controller_node", "trajectory_node"):  # their epoch readers matched the plant's
            wait_for_log(executor, tmp_path / f"{name}.log", EPOCH_HEARD + "0")
        assert call(executor, reset_client, Trigger.Request()).message.endswith("(epoch 1)")  # past the warm-up
        call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request())
        assert spin_until(executor, lambda: fx.ns_from_stamp(states[-1].header.stamp) >= RESET_AFTER_NS
                          if states else False, TIMEOUT_S)
        reset = call(executor, reset_client, Trigger.Request())
        assert reset.success and reset.message == "paper68 reset to t = 0 (epoch 2)", reset.message
        final_ns = fx.time_to_ns(RESET_DURATION_S)
        assert spin_until(executor, lambda: any(fx.time_to_ns(b["t"][0]) == final_ns for b in diagnostics), TIMEOUT_S)
    finally:
        stop(processes)
    for name in ("controller_node", "trajectory_node"):
        assert wait_for_log(executor, tmp_path / f"{name}.log", "new run (reset epoch 2) from t = 0.000000000 s")
    diagnostics = [b for b in diagnostics if b["t"][0] < WARM_UP_NS / 1e9]
    assert all(b["bad_joint_states"][0] == 0 and b["bad_references"][0] == 0 for b in diagnostics)

    def runs(stamps):
        """(first run, second run): split where t = 0 comes again (after a later stamp: state 0
        republished in the first run is still the first run)."""
        again = next(k for k in range(1, len(stamps)) if stamps[k] == 0 and stamps[k - 1] != 0)
        return stamps[:again], stamps[again:]

    state_runs = runs([fx.ns_from_stamp(m.header.stamp) for m in states])
    reset_at_ns = max(state_runs[0])
    print(f"\n~/reset with the first run at t = {reset_at_ns / 1e9:.3f} s")
    assert RESET_AFTER_NS <= reset_at_ns < final_ns  # a reset in the middle of the run
    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=rate, physics_rate_hz=rate,
                           duration_s=RESET_DURATION_S)
    by_stamp = [{}, {}]  # run -> stamp -> the state (a republished one keeps its stamp and values)
    for k, msg in enumerate(states):
        by_stamp[int(k >= len(state_runs[0]))].setdefault(fx.ns_from_stamp(msg.header.stamp), msg)
    assert sorted(by_stamp[1]) == [fx.time_to_ns(k / rate) for k in range(tape.t.size + 1)]
    for run in by_stamp:
        stamps = sorted(ns for ns in run if ns < final_ns)
        samples = [fx.joint_state_from_msg(run[ns], JOINTS) for ns in stamps]
        steps = len(stamps)
        assert np.array_equal(np.array([s.q for s in samples]), tape.q[:steps])
        assert np.array_equal(np.array([s.q_dot for s in samples]), tape.q_dot[:steps])
    diagnostics_runs = runs([fx.time_to_ns(b["t"][0]) for b in diagnostics])
    second = {fx.time_to_ns(b["t"][0]): b for b in diagnostics[len(diagnostics_runs[0]):]}
    stamps = [fx.time_to_ns(k / rate) for k in range(tape.t.size)]
    assert np.array_equal(np.array([second[ns]["s"] for ns in stamps]), tape.s)
    assert np.array_equal(np.array([second[ns]["tau"] for ns in stamps]), tape.tau)


def test_trajectory_refuses_time_going_back_without_a_reset(probe, ros_env, tmp_path):
    """A clock tick older than the last one, the epoch unchanged: no reference, counted and
    warned; the next later tick is served as before. With a new epoch, time may go back."""
    node, executor = probe
    references = []
    node.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, references.append, fx.STREAM_QOS)
    clock_pub = node.create_publisher(Clock, fx.TOPIC_CLOCK, fx.STREAM_QOS)
    epoch_pub = node.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
    log = tmp_path / "trajectory_node.log"
    # Windows of one point: each tick after the first brings the point 1 ms after it.
    process = start("fxtsmc_sim.trajectory_node", ros_env, tmp_path, "-p", "time_grid_hz:=1000.0",
                    "-p", "window_s:=0.001")

    def stamps():
        return [fx.ns_from_stamp(m.header.stamp) for m in references]

    try:
        assert spin_until(executor, lambda: clock_pub.get_subscription_count() >= 1, DEADLINE_S)
        last_ns = warm_up(executor, lambda t_ns: clock_pub.publish(fx.clock_msg(t_ns)),
                          lambda: [{ns - MS for ns in stamps()}])
        heard = len(references)
        clock_pub.publish(fx.clock_msg(last_ns - MS))
        lines = wait_for_log(executor, log, TICK_REFUSED)
        assert (f"clock tick refused (1 so far): stamp {(last_ns - MS) / 1e9:.9f} s is older than the last one "
                f"handled ({last_ns / 1e9:.9f} s), and the plant's reset epoch has not changed (none heard)") in lines[0]
        clock_pub.publish(fx.clock_msg(last_ns + MS))
        assert spin_until(executor, lambda: last_ns + 2 * MS in stamps(), DEADLINE_S)
        assert stamps()[heard:] == [last_ns + 2 * MS]  # nothing for the refused tick (one writer: in order)
        announce_epoch(executor, epoch_pub, 1)  # a reset: now time may go back
        clock_pub.publish(fx.clock_msg(0))
        assert spin_until(executor, lambda: MS in stamps(), DEADLINE_S)
        assert stamps()[heard:] == [last_ns + 2 * MS, 0, MS]  # a first tick again: two windows
        wait_for_log(executor, log, "new run (reset epoch 1) from t = 0.000000000 s")
        # A negative tick (`ros2 topic pub /clock ... "{clock: {sec: -1}}"`): refused, the node lives
        # (no use_sim_time: rclpy's own /clock subscription would raise on it).
        past_the_warning_throttle(executor)
        clock_pub.publish(Clock(clock=Time(sec=-1, nanosec=0)))
        lines = wait_for_log(executor, log, TICK_REFUSED, count=2)
        assert "clock tick refused (2 so far): stamp -1.000000000 s is before t = 0" in lines[-1], lines
        clock_pub.publish(fx.clock_msg(5 * MS))
        assert spin_until(executor, lambda: 5 * MS in stamps(), DEADLINE_S) and process.poll() is None
    finally:
        stop([process])
