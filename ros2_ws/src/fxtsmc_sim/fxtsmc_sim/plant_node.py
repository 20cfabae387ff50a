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
Viewers (RViz, Foxglove; fxtsmc_msgs_py.transforms): at start-up /robot_description (the URDF the
plant loaded, urdf_robot.viewer_description: meshes as absolute file:// URIs) and /tf_static (the
fixed joints' transforms), each once and transient local; /tf (the movable joints' transforms at
the true q, PyBullet's own kinematics, stamped with sim time) at `tf_rate_hz` of sim time with the
states, in either mode (plant_loop).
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
The status also WARNs while more than `warn_late_commands` of the control periods of the last
second of sim time had their command late (free mode), and while a command delay is injected.
Fault injection: with `command_delay_steps` d > 0 a command takes effect no earlier than d physics
steps after the state it answers (held back until then; a newer command due supersedes older
ones); in lockstep exactly then, as run_closed_loop's command_delay_steps, so the delay study runs
through the graph (and a run can be driven to diverge on purpose).
The physics and the two pacings are fxtsmc_sim.plant_loop's; this node holds the parameters, the
topics, services and timers, the reset epoch and the status.
Parameters: the table in fxtsmc_sim.node_parameters; `perturbation`, `command_delay_steps`,
`watchdog_timeout_s`, `real_time_factor`, `warn_late_commands` (free) and `republish_timeout_s`
(lockstep) are applied when set, the rest is read-only.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock as WallClock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String, UInt32
from std_srvs.srv import Trigger
from tf2_msgs.msg import TFMessage

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import transforms as tf
from fxtsmc_node.node_main import spin_node
from fxtsmc_node.parameter_table import ParameterError, check_values, integers_as_floats
from fxtsmc_robots.urdf_robot import ROBOT_DESCRIPTION, ROBOT_DESCRIPTION_ROOT, viewer_description
from fxtsmc_sim.free_running import status_values
from fxtsmc_sim.node_parameters import (PLANT_PARAMETERS, ROBOT_SOURCES, declare_scenario_table, mode_rule,
                                        plant_rates_rule, tf_steps_rule)
from fxtsmc_sim.robot_source import URDF
from fxtsmc_sim.plant import PyBulletPlant, coulomb_friction_per_joint, encoder_resolution
from fxtsmc_sim.plant_loop import FreeRunningPacing, LockstepPacing, PlantLoop

HANDSHAKE_PERIOD_S = 0.01  # wall; how often the plant checks matching and answer timeouts
EPOCH_ACK_TIMEOUT_S = 5.0  # wall; the longest wait for every subscriber to acknowledge an epoch


class PlantNode(Node):
    NODE_NAME = "fxtsmc_plant"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        # parameters, from the one table (fxtsmc_sim.node_parameters)
        values, self._scenario = declare_scenario_table(self, PLANT_PARAMETERS)  # a built-in one, or a URDF's
        substeps = plant_rates_rule(values["control_rate_hz"], values["physics_rate_hz"])
        self._mode = values["mode"]
        # 0: the scenario's horizon in lockstep (an experiment), none in free mode (until stopped)
        duration_s = values["duration_s"] or (math.inf if self._mode == "free" else self._scenario.duration_s)
        self._min_subscribers, self._start_requested = values["min_subscribers"], values["autostart"]
        self._warn_late_commands = values["warn_late_commands"]
        self.add_pre_set_parameters_callback(lambda parameters: integers_as_floats(PLANT_PARAMETERS, parameters))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        plant = self._make_plant(values)
        plant.reset(self._scenario.q0, self._scenario.q_dot0)
        self._started = False
        self._epoch = 0  # reset epoch: 0 at start-up, + 1 at every ~/reset
        # publishers
        publishers = {"clock": self.create_publisher(Clock, fx.TOPIC_CLOCK, fx.PUBLISHER_QOS),
                      "state": self.create_publisher(JointState, fx.TOPIC_JOINT_STATES, fx.PUBLISHER_QOS),
                      "perturbation": self.create_publisher(Float64MultiArray, fx.TOPIC_PERTURBATION,
                                                            fx.PUBLISHER_QOS),
                      "tf": self.create_publisher(TFMessage, tf.TOPIC_TF, tf.TF_QOS)}
        self._state_pub = publishers["state"]
        self._epoch_pub = self.create_publisher(UInt32, fx.TOPIC_EPOCH, fx.EPOCH_QOS)
        self._epoch_pub.publish(UInt32(data=self._epoch))
        self._status_pub = self.create_publisher(DiagnosticArray, fx.TOPIC_STATUS, fx.STATUS_QOS)
        # the loop and its pacing (fxtsmc_sim.plant_loop)
        self._loop = PlantLoop(plant, self._scenario, substeps=substeps,
                               tick_steps=max(1, round(values["physics_rate_hz"] / values["clock_rate_hz"])),
                               duration_s=duration_s, perturbation_on=values["perturbation"],
                               command_delay_steps=values["command_delay_steps"], publishers=publishers,
                               logger=self.get_logger(),
                               tf_steps=tf_steps_rule(values["tf_rate_hz"], values["physics_rate_hz"]))
        self._publish_robot(values)
        self._steady = WallClock(clock_type=ClockType.STEADY_TIME)
        if self._mode == "free":
            self._pacing = FreeRunningPacing(
                self._loop, real_time_factor=values["real_time_factor"],
                watchdog_timeout_s=values["watchdog_timeout_s"], on_stop=self._publish_status,
                create_timer=lambda period_s, callback: self.create_timer(period_s, callback, clock=self._steady),
                answer_published=self._answer_local)
        else:
            self._pacing = LockstepPacing(self._loop, values["republish_timeout_s"])
        # subscriptions, services and timers
        self._command_sub = self.create_subscription(
            Float64MultiArray, fx.TOPIC_COMMANDS, self._pacing.on_command, fx.LOOP_QOS, raw=True)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(Trigger, "~/start", self._on_start)
        self._status_at = (time.monotonic(), 0.0)  # (wall, sim s) at the last status
        self.create_timer(HANDSHAKE_PERIOD_S, self._on_handshake_timer)
        self.create_timer(fx.STATUS_PERIOD_S, self._publish_status, clock=self._steady)

    def _answer_local(self) -> None:
        """A controller composed in this process answers the state just published now (the
        executor's answer_local, fxtsmc_node.loop_executor); elsewhere nothing."""
        answer = getattr(self.executor, "answer_local", None)
        if answer is not None:
            answer()

    def _make_plant(self, values: dict) -> PyBulletPlant:
        """The PyBullet plant of the scenario's robot with the sensing rows; ParameterError, one line, otherwise."""
        robot = self._scenario.robot
        try:  # the sensing rows first: their own one-line refusals (plant.encoder_resolution, ...)
            encoder_resolution(values["encoder_counts_per_rev"])
            coulomb_friction_per_joint(values["coulomb_friction"], robot.n_joints)
        except ValueError as error:
            raise ParameterError(str(error)) from None
        try:
            return PyBulletPlant.of_robot(robot, values["physics_rate_hz"],
                                          encoder_counts_per_rev=values["encoder_counts_per_rev"],
                                          coulomb_friction=values["coulomb_friction"])
        except ValueError as error:  # a URDF that passed urdf_robot's checks, which PyBullet still refuses
            source = next((name for name in ROBOT_SOURCES if values[name]), "scenario")
            raise ParameterError(f"{source}: {error}") from None

    def _publish_robot(self, values: dict) -> None:
        """/robot_description (the URDF the plant loaded, meshes as absolute file:// URIs) and
        /tf_static (the fixed joints' transforms), once each, transient local: a viewer or a
        recorder started later still gets them. The publishers are kept for the node's life."""
        source = values[ROBOT_DESCRIPTION] or values[URDF] or str(self._scenario.robot.urdf_path)
        try:
            description = viewer_description(source, mesh_dir=values[ROBOT_DESCRIPTION_ROOT] or None)
        except ValueError as error:  # the plant loaded it, so its meshes resolved: not expected
            raise ParameterError(f"robot_description: {error}") from None
        self._robot_description_pub = self.create_publisher(String, tf.TOPIC_ROBOT_DESCRIPTION,
                                                            tf.ROBOT_DESCRIPTION_QOS)
        self._robot_description_pub.publish(tf.robot_description_msg(description))
        self._tf_static_pub = self.create_publisher(TFMessage, tf.TOPIC_TF_STATIC, tf.TF_STATIC_QOS)
        self._tf_static_pub.publish(tf.tf_message(self._loop.plant.link_transforms().fixed, 0))

    def _epoch_acknowledged(self) -> None:
        """Wait until every subscriber of the epoch has acknowledged the current epoch (it is in
        their readers), so that it precedes the run's first state there; warn after
        EPOCH_ACK_TIMEOUT_S (a subscriber that died) and go on."""
        if not self._epoch_pub.wait_for_all_acked(Duration(seconds=EPOCH_ACK_TIMEOUT_S)):
            self.get_logger().warning(
                f"reset epoch {self._epoch} not acknowledged by every subscriber within {EPOCH_ACK_TIMEOUT_S:g} s; "
                "going on")

    # ------------------------------------------------------------ callbacks

    def _on_handshake_timer(self) -> None:
        if self._loop.done:
            return
        if not self._started:
            if (self._start_requested and self._state_pub.get_subscription_count() >= self._min_subscribers
                    and self._command_sub.get_publisher_count()):
                self._started = True
                self._epoch_acknowledged()
                self._pacing.start()
        else:
            self._pacing.check()

    def _publish_status(self) -> None:
        """The plant's status on /diagnostics (free_running.status_values: what it achieved)."""
        now = time.monotonic()
        (then, sim_then), sim_now = self._status_at, self._loop.plant.time
        self._status_at = (now, sim_now)
        free = self._pacing if self._mode == "free" and self._pacing.pace is not None else None
        warn, message, values = status_values(
            mode=self._mode, t=sim_now, running=self._started and not self._loop.done,
            real_time_factor_set=getattr(self._pacing, "real_time_factor", 1.0),
            real_time_factor_now=(sim_now - sim_then) / (now - then) if now > then else math.nan,
            bad_commands=self._loop.bad_commands, pace_resets=getattr(self._pacing, "pace_resets", 0),
            watchdog_tripped=free is not None and free.watchdog_tripped(now),
            free=None if free is None else free.figures, command_delay_steps=self._loop.command_delay_steps,
            warn_late_commands=self._warn_late_commands)
        level = fx.STATUS_WARN if warn else fx.STATUS_OK
        self._status_pub.publish(fx.status_array(self.NODE_NAME, level, message, values, time.time_ns()))

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate, then apply: from the next physics step, tick or check. The read-only rows
        are refused by rclpy before this is called."""
        try:
            checked = check_values(PLANT_PARAMETERS, {p.name: p.value for p in parameters})
            for name in checked:
                mode_rule(name, self._mode)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        if "perturbation" in checked:
            self._loop.tau_p_stale = self._loop.perturbation_on != checked["perturbation"]
            self._loop.perturbation_on = checked["perturbation"]
        if "republish_timeout_s" in checked:
            self._pacing.republish_timeout_s = checked["republish_timeout_s"]
        if "watchdog_timeout_s" in checked:
            self._pacing.figures.watchdog_timeout_s = checked["watchdog_timeout_s"]
        if "warn_late_commands" in checked:
            self._warn_late_commands = checked["warn_late_commands"]
        if "command_delay_steps" in checked:
            self._loop.command_delay_steps = checked["command_delay_steps"]
        if "real_time_factor" in checked:
            self._pacing.set_real_time_factor(checked["real_time_factor"])
        return SetParametersResult(successful=True)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self._start_requested = True
        response.success = True
        response.message = "started" if self._started else "starting once the controller is matched"
        return response

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        was_done = self._loop.done
        self._loop.restart()
        self._epoch += 1  # explicit: the other nodes never guess a reset from time going back
        self._epoch_pub.publish(UInt32(data=self._epoch))
        self._epoch_acknowledged()
        self._pacing.restart(was_done)
        if self._started:
            self._loop.publish_state()
        response.success, response.message = True, f"{self._scenario.name} reset to t = 0 (epoch {self._epoch})"
        return response

    def destroy_node(self) -> None:
        self._loop.plant.close()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(PlantNode, args)


if __name__ == "__main__":
    main()
