"""The protective stop and the status that tells the truth, through real processes and real DDS
(a domain of their own):

- a lone controller (the probe in the plant's and the trajectory's place) trips on |e|, k(t) and
  dτ/dt past their bounds: from that state on it commands the brake, its status is ERROR
  naming the joint, the value and the bound, the trip is logged once and counted, and
  `~/reset` re-arms it;
- the composed graph driven to diverge by a command delay injected into the plant after it has
  converged (lockstep, and free-running at a tenth of real time): the controller's status goes
  WARN, then ERROR at the first state whose |e| passes the bound, never OK while |e| grows, and
  the stop's brake slows the arm;
- the plant's status WARNs when most of the last second's commands came late;
- `fxtsmc bringup` exits with its own code (4) when the stop trips.
Deadlines bound a failure only; nothing is timed.
"""

from __future__ import annotations

import json
import math
import re
import subprocess

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helpers.waiting import spin_until
from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_controller.protective_stop import BRAKE_PERIODS, error_bound_rule, trip_from_values
from fxtsmc_msgs_py import interface as fx
from fxtsmc_bringup.plan import BringupPlan
from fxtsmc_tools.arguments import EXIT_PROTECTIVE_STOP as PROTECTIVE_STOP_EXIT
from helpers.graph import (DEADLINE_S, JOINTS, PAPER_YAML, REFERENCE, call, composed, log_lines, set_parameter,
                           start, stop)
from helpers.cli import FXTSMC

CONTROLLER, PLANT = "fxtsmc_controller", "fxtsmc_plant"
MS = 1_000_000
LIMIT = np.array([1000.0, 800.0, 500.0])  # arm3's effort limits, the controller's torque limit
TRIPPED = "protective stop at t = "  # the controller's one log line of a trip (and its status's message)


class Statuses:
    """The statuses of one node heard by the probe, in order: (level, message, {key: value})."""

    def __init__(self, node, name: str) -> None:
        self.name, self.heard = name, []
        node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, self._on_status, fx.STATUS_QOS)

    def _on_status(self, msg) -> None:
        for status in msg.status:
            if status.name == self.name:
                self.heard.append((status.level[0], status.message, fx.status_values(msg, self.name)))

    def wait_for(self, executor, done, what: str):
        start = len(self.heard)
        found = lambda: next((s for s in self.heard[start:] if done(s)), None)  # noqa: E731
        assert spin_until(executor, lambda: found() is not None, DEADLINE_S), f"no status with {what}: {self.heard[-1:]}"
        return found()


def law_torque(e, e_dot, gains=Gains()) -> np.ndarray:
    return control_torque(e, e_dot, np.zeros(3), np.zeros(3), gains, LIMIT).tau


def set_bounds(executor, controller, **bounds) -> None:
    """The stop's bounds set live, after the driver's warm-up (whose states are far from the
    reference: with these bounds they would trip the stop, which stays tripped across the epoch)."""
    for name, value in bounds.items():
        result = set_parameter(executor, controller.set_client, name, value)
        assert result.successful, result.reason


def test_a_lone_controller_trips_on_the_error_bound_commands_zero_and_re_arms(controller, probe):
    node, executor = probe
    statuses = Statuses(node, CONTROLLER)
    set_bounds(executor, controller, stop_error_rad=[0.3])
    q_d = REFERENCE.sample(0.001).q_d
    tau, _, blocks = controller.step(MS, q=q_d + [0.1, -0.2, 0.0])  # within 0.3 rad: the law's torque
    assert np.array_equal(tau, blocks["tau"]) and np.any(tau != 0.0)
    tau, answers_ns, blocks = controller.step(2 * MS, q=REFERENCE.sample(0.002).q_d + [0.1, -0.35, 0.0])
    assert answers_ns == 2 * MS and np.array_equal(tau, np.zeros(3)) and np.array_equal(blocks["tau"], np.zeros(3))
    level, message, values = statuses.wait_for(executor, lambda s: s[0] == fx.STATUS_ERROR, "ERROR")
    trip = trip_from_values(values)
    assert (trip.t_ns, trip.quantity, trip.joint, trip.bound) == (2 * MS, "e", "joint2", 0.3)
    assert trip.value == abs(blocks["e"][1]) and values["protective_stops"] == "1"
    assert message.startswith("protective stop at t = 0.002000 s: |e| of joint2 = 0.35 rad > 0.3 rad "
                              "(stop_error_rad), brake until ~/reset; "), message
    for k in (3, 4):  # every state from then on: the brake, τ = −D q̇ = 0 at rest, whatever its error; ERROR
        tau, _, _ = controller.step(k * MS, q=REFERENCE.sample(k / 1000).q_d)
        assert np.array_equal(tau, np.zeros(3))
    statuses.wait_for(executor, lambda s: s[0] == fx.STATUS_ERROR and s[2]["t"] == repr(0.004), "t = 4 ms")
    assert len(log_lines(controller.log, TRIPPED)) == 1  # logged once
    response = call(executor, node.create_client(Trigger, f"/{CONTROLLER}/reset"), Trigger.Request())
    assert response.success and response.message.startswith("re-armed: cleared the protective stop at t = 0.002000 s")
    tau, _, blocks = controller.step(5 * MS, q=REFERENCE.sample(0.005).q_d + [0.0, 0.05, 0.0])
    assert np.array_equal(tau, law_torque(blocks["e"], blocks["e_dot"])) and np.any(tau != 0.0)
    level, _, values = statuses.wait_for(executor, lambda s: s[2]["t"] == repr(0.005), "t = 5 ms")
    assert level != fx.STATUS_ERROR and values["protective_stop"] == "armed" and values["protective_stops"] == "1"
    again = call(executor, node.create_client(Trigger, f"/{CONTROLLER}/reset"), Trigger.Request())
    assert again.success and again.message.startswith("armed already")


def test_k_and_the_torque_rate_trip_it_too_and_bounds_set_live_are_checked(controller, probe):
    """k(t) = Σ c_i of its monomials (every c_i = 1): 5 N·m is passed at ‖e‖ ≈ 0.8 rad. The
    torque rate: joint 3's law torque swings ±35 N·m (K_s) between the states, 1 ms apart."""
    node, executor = probe
    statuses = Statuses(node, CONTROLLER)
    set_bounds(executor, controller, stop_error_rad=[math.inf], stop_k_max=5.0, stop_torque_rate=[1.0e6, 1.0e6, 1.0e4])
    q_d = REFERENCE.sample(0.001).q_d
    controller.step(MS, q=q_d + [0.1, 0.1, 0.1])
    _, _, blocks = controller.step(2 * MS, q=REFERENCE.sample(0.002).q_d + [0.5, 0.5, 0.5])
    assert blocks["k"][0] > 5.0 and np.array_equal(blocks["tau"], np.zeros(3))
    _, _, values = statuses.wait_for(executor, lambda s: s[0] == fx.STATUS_ERROR, "ERROR")
    assert trip_from_values(values).quantity == "k" and values["stop_joint"] == "none"
    assert values["stop_k_max"] == "5.0" and values["stop_torque_rate"] == "1000000.0,1000000.0,10000.0"
    call(executor, node.create_client(Trigger, f"/{CONTROLLER}/reset"), Trigger.Request())
    for k in range(3, 8):  # ė = 0, e_3 alternating about 0: the switching term flips joint 3's torque by 2 K_s
        reference = REFERENCE.sample(k / 1000)
        _, _, blocks = controller.step(k * MS, q=reference.q_d + [0.0, 0.0, 1e-3 * (-1) ** k], q_dot=reference.q_dot_d)
        if not blocks["tau"].any():
            break
    _, _, values = statuses.wait_for(executor, lambda s: s[0] == fx.STATUS_ERROR and s[2]["protective_stops"] == "2",
                                     "a second trip")
    trip = trip_from_values(values)
    assert (trip.quantity, trip.joint, trip.bound) == ("torque_rate", "joint3", 1e4) and trip.value > 1e4
    # live: checked with the reason, in force from the next step
    client = node.create_client(SetParameters, f"/{CONTROLLER}/set_parameters")
    for name, bad, reason in (("stop_error_rad", [0.1, 0.2], "needs one entry (every joint) or one per joint (3)"),
                              ("stop_k_max", -1.0, "must be a finite number >= 0"),
                              ("warn_rms_rise", 0.5, "must be a finite number > 1")):
        result = set_parameter(executor, client, name, bad)
        assert not result.successful and result.reason.startswith(f"{name}: ") and reason in result.reason, result.reason
    assert set_parameter(executor, client, "stop_error_rad", [0.5]).successful
    _, _, values = statuses.wait_for(executor, lambda s: s[2]["stop_error_rad"] == "0.5,0.5,0.5", "the new bound")


DELAY_FROM_S = 1.6  # sim: paper68 has converged (|e| < 0.005 rad from 0.3 s on with the implicit variant)


@pytest.mark.parametrize("mode, delay_steps", [("lockstep", 30), ("free", 35)])
def test_a_run_driven_to_diverge_warns_then_stops_with_error_and_never_reads_ok(probe, ros_env, tmp_path, mode,
                                                                                 delay_steps):
    """paper68, implicit variant, physics 10 kHz: from 1.6 s every command is held back 3 to 3.5
    control periods (the plant's command_delay_steps), which the in-process loop shows running away
    (tests/test_protective_stop.py). Free-running at ×0.1 (a status spans 10 ms of sim time), with
    a watchdog of 1 s, so that a stall of this loaded machine does not disturb the run before."""
    node, executor = probe
    # a horizon far past the trip (about 1.5 s after the delay takes effect) and the 2 s after it: the
    # probe's set lands a little after DELAY_FROM_S, later on a loaded machine; the test stops the run
    plan = BringupPlan(scenario="paper68", mode=mode, duration_s=12.0, control_rate_hz=1000.0,
                       physics_rate_hz=10_000.0, bag_dir=None, switching="implicit", real_time_factor=0.1)
    statuses = Statuses(node, CONTROLLER)
    diagnostics, states = {}, {}
    node.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
                             lambda m: diagnostics.setdefault(round(fx.decode_blocks(m)["t"][0] * 1e9),
                                                              fx.decode_blocks(m)), fx.PACING_QOS)
    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES,
                             lambda m: states.setdefault(fx.ns_from_stamp(m.header.stamp), m),
                             fx.PACING_QOS)  # keep-all: every state the brake is checked on is heard
    process, log_path = composed(plan, ros_env, tmp_path)
    try:
        assert spin_until(executor, lambda: node.count_publishers(fx.TOPIC_DIAGNOSTICS) >= 1, DEADLINE_S)
        plant_set = node.create_client(SetParameters, f"/{PLANT}/set_parameters")
        if mode == "free":
            assert set_parameter(executor, plant_set, "watchdog_timeout_s", 1.0).successful
        assert call(executor, node.create_client(Trigger, f"/{PLANT}/start"), Trigger.Request()).success
        assert spin_until(executor, lambda: diagnostics and max(diagnostics) >= DELAY_FROM_S * 1e9, DEADLINE_S * 2)
        assert not any(level == fx.STATUS_ERROR for level, _, _ in statuses.heard), statuses.heard[-1]
        assert set_parameter(executor, plant_set, "command_delay_steps", delay_steps).successful
        delay_at_ns = max(diagnostics)  # the last state answered before the set: the delay acts after it
        error = statuses.wait_for(executor, lambda s: s[0] == fx.STATUS_ERROR, "ERROR")
        trip = trip_from_values(error[2])
        after_ns = trip.t_ns + 2_000 * MS  # 2 s of sim time more, for the brake
        assert spin_until(executor, lambda: max(diagnostics) >= after_ns and max(states) >= after_ns, DEADLINE_S * 2), (
            f"heard up to t = {max(diagnostics) / 1e9} s (diagnostics), {max(states) / 1e9} s (states), the trip at "
            f"{trip.t_ns / 1e9} s; the graph's log ends: {log_path.read_text(errors='replace')[-3000:]}")
        assert process.poll() is None, f"the graph ended with {process.returncode}"
    finally:
        stop([process])
    # the answers to states heard: the probe takes the two topics as they come, so the last
    # diagnostics may be heard before their state (a state missed before it still fails below)
    stamps = sorted(t for t in diagnostics if t <= max(states))
    e = {t: np.abs(diagnostics[t]["e"]) for t in stamps}
    # 3 e(0): the rule, from the first state answered (free-running, state 0 may go unanswered)
    bound = error_bound_rule(float(e[stamps[0]].max()))
    assert stamps[0] <= 5 * MS and bound == pytest.approx(3 * math.radians(10.0), rel=0.05)
    # the trip: at the first state answered whose |e| passes the bound, naming it
    first_over = next(t for t in stamps if e[t].max() > bound)
    assert first_over > delay_at_ns, f"|e| past {bound:.4g} rad at t = {first_over / 1e9:.3f} s, before the delay"
    assert (trip.t_ns, trip.quantity, trip.bound) == (first_over, "e", bound)
    assert trip.value == e[first_over].max() and trip.joint == JOINTS[int(np.argmax(e[first_over]))]
    assert len(log_lines(log_path, TRIPPED)) == 1
    # the brake: every command from the trip on is τ = −D q̇ of its state (saturated), and the arm
    # comes to rest where gravity takes it: below 1 rad/s 1.8 s on (joint 1 creeps with τ_p at about
    # 0.4 rad/s; with the torque off instead it spins at 2-6 rad/s, the in-process loop shows)
    damping = np.array(yaml.safe_load(PAPER_YAML.read_text())["fxtsmc_controller"]["ros__parameters"][
        "inertia_bound"]) / (BRAKE_PERIODS * 1e-3)
    speed = {t: np.array(states[t].velocity) for t in states}
    braked = [t for t in stamps if t >= trip.t_ns]
    assert all(np.array_equal(diagnostics[t]["tau"], np.clip(-damping * speed[t], -LIMIT, LIMIT)) for t in braked)
    late = [t for t in sorted(states) if t >= trip.t_ns + 1_800 * MS]
    assert late and max(np.abs(speed[t]).max() for t in late) < 1.0, (
        np.abs(speed[trip.t_ns]).max(), max(np.abs(speed[t]).max() for t in late))
    # the statuses, by the sim time of their last state: OK while converged before the delay,
    # WARN before the trip, never OK after the first WARN, ERROR from the trip on
    heard = [(level, int(round(float(values["t"]) * 1e9)), values) for level, _, values in statuses.heard
             if values["t"] != "none"]
    converged = [level for level, t, _ in heard if 1.3e9 <= t <= delay_at_ns]
    assert converged and all(level == fx.STATUS_OK for level in converged), converged
    warned = [t for level, t, _ in heard if level == fx.STATUS_WARN and t > delay_at_ns]
    assert warned and warned[0] < trip.t_ns, (warned[:1], trip.message())
    assert all(level != fx.STATUS_OK for level, t, _ in heard if t >= warned[0])
    assert all(level == fx.STATUS_ERROR for level, t, _ in heard if t >= trip.t_ns)
    # never OK while |e| grows past the bound: no OK status whose last second held a state (since
    # the delay) with |e| past warn_error_fraction (0.2) of the bound
    for level, t, _ in heard:
        window = [s for s in stamps if max(t - 1_000 * MS, delay_at_ns) < s <= t]
        if level == fx.STATUS_OK and window:
            assert max(e[s].max() for s in window) <= 0.2 * bound, (t, max(e[s].max() for s in window))
    before = max((e[s].max(), s) for s in stamps if 1e9 <= s <= delay_at_ns)
    print(f"\nthe largest |e| between 1 s and the delay: {before[0]:.3g} rad at t = {before[1] / 1e9:.3f} s")
    print(f"\n{mode}: delay {delay_steps} physics steps from t = {delay_at_ns / 1e9:.3f} s; first WARN at t = "
          f"{warned[0] / 1e9:.3f} s; {trip.message()}; {len(heard)} statuses")


def test_the_plants_status_warns_while_most_commands_of_the_last_second_come_late(probe, ros_env, tmp_path):
    """A lone free-running plant, control at 100 Hz and ×0.25 (a control period is 40 ms of wall
    time, ample for the probe); the probe answers each state only when the next has come (every
    command late), then at once: the status WARNs with late commands over the last second above
    warn_late_commands (0.5), then not."""
    node, executor = probe
    statuses = Statuses(node, PLANT)
    command_pub = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.PUBLISHER_QOS)
    late = {"on": True, "last": None}

    def on_state(msg):
        t_ns = fx.ns_from_stamp(msg.header.stamp)
        answer = late["last"] if late["on"] else t_ns
        late["last"] = t_ns
        if answer is not None:
            command_pub.publish(fx.command_msg(np.zeros(3), answers_ns=answer))

    node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, on_state, fx.LOOP_QOS)
    process = start("fxtsmc_sim.plant_node", ros_env, tmp_path, "-p", "mode:=free", "-p", "real_time_factor:=0.25",
                    "-p", "control_rate_hz:=100.0", "-p", "watchdog_timeout_s:=1.0")
    try:
        _, message, values = statuses.wait_for(
            executor, lambda s: s[2].get("late_commands_last_s", "nan") != "nan" and float(s[2]["t"]) > 1.2,
            "a second of late commands")
        assert float(values["late_commands_last_s"]) > 0.9 and message.startswith(
            f"late commands {float(values['late_commands_last_s']):.0%} over the last 1 s > warn_late_commands 0.5")
        level = statuses.heard[-1][0]
        assert level == fx.STATUS_WARN
        late["on"] = False
        t_now = float(statuses.heard[-1][2]["t"])
        _, message, values = statuses.wait_for(executor, lambda s: float(s[2]["t"]) > t_now + 1.2, "a second more")
        assert float(values["late_commands_last_s"]) < 0.5 and "warn_late_commands" not in message, message
    finally:
        stop([process])


def test_a_bringup_whose_stop_trips_exits_4_naming_the_trip(tmp_path, ros_env):
    """paper68 with a params file whose stop_error_rad (0.1 rad) is below e(0) = 10°: the stop
    trips at the first state; `fxtsmc bringup` stops every process there (not at the 10 s horizon)
    and exits 4 with the trip's line."""
    params = yaml.safe_load(PAPER_YAML.read_text())
    params["fxtsmc_controller"]["ros__parameters"]["stop_error_rad"] = [0.1]
    path = tmp_path / "tight.yaml"
    path.write_text(yaml.safe_dump(params))
    done = subprocess.run([*FXTSMC, "bringup", "--scenario", "paper68", "--params",
                           str(path), "--no-record", "--json"], env=ros_env, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == PROTECTIVE_STOP_EXIT == 4, done.stderr[-2000:]
    line = done.stderr.strip().splitlines()[-1]
    assert re.fullmatch(r"fxtsmc bringup: protective stop at t = 0\.000000 s: \|e\| of joint[123] = 0\.1745 rad > "
                        r"0\.1 rad \(stop_error_rad\); every process it started is stopped", line), line
    result = json.loads(done.stdout)
    stopped = result["protective_stop"]
    assert (stopped["stop_t"], stopped["stop_quantity"], stopped["stop_bound"]) == (0.0, "e", 0.1)
    assert stopped["stop_value"] == pytest.approx(math.radians(10.0), abs=1e-4)
    assert all(code == 0 for code in result["exit_codes"].values()), result["exit_codes"]
