"""What a bring-up starts, decided before anything starts: the plan (robot, mode, rates, horizon,
recording, law, sensing), the parameters each node gets, the processes and their command lines, the
topics of the graph. Pure: nothing here starts a process or a node (fxtsmc_bringup.bringup does).
"""

from __future__ import annotations

import dataclasses
import datetime
import sys
from pathlib import Path

import yaml

from fxtsmc_sim.robot_source import scenario_of
from fxtsmc_sim.scenarios import get_scenario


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
    composed: bool = True  # the three nodes in one process (fxtsmc_bringup.graph), else a process each
    real_time_factor: float = 1.0  # free mode: sim seconds per wall second
    urdf: Path | None = None  # the robot's URDF file (plant and trajectory nodes); None: the scenario's robot
    params_file: Path | None = None  # the controller's parameters; None: the scenario robot's (params_file_for)
    # realistic sensing (docs/sensing.md): the plant's encoder and friction, the controller's velocity
    encoder_counts_per_rev: int = 0  # 0: exact positions
    coulomb_friction: tuple = (0.0,)  # N·m, one value (every joint) or one per joint; 0: none
    velocity_filter_hz: float | None = None  # the controller's filtered_difference cutoff; None: measured
    settling_tolerance_rad: float | None = None  # the settling band, rad; None: the suite's (fxtsmc_sim.metrics)
    tf_rate_hz: float | None = None  # the plant's /tf rate (0: none); None: the plant's default

    def scenario_spec(self):
        """The Scenario that runs (fxtsmc_sim.robot_source.scenario_of)."""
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
                         **({"real_time_factor": plan.real_time_factor} if plan.mode == "free" else {}),
                         **({} if plan.tf_rate_hz is None else {"tf_rate_hz": plan.tf_rate_hz}), **sensing},
    }


NODE_MODULES = {"trajectory": "fxtsmc_sim.trajectory_node", "controller": "fxtsmc_controller.controller_node",
                "plant": "fxtsmc_sim.plant_node"}  # a process per node: its module, in start order
GRAPH_PROCESS, GRAPH_MODULE = "graph", "fxtsmc_bringup.graph"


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
    return yaml.safe_dump({node: {"ros__parameters": values} for node, values in node_parameters(plan).items()},
                          sort_keys=False)


LOOP_TOPICS = (  # each published by exactly one node of the graph
    "/joint_states", "/reference", "/effort_controller/commands", "/fxtsmc_controller/diagnostics",
    "/perturbation", "/clock", "/fxtsmc_plant/epoch",
)
# what a viewer draws the robot from (fxtsmc_msgs_py.transforms' names; the plant publishes them):
# /robot_description and /tf_static once, transient local, so the recorder gets them whenever it subscribes
VIEWER_TOPICS = ("/robot_description", "/tf_static", "/tf")
RECORDED_TOPICS = (*LOOP_TOPICS, "/diagnostics", "/parameter_events", *VIEWER_TOPICS)  # every topic of the graph
RECORDER_NODE = "rosbag2_recorder"
BRINGUP_NODE = "fxtsmc_bringup"
UNKNOWN_NODE_NAME = "_NODE_NAME_UNKNOWN_"  # rmw's name of an endpoint whose node is not yet discovered
DISCOVERY_WINDOW_S = 3.0  # wall: time to hear a graph already running in the domain (measured: < 2.3 s)
PARAMETER_NODES = ("/fxtsmc_controller", "/fxtsmc_plant", "/fxtsmc_trajectory")


def recorder_command(bag_dir: Path) -> list[str]:
    return [sys.executable, "-m", "fxtsmc_bag", "record", "-s", "mcap", "-o", str(bag_dir),
            *RECORDED_TOPICS]


def params_file_for(scenario: str) -> Path:
    """The controller's params file for the scenario's robot (config/paper.yaml for arm3,
    config/iiwa7.yaml for iiwa7), from the robot's row (fxtsmc_robots)."""
    return get_scenario(scenario).robot.params_file
