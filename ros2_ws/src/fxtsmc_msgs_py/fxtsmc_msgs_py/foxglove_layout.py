"""A Foxglove layout of a run: the arm in a 3D panel and the run's own versions of the paper's
figures (q and q_d, e, ė, s, τ per joint, k), read from a bag's topics.

The plots name message paths (Foxglove's syntax, `/topic.field[i]`): q from /joint_states,
q_d from /reference (its first point of each window: the trajectory node publishes windows,
so q_d shows at the window rate, a point every window_s), and the controller's diagnostics
from /fxtsmc_controller/diagnostics `.data[k]`, where k is the block's offset in the
diagnostics' block layout (interface.DIAGNOSTIC_BLOCKS; the joint blocks have n entries, so
the offsets depend on n) plus the joint. Every series is plotted at its header stamp (sim time)
where the message has one, at the receive time otherwise (the diagnostics: a Float64MultiArray;
its `t` block is the sim time), and labelled "<block>[j]", which tests/test_viewer_bag.py checks
against the layout of a bring-up's own diagnostics.

The layout is the JSON of Foxglove's "Import layout" (configById, layout, globalVariables,
userNodes, playbackConfig).
"""

from __future__ import annotations

import json

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import transforms as tf

PANEL_3D = "3D!arm"
DIAGNOSTICS_FIGURES = (  # (block, title): the paper's figures of the controller's signals
    ("e", "e = q − q_d [rad], eq. (2)"),
    ("e_dot", "ė [rad/s]"),
    ("s", "s [rad/s], eq. (7)"),
    ("tau", "τ [N·m], eq. (8)"),
    ("k", "k(t) [N·m], eq. (15)"),
)


def diagnostics_offsets(n_joints: int) -> dict[str, tuple[int, int]]:
    """{block: (first index in .data, size)} of an n-joint controller's diagnostics
    (interface.DIAGNOSTIC_BLOCKS in order; the named blocks take no entries)."""
    offsets, at = {}, 0
    for label in fx.DIAGNOSTIC_BLOCKS:
        size = n_joints if label in fx.DIAGNOSTIC_JOINT_BLOCKS else 0 if label in fx.DIAGNOSTIC_NAMED_BLOCKS else 1
        offsets[label] = (at, size)
        at += size
    return offsets


def _series(path: str, label: str, stamped: bool) -> dict:
    return {"value": path, "enabled": True, "label": label,
            "timestampMethod": "headerStamp" if stamped else "receiveTime"}


def _plot(title: str, series: list[dict]) -> dict:
    return {"title": title, "paths": series, "showLegend": True, "legendDisplay": "floating",
            "showXAxisLabels": True, "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp",
            "followingViewWidth": None}


def _split(items: list, direction: str):
    """A Foxglove mosaic of panel ids, split evenly."""
    if len(items) == 1:
        return items[0]
    half = len(items) // 2
    return {"first": _split(items[:half], direction), "second": _split(items[half:], direction),
            "direction": direction, "splitPercentage": 100.0 * half / len(items)}


def foxglove_layout(joint_names: tuple[str, ...], root_frame: str) -> dict:
    """The layout of a robot with these controlled joints (in command order) whose URDF's root
    link is root_frame: the 3D panel (display frame the root link, the robot from
    /robot_description) beside a column of plots."""
    n = len(joint_names)
    if n == 0:
        raise ValueError("foxglove_layout: the robot needs at least one controlled joint")
    panels = {PANEL_3D: {
        "followTf": root_frame, "cameraState": {"distance": 3.0, "perspective": True, "phi": 60.0,
                                                "thetaOffset": 45.0, "targetOffset": [0, 0, 0.5]},
        "scene": {}, "transforms": {}, "topics": {tf.TOPIC_ROBOT_DESCRIPTION: {"visible": True}},
        "layers": {"grid": {"layerId": "foxglove.Grid", "visible": True, "frameLocked": True,
                            "position": [0, 0, 0], "rotation": [0, 0, 0], "size": 4, "divisions": 20}},
        "publish": {}, "imageMode": {}}}
    plots = []
    for j, joint in enumerate(joint_names):
        plot_id = f"Plot!q{j}"
        panels[plot_id] = _plot(f"{joint}: q and q_d [rad]", [
            _series(f"{fx.TOPIC_JOINT_STATES}.position[{j}]", f"q[{j}]", True),
            _series(f"{fx.TOPIC_REFERENCE}.points[0].positions[{j}]", f"q_d[{j}]", True)])
        plots.append(plot_id)
    offsets = diagnostics_offsets(n)
    for block, title in DIAGNOSTICS_FIGURES:
        first, size = offsets[block]
        plot_id = f"Plot!{block}"
        panels[plot_id] = _plot(title, [
            _series(f"{fx.TOPIC_DIAGNOSTICS}.data[{first + j}]", f"{block}[{j}]" if size > 1 else block, False)
            for j in range(size)])
        plots.append(plot_id)
    return {"configById": panels, "globalVariables": {}, "userNodes": {}, "playbackConfig": {"speed": 1.0},
            "layout": {"first": PANEL_3D, "second": _split(plots, "column"), "direction": "row",
                       "splitPercentage": 45.0}}


def layout_text(layout: dict) -> str:
    """The layout as the file Foxglove imports (sorted keys, so a regenerated file diffs cleanly)."""
    return json.dumps(layout, indent=2, ensure_ascii=False, sort_keys=True) + "\n"
