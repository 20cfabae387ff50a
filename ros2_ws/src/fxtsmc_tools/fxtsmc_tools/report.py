"""`fxtsmc report BAG [--json] [--plots DIR] [--scenario NAME]`: Tables 1-2, peak torques,
settling time and Figures 1-8 of a recorded run, from the bag alone (no re-simulation),
streaming (memory flat).

The metrics come from the controller's diagnostics (t, e, ė, τ of every answered state), fed
to the same accumulator as the live bring-up, in the same order, so the numbers are the live
run's. Like the live run, they leave out the answer to the plant's last state (the horizon,
the last /clock of the bag), which no physics step follows. /joint_states, /reference and
/perturbation (windows: every point at its time) add q, q_d and τ_p to the figures.

The law and switching that ran are read by name from the diagnostics' labels (law=NAME,
switching=NAME; a bag recorded before the names holds their positions, read with
interface.INDEXED_NAMES). The scenario is what the bag folder's parameters.yaml (written by
`fxtsmc bringup`) says the plant ran; a bag without one (recorded by hand) does not say, and
the report says so, leaves out the paper's columns, and takes --scenario NAME instead.
"""

from __future__ import annotations

import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import yaml

from fxtsmc_bag.storage import BagError, open_bag
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.foxglove_layout import foxglove_layout
from fxtsmc_msgs_py.transforms import TOPIC_ROBOT_DESCRIPTION
from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD, MetricsAccumulator
from fxtsmc_studies.figures import PlotSeries, write_figures

RUN_TOPICS = (fx.TOPIC_DIAGNOSTICS, fx.TOPIC_JOINT_STATES, fx.TOPIC_REFERENCE, fx.TOPIC_PERTURBATION)


PARAMETERS_FILE = "parameters.yaml"  # in the bag folder: `ros2 param dump` of the graph's nodes
SCENARIO_NODES = ("fxtsmc_plant", "fxtsmc_trajectory")  # whose `scenario` parameter names it, in this order


class ReportError(RuntimeError):
    """A bag that cannot be reported on; the message says why."""


def recorded_scenario(path: str) -> str | None:
    """The scenario the bag at `path` says ran: the plant's (else the trajectory's) `scenario`
    parameter in the folder's parameters.yaml; None when there is no such file or entry.
    ReportError for a file that cannot be read."""
    folder = Path(path)
    parameters_file = (folder if folder.is_dir() else folder.parent) / PARAMETERS_FILE
    if not parameters_file.is_file():
        return None
    try:
        parameters = yaml.safe_load(parameters_file.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ReportError(f"{parameters_file}: cannot be read: {' '.join(str(error).split())}") from None
    for node in SCENARIO_NODES:
        entry = parameters.get(node) if isinstance(parameters, dict) else None
        values = entry.get("ros__parameters") if isinstance(entry, dict) else None
        if isinstance(values, dict) and isinstance(values.get("scenario"), str):
            return values["scenario"]
    return None


def urdf_root_link(urdf_text: str) -> str:
    """The root link of a URDF's text: the one link no joint has as its child; ReportError otherwise."""
    try:
        root = ElementTree.fromstring(urdf_text)
    except ElementTree.ParseError as error:
        raise ReportError(f"{TOPIC_ROBOT_DESCRIPTION}: not a URDF ({error})") from None
    children = {child.get("link") for child in root.iter("child")}
    roots = [link.get("name") for link in root.findall("link") if link.get("name") not in children]
    if len(roots) != 1:
        raise ReportError(f"{TOPIC_ROBOT_DESCRIPTION}: expected one root link, found {roots}")
    return roots[0]


def bag_foxglove_layout(path: str) -> dict:
    """The Foxglove layout (fxtsmc_msgs_py.foxglove_layout) of the robot a bag recorded: its
    joints from the first /joint_states, its root link from /robot_description. ReportError
    for a bag without them (recorded before the plant published /robot_description)."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String

    try:
        bag = open_bag(path)
        found = {}
        for message in bag.messages((fx.TOPIC_JOINT_STATES, TOPIC_ROBOT_DESCRIPTION)):
            found.setdefault(message.topic, message)
            if len(found) == 2:
                break
    except BagError as error:
        raise ReportError(str(error)) from None
    missing = [topic for topic in (fx.TOPIC_JOINT_STATES, TOPIC_ROBOT_DESCRIPTION) if topic not in found]
    if missing:
        raise ReportError(f"bag '{path}' has no {' and no '.join(missing)}, which the layout needs (a bag of "
                          f"fxtsmc bringup records both)")
    joints = tuple(deserialize_message(found[fx.TOPIC_JOINT_STATES].data, JointState).name)
    description = deserialize_message(found[TOPIC_ROBOT_DESCRIPTION].data, String).data
    return foxglove_layout(joints, urdf_root_link(description))


def analyse_bag(path: str, plots: Path | None = None, settling_tolerance_rad: float | None = None) -> dict:
    """Metrics (and figures, if `plots`) of the run recorded in the bag at `path`; the settling
    time with `settling_tolerance_rad` (None: the suite's, fxtsmc_sim.metrics)."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory

    tolerance = SETTLING_TOLERANCE_RAD if settling_tolerance_rad is None else settling_tolerance_rad

    start = time.perf_counter()
    try:
        bag = open_bag(path)
    except BagError as error:
        raise ReportError(str(error)) from None
    counts = bag.counts
    if not counts.get(fx.TOPIC_DIAGNOSTICS):
        raise ReportError(f"bag '{path}' has no messages on {fx.TOPIC_DIAGNOSTICS}, which the report needs; "
                          f"it has: {', '.join(sorted(counts)) or 'no topics'}")

    def decode(message, message_type):
        try:
            return deserialize_message(message.data, message_type)
        except RuntimeError as error:  # rclpy's RMWError: bytes that are not a message_type
            raise ReportError(f"bag '{path}': a message on {message.topic} is not a {message_type.__name__}: "
                              f"{error}") from None

    accumulator, series = None, PlotSeries()
    laws = []  # (t, {"law": ..., "switching": ...}) at the first diagnostics and at every change
    held = None  # the latest diagnostics, added once a later one shows it is not the horizon's
    horizon_ns = None  # the last /clock in the bag
    first_log_ns = last_log_ns = None
    try:
        for message in bag.messages((*RUN_TOPICS, fx.TOPIC_CLOCK)):
            if message.topic == fx.TOPIC_DIAGNOSTICS:
                blocks = fx.decode_blocks(decode(message, Float64MultiArray))
                if accumulator is None:
                    accumulator = MetricsAccumulator(blocks["e"].size, tolerance)
                names = fx.diagnostics_names(blocks)
                if not laws or names != laws[-1][1]:
                    laws.append((float(blocks["t"][0]), names))
                if held is not None:
                    accumulator.add(held["t"], held["e"], held["e_dot"], held["tau"])
                held = blocks
                series.add(blocks["t"], e=blocks["e"], e_dot=blocks["e_dot"], s=blocks["s"], tau=blocks["tau"],
                           k=blocks["k"])
                first_log_ns = message.log_time_ns if first_log_ns is None else first_log_ns
                last_log_ns = message.log_time_ns
            elif message.topic == fx.TOPIC_CLOCK:
                horizon_ns = fx.ns_from_stamp(decode(message, Clock).clock)
            elif message.topic == fx.TOPIC_JOINT_STATES:
                msg = decode(message, JointState)
                series.add(fx.ns_from_stamp(msg.header.stamp) / 1e9, q=np.array(msg.position))
            elif message.topic == fx.TOPIC_REFERENCE:
                msg = decode(message, JointTrajectory)  # a window: every point at its own time
                start_ns = fx.ns_from_stamp(msg.header.stamp)
                if msg.points:
                    series.add(np.array([start_ns + p.time_from_start.sec * 1_000_000_000 + p.time_from_start.nanosec
                                         for p in msg.points]) / 1e9,
                               q_d=np.array([p.positions for p in msg.points]))
            else:
                blocks = fx.decode_blocks(decode(message, Float64MultiArray))
                series.add(blocks["t"], tau_p=blocks["tau_p"])
    except (BagError, ValueError, KeyError) as error:
        raise ReportError(f"bag '{path}': {error}") from None
    if horizon_ns is None or fx.time_to_ns(float(held["t"][0])) < horizon_ns:
        accumulator.add(held["t"], held["e"], held["e_dot"], held["tau"])
    try:
        metrics = accumulator.result().as_dict()
    except ValueError as error:
        raise ReportError(f"bag '{path}': {error}") from None
    span_s = (last_log_ns - first_log_ns) / 1e9
    result = {
        "bag": str(path),
        "scenario": recorded_scenario(path),  # None: the bag does not say
        **laws[0][1],  # the law and switching at the first step, by name
        "law_changes": [{"t_s": t, **names} for t, names in laws[1:]],  # set at run time
        **metrics,
        "settling_tolerance_rad": tolerance,
        # The run's own wall time and pace, read from the receive times of the diagnostics.
        "wall_time_s": span_s,
        "steps_per_s": (counts[fx.TOPIC_DIAGNOSTICS] - 1) / span_s if span_s > 0 else None,
        "message_counts": counts,
        "report_time_s": time.perf_counter() - start,
    }
    if plots is not None:
        title = f"{Path(path).name} ({result['law']}, {result['switching']})"
        try:
            result["figures"] = [str(p) for p in write_figures(series, plots, title=title)]
        except OSError as error:
            raise ReportError(f"--plots {plots}: {error.strerror or error}") from None
    return result
