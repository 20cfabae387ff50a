"""The interface: message <-> numpy conversion round trips and its refusals (no ROS graph)."""

import math

import numpy as np
import pytest
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fxtsmc_msgs_py import interface as fx

JOINTS = ("joint1", "joint2", "joint3")


def test_stamps_are_integer_nanoseconds():
    stamp = fx.stamp_from_ns(12_345_678_901)
    assert (stamp.sec, stamp.nanosec) == (12, 345_678_901)
    assert fx.ns_from_stamp(stamp) == 12_345_678_901
    assert fx.time_to_ns(0.3) == 300_000_000
    assert fx.ns_from_stamp(fx.clock_msg(7).clock) == 7
    with pytest.raises(ValueError, match="stamp"):
        fx.stamp_from_ns(-1)


def test_joint_state_round_trip_is_exact_and_reorders_by_name():
    q, q_dot, tau = np.array([0.1, -0.2, 1.5]), np.array([1e-17, 2.0, -3.0]), np.array([1.0, 2.0, 3.0])
    msg = fx.joint_state_msg(JOINTS, q, q_dot, tau, 1_000_000)
    sample = fx.joint_state_from_msg(msg, JOINTS)
    assert sample.t_ns == 1_000_000
    assert np.array_equal(sample.q, q) and np.array_equal(sample.q_dot, q_dot)
    assert np.array_equal(sample.effort, tau)
    reordered = fx.joint_state_from_msg(msg, ("joint3", "joint1", "joint2"))
    assert np.array_equal(reordered.q, q[[2, 0, 1]])


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(name=["joint1", "joint2", "wrist"]), "unknown: \\['wrist'\\]"),
        (dict(name=["joint1", "joint2"]), "missing: \\['joint3'\\]"),
        (dict(name=["joint1", "joint1", "joint3"]), "once"),
        (dict(position=[0.0, math.nan, 0.0]), "position: every entry must be finite"),
        (dict(velocity=[0.0, 0.0]), "velocity: expected shape \\(3,\\)"),
        (dict(effort=[0.0, math.inf, 0.0]), "effort: every entry must be finite"),
    ],
)
def test_bad_joint_states_are_refused_with_the_field(change, match):
    msg = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), 0)
    for field, value in change.items():
        setattr(msg, field, value)
    with pytest.raises(ValueError, match=match):
        fx.joint_state_from_msg(msg, JOINTS)


def test_joint_state_without_effort_is_accepted():
    msg = JointState(name=list(JOINTS), position=[0.0] * 3, velocity=[0.0] * 3)
    assert fx.joint_state_from_msg(msg, JOINTS).effort is None


def test_command_carries_the_stamp_it_answers():
    msg = fx.command_msg([1.0, -2.0, 3.0], answers_ns=42)
    assert msg.layout.dim[0].label == "effort@t_ns=42" and msg.layout.dim[0].size == 3
    tau, answers_ns = fx.command_from_msg(msg, 3)
    assert tau.tolist() == [1.0, -2.0, 3.0] and answers_ns == 42
    # What ros2_control (or `ros2 topic pub`) sends: data only.
    assert fx.command_from_msg(Float64MultiArray(data=[0.0, 0.0, 0.0]), 3)[1] is None


@pytest.mark.parametrize("data, match", [([1.0, 2.0], "expected shape \\(3,\\)"),
                                         ([1.0, math.nan, 0.0], "finite")])
def test_bad_commands_are_refused(data, match):
    with pytest.raises(ValueError, match=match):
        fx.command_from_msg(Float64MultiArray(data=data), 3)


def test_reference_round_trip():
    msg = fx.reference_msg(JOINTS, [0.1, 0.2, 0.3], [1.0, 2.0, 3.0], [-1.0, -2.0, -3.0], 5)
    assert len(msg.points) == 1 and msg.joint_names == list(JOINTS)
    sample = fx.reference_from_msg(msg, ("joint2", "joint1", "joint3"))
    assert sample.t_ns == 5
    assert sample.q_d.tolist() == [0.2, 0.1, 0.3] and sample.q_ddot_d.tolist() == [-2.0, -1.0, -3.0]
    msg.points.append(msg.points[0])
    with pytest.raises(ValueError, match="exactly one point"):
        fx.reference_from_msg(msg, JOINTS)


def test_reference_window_round_trip():
    """A window: the stamp of its first point, time_from_start of each after it; read back in
    another joint order; accelerations only when every point has them."""
    t_ns = [2_000_000_000, 2_001_000_000, 3_500_000_007]
    q = np.arange(9.0).reshape(3, 3)
    msg = fx.reference_window_msg(JOINTS, t_ns, q, q + 10.0, q + 20.0)
    assert fx.ns_from_stamp(msg.header.stamp) == t_ns[0]
    assert [(p.time_from_start.sec, p.time_from_start.nanosec) for p in msg.points] == [(0, 0), (0, 1_000_000),
                                                                                       (1, 500_000_007)]
    window = fx.reference_window_from_msg(msg, ("joint3", "joint1", "joint2"))
    assert window.t_ns == t_ns
    assert window.q_d.tolist() == q[:, [2, 0, 1]].tolist() and window.q_ddot_d.tolist() == (q + 20.0)[:, [2, 0, 1]].tolist()
    msg.points[1].accelerations = []
    assert fx.reference_window_from_msg(msg, JOINTS).q_ddot_d is None


@pytest.mark.parametrize("spoil, match", [
    (lambda m: m.points.clear(), "expected 1 to 100000 points, got 0"),
    (lambda m: setattr(m.points[1], "time_from_start", m.points[0].time_from_start), "increase strictly"),
    (lambda m: setattr(m.points[1], "positions", [0.0, math.nan, 0.0]), "reference.positions: every entry must be finite"),
    (lambda m: setattr(m.points[0], "velocities", [0.0, 0.0]), "reference.velocities"),
    (lambda m: setattr(m, "joint_names", ["joint1", "joint2", "elbow"]), "unknown: \\['elbow'\\]"),
])
def test_bad_reference_windows_are_refused_with_the_reason(spoil, match):
    msg = fx.reference_window_msg(JOINTS, [0, 1_000_000], np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    spoil(msg)
    with pytest.raises(ValueError, match=match):
        fx.reference_window_from_msg(msg, JOINTS)


def test_diagnostics_are_self_describing():
    blocks = dict(t=0.001, e=[1.0, 2.0, 3.0], e_dot=[4.0, 5.0, 6.0], s=[7.0, 8.0, 9.0],
                  tau=[-1.0, -2.0, -3.0], k=2.5, theorem_ok=1.0, law="ntsm", switching="implicit", commands=1.0,
                  bad_joint_states=0.0, bad_references=0.0, unreferenced_states=0.0, gain_updates=0.0)
    msg = fx.diagnostics_msg(**blocks)
    # law and switching by name, in the label (a block of no entries), never by position
    assert [dim.label for dim in msg.layout.dim] == [
        {"law": "law=ntsm", "switching": "switching=implicit"}.get(label, label) for label in fx.DIAGNOSTIC_BLOCKS]
    assert [dim.size for dim in msg.layout.dim] == [1, 3, 3, 3, 3, 1, 1, 0, 0, 1, 1, 1, 1, 1]
    assert len(msg.data) == 20  # t, 4 × 3 joint entries, k, theorem_ok and the 5 counters
    decoded = fx.decode_blocks(msg)
    assert list(decoded) == list(fx.DIAGNOSTIC_BLOCKS)
    for label, value in blocks.items():
        if label in fx.DIAGNOSTIC_NAMED_BLOCKS:
            assert decoded[label] == value
        else:
            assert decoded[label].tolist() == np.atleast_1d(value).tolist()
    assert fx.diagnostics_names(decoded) == {"law": "ntsm", "switching": "implicit"}
    with pytest.raises(ValueError, match="expected blocks"):
        fx.diagnostics_msg(t=0.0)
    with pytest.raises(ValueError, match="law and switching are names"):
        fx.diagnostics_msg(**dict(blocks, law=3.0))
    msg.data = msg.data[:-1]
    with pytest.raises(ValueError, match="do not add up"):
        fx.decode_blocks(msg)


def test_named_blocks_are_read_by_a_label_split_and_old_positions_by_the_frozen_tables():
    # A reader without our code: split each size-0 label at its first "=".
    msg = fx.blocks_msg({"t": 1.0, "law": "boundary_layer_smc", "x": [2.0]})
    assert [(dim.label, dim.size) for dim in msg.layout.dim] == [("t", 1), ("law=boundary_layer_smc", 0), ("x", 1)]
    assert fx.split_label("law=boundary_layer_smc", 0) == ("law", "boundary_layer_smc")
    assert fx.split_label("a=b", 2) == ("a=b", None)  # numbers under a label with "=": not a name
    assert fx.decode_blocks(msg)["law"] == "boundary_layer_smc"
    with pytest.raises(ValueError, match="name block"):
        fx.blocks_msg({"law": ""})
    # A bag recorded before the names: positions in LAW_NAMES / SWITCHING_VARIANTS as they were
    # then (commit 48c982c), frozen in INDEXED_NAMES.
    old = {"law": np.array([3.0]), "switching": np.array([1.0])}
    assert fx.diagnostics_names(old) == {"law": "ntsm", "switching": "boundary_layer"}
    assert fx.INDEXED_NAMES == {"law": ("fxtsmc", "computed_torque", "boundary_layer_smc", "ntsm"),
                                "switching": ("explicit", "boundary_layer", "implicit")}
    for bad in (np.array([4.0]), np.array([0.5]), np.array([]), None):
        with pytest.raises(ValueError, match="neither a name"):
            fx.diagnostics_names({"law": bad, "switching": "explicit"})


def test_perturbation_blocks():
    decoded = fx.decode_blocks(fx.perturbation_msg([3.0, 2.0, 1.0], 2_000_000_000))
    assert decoded["t"].tolist() == [2.0] and decoded["tau_p"].tolist() == [3.0, 2.0, 1.0]
    # A window: m times, m rows of τ_p one after the other (n = size / m).
    window = fx.decode_blocks(fx.blocks_msg(fx.perturbation_blocks([0, 1_000_000], [[1.0, 2.0], [3.0, 4.0]])))
    assert window["t"].tolist() == [0.0, 0.001] and window["tau_p"].reshape(2, -1).tolist() == [[1.0, 2.0], [3.0, 4.0]]
    with pytest.raises(ValueError, match="one row of equal size per time"):
        fx.perturbation_blocks([0, 1], [[1.0, 2.0], [3.0]])


def test_qos_is_reliable_keep_last():
    from rclpy.qos import HistoryPolicy, ReliabilityPolicy

    for qos in (fx.STREAM_QOS, fx.LOOP_QOS):
        assert qos.reliability == ReliabilityPolicy.RELIABLE and qos.history == HistoryPolicy.KEEP_LAST
    assert fx.LOOP_QOS.depth == 1 and fx.STREAM_QOS.depth >= 1000  # 1 s of states at 1 kHz
    # the publishers and the pacing readers (monitor, recorder): keep-all at both ends, DDS flow control
    for qos in (fx.PUBLISHER_QOS, fx.PACING_QOS):
        assert qos.reliability == ReliabilityPolicy.RELIABLE and qos.history == HistoryPolicy.KEEP_ALL
