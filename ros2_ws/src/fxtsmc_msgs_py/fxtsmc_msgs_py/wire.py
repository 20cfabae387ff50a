"""The loop's messages in their serialized (CDR) form, published and taken without Python
message objects.

A message whose strings and sequence lengths are fixed (joint names, a block layout, a
command's label length) has bytes that change from sample to sample only where its numbers
are. A `Template` lets rclpy serialize one such message with marker numbers, finds the markers,
and from then on packs new numbers between the constant bytes (encode), or reads them out of a
received message whose constant bytes are the template's (decode). The bytes are rclpy's own
apart from the alignment padding, which rclpy leaves unset and a template zeroes, and end
with the last field, as a publish of the message sends them (tests/test_wire.py). A received message of any other shape (other joint order, no effort,
another layout) is decoded the general way: deserialize_message and interface.py.

The encoders and decoders here check what interface.py checks (sizes, names, finite values)
and raise the same ValueErrors. Publishing bytes is invisible to subscribers: a bag, a plain
rclpy subscriber or `ros2 topic echo` receive the same message.
"""

from __future__ import annotations

import struct
from typing import Callable

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.vectors import float_list, joint_vector

STAMP = "stamp"  # a slot: builtin_interfaces/Time from integer ns (int32 sec, uint32 nanosec)
_NS = 1_000_000_000
_MAX_TEMPLATES = 64  # per cache; a stream repeats its shape


def doubles(n: int) -> tuple[str, int]:
    """A slot: a float64 sequence of n entries."""
    return ("d", n)


def text(n: int) -> tuple[str, int]:
    """A slot: a string of n ASCII characters."""
    return ("s", n)


MAX_SLOTS = 4096  # per template: slot k's marker holds k in 12 bits


def _marker(slot, k: int):
    """A value for slot k whose bytes are unlikely anywhere else in a message."""
    if slot == STAMP:
        return (0x5A5A0000 + k) * _NS + 0x3A5A0000 + k
    kind, n = slot
    if kind == "d":  # finite doubles (exponent 0x3F5) with distinct, irregular bit patterns
        return [struct.unpack("<d", bytes((0xA5, 0x3C, k & 0xFF, j, 0xC3, 0x96, 0x50 | k >> 8, 0x3F)))[0]
                for j in range(n)]
    return "\x7f" * n  # DEL characters


def _marker_bytes(slot, value) -> bytes:
    if slot == STAMP:
        return struct.pack("<iI", *divmod(value, _NS))
    kind, n = slot
    return struct.pack(f"<{n}d", *value) if kind == "d" else value.encode()


class Template:
    """The serialized bytes of `build(*values)` (one value per slot) for any values: the bytes
    of one marker message, with the slots' bytes replaced and its alignment padding zeroed.

    slots: STAMP (an int of ns), doubles(n) (n floats), text(n) (a str of n ASCII characters).
    Padding is skipped when decoding (rclpy leaves it unset), so a message matches the
    template when all its other bytes are the template's.
    """

    def __init__(self, build: Callable[..., object], slots: tuple) -> None:
        if len(slots) > MAX_SLOTS:
            raise ValueError(f"template: {len(slots)} slots, at most {MAX_SLOTS}")
        markers = [_marker(slot, k) for k, slot in enumerate(slots)]
        message = build(*markers)
        raw = serialize_message(message)
        padding = cdr_padding(message)
        if padding is None or len(raw) < padding[1]:
            raise ValueError(f"template: the CDR layout of {type(message).__name__} is not understood")
        # serialize_message sizes a message by its bound (rmw_fastrtps counts an empty float64
        # sequence as aligned to 8), so up to 7 unset bytes per such sequence may follow the last
        # field (decode accepts as many as the template's own message had, at least 7). A publish
        # of the message sends it without them, and so does a template (rosbags refuses them).
        serialized_raw, raw = raw, raw[:padding[1]]
        starts = {}  # raw offset -> slot index
        for k, (slot, marker) in enumerate(zip(slots, markers)):
            needle = _marker_bytes(slot, marker)
            offset = raw.find(needle)
            if not needle or offset < 0 or raw.find(needle, offset + 1) >= 0:
                raise ValueError(f"template: slot {slot} is not found exactly once")
            starts[offset] = k
        pad = set(padding[0])
        # the message as items in byte order: constant bytes, padding runs and slots
        self._items, fmt, at, constant = [], "<", 0, bytearray()
        while at < len(raw):
            if at in starts or at in pad:
                if constant:
                    self._items.append(bytes(constant))
                    fmt, constant = fmt + f"{len(constant)}s", bytearray()
                if at in pad:
                    fmt, at = fmt + "x", at + 1
                    continue
                k = starts[at]
                slot = slots[k]
                self._items.append(k)
                fmt += "iI" if slot == STAMP else f"{slot[1]}{slot[0]}"
                at += len(_marker_bytes(slot, markers[k]))
            else:
                constant.append(raw[at])
                at += 1
        if constant:
            self._items.append(bytes(constant))
            fmt += f"{len(constant)}s"
        self.slots, self.size = tuple(slots), len(raw)
        self._after = max(len(serialized_raw) - len(raw), 7)  # what serialize_message may add after the last field
        self._struct = struct.Struct(fmt)
        # where each constant and each slot's values are in the unpacked tuple
        self._constants, self._spans, i = [], [None] * len(slots), 0
        for item in self._items:
            if isinstance(item, bytes):
                self._constants.append((i, item))
                i += 1
            else:
                slot = slots[item]
                width = 2 if slot == STAMP else (slot[1] if slot[0] == "d" else 1)
                self._spans[item] = (i, i + width)
                i += width

    def encode(self, *values) -> bytes:
        """The message's bytes for these slot values (not checked: the callers check)."""
        args = []
        for item in self._items:
            if isinstance(item, bytes):
                args.append(item)
                continue
            slot, value = self.slots[item], values[item]
            if slot == STAMP:
                args.extend(divmod(value, _NS))
            elif slot[0] == "d":
                args.extend(value)
            else:
                args.append(value.encode())
        return self._struct.pack(*args)

    def decode(self, raw: bytes) -> list | None:
        """The slot values (a stamp as ns, a float sequence as a tuple, a text as bytes) of a
        message of this shape (serialize_message's bytes too, with what follows the last field);
        None when `raw` is not one."""
        if not 0 <= len(raw) - self.size <= self._after:
            return None
        values = self._struct.unpack_from(raw)
        if any(values[i] != constant for i, constant in self._constants):
            return None
        return [values[a] * _NS + values[a + 1] if slot == STAMP else
                (values[a:b] if slot[0] == "d" else values[a])
                for slot, (a, b) in zip(self.slots, self._spans)]


_PRIMITIVE_SIZES = {"boolean": 1, "octet": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2,
                    "uint16": 2, "int32": 4, "uint32": 4, "float": 4, "int64": 8, "uint64": 8, "double": 8}


def cdr_padding(message) -> tuple[list[int], int] | None:
    """(offsets of the alignment padding bytes, total size) of `message` serialized as CDR
    (XCDR1: each primitive aligned to its size, counted after the 4-byte encapsulation header);
    None for a field type it does not know (wide strings, ...)."""
    padding, at = [], 4

    def align(size: int) -> None:
        nonlocal at
        while (at - 4) % size:
            padding.append(at)
            at += 1

    def field(kind: str, value) -> bool:
        nonlocal at
        if kind in _PRIMITIVE_SIZES:
            align(_PRIMITIVE_SIZES[kind])
            at += _PRIMITIVE_SIZES[kind]
        elif kind == "string" or kind.startswith("string<"):
            align(4)
            at += 4 + len(value.encode()) + 1
        elif kind.startswith("sequence<") or kind.endswith("]"):
            inner = kind[9:-1].split(",")[0] if kind.startswith("sequence<") else kind[:kind.index("[")]
            if kind.startswith("sequence<"):
                align(4)
                at += 4
            if inner in _PRIMITIVE_SIZES:
                if len(value):
                    align(_PRIMITIVE_SIZES[inner])
                at += _PRIMITIVE_SIZES[inner] * len(value)
            else:
                return all(field(inner, element) for element in value)
        elif "/" in kind:  # a nested message
            return all(field(k, getattr(value, name)) for name, k in value.get_fields_and_field_types().items())
        else:
            return False
        return True

    known = all(field(kind, getattr(message, name)) for name, kind in message.get_fields_and_field_types().items())
    return (padding, at) if known else None


def serialized(message) -> bytes:
    """serialize_message's bytes with the alignment padding zeroed and nothing after the last
    field, as a Template's: the same message gives the same bytes (a bag is reproducible), and
    readers that refuse trailing bytes (rosbags) read it."""
    raw = bytearray(serialize_message(message))
    padding, size = cdr_padding(message)
    for at in padding:
        raw[at] = 0
    return bytes(raw[:size])


class _Cache(dict):
    """Templates by shape, built on first use; cleared when a stream of shapes overflows it."""

    def __init__(self, make: Callable[..., Template]) -> None:
        super().__init__()
        self._make = make

    def __missing__(self, key) -> Template:
        if len(self) >= _MAX_TEMPLATES:
            self.clear()
        template = self[key] = self._make(*key)
        return template


def _array(name: str, values: tuple, n: int) -> np.ndarray:
    """Decoded floats (always n of them) as an (n,) array; joint_vector's ValueError when one
    is not finite (one `sum` tells)."""
    total = sum(values)
    if total - total != 0.0:
        joint_vector(name, values, n)
    return np.array(values)


# ---------------------------------------------------------------- /clock

_CLOCK = Template(fx.clock_msg, (STAMP,))


def clock_bytes(t_ns: int) -> bytes:
    return _CLOCK.encode(t_ns)


def clock_ns(raw: bytes) -> int:
    """The sim time (ns) of a serialized Clock."""
    values = _CLOCK.decode(raw)
    return values[0] if values is not None else fx.ns_from_stamp(deserialize_message(raw, Clock).clock)


# ---------------------------------------------------------------- /joint_states, /reference


class _StampedJointArrays:
    """A message of three float64 arrays in joint order and a stamp (JointState, a one-point
    JointTrajectory): its templates by joint names, its checks and its general decoder."""

    def __init__(self, build_msg, fields: tuple, decoded_fields: tuple, msg_type, from_msg, sample) -> None:
        self._fields, self._decoded_fields = fields, decoded_fields  # field names in errors
        self._msg_type, self._from_msg, self._sample = msg_type, from_msg, sample
        self._templates = _Cache(lambda joints: Template(
            lambda a, b, c, t_ns: build_msg(joints, a, b, c, t_ns), (*[doubles(len(joints))] * 3, STAMP)))

    def encode(self, joints, a, b, c, t_ns: int) -> bytes:
        n = len(joints)
        if t_ns < 0:
            fx.stamp_from_ns(t_ns)  # its ValueError
        return self._templates[(tuple(joints),)].encode(
            *[float_list(name, values, n) for name, values in zip(self._fields, (a, b, c))], t_ns)

    def decode(self, raw: bytes, joints: tuple[str, ...]):
        sample = self.decode_template(raw, joints)
        if sample is None:  # another shape: names in another order, no effort, ...
            return self._from_msg(deserialize_message(raw, self._msg_type), joints)
        return sample

    def decode_template(self, raw: bytes, joints: tuple[str, ...]):
        """The sample of a message of the template's shape; None for any other shape."""
        values = self._templates[(tuple(joints),)].decode(raw)
        if values is None:
            return None
        n = len(joints)
        return self._sample(values[3], *[_array(name, x, n) for name, x in zip(self._decoded_fields, values[:3])])


_JOINT_STATES = _StampedJointArrays(
    fx.joint_state_msg, ("position", "velocity", "effort"),
    ("joint_states.position", "joint_states.velocity", "joint_states.effort"),
    JointState, fx.joint_state_from_msg, fx.JointStateSample)
_REFERENCE_FIELDS = ("reference.positions", "reference.velocities", "reference.accelerations")
_REFERENCES = _StampedJointArrays(fx.reference_msg, _REFERENCE_FIELDS, _REFERENCE_FIELDS, JointTrajectory,
                                  fx.reference_from_msg, fx.ReferenceMsgSample)


def joint_state_bytes(joints: tuple[str, ...], q, q_dot, effort, t_ns: int) -> bytes:
    """fx.joint_state_msg(joints, q, q_dot, effort, t_ns), serialized."""
    return _JOINT_STATES.encode(joints, q, q_dot, effort, t_ns)


def joint_state_from_bytes(raw: bytes, joints: tuple[str, ...]) -> fx.JointStateSample:
    """fx.joint_state_from_msg of a serialized JointState."""
    return _JOINT_STATES.decode(raw, joints)


def reference_bytes(joints: tuple[str, ...], q_d, q_dot_d, q_ddot_d, t_ns: int) -> bytes:
    """fx.reference_msg(joints, q_d, q_dot_d, q_ddot_d, t_ns), serialized."""
    return _REFERENCES.encode(joints, q_d, q_dot_d, q_ddot_d, t_ns)


def reference_from_bytes(raw: bytes, joints: tuple[str, ...]) -> fx.ReferenceMsgSample:
    """fx.reference_from_msg of a serialized JointTrajectory."""
    return _REFERENCES.decode(raw, joints)


def _window_template(joints: tuple[str, ...], m: int) -> Template:
    """A window of m points (m > 1) with accelerations: slots stamp, q, q̇, q̈ of each point, then
    the time_from_start (ns) of the second point on."""
    def build(stamp_ns, *values):
        rows, offsets = values[:3 * m], [0, *values[3 * m:]]
        return fx.reference_window_msg(joints, [stamp_ns + offset for offset in offsets],
                                       rows[0::3], rows[1::3], rows[2::3])

    return Template(build, (STAMP, *[doubles(len(joints))] * (3 * m), *[STAMP] * (m - 1)))


_WINDOWS = _Cache(_window_template)
MAX_TEMPLATE_POINTS = (MAX_SLOTS + 1) // 4  # longer windows are encoded and decoded the general way


def reference_window_bytes(joints: tuple[str, ...], t_ns, q_d, q_dot_d, q_ddot_d) -> bytes:
    """fx.reference_window_msg(joints, t_ns, q_d, q_dot_d, q_ddot_d), serialized (padding
    zeroed, nothing after the last field)."""
    m = len(t_ns)
    if m == 1:
        return reference_bytes(joints, q_d[0], q_dot_d[0], q_ddot_d[0], t_ns[0])
    q_d, q_dot_d, q_ddot_d = (np.asarray(x, dtype=float) for x in (q_d, q_dot_d, q_ddot_d))
    if m > MAX_TEMPLATE_POINTS or not all(x.shape == (m, len(joints)) and np.isfinite(x).all()
                                          for x in (q_d, q_dot_d, q_ddot_d)) or t_ns[0] < 0:
        return serialized(fx.reference_window_msg(joints, t_ns, q_d, q_dot_d, q_ddot_d))  # or its ValueError
    rows = [row for point in zip(q_d.tolist(), q_dot_d.tolist(), q_ddot_d.tolist()) for row in point]
    return _WINDOWS[(tuple(joints), m)].encode(t_ns[0], *rows, *[t - t_ns[0] for t in t_ns[1:]])


def reference_window_from_bytes(raw: bytes, joints: tuple[str, ...]) -> fx.ReferenceWindow:
    """fx.reference_window_from_msg of a serialized JointTrajectory (one point or many)."""
    point = _REFERENCES.decode_template(raw, joints)  # one point, our joint order: the fast path
    if point is not None:
        return fx.ReferenceWindow([point.t_ns], point.q_d[None], point.q_dot_d[None], point.q_ddot_d[None])
    m = _points_in_window(raw, joints)
    values = _WINDOWS[(tuple(joints), m)].decode(raw) if 1 < m <= MAX_TEMPLATE_POINTS else None
    if values is None:  # another shape: names in another order, no accelerations, ...
        return fx.reference_window_from_msg(deserialize_message(raw, JointTrajectory), joints)
    stamp, rows = values[0], values[1:1 + 3 * m]
    t_ns = [stamp, *[stamp + offset for offset in values[1 + 3 * m:]]]
    arrays = [np.array(rows[i::3]) for i in range(3)]
    if any(b <= a for a, b in zip(t_ns, t_ns[1:])) or not all(np.isfinite(x).all() for x in arrays):
        return fx.reference_window_from_msg(deserialize_message(raw, JointTrajectory), joints)  # its ValueError
    return fx.ReferenceWindow(t_ns, *arrays)


def _points_in_window(raw: bytes, joints: tuple[str, ...]) -> int:
    """The point count of a serialized JointTrajectory with an empty frame_id and these joint
    names (where our windows have it); 0 for any other message."""
    if raw[12:17] != b"\x01\x00\x00\x00\x00":  # after encapsulation and stamp: frame_id "" (its NUL)
        return 0
    at = 20  # aligned to 4
    if len(raw) < at + 4 or struct.unpack_from("<I", raw, at)[0] != len(joints):
        return 0
    at += 4
    for joint in joints:
        name = joint.encode() + b"\x00"
        if struct.unpack_from("<I", raw, at)[0] != len(name) or raw[at + 4:at + 4 + len(name)] != name:
            return 0
        at += 4 + len(name)
        at += -(at - 4) % 4
    return struct.unpack_from("<I", raw, at)[0] if len(raw) >= at + 4 else 0


# ---------------------------------------------------------------- /effort_controller/commands


def _command_template(n: int, label_length: int) -> Template:
    def build(tau, label):
        msg = fx.command_msg(tau)
        msg.layout.dim[0].label = label
        return msg

    return Template(build, (doubles(n), text(label_length)))


_COMMANDS = _Cache(_command_template)
_ONE_DIM = struct.pack("<I", 1)


def command_bytes(tau, answers_ns: int | None = None) -> bytes:
    """fx.command_msg(tau, answers_ns), serialized."""
    values = float_list("command", tau)
    label = fx.command_label(answers_ns)
    return _COMMANDS[(len(values), len(label))].encode(values, label)


def command_from_bytes(raw: bytes, n: int) -> tuple[np.ndarray, int | None]:
    """fx.command_from_msg of a serialized Float64MultiArray."""
    values = None
    if raw[4:8] == _ONE_DIM and len(raw) >= 12:  # one dim: its label's length (with its NUL) next
        label_length = struct.unpack_from("<I", raw, 8)[0] - 1
        if 0 < label_length <= 64:
            values = _COMMANDS[(n, label_length)].decode(raw)
    if values is None:
        return fx.command_from_msg(deserialize_message(raw, Float64MultiArray), n)
    tau, label = values
    return _array("command", tau, n), fx.answers_ns_from_label(label.decode())


# ---------------------------------------------------------------- blocks (diagnostics, τ_p)


def _blocks_template(labels_sizes: tuple) -> Template:
    return Template(lambda data: fx.blocks_msg_from_data(labels_sizes, data),
                    (doubles(sum(size for _, size in labels_sizes)),))


_BLOCKS = _Cache(_blocks_template)


def blocks_bytes(blocks: dict) -> bytes:
    """fx.blocks_msg(blocks), serialized."""
    labels_sizes, data = fx.blocks_data(blocks)
    return _BLOCKS[(labels_sizes,)].encode(data)


def _keys(labels_sizes: tuple) -> tuple:
    """((key, name or None, start, end), ...) of a block layout (fx.split_label)."""
    keys, start = [], 0
    for label, size in labels_sizes:
        keys.append((*fx.split_label(label, size), start, start + size))
        start += size
    return tuple(keys)


_KEYS = _Cache(_keys)


def _decode_blocks_template(raw: bytes, expected: tuple) -> dict | None:
    """fx.decode_blocks of `raw` when it has the layout `expected`, else None."""
    values = _BLOCKS[(expected,)].decode(raw)
    if values is None:
        return None
    data = np.array(values[0])
    return {key: data[start:end] if name is None else name for key, name, start, end in _KEYS[(expected,)]}


def decode_blocks_bytes(raw: bytes, expected: tuple) -> dict[str, np.ndarray | str]:
    """fx.decode_blocks of a serialized Float64MultiArray; `expected` is the (label, size)
    layout to look for first (any other layout is decoded the general way)."""
    blocks = _decode_blocks_template(raw, expected)
    return fx.decode_blocks(deserialize_message(raw, Float64MultiArray)) if blocks is None else blocks


def blocks_layout(blocks: dict) -> tuple:
    """The (label, size) layout of decoded blocks (a name as its named block)."""
    return tuple((fx.named_label(key, value), 0) if type(value) is str else (key, len(value))
                 for key, value in blocks.items())


class BlocksDecoder:
    """decode_blocks_bytes for a stream whose layout may change (the diagnostics' law and
    switching names change when the controller's parameters do): it expects the layout of the
    last message it decoded, so a change costs one general decode."""

    def __init__(self, expected: tuple = ()) -> None:
        self.expected = expected

    def __call__(self, raw: bytes) -> dict[str, np.ndarray | str]:
        blocks = _decode_blocks_template(raw, self.expected)
        if blocks is None:
            blocks = fx.decode_blocks(deserialize_message(raw, Float64MultiArray))
            self.expected = blocks_layout(blocks)
        return blocks


def diagnostics_bytes(**blocks) -> bytes:
    """fx.diagnostics_msg(**blocks), serialized: straight into the template of its layout when
    the blocks are the controller's (joint blocks of one size n, scalars, names), else the
    general way (and its ValueError)."""
    e, law, switching = blocks.get("e"), blocks.get("law"), blocks.get("switching")
    if len(blocks) == len(fx.DIAGNOSTIC_BLOCKS) and type(law) is str and type(switching) is str and e is not None:
        n, data = len(e), []
        try:
            for label in fx.DIAGNOSTIC_BLOCKS:
                value = blocks[label]
                if label in fx.DIAGNOSTIC_JOINT_BLOCKS:
                    if len(value) != n:
                        break
                    data.extend(value.tolist() if type(value) is np.ndarray else value)
                elif label not in fx.DIAGNOSTIC_NAMED_BLOCKS:
                    data.append(float(value))
            else:
                return _DIAGNOSTICS[(n, law, switching)].encode(data)
        except (KeyError, TypeError, ValueError):
            pass  # not the controller's blocks: the general way says what is wrong
    return blocks_bytes(fx.diagnostics_blocks(**blocks))


_DIAGNOSTICS = _Cache(lambda n, law, switching: _BLOCKS[(diagnostics_layout(n, law, switching),)])


def diagnostics_layout(n_joints: int, law: str, switching: str) -> tuple:
    """The (label, size) layout of the diagnostics of an n-joint controller running `law`
    with `switching` (their names are in the labels: one layout, one template, per pair)."""
    names = {"law": law, "switching": switching}
    return tuple((fx.named_label(label, names[label]), 0) if label in names else
                 (label, n_joints if label in fx.DIAGNOSTIC_JOINT_BLOCKS else 1) for label in fx.DIAGNOSTIC_BLOCKS)


def perturbation_bytes(t_ns, tau_p) -> bytes:
    """A /perturbation window (fx.perturbation_blocks: times t_ns, one τ_p row each), serialized."""
    return blocks_bytes(fx.perturbation_blocks(t_ns, tau_p))
