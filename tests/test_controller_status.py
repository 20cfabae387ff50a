"""The controller's human-rate status on /diagnostics (diagnostic_msgs/DiagnosticArray every
interface.STATUS_PERIOD_S of wall time), through real processes and real DDS (a domain of its own).

A lockstep graph (the three nodes composed, `python -m fxtsmc_bringup.graph`) runs 2.5 s of sim
time while an rclpy probe records the status and the 1 kHz diagnostics; the status's RMS of e is
checked against the RMS of the recorded e over the same last second. Two lone controllers show
the WARN level: gains outside Theorem 1, and a refusal counter that rose since the last status.
Deadlines bound a failure only; the one measured interval is the count of statuses in a second.
"""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helpers.waiting import spin_until
from fxtsmc_controller.controller_node import ControllerNode
from fxtsmc_controller.parameters import GAIN_NAMES
from fxtsmc_msgs_py import interface as fx
from helpers.graph import DEADLINE_S, JOINTS, PAPER_YAML, call, set_parameter, start, stop

CONTROLLER = ControllerNode.NODE_NAME
DURATION_S = 2.5  # sim; more than the RMS window of 1 s, so later windows have left t = 0 behind
MS = 1_000_000  # ns: the control period at the plant's default 1 kHz
WINDOW_STATES = 1000  # the last second of sim time at 1 kHz (error_window.WINDOW_S / 1 ms)
RMS_RTOL = 1e-9  # the node sums the same squares in another order than numpy
KEYS = ["t", "rms_e_rad", "peak_e_rad", "joints", "k", "law", "switching", *GAIN_NAMES, "torque_limit", "theorem_ok",
        "commands", "bad_joint_states", "bad_references", "unreferenced_states", "gain_updates", "commands_per_s",
        "protective_stop", "protective_stops", "stop_error_rad", "stop_k_max", "stop_torque_rate", "stop_hold", "warn_rms_e_rad",
        "warn_rms_rise", "warn_error_fraction"]


class StatusListener:
    """The controller's statuses heard by the probe, in order: (level, message, {key: value})."""

    def __init__(self, node) -> None:
        self.heard = []
        node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, self._on_status, fx.STATUS_QOS)

    def _on_status(self, msg) -> None:
        for status in msg.status:
            if status.name == CONTROLLER:
                self.heard.append((status.level[0], status.message, fx.status_values(msg, CONTROLLER)))

    def wait_for(self, executor, done, what: str):
        """Spin until a status heard from now on satisfies done(values); that status."""
        start = len(self.heard)
        found = lambda: next((s for s in self.heard[start:] if done(s[2])), None)  # noqa: E731
        assert spin_until(executor, lambda: found() is not None, DEADLINE_S), (
            f"no status with {what}: {self.heard[-1:]}")
        return found()


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def test_the_status_comes_at_a_human_rate_with_the_rms_of_the_last_second_and_the_gains_in_force(
        probe, ros_env, tmp_path):
    node, executor = probe
    statuses = StatusListener(node)
    errors = {}  # t_ns -> e of every diagnostics message (keep-all: the graph waits for the probe)
    diagnostics_sub = node.create_subscription(
        Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
        lambda m: errors.setdefault(fx.time_to_ns(fx.decode_blocks(m)["t"][0]), fx.decode_blocks(m)["e"]),
        fx.PACING_QOS)
    process = start("fxtsmc_bringup.graph", ros_env, tmp_path, "--params-file", str(PAPER_YAML),
                    "-p", f"duration_s:={DURATION_S}", "-p", "autostart:=false")
    try:
        # From the start, before any state: no t, no RMS, the gains of the params file, OK.
        level, message, values = statuses.wait_for(executor, lambda v: True, "any values")
        assert list(values) == KEYS
        assert (values["t"], values["rms_e_rad"], values["peak_e_rad"], values["k"]) == ("none",) * 4
        assert level == fx.STATUS_OK and message == "no state answered yet, fxtsmc explicit", message
        assert values["joints"] == ",".join(JOINTS) and values["k_s"] == "200.0,100.0,35.0"
        assert values["theorem_ok"] == "true" and values["gain_updates"] == "0"
        # k_s set before the start: in force (and counted) from the first step, not before it.
        set_client = node.create_client(SetParameters, f"/{CONTROLLER}/set_parameters")
        assert set_parameter(executor, set_client, "k_s", [300.0, 100.0, 35.0]).successful
        _, _, values = statuses.wait_for(executor, lambda v: True, "any values")
        assert values["k_s"] == "200.0,100.0,35.0" and values["gain_updates"] == "0"
        assert spin_until(executor, lambda: diagnostics_sub.get_publisher_count() >= 1, DEADLINE_S)
        assert call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request()).success
        final = statuses.wait_for(executor, lambda v: v["t"] == repr(DURATION_S), f"t = {DURATION_S}")
        # A second of wall time after the run: about 1 / STATUS_PERIOD_S statuses (fewer than 3×).
        before = len(statuses.heard)
        spin_until(executor, lambda: False, 1.0)
        in_one_second = len(statuses.heard) - before
        assert 1 <= in_one_second < 3 / fx.STATUS_PERIOD_S, in_one_second
    finally:
        stop([process])
    answered = [values for _, _, values in statuses.heard if values["t"] != "none"]
    assert final[2] in answered and final[0] == fx.STATUS_OK, final
    assert all(v["k_s"] == "300.0,100.0,35.0" and v["gain_updates"] == "1" for v in answered)
    assert max(float(v["commands_per_s"]) for v in answered) > 0.0 and answered[-1]["commands_per_s"] == "0.0"
    # rms_e_rad: per joint, the RMS of the recorded e over the states of the last second (the
    # 1000 states on the 1 kHz grid up to t), for every status whose second the probe heard whole.
    compared = []  # the t of each status compared
    for values in answered:
        rms = floats(values["rms_e_rad"])
        assert len(rms) == len(JOINTS) and all(math.isfinite(x) for x in rms), values["rms_e_rad"]
        k_last = round(fx.time_to_ns(float(values["t"])) / MS)
        window = [k * MS for k in range(max(k_last - WINDOW_STATES + 1, 0), k_last + 1)]
        if all(t_ns in errors for t_ns in window):
            e = np.array([errors[t_ns] for t_ns in window])
            np.testing.assert_allclose(rms, np.sqrt(np.mean(e ** 2, axis=0)), rtol=RMS_RTOL, atol=0.0)
            assert floats(values["peak_e_rad"]) == np.abs(e).max(axis=0).tolist()  # the largest |e| of the second
            compared.append(values["t"])
    print(f"\n{len(answered)} statuses during and after the run, {len(compared)} RMS compared, "
          f"{in_one_second} in one second")
    assert final[2]["t"] in compared  # its second (1.5 s, 2.5 s] was heard whole at least
    assert float(final[2]["k"]) > 0.0 and final[2]["commands"] == str(round(DURATION_S * 1000) + 1)


@pytest.mark.parametrize("lambda_e", [1.5])  # < 1.5/tanh(1) ≈ 1.970: condition (6) fails
def test_gains_outside_theorem_1_make_the_status_warn(probe, ros_env, tmp_path, lambda_e):
    node, executor = probe
    statuses = StatusListener(node)
    process = start("fxtsmc_controller.controller_node", ros_env, tmp_path, "-p", f"lambda_e:={[lambda_e] * 3}")
    try:
        level, message, values = statuses.wait_for(executor, lambda v: True, "any values")
    finally:
        stop([process])
    assert level == fx.STATUS_WARN and message == "outside Theorem 1: lambda_e; no state answered yet, fxtsmc explicit"
    assert values["theorem_ok"] == "false" and values["lambda_e"] == ",".join([repr(lambda_e)] * 3)


def test_a_refusal_makes_the_next_status_warn_and_the_one_after_ok(probe, ros_env, tmp_path):
    """NaN joint states are refused (bad_joint_states): the first status that counts one more than
    the status before it is WARN and says so; once none come, the next status is OK again."""
    node, executor = probe
    statuses = StatusListener(node)
    state_pub = node.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.STREAM_QOS)
    process = start("fxtsmc_controller.controller_node", ros_env, tmp_path)
    try:
        statuses.wait_for(executor, lambda v: True, "any values")
        bad = fx.joint_state_msg(JOINTS, np.zeros(3), np.zeros(3), np.zeros(3), MS)
        bad.position = [math.nan, 0.0, 0.0]
        while not spin_until(executor, lambda: statuses.heard[-1][2]["bad_joint_states"] != "0", 0.25):
            state_pub.publish(bad)  # until the controller's reader has matched and taken one
        refused = statuses.heard[-1][2]["bad_joint_states"]
        calm = statuses.wait_for(executor, lambda v: v["bad_joint_states"] == refused, "no new refusal")
    finally:
        stop([process])
    counts = [int(values["bad_joint_states"]) for _, _, values in statuses.heard]
    first = next(i for i, count in enumerate(counts) if count > 0)
    level, message, _ = statuses.heard[first]
    assert level == fx.STATUS_WARN and message.startswith(f"bad_joint_states +{counts[first]}; "), message
    assert all(level == fx.STATUS_OK for level, _, _ in statuses.heard[:first])
    assert calm[0] == fx.STATUS_OK and calm[1] == "no state answered yet, fxtsmc explicit", calm
