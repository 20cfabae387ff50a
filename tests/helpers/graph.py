"""The three nodes driven by a probe over real DDS (tests/test_graph_lockstep.py's docstring
says how readiness and absence are read): starting and stopping them, the warm-up, a lockstep
run from t = 0 and its arrays, parameters through the standard services, and a driver that
plays the plant and the trajectory for one controller process."""

import subprocess
import time
from pathlib import Path

import numpy as np
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_bringup.plan import node_commands, nodes_params_yaml, params_file_for
from fxtsmc_msgs_py import interface as fx
from fxtsmc_sim.scenarios import get_scenario
from helpers.processes import start_node as start, stop_nodes as stop
from helpers.waiting import spin_until

RATE_HZ = 1000.0  # control = physics, as the brief asks
DURATION_S = 0.3  # 300 control steps: short on 2 cores, long enough to leave the initial error
TIMEOUT_S = 120.0  # wall, for a whole run; a healthy one takes a few seconds
DEADLINE_S = 60.0  # wall, for one wait; a healthy one takes milliseconds (bounds a failure only)
RETRY_S = 0.25  # wall: a warm-up input is sent again when no answer came within this (harmless)
WARM_UP_NS = 1000 * 1_000_000_000  # warm-up stamps from 1000 s on: after every stamp of these tests
WARN_PERIOD_S = 2.0  # the nodes' warning throttle (plant_node.WARN_PERIOD_S, controller_node.WARN_PERIOD_S)
JOINTS = ("joint1", "joint2", "joint3")
THEOREM_WARNING = "gains accepted, but outside Theorem 1: "  # controller_node._check_theorem
EPOCH_HEARD = "the plant's reset epoch is "  # controller_node._on_epoch, trajectory_node._on_epoch
PAPER_YAML = Path(__file__).resolve().parents[2] / "config" / "paper.yaml"
REFERENCE = get_scenario("paper68").reference  # the reference of every probe-driven test


def call(executor, client, request, timeout_s: float = DEADLINE_S):
    assert client.wait_for_service(timeout_sec=timeout_s), f"{client.srv_name} not available"
    future = client.call_async(request)
    assert spin_until(executor, future.done, timeout_s), f"{client.srv_name} did not answer"
    return future.result()


def warm_up(executor, publish, heard, timeout_s: float = DEADLINE_S) -> int:
    """Readiness by a first message. `publish(t_ns)` sends an input stamped t_ns (from
    WARM_UP_NS on); `heard()` gives, per output the probe listens to, the warm-up stamps heard on
    it. Inputs go out (one per RETRY_S) until every output has been heard once, so every writer
    has matched the probe's reader; then the answers to the last input sent must all come.
    Returns that input's stamp. The probe's readers are first seen matched from their side, as
    a first guess of when to send."""
    deadline = time.monotonic() + timeout_s
    t_ns = WARM_UP_NS
    publish(t_ns)
    while not spin_until(executor, lambda: all(heard()), RETRY_S):
        assert time.monotonic() < deadline, f"no answer to {(t_ns - WARM_UP_NS) // 1_000_000 + 1} warm-up inputs"
        t_ns += 1_000_000
        publish(t_ns)
    assert spin_until(executor, lambda: all(t_ns in stamps for stamps in heard()), timeout_s), (
        "the answer to the last warm-up input did not come")
    return t_ns


def announce_epoch(executor, epoch_pub, epoch: int) -> None:
    """The probe in the plant's place on its reset: publish `epoch` and wait until every node
    reading it has acknowledged it (it is in their readers before any stamp that follows)."""
    assert spin_until(executor, lambda: epoch_pub.get_subscription_count() >= 1, DEADLINE_S)
    epoch_pub.publish(UInt32(data=epoch))
    assert epoch_pub.wait_for_all_acked(Duration(seconds=DEADLINE_S)), f"epoch {epoch} not acknowledged"


def points_ns(msg: JointTrajectory) -> list[int]:
    """The sim times (ns) of a reference window's points: its stamp plus each time_from_start."""
    start = fx.ns_from_stamp(msg.header.stamp)
    return [start + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec for p in msg.points]


def log_lines(path: Path, text: str) -> list[str]:
    """The lines of a node's log (stdout and stderr) that contain `text`."""
    return [line for line in path.read_text(errors="replace").splitlines() if text in line]


def wait_for_log(executor, path: Path, text: str, count: int = 1, timeout_s: float = DEADLINE_S) -> list[str]:
    """Spin until `text` is in `count` lines of the log; those lines."""
    assert spin_until(executor, lambda: len(log_lines(path, text)) >= count, timeout_s), (
        f"{path.name}: {count} line(s) with {text!r} expected, got: {log_lines(path, text)}")
    return log_lines(path, text)


def past_the_warning_throttle(executor) -> None:
    """Wait out the nodes' warning throttle (counted from when the test saw the last warning,
    which is after the node logged it): the next refusal is logged again. A longer wait on a
    loaded machine changes nothing."""
    spin_until(executor, lambda: False, WARN_PERIOD_S)


def composed(plan, ros_env, log_dir: Path) -> tuple[subprocess.Popen, Path]:
    """The composed graph of a bring-up plan (fxtsmc_bringup.plan: its params files in log_dir),
    started as bring-up starts it: (process, its log's path)."""
    nodes_file = log_dir / "nodes.yaml"
    nodes_file.write_text(nodes_params_yaml(plan))
    (_, argv), = node_commands(plan, params_file_for(plan.scenario), nodes_file)
    log_path = log_dir / "graph.log"
    with open(log_path, "wb") as log:
        return subprocess.Popen(argv, env=ros_env, stdout=log, stderr=subprocess.STDOUT), log_path


def lockstep_run(probe, ros_env, log_dir, *, physics_rate_hz: float, window_s: float, clock_rate_hz: float,
                 duration_s: float = DURATION_S, controller_args=(), plant_args=()):
    """The three nodes as processes, lockstep at RATE_HZ from t = 0 to duration_s after a warm-up
    and a ~/reset of the plant (module docstring): ({stamp ns: JointState}, {stamp ns: diagnostics},
    wall s), the warm-up's left out. controller_args, plant_args: more --ros-args for those nodes."""
    node, executor = probe
    states, diagnostics = {}, {}
    diagnostics_sub = node.create_subscription(
        Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
        lambda m: diagnostics.setdefault(fx.time_to_ns(fx.decode_blocks(m)["t"][0]), m), fx.STREAM_QOS)
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: states.setdefault(fx.ns_from_stamp(m.header.stamp), m), fx.STREAM_QOS)
    state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)  # warm-up only
    reference_pub = node.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
    rate = f"{RATE_HZ}"
    processes = []
    try:
        wall_start = time.monotonic()
        processes.append(start("fxtsmc_controller.controller_node", ros_env, log_dir,
                               "--params-file", str(PAPER_YAML), *controller_args))
        # time_grid_hz = physics rate: the reference is sampled at step·(1/f), as in-process.
        processes.append(start("fxtsmc_sim.trajectory_node", ros_env, log_dir,
                               "-p", f"time_grid_hz:={physics_rate_hz}", "-p", f"window_s:={window_s}"))
        # min_subscribers 2: state 0 goes out once the plant's writer has matched the
        # controller's reader and this probe's, so the probe misses no state from t = 0.
        processes.append(start("fxtsmc_sim.plant_node", ros_env, log_dir,
                               "-p", "scenario:=paper68", "-p", f"physics_rate_hz:={physics_rate_hz}",
                               "-p", f"control_rate_hz:={rate}", "-p", f"duration_s:={duration_s}",
                               "-p", f"clock_rate_hz:={clock_rate_hz}", "-p", "autostart:=false",
                               "-p", "min_subscribers:=2", *plant_args))
        # The probe's warm-up writers matched at the controller (/joint_states: the probe's own
        # subscription counts too) ...
        assert spin_until(executor, lambda: state_pub.get_subscription_count() >= 2
                          and reference_pub.get_subscription_count() >= 1
                          and diagnostics_sub.get_publisher_count() >= 1, DEADLINE_S)

        def publish(t_ns):
            reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
            state_pub.publish(fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), t_ns))

        # ... and the controller's diagnostics writer matched at the probe: a warm-up answer heard.
        # (The plant drops the warm-up commands: not started yet, or not the answer it waits for.)
        warm_up(executor, publish, lambda: [{ns for ns in diagnostics if ns >= WARM_UP_NS}])
        # The warm-up went past t = 0: the run starts under a new epoch, which the controller
        # acknowledges before state 0 once its reader has matched the plant's (it heard epoch 0).
        wait_for_log(executor, log_dir / "controller_node.log", EPOCH_HEARD + "0")
        reset = call(executor, node.create_client(Trigger, "/fxtsmc_plant/reset"), Trigger.Request())
        assert reset.success and reset.message.endswith("(epoch 1)"), reset.message
        call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request())
        final_ns = fx.time_to_ns(duration_s)
        assert spin_until(executor, lambda: final_ns in states and final_ns in diagnostics, TIMEOUT_S), (
            f"the run did not reach {duration_s} s; got {len(states)} states, {len(diagnostics)} diagnostics")
        wall_s = time.monotonic() - wall_start
    finally:
        stop(processes)
    for heard in (states, diagnostics):  # the warm-up's
        for ns in [ns for ns in heard if ns >= WARM_UP_NS]:
            del heard[ns]
    return states, diagnostics, wall_s


def recorded_arrays(states: dict, diagnostics: dict, m: int):
    """(q, q̇, τ applied over each step, diagnostics blocks) of a lockstep run of m steps at
    RATE_HZ, after checking that every state from t = 0 and its diagnostics came once (a
    republished state keeps its stamp)."""
    stamps = [fx.time_to_ns(k / RATE_HZ) for k in range(m + 1)]
    assert sorted(states) == stamps and sorted(diagnostics) == stamps
    graph = [fx.joint_state_from_msg(states[ns], JOINTS) for ns in stamps]
    q = np.array([sample.q for sample in graph[:-1]])
    q_dot = np.array([sample.q_dot for sample in graph[:-1]])
    effort = np.array([sample.effort for sample in graph[1:]])  # τ applied over step k
    return q, q_dot, effort, [fx.decode_blocks(diagnostics[ns]) for ns in stamps[:-1]]


def set_parameter(executor, client, name: str, value):
    """One parameter through the standard rcl_interfaces SetParameters service."""
    request = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
    return call(executor, client, request).results[0]


def get_double_array(executor, client, name: str) -> list[float]:
    response = call(executor, client, GetParameters.Request(names=[name]))
    return list(response.values[0].double_array_value)


class ControllerDriver:
    """The probe in the plant's and the trajectory's place, for one controller process.

    `commands_before` is the controller's own command count after the warm-up (its diagnostics
    count every command it sends); the warm-up's messages are not in `commands`/`diagnostics`.
    After the warm-up the probe announces reset epoch 1, as the plant's ~/reset does, so the
    test's stamps (before the warm-up's) are a new run."""

    def __init__(self, node, executor, log: Path):
        self.executor, self.log, self.commands, self.diagnostics = executor, log, [], []
        readers = [node.create_subscription(Float64MultiArray, topic, received.append, fx.STREAM_QOS)
                   for topic, received in ((fx.TOPIC_COMMANDS, self.commands),
                                           (fx.TOPIC_DIAGNOSTICS, self.diagnostics))]
        self.state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)
        self.reference_pub = node.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
        self.epoch_pub = node.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
        assert spin_until(executor, lambda: self.state_pub.get_subscription_count()
                          and self.reference_pub.get_subscription_count()
                          and all(reader.get_publisher_count() for reader in readers), DEADLINE_S)
        last_ns = warm_up(executor, self.publish, lambda: [
            {fx.command_from_msg(m, 3)[1] for m in self.commands},
            {fx.time_to_ns(fx.decode_blocks(m)["t"][0]) for m in self.diagnostics}])
        last = next(m for m in self.diagnostics if fx.time_to_ns(fx.decode_blocks(m)["t"][0]) == last_ns)
        self.commands_before = int(fx.decode_blocks(last)["commands"][0])
        self.commands.clear()
        self.diagnostics.clear()
        announce_epoch(executor, self.epoch_pub, 1)
        self.set_client = node.create_client(SetParameters, "/fxtsmc_controller/set_parameters")
        self.get_client = node.create_client(GetParameters, "/fxtsmc_controller/get_parameters")

    def publish(self, t_ns: int, q=(0.0, 0.0, 0.0), q_dot=(0.0, 0.0, 0.0)) -> None:
        self.reference_pub.publish(fx.reference_msg(JOINTS, *REFERENCE.sample(t_ns / 1e9), t_ns))
        self.state_pub.publish(fx.joint_state_msg(JOINTS, q, q_dot, np.zeros(3), t_ns))

    def step(self, t_ns: int, **state):
        """Publish one state and its reference; (τ, stamp answered, diagnostics blocks) of the
        answer (the command and the diagnostics come on two topics, in either order)."""
        commands, diagnostics = len(self.commands), len(self.diagnostics)
        self.publish(t_ns, **state)
        assert spin_until(self.executor, lambda: len(self.commands) > commands
                          and len(self.diagnostics) > diagnostics, DEADLINE_S), "no answer"
        tau, answers_ns = fx.command_from_msg(self.commands[-1], 3)
        return tau, answers_ns, fx.decode_blocks(self.diagnostics[-1])
