"""Serialized messages (fxtsmc_msgs_py.wire) against rclpy's serializer and interface.py's
decoders: the same messages, the same values, the same refusals (no ROS graph)."""

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_robots.iiwa7 import IIWA7_JOINT_NAMES
from fxtsmc_robots.arm3 import ARM3_JOINT_NAMES

# 0, a nanosecond, the last of a second, 10 s, a day: seconds and nanoseconds of every width
STAMPS_NS = (0, 1, 999_999_999, 10_000_000_000, 86_400_123_456_789)
JOINT_SETS = (ARM3_JOINT_NAMES, IIWA7_JOINT_NAMES)
# law and switching names of every length class, as the controller may switch between them live
NAME_PAIRS = (("fxtsmc", "explicit"), ("ntsm", "implicit"), ("boundary_layer_smc", "boundary_layer"),
              ("computed_torque", "explicit"))


def rclpy_bytes_with_zero_padding(msg) -> bytes:
    """rclpy's serialization of msg up to its last field, as a publish of msg sends it
    (tests/test_bag_readers.py), its alignment padding (left unset by rclpy) zeroed."""
    padding, end = wire.cdr_padding(msg)
    raw = bytearray(serialize_message(msg)[:end])
    for offset in padding:
        raw[offset] = 0
    return bytes(raw)


def assert_same_message(raw: bytes, msg) -> None:
    assert deserialize_message(raw, type(msg)) == msg
    assert raw == rclpy_bytes_with_zero_padding(msg)


def samples(n: int, count: int = 5):
    rng = np.random.default_rng(n)  # seeded: the same values every run
    for t_ns in STAMPS_NS[:count]:
        yield t_ns, *rng.normal(scale=10.0, size=(3, n))


@pytest.mark.parametrize("joints", JOINT_SETS)
def test_encoders_give_rclpys_bytes(joints):
    n = len(joints)
    for t_ns, a, b, c in samples(n):
        assert_same_message(wire.joint_state_bytes(joints, a, b, c, t_ns), fx.joint_state_msg(joints, a, b, c, t_ns))
        assert_same_message(wire.reference_bytes(joints, a, b, c, t_ns), fx.reference_msg(joints, a, b, c, t_ns))
        assert_same_message(wire.command_bytes(a, answers_ns=t_ns), fx.command_msg(a, answers_ns=t_ns))
        assert_same_message(wire.command_bytes(a), fx.command_msg(a))
        assert_same_message(wire.perturbation_bytes([t_ns], [a]), fx.perturbation_msg(a, t_ns))
        window = [t_ns, t_ns + 1_000_000]
        assert_same_message(wire.perturbation_bytes(window, [a, b]),
                            fx.blocks_msg(fx.perturbation_blocks(window, [a, b])))
        assert_same_message(wire.reference_window_bytes(joints, window, [a, b], [b, c], [c, a]),
                            fx.reference_window_msg(joints, window, [a, b], [b, c], [c, a]))
        assert_same_message(wire.clock_bytes(t_ns), fx.clock_msg(t_ns))
        for law, switching in NAME_PAIRS:  # one template per pair: the names are in the labels
            diagnostics = dict(
                t=t_ns / 1e9, e=a, e_dot=b, s=c, tau=a, k=math.inf, theorem_ok=1.0, law=law, switching=switching,
                commands=t_ns % 977, bad_joint_states=1, bad_references=0, unreferenced_states=2, gain_updates=3)
            raw = wire.diagnostics_bytes(**diagnostics)
            message = deserialize_message(raw, Float64MultiArray)
            assert message.layout == fx.diagnostics_msg(**diagnostics).layout
            assert message.layout.dim[7].label == f"law={law}" and message.layout.dim[8].label == f"switching={switching}"
            assert message.data.tobytes() == fx.diagnostics_msg(**diagnostics).data.tobytes()  # inf, bit for bit
            assert raw == rclpy_bytes_with_zero_padding(fx.diagnostics_msg(**diagnostics))


def test_cdr_padding_is_where_rclpy_leaves_bytes_unset():
    # The unset bytes of rclpy's serialization: after a string, before an aligned field. A
    # one-point reference also ends with 4 (its empty effort counted as 8-aligned).
    msg = fx.reference_msg(("a", "bc", "def"), [1.0] * 3, [2.0] * 3, [3.0] * 3, 5)
    padding, end = wire.cdr_padding(msg)
    assert len(serialize_message(msg)) - end == 4
    joint_state = fx.joint_state_msg(("a", "bc", "def"), [1.0] * 3, [2.0] * 3, [3.0] * 3, 5)
    # "": 4 + 1 bytes at 12 -> 3 pad; "a": 4 + 2 -> 2 pad; "bc" 4 + 3 -> 1; "def" 4 + 4 -> 0
    assert wire.cdr_padding(joint_state)[0][:6] == [17, 18, 19, 30, 31, 39]
    assert wire.cdr_padding(joint_state)[1] == len(serialize_message(joint_state))


@pytest.mark.parametrize("joints", JOINT_SETS)
def test_decoders_give_interfaces_values_from_either_serializer(joints):
    n = len(joints)
    for t_ns, a, b, c in samples(n):
        message = fx.joint_state_msg(joints, a, b, c, t_ns)
        expected = fx.joint_state_from_msg(message, joints)
        for raw in (wire.joint_state_bytes(joints, a, b, c, t_ns), serialize_message(message)):
            assert wire._JOINT_STATES._templates[(joints,)].decode(raw) is not None  # the template's shape
            got = wire.joint_state_from_bytes(raw, joints)
            assert got.t_ns == expected.t_ns and all(np.array_equal(x, y) for x, y in zip(got[1:], expected[1:]))
        reference = fx.reference_msg(joints, a, b, c, t_ns)
        expected = fx.reference_from_msg(reference, joints)
        got = wire.reference_from_bytes(serialize_message(reference), joints)
        assert got.t_ns == expected.t_ns and all(np.array_equal(x, y) for x, y in zip(got[1:], expected[1:]))
        for window in (reference, fx.reference_window_msg(joints, [t_ns, t_ns + 7], [a, b], [b, c], [c, a])):
            expected = fx.reference_window_from_msg(window, joints)  # one point (the fast path) or two
            got = wire.reference_window_from_bytes(serialize_message(window), joints)
            assert got.t_ns == expected.t_ns and all(np.array_equal(x, y) for x, y in zip(got[1:], expected[1:]))
        tau, answers_ns = wire.command_from_bytes(serialize_message(fx.command_msg(a, answers_ns=t_ns)), n)
        assert np.array_equal(tau, a) and answers_ns == t_ns
        assert wire.clock_ns(serialize_message(fx.clock_msg(t_ns))) == t_ns
        for law, switching in NAME_PAIRS:
            layout = wire.diagnostics_layout(n, law, switching)
            diagnostics = fx.diagnostics_msg(t=t_ns / 1e9, e=a, e_dot=b, s=c, tau=a, k=math.nan, theorem_ok=0.0,
                                             law=law, switching=switching, commands=5, bad_joint_states=0,
                                             bad_references=0, unreferenced_states=0, gain_updates=0)
            raw = serialize_message(diagnostics)
            assert wire._BLOCKS[(layout,)].decode(raw) is not None  # the template's shape
            got, expected = wire.decode_blocks_bytes(raw, layout), fx.decode_blocks(diagnostics)
            assert list(got) == list(expected) and got["law"] == law and got["switching"] == switching
            assert all(got[k] == expected[k] if type(got[k]) is str else got[k].tobytes() == expected[k].tobytes()
                       for k in got)  # NaN too


def test_a_stream_decoder_follows_a_change_of_law():
    """The bring-up's monitor decodes the diagnostics with the layout of the last message: a
    law set at run time changes the labels, costs one general decode, then the fast path again."""
    decode = wire.BlocksDecoder(wire.diagnostics_layout(3, "fxtsmc", "explicit"))
    for step, (law, switching) in enumerate([NAME_PAIRS[0], NAME_PAIRS[0], NAME_PAIRS[1], NAME_PAIRS[1]]):
        raw = wire.diagnostics_bytes(t=step * 1e-3, e=[1.0] * 3, e_dot=[2.0] * 3, s=[3.0] * 3, tau=[4.0] * 3, k=5.0,
                                     theorem_ok=1.0, law=law, switching=switching, commands=step,
                                     bad_joint_states=0, bad_references=0, unreferenced_states=0, gain_updates=0)
        blocks = decode(raw)
        assert fx.diagnostics_names(blocks) == {"law": law, "switching": switching}
        assert blocks["commands"].tolist() == [float(step)]
        assert decode.expected == wire.diagnostics_layout(3, law, switching)


def test_other_shapes_are_decoded_the_general_way():
    joints = ARM3_JOINT_NAMES
    reordered = fx.joint_state_msg(joints[::-1], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0], 3)
    assert wire.joint_state_from_bytes(serialize_message(reordered), joints).q.tolist() == [3.0, 2.0, 1.0]
    no_effort = JointState(name=list(joints), position=[0.0] * 3, velocity=[1.0] * 3)
    assert wire.joint_state_from_bytes(serialize_message(no_effort), joints).effort is None
    # What ros2_control (or `ros2 topic pub`) sends: data only, no layout.
    tau, answers_ns = wire.command_from_bytes(serialize_message(Float64MultiArray(data=[1.0, 2.0, 3.0])), 3)
    assert tau.tolist() == [1.0, 2.0, 3.0] and answers_ns is None
    other = fx.blocks_msg({"t": 1.0, "x": [2.0, 3.0]})
    assert {k: v.tolist() for k, v in wire.decode_blocks_bytes(serialize_message(other),
                                                                wire.diagnostics_layout(3, "fxtsmc", "explicit")).items()} == \
        {"t": [1.0], "x": [2.0, 3.0]}
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 2, 5
    assert wire.clock_ns(serialize_message(clock)) == 2_000_000_005
    assert wire.reference_from_bytes(serialize_message(fx.reference_msg(
        joints[::-1], [1.0, 2.0, 3.0], [0.0] * 3, [0.0] * 3, 0)), joints).q_d.tolist() == [3.0, 2.0, 1.0]


@pytest.mark.parametrize("field, value, match", [
    ("position", [0.0, math.nan, 0.0], "position: every entry must be finite"),
    ("velocity", [0.0, 0.0], "velocity: expected shape \\(3,\\)"),
    ("effort", [0.0, math.inf, 0.0], "effort: every entry must be finite"),
])
def test_bad_joint_states_are_refused_as_interface_refuses_them(field, value, match):
    joints = ARM3_JOINT_NAMES
    arrays = {"position": [0.0] * 3, "velocity": [0.0] * 3, "effort": [0.0] * 3, field: value}
    with pytest.raises(ValueError, match=match):
        wire.joint_state_bytes(joints, arrays["position"], arrays["velocity"], arrays["effort"], 0)
    message = fx.joint_state_msg(joints, [0.0] * 3, [0.0] * 3, [0.0] * 3, 0)
    setattr(message, field, value)
    with pytest.raises(ValueError, match=match):
        wire.joint_state_from_bytes(serialize_message(message), joints)


def test_bad_commands_and_stamps_are_refused():
    with pytest.raises(ValueError, match="command: every entry must be finite"):
        wire.command_bytes([1.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="command: must be a flat list"):
        wire.command_bytes(3.0)
    with pytest.raises(ValueError, match="command: every entry must be finite"):
        wire.command_from_bytes(serialize_message(Float64MultiArray(data=[1.0, math.nan, 0.0])), 3)
    with pytest.raises(ValueError, match="command: expected shape \\(3,\\)"):
        wire.command_from_bytes(wire.command_bytes([1.0, 2.0]), 3)
    unreadable = fx.command_msg([1.0, 2.0, 3.0])
    unreadable.layout.dim[0].label = "effort@t_ns=soon"
    with pytest.raises(ValueError, match="unreadable label"):
        wire.command_from_bytes(serialize_message(unreadable), 3)
    with pytest.raises(ValueError, match="stamp"):
        wire.joint_state_bytes(ARM3_JOINT_NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3, -1)
    with pytest.raises(ValueError, match="diagnostics: expected blocks"):
        wire.diagnostics_bytes(t=0.0, e=[0.0] * 3)
    with pytest.raises(ValueError, match="tau_p: every entry must be finite"):
        wire.perturbation_bytes([0], [[0.0, math.nan, 0.0]])
    with pytest.raises(ValueError, match="reference.velocities: every entry must be finite"):
        wire.reference_bytes(ARM3_JOINT_NAMES, [0.0] * 3, [math.inf, 0.0, 0.0], [0.0] * 3, 0)


def test_a_template_refuses_a_slot_it_cannot_find():
    # A slot whose marker the message does not carry (the builder ignores it).
    with pytest.raises(ValueError, match="not found exactly once"):
        wire.Template(lambda tau, label: fx.command_msg(tau), (wire.doubles(3), wire.text(12)))


def test_decoders_skip_messages_of_another_type_or_size():
    template = wire._JOINT_STATES._templates[(ARM3_JOINT_NAMES,)]
    assert template.decode(b"") is None
    assert template.decode(serialize_message(fx.reference_msg(ARM3_JOINT_NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3,
                                                              0))) is None
    assert isinstance(deserialize_message(wire.reference_bytes(ARM3_JOINT_NAMES, [0.0] * 3, [0.0] * 3, [0.0] * 3, 0),
                                          JointTrajectory), JointTrajectory)
