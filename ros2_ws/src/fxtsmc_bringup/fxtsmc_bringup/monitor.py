"""The bring-up's own node: what it hears of the run and of the graph.

It listens to the controller's diagnostics (t, e, ė, τ of every state answered) and accumulates
the metrics from them in constant memory, to the plant's status (what a free-running plant
achieved) and the controller's (a protective stop), asks every node for its parameters while the
others start, and looks for another graph in its domain. Imported by fxtsmc_bringup.bringup only
once the node processes have started, so that rclpy and the messages load while they do.
"""

from __future__ import annotations

import os
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from fxtsmc_bringup.plan import LOOP_TOPICS, RECORDED_TOPICS, BringupPlan
from fxtsmc_controller.protective_stop import trip_from_values
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_node.dds_transport import init_rclpy
from fxtsmc_node.loop_executor import watcher_executor
from fxtsmc_ros2cli.param import nested_parameters
from fxtsmc_sim.free_running import figures_from_status
from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD, MetricsAccumulator

BRINGUP_NODE = "fxtsmc_bringup"
RECORDER_NODE = "rosbag2_recorder"
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name of an endpoint whose node is not yet discovered
PARAMETER_NODES = ("/fxtsmc_controller", "/fxtsmc_plant", "/fxtsmc_trajectory")
PARAMETER_RETRY_S = 0.1  # wall: a parameter call unanswered this long is made again


class RunMonitor:
    """The run as the diagnostics and statuses tell it: steps answered, the latest t, whether the
    answer at the horizon came, the metrics, the plant's figures, a protective stop."""

    def __init__(self, plan: BringupPlan, n_joints: int, on_first_step) -> None:
        tolerance = SETTLING_TOLERANCE_RAD if plan.settling_tolerance_rad is None else plan.settling_tolerance_rad
        self.accumulator = MetricsAccumulator(n_joints, tolerance)
        # the layout of the law it starts with; a law set at run time is followed (wire.BlocksDecoder)
        self._decode = wire.BlocksDecoder(wire.diagnostics_layout(n_joints, plan.law, plan.switching))
        self._horizon_ns = fx.time_to_ns(plan.duration_s - 0.5 / plan.physics_rate_hz)
        self._on_first_step = on_first_step
        self.steps, self.t, self.final = 0, 0.0, False
        self.last_at = time.monotonic()
        self.counters: dict = {}
        self.names: dict = {}
        self.plant: dict = {}
        self.plant_stopped_at: float | None = None
        self.trip = None

    def on_diagnostics(self, raw: bytes) -> None:
        if self.steps == 0 and not self.final:
            self._on_first_step()
        blocks = self._decode(raw)
        self.last_at = time.monotonic()
        self.counters = {name: int(blocks[name][0]) for name in ("bad_joint_states", "bad_references")}
        self.names = fx.diagnostics_names(blocks)  # the law and switching that answered, by name
        if fx.time_to_ns(float(blocks["t"][0])) >= self._horizon_ns:
            self.final = True  # the answer to the state at the horizon: never applied
            return
        self.accumulator.add_sample(blocks["t"][0], blocks["e"], blocks["e_dot"], blocks["tau"])
        self.steps += 1
        self.t = float(blocks["t"][0])

    def on_status(self, msg) -> None:
        controller = fx.status_values(msg, "fxtsmc_controller")
        if controller is not None and self.trip is None:
            self.trip = trip_from_values(controller)
        values = fx.status_values(msg, "fxtsmc_plant")
        if values is None or self.steps == 0:
            return
        self.plant = figures_from_status(values)
        if values["running"] == "False" and float(values["t"]) > 0 and self.plant_stopped_at is None:
            self.plant_stopped_at = time.monotonic()


class ParameterFetch:
    """{node: {ros__parameters: {...}}} of the named nodes, as `ros2 param dump` writes them:
    each node asked as soon as its services are seen, the answers taken by the run's executor,
    so the parameters come in while the other nodes start. A call unanswered for
    PARAMETER_RETRY_S is made again (a response the service sends before its reply writer has
    matched our reader is lost; the calls change nothing, the first answer counts). Create it
    after the bring-up's own subscriptions: a participant handles another's endpoints in the
    order they were announced, so a node that answers has matched those subscriptions too."""

    def __init__(self, node, names: tuple[str, ...] = PARAMETER_NODES) -> None:
        self._requests = {"list": ListParameters.Request, "get": GetParameters.Request}
        self._calls = {name.lstrip("/"): {"list": node.create_client(ListParameters, f"{name}/list_parameters"),
                                          "get": node.create_client(GetParameters, f"{name}/get_parameters"),
                                          "names": None, "future": None, "asked_at": 0.0} for name in names}
        self.parameters: dict = {}

    def done(self) -> bool:
        """Take the answers in, ask what is due; whether every node's parameters are in."""
        now = time.monotonic()
        for name, call in self._calls.items():
            future = call["future"]
            if name in self.parameters:
                continue
            if future is not None and future.done() and future.result() is not None:
                if call["names"] is None:
                    call["names"], call["future"] = sorted(future.result().result.names), None
                else:
                    self.parameters[name] = {"ros__parameters": nested_parameters(call["names"],
                                                                                  future.result().values)}
                    continue
            stage = "list" if call["names"] is None else "get"
            if (call["future"] is None or now - call["asked_at"] > PARAMETER_RETRY_S) and call[stage].service_is_ready():
                request = self._requests[stage]() if stage == "list" else self._requests[stage](names=call["names"])
                call["future"], call["asked_at"] = call[stage].call_async(request), now
        return len(self.parameters) == len(self._calls)


class MonitorNode:
    """The bring-up's node and executor, its subscriptions to the run, the plant's start client."""

    def __init__(self, monitor: RunMonitor) -> None:
        init_rclpy()
        self.node = Node(BRINGUP_NODE)
        self.node.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS, monitor.on_diagnostics,
                                      fx.PACING_QOS, raw=True)
        self.node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, monitor.on_status, fx.STATUS_QOS)
        self.start_client = self.node.create_client(Trigger, "/fxtsmc_plant/start")
        self.executor = watcher_executor()
        self.executor.add_node(self.node)

    def spin_once(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)

    def node_count(self) -> int:
        return len(self.node.get_node_names_and_namespaces())

    def nodes_up(self, recording: bool) -> bool:
        """The plant serves ~/start, the controller publishes, and (recording) the recorder
        subscribes to every topic, so the bag misses nothing from t = 0."""
        return bool(self.start_client.service_is_ready() and self.node.count_publishers(fx.TOPIC_DIAGNOSTICS)
                    and (not recording or self.recorder_hears_everything()))

    def recorder_hears_everything(self) -> bool:
        return all(any(info.node_name == RECORDER_NODE for info in self.node.get_subscriptions_info_by_topic(topic))
                   for topic in RECORDED_TOPICS)

    def subscribers(self) -> dict[str, int]:
        """Who listens to each topic of the graph (this monitor and a recorder included): with the
        topics' message counts, the DDS deliveries of a run."""
        return {topic: self.node.count_subscribers(topic) for topic in RECORDED_TOPICS}

    def a_loop_topic_has_two_publishers(self) -> bool:
        return any(self.node.count_publishers(topic) > 1 for topic in LOOP_TOPICS)

    def start_the_clock(self) -> None:
        self.start_client.call_async(Trigger.Request())

    def another_graph(self, own_publishers: int) -> list[str]:
        """What shows another graph in this domain: a node of ours by name (names must be unique in
        a domain), another bring-up's node, or a loop topic with more than `own_publishers`
        publishers. Subscribers (a `ros2 topic echo`, a recorder) are welcome."""
        ours = {name.lstrip("/") for name in PARAMETER_NODES}
        names = [name for name, _ in self.node.get_node_names_and_namespaces()]
        nodes = sorted({f"/{name}" for name in names if name in ours})
        found = [f"nodes {', '.join(nodes)}"] if nodes and own_publishers == 0 else []
        if names.count(BRINGUP_NODE) > 1:  # another bring-up, on another host (this host's hold the domain lock)
            found.append(f"nodes /{BRINGUP_NODE}")
        for topic in LOOP_TOPICS:
            publishers = self.node.get_publishers_info_by_topic(topic)
            if len(publishers) > own_publishers:
                names = sorted({"a node not yet known by name" if p.node_name == UNKNOWN_NODE_NAME
                                else f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in publishers})
                found.append(f"{topic} (published by {', '.join(names)})")
        return found

    def refuse_another_graph(self, own_publishers: int) -> None:
        found = self.another_graph(own_publishers)
        if found:
            raise RuntimeError(f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')} has another graph: "
                               f"{'; '.join(found)}; stop it, or run in a domain of its own (--domain auto)")

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.try_shutdown()


INTERRUPTIONS = (KeyboardInterrupt, ExternalShutdownException)  # Ctrl-C: rclpy may shut the context down mid-spin


def context_ok() -> bool:
    return rclpy.ok()
