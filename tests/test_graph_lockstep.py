"""The ROS graph through real processes and real DDS (localhost, a domain of its own).

The plant, trajectory and controller nodes run as subprocesses; an rclpy node in the test
listens and talks to them. The lockstep run must reproduce `run_closed_loop` exactly: the same
float operations happen in the same order, and float64 survives the messages unchanged.
"""

import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_msgs_py import interface as fx
from fxtsmc_sim.closed_loop import run_closed_loop
from fxtsmc_sim.scenarios import get_scenario

RATE_HZ = 1000.0  # control = physics, as the brief asks
DURATION_S = 0.3  # 300 control steps: short on 2 cores, long enough to leave the initial error
TIMEOUT_S = 60.0  # wall, for a whole run; a healthy one takes a few seconds
SETTLE_S = 1.0  # wall, after both ends of a subscription see each other in the graph
JOINTS = ("joint1", "joint2", "joint3")
PAPER_YAML = Path(__file__).resolve().parents[1] / "config" / "paper.yaml"


def start(module: str, env: dict, log_dir, *ros_args: str) -> subprocess.Popen:
    with open(log_dir / f"{module.rsplit('.', 1)[-1]}.log", "wb") as log:  # the child keeps its fd
        return subprocess.Popen([sys.executable, "-m", module, "--ros-args", *ros_args],
                                env=env, stdout=log, stderr=subprocess.STDOUT)


def stop(processes) -> None:
    for process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for process in processes:
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait(timeout=5)


@pytest.fixture
def probe(ros_env):
    """An rclpy node in the subprocesses' domain: (node, executor)."""
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("fxtsmc_test_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(executor, done, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    return done()


def call(executor, client, request, timeout_s: float = 20.0):
    assert client.wait_for_service(timeout_sec=timeout_s), f"{client.srv_name} not available"
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout_s), f"{client.srv_name} did not answer"
    return future.result()


@pytest.mark.parametrize("physics_rate_hz, lead_s", [(RATE_HZ, 0.0), (10 * RATE_HZ, 1.0 / RATE_HZ)],
                         ids=["physics-1kHz", "physics-10kHz-reference-ahead"])
def test_lockstep_graph_reproduces_the_in_process_loop(probe, ros_env, tmp_path, physics_rate_hz, lead_s):
    node, executor = probe
    states, diagnostics = {}, {}
    diagnostics_sub = node.create_subscription(
        Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
        lambda m: diagnostics.setdefault(fx.time_to_ns(fx.decode_blocks(m)["t"][0]), m), fx.STREAM_QOS)
    rate = f"{RATE_HZ}"
    processes = []
    try:
        wall_start = time.monotonic()
        processes.append(start("fxtsmc_controller.controller_node", ros_env, tmp_path,
                               "--params-file", str(PAPER_YAML)))
        # time_grid_hz = physics rate: the reference is sampled at step·(1/f), as in-process.
        processes.append(start("fxtsmc_sim.trajectory_node", ros_env, tmp_path,
                               "-p", f"time_grid_hz:={physics_rate_hz}", "-p", f"lead_s:={lead_s}"))
        processes.append(start("fxtsmc_sim.plant_node", ros_env, tmp_path,
                               "-p", "scenario:=paper68", "-p", f"physics_rate_hz:={physics_rate_hz}",
                               "-p", f"control_rate_hz:={rate}", "-p", f"duration_s:={DURATION_S}",
                               "-p", "autostart:=false"))
        states_sub = node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                                              lambda m: states.setdefault(fx.ns_from_stamp(m.header.stamp), m),
                                              fx.STREAM_QOS)
        # Start the plant once this probe hears the controller and the plant, plus a settling
        # time for the publishers' side of discovery, so it misses no message from t = 0.
        assert spin_until(executor, lambda: diagnostics_sub.get_publisher_count() and
                          states_sub.get_publisher_count(), 20.0)
        spin_until(executor, lambda: False, SETTLE_S)
        call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request())
        final_ns = fx.time_to_ns(DURATION_S)
        assert spin_until(executor, lambda: final_ns in states, TIMEOUT_S), (
            f"the run did not reach {DURATION_S} s; got {len(states)} states")
        wall_s = time.monotonic() - wall_start
        spin_until(executor, lambda: final_ns in diagnostics, 5.0)  # the controller answers it too
    finally:
        stop(processes)
    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=RATE_HZ,
                           physics_rate_hz=physics_rate_hz, duration_s=DURATION_S)
    stamps = [fx.time_to_ns(k / RATE_HZ) for k in range(tape.t.size + 1)]
    assert sorted(states) == stamps  # every state once (a republished one keeps its stamp)
    graph = [fx.joint_state_from_msg(states[ns], JOINTS) for ns in stamps]
    q = np.array([sample.q for sample in graph[:-1]])
    q_dot = np.array([sample.q_dot for sample in graph[:-1]])
    effort = np.array([sample.effort for sample in graph[1:]])  # τ applied over step k
    print(f"\nlockstep {DURATION_S} s at {RATE_HZ:g} Hz (physics {physics_rate_hz:g} Hz) in {wall_s:.2f} s wall (start-up included); max |Δq| = "
          f"{np.max(np.abs(q - tape.q)):.3g} rad, max |Δq̇| = {np.max(np.abs(q_dot - tape.q_dot)):.3g} rad/s")
    # The same float operations in the same order: bit for bit.
    assert np.array_equal(q, tape.q) and np.array_equal(q_dot, tape.q_dot)
    assert np.array_equal(effort, tape.tau)
    # The controller's diagnostics: one per state answered, the law's own terms.
    assert sorted(diagnostics) == stamps
    blocks = [fx.decode_blocks(diagnostics[ns]) for ns in stamps[:-1]]
    assert np.array_equal(np.array([b["s"] for b in blocks]), tape.s)
    assert np.array_equal(np.array([b["k"][0] for b in blocks]), tape.k)
    assert all(b["theorem_ok"][0] == 1.0 and b["bad_joint_states"][0] == 0.0 for b in blocks)
    assert blocks[-1]["commands"][0] >= tape.t.size


def set_parameter(executor, client, name: str, value):
    """One parameter through the standard rcl_interfaces SetParameters service."""
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return call(executor, client, request).results[0]


def get_double_array(executor, client, name: str) -> list[float]:
    response = call(executor, client, GetParameters.Request(names=[name]))
    return list(response.values[0].double_array_value)


class ControllerDriver:
    """The probe in the plant's and the trajectory's place, for one controller process."""

    def __init__(self, node, executor):
        self.executor, self.commands, self.diagnostics = executor, [], []
        node.create_subscription(Float64MultiArray, fx.TOPIC_COMMANDS, self.commands.append, fx.STREAM_QOS)
        diagnostics_sub = node.create_subscription(
            Float64MultiArray, fx.TOPIC_DIAGNOSTICS, self.diagnostics.append, fx.STREAM_QOS)
        self.state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)
        self.reference_pub = node.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
        matched = (self.state_pub.get_subscription_count, self.reference_pub.get_subscription_count,
                   diagnostics_sub.get_publisher_count)
        assert spin_until(executor, lambda: all(count() for count in matched), 20.0)
        self.set_client = node.create_client(SetParameters, "/fxtsmc_controller/set_parameters")
        self.get_client = node.create_client(GetParameters, "/fxtsmc_controller/get_parameters")

    def publish(self, t_ns: int, q=(0.0, 0.0, 0.0), q_dot=(0.0, 0.0, 0.0)) -> None:
        self.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
        self.state_pub.publish(fx.joint_state_msg(JOINTS, q, q_dot, np.zeros(3), t_ns))

    def step(self, t_ns: int, **state):
        """Publish one state and its reference; (τ, stamp answered, diagnostics blocks)."""
        count = len(self.commands)
        self.publish(t_ns, **state)
        assert spin_until(self.executor, lambda: len(self.diagnostics) > count, 10.0), "no answer"
        tau, answers_ns = fx.command_from_msg(self.commands[-1], 3)
        return tau, answers_ns, fx.decode_blocks(self.diagnostics[-1])


REFERENCE = get_scenario("paper68").reference


@pytest.fixture
def controller(probe, ros_env, tmp_path):
    process = start("fxtsmc_controller.controller_node", ros_env, tmp_path)
    try:
        yield ControllerDriver(*probe)
    finally:
        stop([process])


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


def test_law_and_switching_set_at_run_time_take_effect_at_the_next_step(controller):
    """`ros2 param set /fxtsmc_controller law|switching ...` (the SetParameters service it calls):
    validated with a reason, and the step right after the set runs the new law."""
    from fxtsmc_controller.comparison_laws import ComputedTorquePD
    from fxtsmc_controller.laws import LAW_NAMES
    from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS, Switching, sampled_control_torque
    from fxtsmc_sim.robot import ARM3, Arm3Model

    executor, set_client = controller.executor, controller.set_client
    limit = np.array([1000.0, 800.0, 500.0])
    state = dict(q=(0.1, -0.2, 1.4), q_dot=(0.5, 0.0, -0.3))

    def expected(t_ns, law):
        return law(np.array(state["q"]), np.array(state["q_dot"]), REFERENCE.sample(t_ns / 1e9)).tau

    tau, _, blocks = controller.step(1_000_000, **state)
    paper = lambda q, q_dot, ref: control_torque(q, q_dot, ref[0], ref[1], Gains(), limit)  # noqa: E731
    assert np.array_equal(tau, expected(1_000_000, paper)) and blocks["law"][0] == 0.0
    for name, bad, rule in (("law", "pid", "law: must be one of"), ("switching", "smooth", "switching: must be one of"),
                            ("control_period_s", -1.0, "control_period_s: must be a finite number > 0"),
                            ("boundary_width", "wide", "boundary_width: must be a real number"),
                            ("inertia_bound", [0.1, -0.2, 0.3], "inertia_bound: every entry must be finite and > 0")):
        result = set_parameter(executor, set_client, name, bad)
        assert not result.successful and result.reason.startswith(rule), (name, result.reason)
    assert set_parameter(executor, set_client, "law", "computed_torque").successful
    tau, answers_ns, blocks = controller.step(2_000_000, **state)
    assert answers_ns == 2_000_000 and blocks["law"][0] == LAW_NAMES.index("computed_torque")
    assert np.array_equal(tau, expected(2_000_000, ComputedTorquePD(Arm3Model(ARM3), limit)))
    assert set_parameter(executor, set_client, "law", "fxtsmc").successful
    assert set_parameter(executor, set_client, "switching", "implicit").successful
    assert set_parameter(executor, set_client, "control_period_s", 0.002).successful
    tau, _, blocks = controller.step(3_000_000, **state)
    implicit = Switching("implicit", period_s=0.002)
    assert blocks["law"][0] == 0.0 and blocks["switching"][0] == SWITCHING_VARIANTS.index("implicit")
    assert np.array_equal(tau, expected(3_000_000, lambda q, q_dot, ref: sampled_control_torque(
        q, q_dot, ref[0], ref[1], Gains(), limit, implicit)))
    assert blocks["gain_updates"][0] == 2.0  # one swap per step that followed sets


def test_controller_refuses_bad_joint_states_and_answers_good_ones(controller):
    bad = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), 1_000_000)
    bad.position = [0.0, math.nan, 0.0]
    controller.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(0.001), 1_000_000))
    unknown = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), 1_000_000)
    unknown.name = ["joint1", "joint2", "wrist"]
    for message in (bad, unknown):  # one at a time: the controller keeps only the newest (LOOP_QOS)
        controller.state_pub.publish(message)
        assert not spin_until(controller.executor, lambda: controller.commands, 0.5)  # no command
    tau, answers_ns, blocks = controller.step(1_000_000)
    assert answers_ns == 1_000_000 and np.all(np.isfinite(tau))
    assert blocks["bad_joint_states"][0] == 2.0 and blocks["commands"][0] == 1.0
    assert np.array_equal(blocks["tau"], tau) and blocks["theorem_ok"][0] == 1.0
    assert len(controller.commands) == 1  # exactly one command per answered state


def test_plant_refuses_bad_commands_and_resets(probe, ros_env, tmp_path):
    node, executor = probe
    states = []
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, states.append, fx.STREAM_QOS)
    command_pub = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "duration_s:=1.0")
    try:
        assert spin_until(executor, lambda: states, 20.0)  # state 0, once we are matched
        command_pub.publish(Float64MultiArray(data=[math.nan, 0.0, 0.0]))  # refused: held τ = 0
        assert spin_until(executor, lambda: len(states) >= 2, 5.0)
        assert fx.ns_from_stamp(states[-1].header.stamp) == 1_000_000
        assert list(states[-1].effort) == [0.0, 0.0, 0.0]
        command_pub.publish(fx.command_msg([5.0, 6.0, 7.0], answers_ns=999))  # a late answer
        command_pub.publish(fx.command_msg([1.0, 2.0, 2000.0], answers_ns=1_000_000))
        assert spin_until(executor, lambda: len(states) >= 3, 5.0)
        assert list(states[-1].effort) == [1.0, 2.0, 500.0]  # saturated to the URDF limit
        reset = call(executor, node.create_client(Trigger, "/fxtsmc_plant/reset"), Trigger.Request())
        assert reset.success
        assert spin_until(executor, lambda: fx.ns_from_stamp(states[-1].header.stamp) == 0, 5.0)
        assert list(states[-1].position) == get_scenario("paper68").q0.tolist()
    finally:
        stop([process])


def test_free_running_plant_holds_commands_and_its_watchdog_zeroes_them(probe, ros_env, tmp_path):
    node, executor = probe
    states = []  # (wall time, JointState)
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: states.append((time.monotonic(), m)), fx.STREAM_QOS)
    command_pub = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)
    watchdog_s = 0.3
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "mode:=free",
                    "-p", "real_time_factor:=0.2", "-p", f"watchdog_timeout_s:={watchdog_s}")
    try:
        assert spin_until(executor, lambda: states, 20.0)
        command_pub.publish(Float64MultiArray(data=[1.0, 2.0, 3.0]))  # unlabelled, as ros2_control
        held = lambda: states and list(states[-1][1].effort) == [1.0, 2.0, 3.0]  # noqa: E731
        assert spin_until(executor, held, 5.0)
        held_at = states[-1][0]
        zeroed = lambda: list(states[-1][1].effort) == [0.0, 0.0, 0.0]  # noqa: E731
        assert spin_until(executor, zeroed, 5.0)
        assert states[-1][0] - held_at > 0.5 * watchdog_s  # held (zero-order hold), then zeroed
        stamps = [fx.ns_from_stamp(m.header.stamp) for _, m in states]
        assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)  # sim time advances
    finally:
        stop([process])
    log = (tmp_path / "plant_node.log").read_text()
    assert "torque zeroed by the watchdog (watchdog trips so far: 1)" in log


def test_trajectory_sends_the_next_reference_ahead_and_again_on_a_repeated_tick(probe, ros_env, tmp_path):
    """lead_s: each clock tick brings the reference one control period ahead (none past
    horizon_s); the tick's own reference only when it was not sent ahead (first tick, a
    republished tick, a reset)."""
    node, executor = probe
    references = []
    node.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, references.append, fx.STREAM_QOS)
    clock_pub = node.create_publisher(Clock, fx.TOPIC_CLOCK, fx.STREAM_QOS)
    process = start("fxtsmc_sim.trajectory_node", ros_env, tmp_path,
                    "-p", f"time_grid_hz:={RATE_HZ}", "-p", f"lead_s:={1.0 / RATE_HZ}", "-p", "horizon_s:=0.003")
    try:
        assert spin_until(executor, lambda: clock_pub.get_subscription_count() >= 1 and
                          node.count_publishers(fx.TOPIC_REFERENCE) >= 1, 20.0)
        spin_until(executor, lambda: False, SETTLE_S)
        ms = 1_000_000
        # tick -> the stamps it must bring, in order: first tick, next, republished, next, reset
        for tick_ns, expected in ((0, [0, ms]), (ms, [2 * ms]), (ms, [ms, 2 * ms]), (2 * ms, [3 * ms]),
                                  (3 * ms, []), (0, [0, ms])):  # nothing ahead past horizon_s = 3 ms
            before = len(references)
            clock_pub.publish(fx.clock_msg(tick_ns))
            assert spin_until(executor, lambda: len(references) >= before + len(expected), 10.0), tick_ns
            spin_until(executor, lambda: False, 0.2)  # and nothing more
            assert [fx.ns_from_stamp(m.header.stamp) for m in references[before:]] == expected, tick_ns
        for msg in references:  # each the scenario's reference at its grid time, bit for bit
            t_ns = fx.ns_from_stamp(msg.header.stamp)
            sample = REFERENCE.sample(round(t_ns * RATE_HZ / 1e9) * (1.0 / RATE_HZ))
            assert list(msg.points[0].positions) == sample.q_d.tolist()
            assert list(msg.points[0].velocities) == sample.q_dot_d.tolist()
    finally:
        stop([process])
