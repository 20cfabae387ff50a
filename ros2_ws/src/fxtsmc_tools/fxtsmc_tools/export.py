"""`fxtsmc report BAG --export csv|npz`: a recorded run's signals, one row per answered state, for
people who analyse elsewhere (pandas, MATLAB, Julia).

Columns: t (s, the sim time of the joint state answered), then per joint q (rad, the state
answered, /joint_states), q_d (rad, the reference as the controller evaluated it: q − e, since
e = q − q_d, eq. 2), e (rad), e_dot (rad/s), s (rad/s, eq. 7), tau (N·m, eq. 8 after the torque
limit), and k (N·m, k(t)). All but q come from the controller's diagnostics; q from the state with
the same stamp (NaN where the bag lacks it, e.g. a recording started after the run). Streaming:
one pass over the bag, the states kept only until their answer.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from fxtsmc_bag.storage import BagError, open_bag
from fxtsmc_msgs_py import interface as fx

EXPORT_FORMATS = ("csv", "npz")
JOINT_SIGNALS = ("q", "q_d", "e", "e_dot", "s", "tau")


class ExportError(RuntimeError):
    """A bag whose signals cannot be exported; the message says why."""


def default_export_path(bag: str, export_format: str) -> Path:
    """Where `--export` writes without --export-to: BAGNAME_signals.FORMAT in the working directory."""
    return Path(f"{Path(bag).resolve().name}_signals.{export_format}")


def _rows(path: str):
    """(joint names, iterator of (t, {signal: (n,)}, k)) of the bag's answered states, in order."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    try:
        bag = open_bag(path)
    except BagError as error:
        raise ExportError(str(error)) from None
    if not bag.counts.get(fx.TOPIC_DIAGNOSTICS):
        raise ExportError(f"bag '{path}' has no messages on {fx.TOPIC_DIAGNOSTICS}, which the export needs")
    names: list[str] = []
    states: dict[int, np.ndarray] = {}  # q by stamp, until the diagnostics answering it
    for message in bag.messages((fx.TOPIC_DIAGNOSTICS, fx.TOPIC_JOINT_STATES)):
        try:
            if message.topic == fx.TOPIC_JOINT_STATES:
                state = deserialize_message(message.data, JointState)
                names = names or list(state.name)
                states[fx.ns_from_stamp(state.header.stamp)] = np.array(state.position, dtype=float)
                continue
            blocks = fx.decode_blocks(deserialize_message(message.data, Float64MultiArray))
        except (RuntimeError, ValueError, KeyError) as error:
            raise ExportError(f"bag '{path}': a message on {message.topic} cannot be read: {error}") from None
        t = float(blocks["t"][0])
        t_ns = fx.time_to_ns(t)
        q = states.pop(t_ns, np.full(blocks["e"].size, np.nan))
        for older in [stamp for stamp in states if stamp < t_ns]:  # unanswered states: not kept
            del states[older]
        signals = {"q": q, "q_d": q - blocks["e"], **{name: blocks[name] for name in JOINT_SIGNALS[2:]}}
        yield names, t, signals, float(blocks["k"][0])


def export_signals(path: str, export_format: str, out: Path) -> tuple[Path, int]:
    """Write the run's signals to `out` as `export_format` (csv or npz); (the file, its rows)."""
    if export_format not in EXPORT_FORMATS:
        raise ExportError(f"--export: unknown format {export_format!r}; known: {', '.join(EXPORT_FORMATS)}")
    if export_format == "csv":
        return out, _write_csv(path, out)
    columns: dict[str, list] = {name: [] for name in ("t", *JOINT_SIGNALS, "k")}
    names: list[str] = []
    for names, t, signals, k in _rows(path):
        columns["t"].append(t)
        columns["k"].append(k)
        for name in JOINT_SIGNALS:
            columns[name].append(signals[name])
    arrays = {name: np.asarray(values, dtype=float) for name, values in columns.items()}
    with open(out, "wb") as file:  # np.savez would add ".npz" to a name without it
        np.savez(file, joints=np.array(names), **arrays)
    return out, arrays["t"].size


def _write_csv(path: str, out: Path) -> int:
    rows = 0
    with open(out, "w", newline="") as file:
        writer = csv.writer(file)
        for names, t, signals, k in _rows(path):
            if rows == 0:
                joints = names or [f"joint{i + 1}" for i in range(signals["e"].size)]
                writer.writerow(["t", *(f"{name}_{joint}" for name in JOINT_SIGNALS for joint in joints), "k"])
            writer.writerow([repr(t), *(repr(float(v)) for name in JOINT_SIGNALS for v in signals[name]), repr(k)])
            rows += 1
    return rows
