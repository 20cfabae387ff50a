"""Node `fxtsmc_plant`: the PyBullet plant of model (1) behind /joint_states and the commands.

It is the graph's clock: /joint_states at every control step (stamped with sim time; effort =
the torque applied over the step that ended there); /clock at `clock_rate_hz` (100 Hz of sim
time by default: at the first state at or after each tick time, and with a republished state
and the last one), each tick followed by /perturbation as a window: the τ_p acting from each
state until the next tick (from the last one, the rest of that window, when `perturbation` is
set at run time).

mode "lockstep" (default): publish state k; wait for the command that answers it (its label
  carries state k's stamp; an unlabelled command is taken as the answer); hold it for the
  physics/control substeps; publish state k+1. State 0 goes out once `min_subscribers`
  subscriptions of /joint_states and a command publisher are matched; the current state is
  republished when no answer comes within `republish_timeout_s` (wall), so a message lost
  during discovery does not hang.
mode "free": after the same handshake, physics paced by the wall clock at `real_time_factor`
  (sim s per wall s; fxtsmc_sim.free_running): at every control tick of a steady wall-clock timer,
  and whenever a command arrives, the plant computes the physics steps due by then (catching up in
  whole steps when a tick is late) and publishes each state as its time comes. The newest command
  is held (zero-order hold) from the step due when it arrived; the answer to the newest state then
  has the rest of its period computed at once, so that the next state goes out as soon as it is due
  (a further command in that period acts from the next state on); a command answering an older state
  than the one applied, or a state published longer ago than `watchdog_timeout_s` (wall), is
  never applied; torque is zeroed when no command came for that long, and commands that come back
  are applied again. It runs until stopped unless `duration_s` is given.
A refused command (wrong length, non-finite) is counted and warned about (throttled); the
held torque stays (in lockstep, the step still advances). At `duration_s` the plant publishes
its last state and stops. `~/reset` (std_srvs/Trigger) restarts the scenario from time 0
under a new reset epoch: the plant publishes epoch + 1 on /fxtsmc_plant/epoch and waits (at most
EPOCH_ACK_TIMEOUT_S) until every subscriber has acknowledged it before the new run's first
state, so a node that sees time go back finds the new epoch already in its reader
(interface.StampRule). Epoch 0 goes out at start-up, acknowledged before state 0 likewise.
With `autostart` false the handshake also waits for `~/start` (std_srvs/Trigger), so that a
bring-up can first make sure its recorder hears every topic.
Status: /diagnostics (fx.TOPIC_STATUS) every fx.STATUS_PERIOD_S of wall time, the plant's figures
as key/value strings (free_running.status_values): in free mode the real-time factor achieved
(over the run and the last period), late ticks, late commands, watchdog trips, the commands
applied, superseded and stale, each command's latency (wall time from the state's publication to
the command answering it: p50, p99, p99.9, max) and the delay in physics steps with which each
took effect; a last one when the plant stops.
With `encoder_counts_per_rev` the published q is the encoder's (the velocity the true one) and with
`coulomb_friction` the joints have Coulomb friction (fxtsmc_sim.plant).
The robot is the scenario's, or any URDF's (`urdf`, a file, or `robot_description`, its XML
text; `scenario` then reads the robot's name): its joint names are in every message.
Parameters: the table in fxtsmc_sim.node_parameters; `perturbation`, `watchdog_timeout_s`,
`real_time_factor` (free) and `republish_timeout_s` (lockstep) are applied when set, the rest
is read-only.
"""

from __future__ import annotations

import math
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as WallClock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, UInt32
from std_srvs.srv import Trigger

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_msgs_py.node_main import spin_node
from fxtsmc_msgs_py.parameter_table import ParameterError, check_values, integers_as_floats
from fxtsmc_sim.free_running import APPLIED, STALE, FreeRunStats, RealTimePace, status_values
from fxtsmc_sim.perturbation import perturbation_table
from fxtsmc_sim.node_parameters import (
    PLANT_PARAMETERS, ROBOT_SOURCES, declare_scenario_table, mode_rule, plant_rates_rule,
)
from fxtsmc_sim.plant import PyBulletPlant, coulomb_friction_per_joint, encoder_resolution

HANDSHAKE_PERIOD_S = 0.01  # wall; how often the plant checks matching and answer timeouts
WARN_PERIOD_S = 2.0
EPOCH_ACK_TIMEOUT_S = 5.0  # wall; the longest wait for every subscriber to acknowledge an epoch
PERTURBATION_CHUNK_STEPS = 1000  # τ_p computed for this many plant steps at a time
MAX_BEHIND_S = 0.5  # wall; free mode: a plant this far behind its pace re-anchors it (and says so)


class PlantNode(Node):
    NODE_NAME = "fxtsmc_plant"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        # parameters, from the one table (fxtsmc_sim.node_parameters)
        values, self._scenario = declare_scenario_table(self, PLANT_PARAMETERS)  # a built-in one, or a URDF's
        substeps = plant_rates_rule(values["control_rate_hz"], values["physics_rate_hz"])
        if isinstance(substeps, str):
            raise ParameterError(substeps)
        self._substeps = substeps
        physics_rate_hz, self._mode = values["physics_rate_hz"], values["mode"]
        self._perturbation_on = values["perturbation"]
        # 0: the scenario's horizon in lockstep (an experiment), none in free mode (until stopped)
        self._duration_s = values["duration_s"] or (math.inf if self._mode == "free" else self._scenario.duration_s)
        self._tick_steps = max(1, round(physics_rate_hz / values["clock_rate_hz"]))  # physics steps
        self._next_tick = 0  # the physics step from which the next state brings a clock tick
        self._republish_timeout_s = values["republish_timeout_s"]
        self._min_subscribers, self._start_requested = values["min_subscribers"], values["autostart"]
        real_time_factor = values["real_time_factor"]
        self.add_pre_set_parameters_callback(lambda parameters: integers_as_floats(PLANT_PARAMETERS, parameters))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        robot = self._scenario.robot
        try:  # the sensing rows first: their own one-line refusals (plant.encoder_resolution, ...)
            encoder_resolution(values["encoder_counts_per_rev"])
            coulomb_friction_per_joint(values["coulomb_friction"], robot.n_joints)
        except ValueError as error:
            raise ParameterError(str(error)) from None
        try:
            self._plant = PyBulletPlant.of_robot(robot, physics_rate_hz,
                                                 encoder_counts_per_rev=values["encoder_counts_per_rev"],
                                                 coulomb_friction=values["coulomb_friction"])
        except ValueError as error:  # a URDF that passed urdf_robot's checks, which PyBullet still refuses
            source = next((name for name in ROBOT_SOURCES if values[name]), "scenario")
            raise ParameterError(f"{source}: {error}") from None
        self._plant.reset(self._scenario.q0, self._scenario.q_dot0)
        self._tau_p_first, self._tau_p_table = 0, np.empty((0, robot.n_joints))  # τ_p from that step on
        self._bad_commands = 0
        self._waiting_ns = None  # lockstep: stamp of the published state awaiting its answer
        self._published_at = 0.0  # wall time of that publication
        self._started = self._done = False
        self._last_command_at = -np.inf  # free mode watchdog, wall time
        self._epoch = 0  # reset epoch: 0 at start-up, + 1 at every ~/reset
        self._tau_p_stale = False  # `perturbation` was set: the window published no longer holds
        # publishers
        self._clock_pub = self.create_publisher(Clock, fx.TOPIC_CLOCK, fx.PUBLISHER_QOS)
        self._state_pub = self.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.PUBLISHER_QOS)
        self._perturbation_pub = self.create_publisher(Float64MultiArray, fx.TOPIC_PERTURBATION, fx.PUBLISHER_QOS)
        self._epoch_pub = self.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
        self._epoch_pub.publish(UInt32(data=self._epoch))
        # subscriptions and services
        self._command_sub = self.create_subscription(
            Float64MultiArray, fx.TOPIC_COMMANDS, self._on_command, fx.LOOP_QOS, raw=True)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/start", self._on_start)
        self._status_pub = self.create_publisher(DiagnosticArray, fx.TOPIC_STATUS, fx.STATUS_QOS)
        # free mode: the pace and its figures, from the handshake; the tick timer (a control period
        # of wall time at the factor) starts with them
        self._physics_rate_hz, self._real_time_factor = physics_rate_hz, real_time_factor
        self._pace: RealTimePace | None = None
        # the watchdog timeout lives in the figures' judge of commands (one copy)
        self._free = FreeRunStats(self._substeps, self._control_period_wall_s(), values["watchdog_timeout_s"])
        self._tick_timer = None
        self._pace_resets = 0
        self._published_step = 0  # the physics step of the state published last
        self._pending_command = None  # (τ, stamp answered): free mode, held from the next state on
        self._status_at = (time.monotonic(), 0.0)  # (wall, sim s) at the last status
        self._steady = WallClock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(HANDSHAKE_PERIOD_S, self._on_handshake_timer)
        self.create_timer(fx.STATUS_PERIOD_S, self._publish_status, clock=self._steady)

    # ------------------------------------------------------------ helpers

    def _perturbation(self) -> np.ndarray | None:
        """τ_p now, from a table of the next PERTURBATION_CHUNK_STEPS plant steps (one vectorised
        call, the floats of torque(plant.time) at each step, as the in-process loop uses)."""
        if not self._perturbation_on:
            return None
        k = self._plant.step_count
        if not 0 <= k - self._tau_p_first < len(self._tau_p_table):
            self._tau_p_first, self._tau_p_table = k, perturbation_table(
                self._scenario.perturbation, PERTURBATION_CHUNK_STEPS, self._plant.time_step, first_step=k)
        return self._tau_p_table[k - self._tau_p_first]

    def _control_period_wall_s(self) -> float:
        return self._substeps / (self._physics_rate_hz * self._real_time_factor)

    def _publish_state(self, again: bool = False) -> None:
        """/joint_states (first: the controller waits for it); with it a /clock tick when one is
        due, the state is published `again` or it is the last, and /perturbation from it to the
        next tick when a tick is due or the window published no longer holds."""
        t_ns = fx.time_to_ns(self._plant.time)
        state = self._plant.measured_state()  # q as the encoder gives it (plant.py)
        self._state_pub.publish(wire.joint_state_bytes(
            self._plant.joint_names, state.q, state.q_dot, self._plant.applied_torque, t_ns))
        self._waiting_ns, self._published_at = t_ns, time.monotonic()
        k = self._published_step = self._plant.step_count
        if self._pace is not None:
            self._free.state_published(t_ns, k, self._published_at, self._pace.due_at_s(k))
        due = k >= self._next_tick
        if due or again or self._done:
            self._clock_pub.publish(wire.clock_bytes(t_ns))
        if due:
            self._next_tick = (k // self._tick_steps + 1) * self._tick_steps
        if due or self._tau_p_stale:
            self._publish_perturbation_window(k)

    def _publish_perturbation_window(self, first_step: int) -> None:
        """τ_p at the states from first_step until the next tick (none past the horizon): the
        floats the plant applies at those physics steps (perturbation_table's, elementwise)."""
        end = self._next_tick if math.isinf(self._duration_s) else min(
            self._next_tick, round(self._duration_s * self._physics_rate_hz) + 1)
        steps = range(first_step, end, self._substeps)
        if not steps:
            return
        n = self._plant.n_joints
        tau_p = (perturbation_table(self._scenario.perturbation, steps[-1] + 1 - first_step, self._plant.time_step,
                                    first_step=first_step)[::self._substeps] if self._perturbation_on
                 else np.zeros((len(steps), n)))
        self._perturbation_pub.publish(wire.perturbation_bytes(
            [fx.time_to_ns(step * self._plant.time_step) for step in steps], tau_p))
        self._tau_p_stale = False

    def _epoch_acknowledged(self) -> None:
        """Wait until every subscriber of the epoch has acknowledged the current epoch (it is in
        their readers), so that it precedes the run's first state there; warn after
        EPOCH_ACK_TIMEOUT_S (a subscriber that died) and go on."""
        if not self._epoch_pub.wait_for_all_acked(Duration(seconds=EPOCH_ACK_TIMEOUT_S)):
            self.get_logger().warning(
                f"reset epoch {self._epoch} not acknowledged by every subscriber within {EPOCH_ACK_TIMEOUT_S:g} s; "
                "going on")

    def _step(self) -> None:
        """One physics step with the held torque and τ_p(t)."""
        self._plant.step(self._perturbation())

    def _at_horizon(self) -> bool:
        return self._plant.time >= self._duration_s - 0.5 * self._plant.time_step

    def _advance(self, now: float) -> None:
        """Free mode: the physics steps due at wall time `now`, each state published on the way
        (a late tick catches up); the watchdog first. A plant more than MAX_BEHIND_S behind its
        pace cannot keep the factor: it re-anchors the pace at now, counted and warned about."""
        if now - self._last_command_at > self._free.watchdog_timeout_s and np.any(self._plant.applied_torque != 0.0):
            self._plant.set_torque(np.zeros(self._plant.n_joints))  # stale commands: zero torque
            self._free.watchdog_trips += 1
            self.get_logger().warning(
                f"no command for {self._free.watchdog_timeout_s:g} s: torque zeroed by the watchdog "
                f"(watchdog trips so far: {self._free.watchdog_trips})", throttle_duration_sec=WARN_PERIOD_S)
        if now - self._pace.due_at_s(self._plant.step_count) > MAX_BEHIND_S:
            self._pace_resets += 1
            self._pace.anchor(now, self._plant.step_count)
            self.get_logger().warning(
                f"{MAX_BEHIND_S:g} s behind real time x {self._real_time_factor:g}: the pace re-anchored at "
                f"t = {self._plant.time:.3f} s ({self._pace_resets} times so far)", throttle_duration_sec=WARN_PERIOD_S)
        due = self._pace.due_steps(now)
        while not self._done:
            next_state = self._published_step + self._substeps
            while self._plant.step_count < min(due, next_state):
                self._step()
            if due < next_state:
                break
            self._done = self._at_horizon()
            self._publish_state()  # computed now, or ahead by _on_free_command
            if self._pending_command is not None:
                (tau, answers_ns), self._pending_command = self._pending_command, None
                self._hold(tau, answers_ns)
        if self._done:
            self._stop_free_run()

    def _hold(self, tau: np.ndarray, answers_ns: int | None) -> None:
        """Free mode: τ held from the next physics step computed."""
        self._plant.set_torque(tau)
        if answers_ns is not None:
            self._free.took_effect(answers_ns, self._plant.step_count)

    def _stop_free_run(self) -> None:
        self._tick_timer.cancel()
        self._publish_status()
        self.get_logger().info(f"horizon {self._duration_s:g} s reached; stopped")

    def _read_command(self, raw: bytes) -> tuple[np.ndarray | None, int | None]:
        """(τ, stamp it answers) of a serialized command; τ is None for a refused one (counted,
        warned)."""
        try:
            return wire.command_from_bytes(raw, self._plant.n_joints)
        except ValueError as error:
            self._bad_commands += 1
            self.get_logger().warning(
                f"command refused ({self._bad_commands} so far), torque held: {error}",
                throttle_duration_sec=WARN_PERIOD_S)
            return None, None

    # ------------------------------------------------------------ callbacks

    def _on_handshake_timer(self) -> None:
        if self._done:
            return
        if not self._started:
            if (self._start_requested and self._state_pub.get_subscription_count() >= self._min_subscribers
                    and self._command_sub.get_publisher_count()):
                self._started = True
                self._epoch_acknowledged()
                if self._mode == "free":
                    self._pace = RealTimePace(self._physics_rate_hz, self._real_time_factor, time.monotonic())
                    self._tick_timer = self.create_timer(self._control_period_wall_s(), self._on_tick,
                                                         clock=self._steady)
                self._publish_state()
        elif self._mode == "lockstep" and time.monotonic() - self._published_at > self._republish_timeout_s:
            self.get_logger().info(
                f"no answer to the state at t = {self._waiting_ns / 1e9:.6f} s; republishing",
                throttle_duration_sec=WARN_PERIOD_S)
            self._publish_state(again=True)

    def _on_command(self, raw: bytes) -> None:
        if self._mode == "free":
            self._on_free_command(raw)
            return
        if self._waiting_ns is None:
            return  # not started, or at the horizon
        tau, answers_ns = self._read_command(raw)
        if tau is not None:
            if answers_ns not in (None, self._waiting_ns):
                return  # a late answer to a state already answered
            self._plant.set_torque(tau)
        for _ in range(self._substeps):  # zero-order hold over the physics substeps
            self._step()
        self._done = self._at_horizon()
        self._publish_state()
        if self._done:
            self._waiting_ns = None
            self.get_logger().info(f"horizon {self._duration_s:g} s reached; stopped")

    def _on_free_command(self, raw: bytes) -> None:
        """Free mode: physics up to now with the torque held so far, then the command judged
        (FreeRunStats.judge_command) and, if applied, held from the next step. The answer to the
        newest state is the period's one command: the rest of the period's steps are computed at
        once (the next state then goes out as soon as it is due, with no physics left to do); a
        command that comes after that acts from the next state on."""
        if self._pace is None or self._done:
            return  # not started, or stopped
        tau, answers_ns = self._read_command(raw)
        if tau is None:
            return
        now = time.monotonic()
        self._advance(now)
        verdict = self._free.judge_command(answers_ns, now)
        if verdict == APPLIED:
            self._last_command_at = now
            next_state = self._published_step + self._substeps
            if self._plant.step_count == next_state:  # the period's steps are computed already
                self._pending_command = (tau, answers_ns)
                return
            self._hold(tau, answers_ns)
            if answers_ns == self._waiting_ns:
                while self._plant.step_count < next_state:
                    self._step()
        elif verdict == STALE:
            self.get_logger().warning(
                f"command answering t = {answers_ns / 1e9:.6f} s not applied: its state was published more than "
                f"{self._free.watchdog_timeout_s:g} s ago ({self._free.commands[STALE]} such so far)",
                throttle_duration_sec=WARN_PERIOD_S)

    def _on_tick(self) -> None:
        if not self._done:
            self._advance(time.monotonic())

    def _publish_status(self) -> None:
        """The plant's status on /diagnostics (free_running.status_values: what it achieved)."""
        now = time.monotonic()
        (then, sim_then), sim_now = self._status_at, self._plant.time
        self._status_at = (now, sim_now)
        warn, message, values = status_values(
            mode=self._mode, t=sim_now, running=self._started and not self._done,
            real_time_factor_set=self._real_time_factor,
            real_time_factor_now=(sim_now - sim_then) / (now - then) if now > then else math.nan,
            bad_commands=self._bad_commands, pace_resets=self._pace_resets,
            watchdog_tripped=bool(self._pace is not None
                                  and now - self._last_command_at > self._free.watchdog_timeout_s),
            free=self._free if self._pace is not None else None)
        level = fx.STATUS_WARN if warn else fx.STATUS_OK
        self._status_pub.publish(fx.status_array(self.NODE_NAME, level, message, values, time.time_ns()))

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate, then apply: from the next physics step, tick or check. The read-only rows
        are refused by rclpy before this is called."""
        changes = {p.name: p.value for p in parameters}
        checked = check_values(PLANT_PARAMETERS, changes)
        if isinstance(checked, str):
            return SetParametersResult(successful=False, reason=checked)
        for name in checked:
            if (reason := mode_rule(name, self._mode)) is not None:
                return SetParametersResult(successful=False, reason=reason)
        if "perturbation" in checked:
            self._tau_p_stale = self._perturbation_on != checked["perturbation"]
            self._perturbation_on = checked["perturbation"]
        if "republish_timeout_s" in checked:
            self._republish_timeout_s = checked["republish_timeout_s"]
        if "watchdog_timeout_s" in checked:
            self._free.watchdog_timeout_s = checked["watchdog_timeout_s"]
        if "real_time_factor" in checked:
            if self._pace is not None and not self._done:  # what was due at the old pace, then the new one
                now = time.monotonic()
                self._advance(now)
                self._pace.anchor(now, self._plant.step_count, checked["real_time_factor"])
            self._real_time_factor = checked["real_time_factor"]
            self._free.control_period_s = self._control_period_wall_s()
            if self._tick_timer is not None:
                self._tick_timer.timer_period_ns = round(self._free.control_period_s * 1e9)
        return SetParametersResult(successful=True)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._start_requested = True
        response.success = True
        response.message = "started" if self._started else "starting once the controller is matched"
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._plant.reset(self._scenario.q0, self._scenario.q_dot0)
        was_done = self._done
        self._done, self._last_command_at, self._next_tick = False, -np.inf, 0
        self._epoch += 1  # explicit: the other nodes never guess a reset from time going back
        self._epoch_pub.publish(UInt32(data=self._epoch))
        self._epoch_acknowledged()
        if self._pace is not None:  # free mode: the new run's pace starts now
            self._free.new_run()
            self._pending_command = None
            self._pace.anchor(time.monotonic(), 0)
            if was_done:
                self._tick_timer.reset()
        if self._started:
            self._publish_state()
        response.success, response.message = True, f"{self._scenario.name} reset to t = 0 (epoch {self._epoch})"
        return response

    def destroy_node(self) -> None:
        self._plant.close()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(PlantNode, args)


if __name__ == "__main__":
    main()
