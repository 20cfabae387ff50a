"""The fxtsmc graph's interface: topic names, QoS profiles, and message <-> numpy conversion.

Every decoder validates (sizes, joint names, finite values) and raises ValueError with a
message naming the field; every encoder takes SI arrays and a sim time in integer nanoseconds.

Topics (docs/architecture.md):
  /joint_states                  sensor_msgs/JointState: q (rad), q̇ (rad/s), applied τ (N·m),
                                 header.stamp = sim time
  /effort_controller/commands    std_msgs/Float64MultiArray: one effort (N·m) per joint, in the
                                 controller's `joints` order (what ros2_control's
                                 JointGroupEffortController takes)
  /reference                     trajectory_msgs/JointTrajectory: a window of points (q_d, q̇_d, q̈_d)
                                 on the control grid, time_from_start from header.stamp
  /clock                         rosgraph_msgs/Clock, published by the plant
  /perturbation                  std_msgs/Float64MultiArray in blocks: a window of times t (m,) s and
                                 the τ_p acting from each, tau_p (m·n) N·m, row after row
  /fxtsmc_controller/diagnostics std_msgs/Float64MultiArray in blocks (see DIAGNOSTIC_BLOCKS)
  /fxtsmc_plant/epoch            std_msgs/UInt32: the plant's reset epoch, 0 at its start, + 1 at
                                 every ~/reset (EPOCH_QOS; the stamp rule, StampRule, reads it)
  /diagnostics                   diagnostic_msgs/DiagnosticArray at a human rate (STATUS_PERIOD_S of
                                 wall time): each node's status, one DiagnosticStatus named after
                                 the node, its figures as key/value strings (status_array,
                                 status_values), as ROS's diagnostic tools read them

Blocks: a Float64MultiArray whose layout.dim are consecutive labelled blocks of `data`
(dim[i].size entries each, dim[i].stride = dim[i].size), not the axes of one array. A block
may name something instead of holding numbers: its label is `key=name` and its size 0 (the
diagnostics' `law=fxtsmc`, `switching=explicit`); split the label at its first "=". A bag of
such messages can be decoded alone with `decode_blocks` (a named block decodes to its name).
"""

from __future__ import annotations

import array
import math
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Duration, Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from fxtsmc_msgs_py.sim_time import time_to_ns  # noqa: F401  (the stamps' unit, re-exported for the nodes)
from fxtsmc_msgs_py.vectors import float_list, joint_vector

TOPIC_JOINT_STATES = "/joint_states"
TOPIC_COMMANDS = "/effort_controller/commands"
TOPIC_REFERENCE = "/reference"
TOPIC_CLOCK = "/clock"
TOPIC_PERTURBATION = "/perturbation"
TOPIC_DIAGNOSTICS = "/fxtsmc_controller/diagnostics"
TOPIC_EPOCH = "/fxtsmc_plant/epoch"
TOPIC_STATUS = "/diagnostics"
STATUS_PERIOD_S = 0.1  # wall; a status that `ros2 topic echo` shows without flooding


def _keep_last(depth: int) -> QoSProfile:
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


# Reliable and volatile.
# PUBLISHER_QOS: every publisher of the graph's streams, keep-all: a sample stays in the writer
#   until every reliable reader has it. A reader that asks keep-all too (PACING_QOS) then paces
#   the writer when it falls behind (DDS flow control: the write waits for room) instead of
#   losing samples; keep-last readers (the loop's, STREAM_QOS) take what they can and never
#   make it wait.
# PACING_QOS: the subscribers that must hear every message of a lockstep run (the bring-up's
#   monitor, the recorder): a lockstep graph runs no faster than they take its messages.
#   (Measured: a keep-last reader that lags loses samples at any depth; keep-all at both ends
#   loses none.)
# STREAM_QOS: subscribers that only watch (tests, a `ros2 topic echo`), keep-last: they lose
#   what they fall more than STREAM_DEPTH messages behind on.
# LOOP_QOS: the subscriptions that close the loop (controller, trajectory, plant). Lockstep
#   has one state, one clock tick and one command in flight, so depth 1 drops nothing; free-
#   running, the newest message is the one to act on.
# REFERENCE_QOS: the controller's /reference subscription: the trajectory node sends two windows
#   at a run's first tick, and a publisher of its own may send several at once.
STREAM_DEPTH = 1000
REFERENCE_DEPTH = 16
STREAM_QOS = _keep_last(STREAM_DEPTH)
PUBLISHER_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
PACING_QOS = PUBLISHER_QOS
LOOP_QOS = _keep_last(1)
REFERENCE_QOS = _keep_last(REFERENCE_DEPTH)
# STATUS_QOS: /diagnostics, as ROS's diagnostic_updater publishes it (keep-last, reliable).
STATUS_QOS = _keep_last(10)
# EPOCH_QOS: the plant's reset epoch, its writer and every reader. Transient-local with depth 1:
#   a reader that matches late still gets the current epoch.
EPOCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)

# The controller's diagnostics, in this order; n-joint blocks, scalars (size 1) and names.
DIAGNOSTIC_BLOCKS = (
    "t",  # s, sim time of the joint state answered
    "e",  # rad, e = q − q_d, eq. (2)
    "e_dot",  # rad/s
    "s",  # rad/s, sliding surface (7)
    "tau",  # N·m, commanded torque (8) after the torque limit
    "k",  # N·m, k(t) (structure of b(t), eq. 15)
    "theorem_ok",  # 1 when gains.theorem_violations is empty, else 0
    "law",  # named block "law=<name>": the law that computed τ (fxtsmc_controller.laws.LAW_NAMES)
    "switching",  # named block "switching=<variant>" (fxtsmc_controller.sampled_law.SWITCHING_VARIANTS)
    "commands",  # commands sent so far
    "bad_joint_states",  # joint states refused so far
    "bad_references",  # references refused so far
    "unreferenced_states",  # states no reference covered (no command) so far
    "gain_updates",  # gain sets applied so far
)
DIAGNOSTIC_JOINT_BLOCKS = ("e", "e_dot", "s", "tau")  # one entry per joint
DIAGNOSTIC_NAMED_BLOCKS = ("law", "switching")  # a name in the label, no entries; the others are scalars
NAME_SEPARATOR = "="  # a named block's label: "<key>=<name>", size 0
# Bags recorded before the names (up to commit 48c982c) hold law and switching as one float
# each: the position in LAW_NAMES and SWITCHING_VARIANTS as they were then, frozen here so that
# a later law cannot change what those bags say.
INDEXED_NAMES = {
    "law": ("fxtsmc", "computed_torque", "boundary_layer_smc", "ntsm"),
    "switching": ("explicit", "boundary_layer", "implicit"),
}

COMMAND_LABEL = "effort"
_ANSWERS_TAG = "@t_ns="  # command label "effort@t_ns=<stamp>": the joint state it answers


# ---------------------------------------------------------------- time


def stamp_from_ns(t_ns: int) -> Time:
    if t_ns < 0:
        raise ValueError(f"stamp: sim time must be >= 0 ns, got {t_ns}")
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def ns_from_stamp(stamp: Time) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def clock_msg(t_ns: int) -> Clock:
    return Clock(clock=stamp_from_ns(t_ns))


# ---------------------------------------------------------------- stamps and the reset epoch

# What a node does with a stamped message of the loop (StampRule.verdict)
NEXT = "next"  # later than the last one handled, or the first of a run: handle it
REPEAT = "repeat"  # the stamp last handled again (the plant republishing): the same answer again
NEW_RUN = "new run"  # not later, and the plant's epoch changed: reset the run, then handle it
OLDER = "older"  # older than the last one handled, the epoch unchanged: refused
NEGATIVE = "negative"  # before t = 0: refused


class StampRule:
    """The one stamp rule of the nodes that take the loop's stamped messages (the controller:
    /joint_states and /reference; the trajectory node: /clock), held per node:

    - a stamp before t = 0 is refused (NEGATIVE);
    - a stamp later than the last one handled, or the first of a run, is handled (NEXT);
    - a stamp that is not later ends the run if the plant's reset epoch (TOPIC_EPOCH) is no
      longer the run's (NEW_RUN); else the same stamp is the plant republishing a state whose
      answer was lost (REPEAT), and an older one is refused (OLDER).

    A reset is never guessed from time going back. The epoch is looked at only when time does
    not advance, after taking whatever epoch message is still pending (`take_epoch()`: takes
    the newest one the node's reader holds, if any, and gives it to `heard`), so the order in
    which a node's callbacks run does not matter: the plant publishes a new epoch and waits
    until every subscriber has acknowledged it before the first state of the new run. A node
    that heard no epoch yet handles a run whose epoch is None; the first epoch it hears starts
    a new run only at the next stamp that does not advance.
    """

    def __init__(self, take_epoch) -> None:
        self._take_pending = take_epoch
        self.epoch = None  # the plant's newest reset epoch heard
        self.run_epoch = None  # the epoch of the run being handled
        self.last_ns = None  # the stamp last handled in this run (None: none yet)

    def heard(self, epoch: int) -> bool:
        """An epoch message (from the node's subscription callback or `take_epoch`); True when
        it is another epoch than the last one heard."""
        new, self.epoch = epoch != self.epoch, epoch
        return new

    def verdict(self, t_ns: int) -> str:
        """NEXT, REPEAT, NEW_RUN, OLDER or NEGATIVE for a message stamped t_ns. NEW_RUN has
        already begun the new run (no stamp handled yet, the run's epoch the newest)."""
        if t_ns < 0:
            return NEGATIVE
        if self.last_ns is None:
            if self.run_epoch is None:  # a run's first message: its epoch is the one in force
                self._take_pending()
                self.run_epoch = self.epoch
            return NEXT
        if t_ns > self.last_ns:
            return NEXT
        self._take_pending()
        if self.epoch != self.run_epoch:
            self.run_epoch, self.last_ns = self.epoch, None
            return NEW_RUN
        return REPEAT if t_ns == self.last_ns else OLDER

    def handled(self, t_ns: int) -> None:
        """The message stamped t_ns was handled (answered, for the controller)."""
        self.last_ns = t_ns

    def reason(self, t_ns: int, verdict: str) -> str:
        """Why a message stamped t_ns was refused (verdict NEGATIVE or OLDER), for a warning."""
        if verdict == NEGATIVE:
            return f"stamp {t_ns / 1e9:.9f} s is before t = 0"
        epoch = "none heard" if self.run_epoch is None else self.run_epoch
        return (f"stamp {t_ns / 1e9:.9f} s is older than the last one handled ({self.last_ns / 1e9:.9f} s), "
                f"and the plant's reset epoch has not changed ({epoch})")


# ---------------------------------------------------------------- helpers


def _doubles(name: str, value, n: int | None = None) -> array.array:
    """`value` as a message's float64 sequence: an array.array('d'), which the generated
    setters store without checking each element (a list is checked value by value). Raises
    joint_vector's ValueError for a wrong shape or a non-finite entry."""
    return array.array("d", float_list(name, value, n))


def _order(field: str, names, joints: tuple[str, ...]) -> np.ndarray:
    """Indices into a message's arrays that put them in `joints` order; ValueError when the
    names are not exactly `joints` (in any order)."""
    names = list(names)
    unknown = [name for name in names if name not in joints]
    missing = [joint for joint in joints if joint not in names]
    if unknown or missing or len(names) != len(set(names)):
        raise ValueError(
            f"{field}: expected each of the joints {list(joints)} once, got {names}"
            + (f" (unknown: {unknown})" if unknown else "")
            + (f" (missing: {missing})" if missing else "")
        )
    return np.array([names.index(joint) for joint in joints], dtype=int)


def _field(name: str, values, n: int, order: np.ndarray | None) -> np.ndarray:
    """The field as a float array in `joints` order (order None: already in that order)."""
    if order is None and len(values) == n:  # the per-step case: one conversion, one check
        field = np.array(values, dtype=float)
        total = float(field.sum()) if field.ndim == 1 else np.nan
        if total - total == 0.0:  # flat and all finite (else the exact check below names it)
            return field
    field = joint_vector(name, values, n)
    return field if order is None else field[order]


def _joint_order(field: str, names, joints: tuple[str, ...]) -> np.ndarray | None:
    """None when the names are exactly `joints` in order (no reordering), else _order's."""
    if len(names) == len(joints) and all(a == b for a, b in zip(names, joints)):
        return None
    return _order(field, names, joints)


# ---------------------------------------------------------------- /joint_states


class JointStateSample(NamedTuple):
    t_ns: int  # header.stamp, sim time
    q: np.ndarray  # (n,) rad
    q_dot: np.ndarray  # (n,) rad/s
    effort: np.ndarray | None  # (n,) N·m, applied torque; None when the message has none


def joint_state_msg(joints, q, q_dot, effort, t_ns: int) -> JointState:
    """JointState for `joints` (names in order), stamped with the sim time t_ns."""
    n = len(joints)
    msg = JointState()
    msg.header.stamp = stamp_from_ns(t_ns)
    msg.name = list(joints)
    msg.position = _doubles("position", q, n)
    msg.velocity = _doubles("velocity", q_dot, n)
    msg.effort = _doubles("effort", effort, n)
    return msg


def joint_state_from_msg(msg: JointState, joints: tuple[str, ...]) -> JointStateSample:
    """q, q̇ (and effort, if present) in `joints` order. ValueError for unknown or missing
    names, wrong sizes or non-finite values."""
    n = len(joints)
    order = _joint_order("joint_states.name", msg.name, joints)
    effort = None
    if len(msg.effort):
        effort = _field("joint_states.effort", msg.effort, n, order)
    return JointStateSample(
        t_ns=ns_from_stamp(msg.header.stamp),
        q=_field("joint_states.position", msg.position, n, order),
        q_dot=_field("joint_states.velocity", msg.velocity, n, order),
        effort=effort,
    )


# ---------------------------------------------------------------- /effort_controller/commands


def command_msg(tau, answers_ns: int | None = None) -> Float64MultiArray:
    """One effort per joint. The layout's label records the stamp of the joint state this
    command answers ("effort@t_ns=..."), so a lockstep plant can tell a late answer from the
    one it waits for; ros2_control ignores the layout and reads only `data`."""
    data = _doubles("command", tau)
    label = command_label(answers_ns)
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    msg.data = data
    return msg


def command_label(answers_ns: int | None) -> str:
    """"effort", or "effort@t_ns=<stamp>" for a command answering the state stamped answers_ns."""
    return COMMAND_LABEL if answers_ns is None else f"{COMMAND_LABEL}{_ANSWERS_TAG}{int(answers_ns)}"


def answers_ns_from_label(label: str) -> int | None:
    """The stamp a command's label says it answers (None: no stamp); ValueError if unreadable."""
    if _ANSWERS_TAG not in label:
        return None
    try:
        return int(label.split(_ANSWERS_TAG, 1)[1])
    except ValueError:
        raise ValueError(f"command: unreadable label {label!r}") from None


def command_from_msg(msg: Float64MultiArray, n: int) -> tuple[np.ndarray, int | None]:
    """(τ (n,) N·m, stamp in ns of the joint state it answers or None). ValueError for a wrong
    length or a non-finite entry."""
    tau = joint_vector("command", msg.data, n)
    return tau, answers_ns_from_label(msg.layout.dim[0].label) if len(msg.layout.dim) else None


# ---------------------------------------------------------------- /reference

MAX_REFERENCE_POINTS = 100_000  # in one /reference message


class ReferenceMsgSample(NamedTuple):
    t_ns: int
    q_d: np.ndarray  # (n,) rad
    q_dot_d: np.ndarray  # (n,) rad/s
    q_ddot_d: np.ndarray | None  # (n,) rad/s², None when the point has no accelerations


class ReferenceWindow(NamedTuple):
    """The points of one /reference message, in `joints` order."""
    t_ns: list[int]  # header.stamp + time_from_start of each point, strictly increasing
    q_d: np.ndarray  # (m, n) rad
    q_dot_d: np.ndarray  # (m, n) rad/s
    q_ddot_d: np.ndarray | None  # (m, n) rad/s², None unless every point has accelerations


def reference_msg(joints, q_d, q_dot_d, q_ddot_d, t_ns: int) -> JointTrajectory:
    """JointTrajectory with one point: the reference at sim time t_ns (time_from_start = 0)."""
    return reference_window_msg(joints, [t_ns], [q_d], [q_dot_d], [q_ddot_d])


def reference_window_msg(joints, t_ns, q_d, q_dot_d, q_ddot_d) -> JointTrajectory:
    """JointTrajectory with one point per time of t_ns (ints, increasing): header.stamp the
    first time, each point's time_from_start its time after that; q_d, q̇_d, q̈_d one row
    (n,) per point."""
    n = len(joints)
    msg = JointTrajectory()
    msg.header.stamp = stamp_from_ns(t_ns[0])
    msg.joint_names = list(joints)
    msg.points = [
        JointTrajectoryPoint(
            positions=_doubles("reference.positions", q, n),
            velocities=_doubles("reference.velocities", q_dot, n),
            accelerations=_doubles("reference.accelerations", q_ddot, n),
            time_from_start=Duration(sec=(t - t_ns[0]) // 1_000_000_000, nanosec=(t - t_ns[0]) % 1_000_000_000),
        )
        for t, q, q_dot, q_ddot in zip(t_ns, q_d, q_dot_d, q_ddot_d)
    ]
    return msg


def reference_from_msg(msg: JointTrajectory, joints: tuple[str, ...]) -> ReferenceMsgSample:
    """q_d, q̇_d (and q̈_d, if present) in `joints` order from a one-point JointTrajectory."""
    if len(msg.points) != 1:
        raise ValueError(f"reference: expected exactly one point, got {len(msg.points)}")
    window = reference_window_from_msg(msg, joints)
    return ReferenceMsgSample(window.t_ns[0], window.q_d[0], window.q_dot_d[0],
                              None if window.q_ddot_d is None else window.q_ddot_d[0])


def reference_window_from_msg(msg: JointTrajectory, joints: tuple[str, ...]) -> ReferenceWindow:
    """The points of a JointTrajectory in `joints` order. ValueError for no points (or more
    than MAX_REFERENCE_POINTS), times that do not increase, unknown or missing joint names,
    wrong sizes or non-finite values; accelerations count only when every point has them."""
    n, points = len(joints), msg.points
    if not 1 <= len(points) <= MAX_REFERENCE_POINTS:
        raise ValueError(f"reference: expected 1 to {MAX_REFERENCE_POINTS} points, got {len(points)}")
    order = _joint_order("reference.joint_names", msg.joint_names, joints)
    start = ns_from_stamp(msg.header.stamp)
    t_ns = [start + point.time_from_start.sec * 1_000_000_000 + point.time_from_start.nanosec for point in points]
    if any(b <= a for a, b in zip(t_ns, t_ns[1:])):
        raise ValueError("reference: the points' time_from_start must increase strictly")
    accelerations = all(len(point.accelerations) for point in points)
    return ReferenceWindow(
        t_ns=t_ns,
        q_d=np.array([_field("reference.positions", point.positions, n, order) for point in points]),
        q_dot_d=np.array([_field("reference.velocities", point.velocities, n, order) for point in points]),
        q_ddot_d=np.array([_field("reference.accelerations", point.accelerations, n, order) for point in points])
        if accelerations else None,
    )


# ---------------------------------------------------------------- blocks (diagnostics, τ_p)


_LAYOUTS: dict[tuple, list[MultiArrayDimension]] = {}  # (label, size) pairs -> their dims
_MAX_LAYOUTS = 64


def _layout(labels_sizes: tuple) -> list[MultiArrayDimension]:
    """The dims of a block layout, built once per layout (a stream repeats its layout); the
    objects are shared between messages, and no code here changes a message's dims."""
    dims = _LAYOUTS.get(labels_sizes)
    if dims is None:
        if len(_LAYOUTS) >= _MAX_LAYOUTS:
            _LAYOUTS.clear()
        dims = _LAYOUTS[labels_sizes] = [
            MultiArrayDimension(label=label, size=size, stride=size) for label, size in labels_sizes]
    return list(dims)


def blocks_msg(blocks: dict) -> Float64MultiArray:
    """Labelled blocks -> Float64MultiArray; scalars become blocks of size 1. Values may be
    non-finite (diagnostics report what happened)."""
    return blocks_msg_from_data(*blocks_data(blocks))


def blocks_msg_from_data(labels_sizes: tuple, data: list[float]) -> Float64MultiArray:
    """The Float64MultiArray of a block layout ((label, size), ...) and its data."""
    msg = Float64MultiArray()
    msg.layout.dim = _layout(labels_sizes)
    msg.data = array.array("d", data)
    return msg


def named_label(key: str, name: str) -> str:
    """The label of a named block: "key=name" (ValueError for an empty part or an "=" in the key)."""
    if not key or not name or NAME_SEPARATOR in key or type(name) is not str:
        raise ValueError(f"block {key!r}: a name block needs a key without {NAME_SEPARATOR!r} and a "
                         f"non-empty name, got {name!r}")
    return f"{key}{NAME_SEPARATOR}{name}"


def split_label(label: str, size: int) -> tuple[str, str | None]:
    """(key, name) of a block's label: a label "key=name" of size 0 is named, any other is
    (label, None)."""
    if size == 0 and NAME_SEPARATOR in label:
        key, _, name = label.partition(NAME_SEPARATOR)
        if key and name:
            return key, name
    return label, None


def blocks_data(blocks: dict) -> tuple[tuple, list[float]]:
    """Labelled blocks -> their layout ((label, size), ...) and their data, as floats. A str
    value is a named block: label "key=value", no data."""
    data, labels_sizes = [], []
    for label, value in blocks.items():
        if type(value) is float or type(value) is int:  # a scalar: a block of size 1
            values = [float(value)]
        elif type(value) is str:
            labels_sizes.append((named_label(label, value), 0))
            continue
        else:
            values = np.atleast_1d(np.asarray(value, dtype=float))
            if values.ndim != 1:
                raise ValueError(f"block {label!r}: expected a scalar or a flat list, got {values.shape}")
            values = values.tolist()
        labels_sizes.append((label, len(values)))
        data.extend(values)
    return tuple(labels_sizes), data


def decode_blocks(msg: Float64MultiArray) -> dict[str, np.ndarray | str]:
    """Float64MultiArray in blocks -> {label: array}, {key: name} for a named block ("key=name",
    size 0). ValueError when the sizes do not add up to len(data) or a label (key) repeats."""
    data = np.asarray(msg.data, dtype=float)
    sizes = [dim.size for dim in msg.layout.dim]
    keys = [split_label(dim.label, dim.size) for dim in msg.layout.dim]
    if len({key for key, _ in keys}) != len(keys):
        raise ValueError(f"blocks: labels repeat: {[dim.label for dim in msg.layout.dim]}")
    if sum(sizes) + msg.layout.data_offset != data.size:
        raise ValueError(f"blocks: sizes {sizes} do not add up to {data.size} entries")
    bounds = np.cumsum([msg.layout.data_offset, *sizes])
    return {key: data[start:end] if name is None else name
            for (key, name), start, end in zip(keys, bounds[:-1], bounds[1:])}


def diagnostics_names(blocks: dict) -> dict[str, str]:
    """{"law": ..., "switching": ...} of decoded diagnostics: the names of the labels, or, in a
    bag recorded before them, the names of INDEXED_NAMES at the recorded positions. ValueError
    for a block that is neither."""
    names = {}
    for key in DIAGNOSTIC_NAMED_BLOCKS:
        value = blocks.get(key)
        if type(value) is str:
            names[key] = value
            continue
        table = INDEXED_NAMES[key]
        index = float(value[0]) if isinstance(value, np.ndarray) and value.size == 1 else math.nan
        if not (index.is_integer() and 0 <= index < len(table)):
            raise ValueError(f"diagnostics: block {key!r} is neither a name ({key}=NAME) nor a position in "
                             f"{list(table)}, got {value!r}")
        names[key] = table[int(index)]
    return names


def diagnostics_msg(**blocks) -> Float64MultiArray:
    """The controller's diagnostics: exactly the blocks of DIAGNOSTIC_BLOCKS, in that order."""
    return blocks_msg(diagnostics_blocks(**blocks))


def diagnostics_blocks(**blocks) -> dict:
    """The blocks of DIAGNOSTIC_BLOCKS in that order, law and switching given by name (str);
    ValueError for any other set of blocks."""
    if set(blocks) != set(DIAGNOSTIC_BLOCKS):
        raise ValueError(f"diagnostics: expected blocks {DIAGNOSTIC_BLOCKS}, got {tuple(blocks)}")
    if type(blocks["law"]) is not str or type(blocks["switching"]) is not str:
        raise ValueError(f"diagnostics: law and switching are names, got {blocks['law']!r} and "
                         f"{blocks['switching']!r}")
    return {label: blocks[label] for label in DIAGNOSTIC_BLOCKS}


def perturbation_msg(tau_p, t_ns: int) -> Float64MultiArray:
    """τ_p (N·m) acting from sim time t_ns, with the time (s) as a block of its own."""
    return blocks_msg(perturbation_blocks([t_ns], [tau_p]))


def perturbation_blocks(t_ns, tau_p) -> dict:
    """The blocks of a /perturbation message: a window of m times, "t" (m,) s, and the τ_p
    acting from each, "tau_p" (m·n) N·m, row after row (n = its size / m). ValueError for a
    non-finite entry or rows of unequal sizes."""
    rows = [joint_vector("tau_p", row) for row in tau_p]
    if len(rows) != len(t_ns) or len({row.size for row in rows}) > 1:
        raise ValueError(f"tau_p: expected one row of equal size per time, got {len(rows)} rows for {len(t_ns)} times")
    return {"t": np.array(t_ns, dtype=float) / 1e9, "tau_p": np.concatenate(rows)}


# ---------------------------------------------------------------- status (/diagnostics)

STATUS_OK, STATUS_WARN, STATUS_ERROR = 0, 1, 2  # DiagnosticStatus levels


def status_array(node_name: str, level: int, message: str, values: dict, wall_ns: int):
    """A DiagnosticArray holding one DiagnosticStatus of `node_name` (name and hardware_id):
    level (STATUS_OK, _WARN, _ERROR), a one-line message, and `values` as key/value strings
    (floats as repr, so they read back exactly; sequences comma-separated); stamped with wall time."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    def text(value) -> str:
        if isinstance(value, (list, tuple, np.ndarray)):
            return ",".join(text(v) for v in value)
        if isinstance(value, (float, np.floating)):
            return repr(float(value))
        return str(value)

    status = DiagnosticStatus(level=bytes([level]), name=node_name, message=message, hardware_id=node_name,
                              values=[KeyValue(key=key, value=text(value)) for key, value in values.items()])
    array_msg = DiagnosticArray(status=[status])
    array_msg.header.stamp.sec, array_msg.header.stamp.nanosec = divmod(int(wall_ns), 1_000_000_000)
    return array_msg


def status_values(msg, node_name: str) -> dict[str, str] | None:
    """{key: value} of `node_name`'s status in a DiagnosticArray, or None when it holds none."""
    for status in msg.status:
        if status.name == node_name:
            return {kv.key: kv.value for kv in status.values}
    return None
