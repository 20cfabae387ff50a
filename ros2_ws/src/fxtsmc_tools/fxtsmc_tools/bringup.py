"""`fxtsmc bringup`: the plant, trajectory and controller nodes (a launch file's job), composed
in one process (fxtsmc_tools.graph; `composed` False: a process each), run to the horizon,
every process stopped, the metrics of `fxtsmc simulate` printed.

The bring-up's own node listens to the controller's diagnostics (t, e, ė, τ for every state
it answered) and accumulates the metrics from them in constant memory, with a progress line.
Free-running, it also listens to the plant's status on /diagnostics and reports what the plant
achieved at the end (fxtsmc_sim.free_running: real-time factor, late ticks and commands,
watchdog trips, command latency). It exits non-zero when a node dies, when the run stalls, or
when it is interrupted.
"""

from __future__ import annotations

import dataclasses
import datetime
import os
import sys
import tempfile
import time
from pathlib import Path

FAILED_NODE_EXIT = 3  # a node died, the recorder failed, or the run stalled
INTERRUPTED_EXIT = 130  # Ctrl-C, as a shell reports SIGINT
STALL_TIMEOUT_S = 60.0  # wall seconds without a new diagnostics message
FREE_STOP_GRACE_S = 1.0  # wall; free mode: how long after the plant stopped its last answer may come
WATCHER_NICE = 10  # free mode: the recorder and this monitor yield the CPU to the nodes (lockstep waits for them)
CHECK_PERIOD_S = 0.1  # wall; how often the run loop looks at the processes and the progress
POLL_PERIOD_S = 0.01  # wall; how often start-up looks at the graph


@dataclasses.dataclass(frozen=True)
class BringupPlan:
    scenario: str  # a built-in scenario's name, or the URDF robot's (its scenario is scenario_from_urdf's)
    mode: str
    duration_s: float
    control_rate_hz: float
    physics_rate_hz: float
    bag_dir: Path | None  # None: do not record
    law: str = "fxtsmc"  # the controller's `law` and `switching` parameters
    switching: str = "explicit"
    composed: bool = True  # the three nodes in one process (fxtsmc_tools.graph), else a process each
    real_time_factor: float = 1.0  # free mode: sim seconds per wall second
    urdf: Path | None = None  # the robot's URDF file (plant and trajectory nodes); None: the scenario's robot
    params_file: Path | None = None  # the controller's parameters; None: the scenario robot's (params_file_for)
    # realistic sensing (docs/sensing.md): the plant's encoder and friction, the controller's velocity
    encoder_counts_per_rev: int = 0  # 0: exact positions
    coulomb_friction: tuple = (0.0,)  # N·m, one value (every joint) or one per joint; 0: none
    velocity_filter_hz: float | None = None  # the controller's filtered_difference cutoff; None: measured
    settling_tolerance_rad: float | None = None  # the settling band, rad; None: the suite's (fxtsmc_sim.metrics)

    def scenario_spec(self):
        """The Scenario that runs (fxtsmc_sim.robot_source.scenario_of)."""
        from fxtsmc_sim.robot_source import scenario_of

        return scenario_of(self.scenario, urdf=self.urdf, params_file=self.params_file)

    def controller_params_file(self) -> Path:
        """The controller's params file: the plan's, else the built-in scenario robot's."""
        if self.params_file is None and self.urdf is not None:
            raise ValueError(f"{self.urdf}: a URDF robot's bring-up needs params_file, the controller's gains")
        return self.params_file or params_file_for(self.scenario)

    @property
    def expected_steps(self) -> int:
        return int(round(self.duration_s * self.control_rate_hz))


def default_bag_dir(scenario: str, root: Path = Path("bags")) -> Path:
    """bags/<scenario>-<UTC timestamp>/, as rosbag2 names its folders."""
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y_%m_%d-%H_%M_%S")
    return root / f"{scenario}-{stamp}"


def node_parameters(plan: BringupPlan) -> dict[str, dict]:
    """{node name: {parameter: value}} that the plan sets on each node (the controller's gains
    come from the robot's params file, these after it). A URDF robot's plant and trajectory get
    its `urdf` (their `scenario` then reads the robot's name) instead of `scenario`."""
    robot = {"urdf": str(plan.urdf)} if plan.urdf is not None else {"scenario": plan.scenario}
    # the sensing parameters only when asked for: a plan without them sets what it always did
    sensing = {**({"encoder_counts_per_rev": plan.encoder_counts_per_rev} if plan.encoder_counts_per_rev else {}),
               **({"coulomb_friction": list(plan.coulomb_friction)} if any(plan.coulomb_friction) else {})}
    velocity = ({} if plan.velocity_filter_hz is None else
                {"velocity_source": "filtered_difference", "velocity_filter_hz": plan.velocity_filter_hz})
    return {
        "fxtsmc_trajectory": {**robot, "time_grid_hz": plan.physics_rate_hz,
                              "control_rate_hz": plan.control_rate_hz, "horizon_s": plan.duration_s},
        "fxtsmc_controller": {"law": plan.law, "switching": plan.switching,
                              "control_period_s": 1.0 / plan.control_rate_hz, **velocity},
        "fxtsmc_plant": {**robot, "mode": plan.mode, "duration_s": plan.duration_s,
                         "physics_rate_hz": plan.physics_rate_hz, "control_rate_hz": plan.control_rate_hz,
                         "autostart": False,
                         # recorded: state 0 waits until the plant's own writer has matched the recorder too
                         "min_subscribers": 1 if plan.bag_dir is None else 2,
                         **({"real_time_factor": plan.real_time_factor} if plan.mode == "free" else {}), **sensing},
    }


NODE_MODULES = {"trajectory": "fxtsmc_sim.trajectory_node", "controller": "fxtsmc_controller.controller_node",
                "plant": "fxtsmc_sim.plant_node"}  # a process per node: its module, in start order
GRAPH_PROCESS, GRAPH_MODULE = "graph", "fxtsmc_tools.graph"


def process_names(plan: BringupPlan) -> list[str]:
    """The node processes of the plan, in start order."""
    return [GRAPH_PROCESS] if plan.composed else list(NODE_MODULES)


def node_commands(plan: BringupPlan, params_file: Path, nodes_file: Path) -> list[tuple[str, list[str]]]:
    """(name, argv) of each node process, in start order (the plant last, as it starts the
    clock): one process (composed) or one per node, each reading the robot's params file and then
    `nodes_file`, where the caller has written nodes_params_yaml(plan), a section per node (a node
    takes its own section)."""
    python = sys.executable
    files = ["--ros-args", "--params-file", str(params_file), "--params-file", str(nodes_file)]
    if plan.composed:
        return [(GRAPH_PROCESS, [python, "-m", GRAPH_MODULE, *files])]
    return [(process, [python, "-m", module, *files]) for process, module in NODE_MODULES.items()]


def nodes_params_yaml(plan: BringupPlan) -> str:
    """node_parameters(plan) as a params file, a section per node."""
    import yaml

    return yaml.safe_dump({node: {"ros__parameters": values} for node, values in node_parameters(plan).items()},
                          sort_keys=False)


LOOP_TOPICS = (  # each published by exactly one node of the graph
    "/joint_states", "/reference", "/effort_controller/commands", "/fxtsmc_controller/diagnostics",
    "/perturbation", "/clock", "/fxtsmc_plant/epoch",
)
RECORDED_TOPICS = (*LOOP_TOPICS, "/diagnostics", "/parameter_events")  # every topic of the graph
RECORDER_NODE = "rosbag2_recorder"
BRINGUP_NODE = "fxtsmc_bringup"
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name of an endpoint whose node is not yet discovered
DISCOVERY_WINDOW_S = 3.0  # wall: time to hear a graph already running in the domain (measured: < 2.3 s)
PARAMETER_NODES = ("/fxtsmc_controller", "/fxtsmc_plant", "/fxtsmc_trajectory")


def recorder_command(bag_dir: Path) -> list[str]:
    return [sys.executable, "-m", "fxtsmc_tools.bag", "record", "-s", "mcap", "-o", str(bag_dir),
            *RECORDED_TOPICS]


def params_file_for(scenario: str) -> Path:
    """The controller's params file for the scenario's robot (config/paper.yaml for arm3,
    config/iiwa7.yaml for iiwa7), from the robots room (fxtsmc_robots)."""
    from fxtsmc_sim.scenarios import get_scenario

    return get_scenario(scenario).robot.params_file


def boot_clock_s() -> float:
    """Now on CLOCK_BOOTTIME, the clock the kernel's process start times are on."""
    return time.clock_gettime(time.CLOCK_BOOTTIME)


def process_started_at() -> float:
    """When the kernel started this process, on CLOCK_BOOTTIME (/proc/self/stat's starttime, in
    clock ticks, truncated: at most 1/SC_CLK_TCK early), so interpreter start and imports count."""
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()  # the name may hold spaces
    return int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22, starttime


class StartupPhases:
    """Wall seconds of each phase from `started_at` (CLOCK_BOOTTIME) to the first control step,
    each phase ending at its `end` call; they sum to `total_s`."""

    def __init__(self, started_at: float) -> None:
        self.started_at = self.last = started_at
        self.phases: dict[str, float] = {}

    def end(self, phase: str) -> None:
        now = boot_clock_s()
        self.phases[phase] = self.phases.get(phase, 0.0) + now - self.last
        self.last = now

    @property
    def total_s(self) -> float:
        return self.last - self.started_at

    def line(self) -> str:
        return (f"start-up {self.total_s:.2f} s: "
                + ", ".join(f"{phase} {seconds:.2f}" for phase, seconds in self.phases.items()))


class _Progress:
    """One line on stderr: sim time / horizon and steps per wall second since `start` (the start
    of the clock), at most twice a second."""

    def __init__(self, plan: BringupPlan) -> None:
        self.plan, self.start, self.last = plan, time.monotonic(), 0.0
        self.tty = sys.stderr.isatty()

    def show(self, sim_time_s: float, steps: int, final: bool = False) -> None:
        now = time.monotonic()
        if not final and now - self.last < (0.5 if self.tty else 5.0):
            return
        self.last = now
        rate = steps / max(now - self.start, 1e-9)
        line = (f"{self.plan.scenario} {self.plan.mode}: t = {sim_time_s:7.3f} / {self.plan.duration_s:g} s, "
                f"{steps} steps, {rate:7.0f} steps/s")
        end = "\n" if final or not self.tty else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


PARAMETER_RETRY_S = 0.1  # wall: a parameter call unanswered this long is made again


class _ParameterFetch:
    """{node: {ros__parameters: {...}}} of the named nodes, as `ros2 param dump` writes them:
    each node asked as soon as its services are seen, the answers taken by the run's executor,
    so the parameters come in while the other nodes start. A call unanswered for
    PARAMETER_RETRY_S is made again (a response the service sends before its reply writer has
    matched our reader is lost; the calls change nothing, the first answer counts). Create it
    after the bring-up's own subscriptions: a participant handles another's endpoints in the
    order they were announced, so a node that answers has matched those subscriptions too."""

    def __init__(self, node, names: tuple[str, ...]) -> None:
        from rcl_interfaces.srv import GetParameters, ListParameters

        self._requests = {"list": ListParameters.Request, "get": GetParameters.Request}
        self._calls = {name.lstrip("/"): {"list": node.create_client(ListParameters, f"{name}/list_parameters"),
                                          "get": node.create_client(GetParameters, f"{name}/get_parameters"),
                                          "names": None, "future": None, "asked_at": 0.0} for name in names}
        self.parameters: dict = {}

    def done(self) -> bool:
        """Take the answers in, ask what is due; whether every node's parameters are in."""
        from fxtsmc_tools.ros2cli.param import nested_parameters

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


def _another_graph(node, own_publishers: int) -> list[str]:
    """What shows another graph in this domain: a node of ours by name (names must be unique in
    a domain), another bring-up's node, or a loop topic with more than `own_publishers`
    publishers. Subscribers (a `ros2 topic echo`, a recorder) are welcome."""
    ours = {name.lstrip("/") for name in PARAMETER_NODES}
    names = [name for name, _ in node.get_node_names_and_namespaces()]
    nodes = sorted({f"/{name}" for name in names if name in ours})
    found = [f"nodes {', '.join(nodes)}"] if nodes and own_publishers == 0 else []
    if names.count(BRINGUP_NODE) > 1:  # another bring-up: its graph runs, or is about to
        found.append(f"nodes /{BRINGUP_NODE}")
    for topic in LOOP_TOPICS:
        publishers = node.get_publishers_info_by_topic(topic)
        if len(publishers) > own_publishers:
            names = sorted({"a node not yet known by name" if p.node_name == UNKNOWN_NODE_NAME
                            else f"{p.node_namespace.rstrip('/')}/{p.node_name}" for p in publishers})
            found.append(f"{topic} (published by {', '.join(names)})")
    return found


def _refuse_a_second_graph(found: list[str]) -> None:
    if found:
        raise RuntimeError(f"ROS_DOMAIN_ID {os.environ.get('ROS_DOMAIN_ID', '0')} has another graph: "
                           f"{'; '.join(found)}; stop it, or run in a domain of its own (--domain auto)")


def _recorder_hears_everything(node) -> bool:
    return all(any(info.node_name == RECORDER_NODE for info in node.get_subscriptions_info_by_topic(topic))
               for topic in RECORDED_TOPICS)


RECORDER_PRELOAD = ("fxtsmc_tools.bag.main", "fxtsmc_tools.bag.recorder")  # what `bag record` imports


def gated(argv: list[str], preload: tuple[str, ...] = ()) -> list[str]:
    """`python -m MODULE ARGS` as a process that imports MODULE (and `preload`) at once and runs
    it at _release (fxtsmc_tools.gated)."""
    python, option, module, *arguments = argv
    assert option == "-m", argv
    return [python, "-m", "fxtsmc_tools.gated", *[x for name in preload for x in ("--preload", name)],
            "-m", module, *arguments]


def _release(group) -> None:
    """Let every gated process run its module (each creates its node now)."""
    for child in group.children:
        try:
            child.process.stdin.write(b"\n")
            child.process.stdin.close()
        except BrokenPipeError:  # it has ended: the start-up loop reports its exit code
            pass


def run_bringup(plan: BringupPlan, *, env: dict[str, str] | None = None,
                started_at: float | None = None) -> tuple[int, dict]:
    """Run the graph for `plan`; (exit code, result dict with the metrics and run facts).
    `startup_s` in the result is from `started_at` (CLOCK_BOOTTIME; `fxtsmc bringup` passes its
    process's start, process_started_at(); default: this call) to the first control step (the
    first diagnostics heard), `startup_phases` its parts; None and the phases so far when the
    run failed before it. `wall_time_s` is from `started_at` to every process stopped,
    `run_wall_time_s` from the start of the clock to the last answer, `steps_per_s` physics
    steps per wall second of that run."""
    startup = StartupPhases(boot_clock_s() if started_at is None else started_at)
    import subprocess

    from fxtsmc_msgs_py.dds_transport import PROFILES_VARIABLE, SWITCH
    from fxtsmc_tools.processes import ProcessGroup

    env = dict(os.environ if env is None else env)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.update({k: env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", SWITCH, PROFILES_VARIABLE)
                       if k in env})
    startup.end("python+imports")
    # Every process starts now and imports while this one imports and checks the domain; none
    # creates its node before _release (fxtsmc_tools.gated).
    group = ProcessGroup(env)
    recorder_log = None if plan.bag_dir is None else tempfile.TemporaryFile()  # into the bag folder at the end
    try:
        watcher_nice = WATCHER_NICE if plan.mode == "free" else 0
        if plan.bag_dir is not None:
            group.start("recorder", gated(recorder_command(plan.bag_dir), RECORDER_PRELOAD), stdin=subprocess.PIPE,
                        stdout=recorder_log, stderr=recorder_log, nice=watcher_nice)
        nodes_file = tempfile.NamedTemporaryFile("w", prefix="fxtsmc-nodes-", suffix=".yaml")
        nodes_file.write(nodes_params_yaml(plan))
        nodes_file.flush()
        for name, argv in node_commands(plan, plan.controller_params_file(), Path(nodes_file.name)):
            group.start(name, gated(argv), stdin=subprocess.PIPE)
        if watcher_nice:
            os.nice(watcher_nice)  # before rclpy starts this process's DDS threads: they inherit it
        startup.end("processes started")
        import rclpy
        from rclpy.executors import ExternalShutdownException
        from rclpy.node import Node
        from diagnostic_msgs.msg import DiagnosticArray
        from std_msgs.msg import Float64MultiArray
        from std_srvs.srv import Trigger

        from fxtsmc_msgs_py import interface as fx
        from fxtsmc_msgs_py import wire
        from fxtsmc_msgs_py.dds_transport import init_rclpy
        from fxtsmc_msgs_py.loop_executor import watcher_executor
        from fxtsmc_sim.free_running import figures_from_status
        from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD, MetricsAccumulator
        from fxtsmc_tools.domains import MAX_PARTICIPANTS, participants_in_domain

        robot = plan.scenario_spec().robot
        n_joints = robot.n_joints
        tolerance = SETTLING_TOLERANCE_RAD if plan.settling_tolerance_rad is None else plan.settling_tolerance_rad
        accumulator = MetricsAccumulator(n_joints, tolerance)
        # the layout of the law it starts with; a law set at run time is followed (wire.BlocksDecoder)
        decode = wire.BlocksDecoder(wire.diagnostics_layout(n_joints, plan.law, plan.switching))
        others_here = participants_in_domain(int(os.environ.get("ROS_DOMAIN_ID", "0")), MAX_PARTICIPANTS)
        init_rclpy()
        node = Node(BRINGUP_NODE)
    except BaseException:
        group.stop()
        raise
    state = {"steps": 0, "t": 0.0, "final": False, "last_at": time.monotonic(), "counters": {}, "names": {},
             "plant": {}, "plant_stopped_at": None}
    horizon_ns = fx.time_to_ns(plan.duration_s - 0.5 / plan.physics_rate_hz)

    def on_diagnostics(raw: bytes) -> None:
        if "first step" not in startup.phases:
            startup.end("first step")
        blocks = decode(raw)
        state["last_at"] = time.monotonic()
        state["counters"] = {name: int(blocks[name][0]) for name in ("bad_joint_states", "bad_references")}
        state["names"] = fx.diagnostics_names(blocks)  # the law and switching that answered, by name
        if fx.time_to_ns(float(blocks["t"][0])) >= horizon_ns:
            state["final"] = True  # the answer to the state at the horizon: never applied
            return
        accumulator.add_sample(blocks["t"][0], blocks["e"], blocks["e_dot"], blocks["tau"])
        state["steps"] += 1
        state["t"] = float(blocks["t"][0])

    def on_status(msg) -> None:
        values = fx.status_values(msg, "fxtsmc_plant")
        if values is None or "first step" not in startup.phases:
            return
        state["plant"] = figures_from_status(values)
        if values["running"] == "False" and float(values["t"]) > 0 and state["plant_stopped_at"] is None:
            state["plant_stopped_at"] = time.monotonic()

    node.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS, on_diagnostics, fx.PACING_QOS, raw=True)
    node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, on_status, fx.STATUS_QOS)
    start_client = node.create_client(Trigger, "/fxtsmc_plant/start")
    executor = watcher_executor()
    executor.add_node(node)
    startup.end("rclpy init")
    progress = _Progress(plan)
    exit_code, failure = 0, None
    started_at = running_since = time.monotonic()
    parameters = subscribers = None
    try:
        # No node of ours starts where another graph runs: its controller would answer that plant.
        # The participants already in the domain (each has a node) are heard first, or the window
        # passes.
        while (len(node.get_node_names_and_namespaces()) <= others_here and not _another_graph(node, 0)
               and time.monotonic() - started_at < DISCOVERY_WINDOW_S):
            executor.spin_once(timeout_sec=0.02)
        _refuse_a_second_graph(_another_graph(node, 0))
        startup.end("discovery check")
        _release(group)
        # Start the clock only once the plant serves ~/start, we hear the controller, the
        # recorder subscribes to every topic (so the bag misses nothing from t = 0), and every
        # node has answered for its parameters (which shows it has matched our subscriptions).
        fetch = _ParameterFetch(node, PARAMETER_NODES)
        while not fetch.done() or "nodes up" not in startup.phases:
            if "nodes up" not in startup.phases and (
                    start_client.service_is_ready() and node.count_publishers(fx.TOPIC_DIAGNOSTICS)
                    and (plan.bag_dir is None or _recorder_hears_everything(node))):
                startup.end("nodes up")
                continue
            executor.spin_once(timeout_sec=POLL_PERIOD_S)
            if group.exited() or time.monotonic() - started_at > STALL_TIMEOUT_S:
                raise RuntimeError("the nodes did not come up: " + (
                    ", ".join(f"{c.name} exited with {c.returncode}" for c in group.exited()) or "timed out"))
        parameters = fetch.parameters
        startup.end("parameters")
        _refuse_a_second_graph(_another_graph(node, 1))  # one started with this one
        # Who listens to each topic of the graph (this monitor and a recorder included): every
        # topic carries one message per step, so their sum is the DDS deliveries per step.
        subscribers = {topic: node.count_subscribers(topic) for topic in RECORDED_TOPICS}
        start_client.call_async(Trigger.Request())
        state["last_at"] = running_since = progress.start = time.monotonic()  # the line's rate: since the start
        # Done when the controller has answered the plant's last state, the one at the horizon
        # (free-running, that answer may be superseded or lost: then FREE_STOP_GRACE_S after the
        # plant said it stopped).
        checked_at = time.monotonic()
        startup_printed = False
        while not (state["final"] or (plan.mode == "free" and state["plant_stopped_at"] is not None
                                      and time.monotonic() - state["plant_stopped_at"] > FREE_STOP_GRACE_S)):
            executor.spin_once(timeout_sec=0.05)
            if not startup_printed and "first step" in startup.phases:
                print(startup.line(), file=sys.stderr, flush=True)  # once, before any progress line
                startup_printed = True
            if time.monotonic() - checked_at < CHECK_PERIOD_S:
                continue
            checked_at = time.monotonic()
            if startup_printed:
                progress.show(state["t"], state["steps"])
            dead = group.exited()
            if dead:
                raise RuntimeError(", ".join(f"{c.name} exited with {c.returncode}" for c in dead))
            if any(node.count_publishers(topic) > 1 for topic in LOOP_TOPICS):
                _refuse_a_second_graph(_another_graph(node, 1))  # one that joined
            if checked_at - state["last_at"] > STALL_TIMEOUT_S:
                raise RuntimeError(f"no progress for {STALL_TIMEOUT_S:g} s at t = {state['t']:.4f} s")
        progress.show(state["t"], state["steps"], final=True)
        if plan.mode == "lockstep" and state["steps"] != plan.expected_steps:  # never metrics with a gap
            raise RuntimeError(f"the bring-up heard the controller answer {state['steps']} of the run's "
                               f"{plan.expected_steps} states; the metrics would leave the others out")
    except (KeyboardInterrupt, ExternalShutdownException):  # Ctrl-C: rclpy's SIGINT handler may
        exit_code, failure = INTERRUPTED_EXIT, "interrupted"  # shut the context down mid-spin
    except RuntimeError as error:
        if rclpy.ok():
            exit_code, failure = FAILED_NODE_EXIT, str(error)
        else:  # Ctrl-C shut the context down under an rclpy call in flight (seen once: a pybind
            exit_code, failure = INTERRUPTED_EXIT, "interrupted"  # cast error): an interruption
    finally:
        running = time.monotonic() - running_since
        # The nodes stop first: each waits until the recorder has acknowledged what it published,
        # and the recorder takes what it holds before it closes the bag.
        codes = group.stop(process_names(plan))
        nodes_file.close()
        if plan.bag_dir is not None:
            codes.update(group.stop(["recorder"]))
        node.destroy_node()
        rclpy.try_shutdown()
        wall = boot_clock_s() - startup.started_at  # start-up and clean-up included
    if plan.bag_dir is not None:
        if codes.get("recorder") != 0 and not failure:
            exit_code, failure = FAILED_NODE_EXIT, f"the recorder exited with {codes.get('recorder')}"
        if parameters is not None and plan.bag_dir.is_dir():
            import yaml

            (plan.bag_dir / "parameters.yaml").write_text(yaml.safe_dump(parameters, sort_keys=False))
        recorder_log.seek(0)
        if plan.bag_dir.is_dir():
            (plan.bag_dir / "recorder.log").write_bytes(recorder_log.read())
        elif failure:
            sys.stderr.write(recorder_log.read().decode(errors="replace"))
        recorder_log.close()
    result = {
        "scenario": plan.scenario, "robot": robot.name, "urdf": None if plan.urdf is None else str(plan.urdf),
        "params_file": str(plan.controller_params_file()), "mode": plan.mode,
        "control_rate_hz": plan.control_rate_hz, "physics_rate_hz": plan.physics_rate_hz,
        "duration_s": plan.duration_s, "steps": state["steps"], "exit_codes": codes, "subscribers": subscribers,
        "bag": None if plan.bag_dir is None else str(plan.bag_dir),
        **state["counters"], **state["names"], **state["plant"], "wall_time_s": wall, "run_wall_time_s": running,
        "startup_s": startup.total_s if "first step" in startup.phases else None,
        "startup_phases": startup.phases,
        "steps_per_s": state["steps"] * plan.physics_rate_hz / plan.control_rate_hz / max(running, 1e-9),
    }
    if failure:
        result["error"] = failure
        return exit_code, result
    try:
        result.update(accumulator.result().as_dict(), settling_tolerance_rad=accumulator.tolerance)
    except ValueError as error:  # a run shorter than the metric windows (benchmarks)
        result["metrics_error"] = str(error)
    return 0, result
