"""Node `fxtsmc_controller`: the law (8) between /joint_states + /reference and the commands.

For each joint state it evaluates the reference at the state's own time (reference_points:
the point itself at a point's time, JointTrajectoryController's Hermite segment between two
points), computes the law once and publishes exactly one command (labelled with the stamp it
answers) and one diagnostics message (at its next wake, a guard condition's: off the path from
state to command). A state later than every reference point waits for the
next window (in lockstep the plant waits with it); a state that no reference covers (before
the first point held, or replaced by a newer state while it waited) gets no command and is
counted (`unreferenced_states` in the diagnostics) and warned about. Its time comes from the
stamps it receives: it does not subscribe to /clock (use_sim_time stays false).
The law is the `law` parameter (the paper's, or a comparison law with the exact model of
arm3), its switching term sampled as `switching` says. New gains, law or
variant are validated in the on-set callback and swapped in whole at the next control step; the
implicit_integral variant's integral carries over when it stays in force (its torque kept, rescaled
to the new m̂ α/h: bumpless) and starts from zero when the variant is switched to it.
The law's q̇ is the joint state's velocity, or with `velocity_source` filtered_difference the
estimate from the positions (velocity_estimate.FilteredDifference, cutoff `velocity_filter_hz`):
updated once per state answered (a republished stamp is not counted twice) and reset with the run.

Stamps follow the loop's one rule (interface.StampRule), judged against the last state
answered: a joint state or a reference window whose first point is stamped before t = 0, or
older than that state while the plant's reset epoch is unchanged (a window keeps its points
after that state, if it has any), is refused (bad_joint_states, bad_references; a throttled
warning with the reason). The same stamp again is the plant republishing a state whose command
was lost: the command sent for it goes out again, byte for byte, without running the law (it
may hold state) and without diagnostics (`commands` counts it: commands sent, not states
answered). A new epoch (the plant was reset) starts a new run: no stamp answered, no command
kept, no pending state or reference, the law afresh.

Status: every interface.STATUS_PERIOD_S of wall time (a steady-clock timer) a
diagnostic_msgs/DiagnosticArray on /diagnostics, which `ros2 topic echo /diagnostics` shows at a
human rate: the sim time `t` of the last state answered, `rms_e_rad` (per joint over the last
second of sim time, error_window.ErrorWindow), `k`, the law, its switching, the gains in force
(under their parameter names), `theorem_ok`, the counters and `commands_per_s` (wall, over the
last status period). It comes from the start: until the first state of a run is answered, `t`,
`rms_e_rad` and `k` read "none". WARN when the gains are outside Theorem 1 or a refusal counter
(REFUSAL_COUNTERS) rose since the last status, the message saying which; else OK. A control step
only adds its e to the window; the status is built in the timer.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rcl_interfaces.msg import SetParametersResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_controller.error_window import ErrorWindow
from fxtsmc_controller.gains import Gains, theorem_violations
from fxtsmc_controller.laws import law_for_robot
from fxtsmc_controller.parameters import (
    LAW_PARAMETERS, PARAMETERS, SPECS, gains_from_parameters, joints_from_parameter,
    law_from_parameters, torque_limit_from_parameter, velocity_from_parameters,
)
from fxtsmc_controller.reference_points import ReferencePoints
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_controller.velocity_estimate import FilteredDifference, velocity_filter_problem
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_msgs_py.node_main import spin_node
from fxtsmc_msgs_py.parameter_table import ParameterError, declare_table, integers_as_floats
from fxtsmc_msgs_py.reset_epoch import stamp_rule_following_the_plant

WARN_PERIOD_S = 2.0
REFUSAL_COUNTERS = ("bad_joint_states", "bad_references", "unreferenced_states")  # a rise makes the status WARN


class ControllerNode(Node):
    NODE_NAME = "fxtsmc_controller"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        # parameters, from the one table
        values = declare_table(self, PARAMETERS)
        # One entry of every gain per joint: the joint count comes from `joints` (read-only).
        n_joints = len(values["joints"]) if isinstance(values["joints"], (list, tuple)) else 1
        gains = gains_from_parameters(Gains.uniform(max(n_joints, 1)), values)
        if isinstance(gains, str):
            raise ParameterError(gains)
        joints = joints_from_parameter(values["joints"], gains.n_joints)
        limit = torque_limit_from_parameter(values["torque_limit"], gains.n_joints)
        law = law_from_parameters((values["law"], Switching()), {n: values[n] for n in LAW_PARAMETERS},
                                  gains.n_joints)
        for result in (joints, limit, law):
            if isinstance(result, str):
                raise ParameterError(result)
        velocity = velocity_from_parameters(values, law[1].period_s)  # its cutoff against the control period
        if isinstance(velocity, str):
            raise ParameterError(velocity)
        # q̇ estimated from the positions (None: the joint state's velocity)
        self._velocity_estimate = (FilteredDifference(velocity[1], gains.n_joints)
                                   if velocity[0] == "filtered_difference" else None)
        self._joints, self._gains, self._torque_limit = joints, gains, limit
        self._law_choice = law  # (name, Switching)
        try:
            self._law = self._build_law(gains, limit, law)
        except ValueError as error:  # a comparison law on a robot without a model
            raise ParameterError(str(error)) from None
        self._theorem_ok = self._check_theorem(gains)
        # (gains, torque_limit, theorem_ok, law choice, law) validated, applied at the next step
        self._next = None
        self._counters = dict(commands=0, bad_joint_states=0, bad_references=0, unreferenced_states=0,
                              gain_updates=0)
        self._pending_state = None  # the newest state not answered yet, waiting for its reference
        self._references = ReferencePoints()
        self._answered = None  # (state, command bytes, k) last answered: the command sent again when republished
        self._repeats = 0
        self._error_window = ErrorWindow(gains.n_joints, law[1].period_s)  # e over the last second, for the status
        self._status_clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._last_status = (self._status_clock.now().nanoseconds, dict(self._counters))  # (wall ns, counters)
        self.add_pre_set_parameters_callback(lambda parameters: integers_as_floats(PARAMETERS, parameters))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # publishers
        self._command_pub = self.create_publisher(
            Float64MultiArray, fx.TOPIC_COMMANDS, fx.PUBLISHER_QOS)
        self._diagnostics_due = []  # (t_ns, terms, theorem_ok, law, switching, counters) not published yet
        self._diagnostics_guard = self.create_guard_condition(self._publish_diagnostics)
        self._diagnostics_pub = self.create_publisher(
            Float64MultiArray, fx.TOPIC_DIAGNOSTICS, fx.PUBLISHER_QOS)
        self._status_pub = self.create_publisher(DiagnosticArray, fx.TOPIC_STATUS, fx.STATUS_QOS)
        # subscriptions
        self.create_subscription(JointState, fx.TOPIC_JOINT_STATES, self._on_joint_state, fx.LOOP_QOS, raw=True)
        self.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, self._on_reference, fx.REFERENCE_QOS, raw=True)
        self._stamps = stamp_rule_following_the_plant(self)  # over the states answered
        # timers
        self.create_timer(fx.STATUS_PERIOD_S, self._on_status_timer, clock=self._status_clock)

    def _build_law(self, gains, limit, law_choice):
        """The law for this node's joints (laws.law_for_robot: the exact model of a comparison
        law is the robot's with these joints, if it has one); ValueError saying why not."""
        name, switching = law_choice
        return law_for_robot(self._joints, name, gains=gains, torque_limit=limit, switching=switching)

    def _check_theorem(self, gains: Gains) -> bool:
        """True when the gains meet Theorem 1's conditions; warns (throttled) otherwise."""
        violations = theorem_violations(gains)
        if violations:
            self.get_logger().warning("gains accepted, but outside Theorem 1: " + "; ".join(violations),
                                      throttle_duration_sec=WARN_PERIOD_S)
        return not violations

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        """Validate, then apply (at the next control step); reject with the reason."""
        changes = {p.name: p.value for p in parameters if p.name in SPECS}
        if not changes:
            return SetParametersResult(successful=True)
        gains, limit, _, law = (
            (self._gains, self._torque_limit, None, self._law_choice) if self._next is None else self._next[:4])
        gains = gains_from_parameters(gains, changes)
        if isinstance(gains, str):
            return SetParametersResult(successful=False, reason=gains)
        if "torque_limit" in changes:
            limit = torque_limit_from_parameter(changes["torque_limit"], gains.n_joints)
            if isinstance(limit, str):
                return SetParametersResult(successful=False, reason=limit)
        law = law_from_parameters(law, changes, gains.n_joints)
        if isinstance(law, str):
            return SetParametersResult(successful=False, reason=law)
        if self._velocity_estimate is not None:  # a new control period keeps the filter below Nyquist
            if velocity_filter_problem(self._velocity_estimate.cutoff_hz, law[1].period_s):
                return SetParametersResult(successful=False, reason=(
                    f"control_period_s: {law[1].period_s:g} s puts the Nyquist frequency at or below "
                    f"velocity_filter_hz ({self._velocity_estimate.cutoff_hz:g} Hz, read-only)"))
        try:
            built = self._build_law(gains, limit, law)
        except ValueError as error:  # a comparison law on a robot without a model
            return SetParametersResult(successful=False, reason=str(error))
        self._next = (gains, limit, self._check_theorem(gains), law, built)
        last = self._stamps.last_ns
        self.get_logger().info(
            f"{', '.join(sorted(changes))} accepted; in force from the next control step (the last state answered: "
            + ("none" if last is None else f"t = {last / 1e9:.9f} s") + ")")
        return SetParametersResult(successful=True)

    def _new_run(self, t_ns: int) -> None:
        """The plant was reset (StampRule NEW_RUN): nothing of the last run is kept."""
        self._publish_diagnostics()  # the last run's, before the new run's
        self._answered, self._pending_state = None, None
        self._references.clear()
        self._error_window.clear()
        if self._velocity_estimate is not None:
            self._velocity_estimate.reset()
        self._law = self._build_law(self._gains, self._torque_limit, self._law_choice)  # any memory afresh
        self.get_logger().info(f"new run (reset epoch {self._stamps.run_epoch}) from t = {t_ns / 1e9:.9f} s")

    def _refuse_state(self, reason: str) -> None:
        self._counters["bad_joint_states"] += 1
        self.get_logger().warning(f"joint state refused: {reason}", throttle_duration_sec=WARN_PERIOD_S)

    def _refuse_reference(self, reason: str) -> None:
        self._counters["bad_references"] += 1
        self.get_logger().warning(f"reference refused: {reason}", throttle_duration_sec=WARN_PERIOD_S)

    def _on_joint_state(self, raw: bytes) -> None:
        try:
            state = wire.joint_state_from_bytes(raw, self._joints)
        except ValueError as error:
            self._refuse_state(str(error))
            return
        verdict = self._stamps.verdict(state.t_ns)
        if verdict in (fx.NEGATIVE, fx.OLDER):
            self._refuse_state(self._stamps.reason(state.t_ns, verdict))
        elif verdict == fx.REPEAT:
            self._answer_again(state)
        else:
            if verdict == fx.NEW_RUN:
                self._new_run(state.t_ns)
            waiting = self._pending_state
            if waiting is not None and waiting.t_ns != state.t_ns:  # not the same state republished
                self._unreferenced(waiting.t_ns, "a newer state came before a reference covering it")
            self._pending_state = state
            self._try_step()

    def _answer_again(self, state) -> None:
        """The state last answered, republished: its command again, the same bytes."""
        answered, command, _ = self._answered
        if not (np.array_equal(state.q, answered.q) and np.array_equal(state.q_dot, answered.q_dot)):
            self._refuse_state(f"stamp {state.t_ns / 1e9:.9f} s is the last one answered, but its positions or "
                               "velocities differ (a republished state is the same state)")
            return
        self._command_pub.publish(command)
        self._counters["commands"] += 1
        self._repeats += 1
        self.get_logger().info(
            f"the state at t = {state.t_ns / 1e9:.9f} s again (republished: its command was lost); the same "
            f"command sent again ({self._repeats} so far)", throttle_duration_sec=WARN_PERIOD_S)

    def _unreferenced(self, t_ns: int, why: str) -> None:
        self._counters["unreferenced_states"] += 1
        self.get_logger().warning(
            f"no command for the state at t = {t_ns / 1e9:.9f} s: {why} "
            f"({self._counters['unreferenced_states']} such states so far)", throttle_duration_sec=WARN_PERIOD_S)

    def _on_reference(self, raw: bytes) -> None:
        """A window of reference points. Judged by the stamp rule at its first point; one that
        starts at or before the last state answered (in this run) keeps only its later points."""
        try:
            window = wire.reference_window_from_bytes(raw, self._joints)
        except ValueError as error:
            self._refuse_reference(str(error))
            return
        verdict = self._stamps.verdict(window.t_ns[0])
        if verdict == fx.NEGATIVE:
            self._refuse_reference(self._stamps.reason(window.t_ns[0], verdict))
            return
        if verdict in (fx.OLDER, fx.REPEAT):
            later = next((i for i, t in enumerate(window.t_ns) if t > self._stamps.last_ns), None)
            if later is None:  # nothing after the state answered last
                if verdict == fx.OLDER:
                    self._refuse_reference(self._stamps.reason(window.t_ns[-1], verdict))
                return  # REPEAT: the points of a republished tick, answered already
            window = fx.ReferenceWindow(window.t_ns[later:], window.q_d[later:], window.q_dot_d[later:],
                                        None if window.q_ddot_d is None else window.q_ddot_d[later:])
        if verdict == fx.NEW_RUN:
            self._new_run(window.t_ns[0])
        self._references.add(*window)
        self._try_step()

    def _try_step(self) -> None:
        """One control step when the reference covers the pending joint state's time."""
        state = self._pending_state
        if state is None:
            return
        self._publish_diagnostics()  # any still due, before this step's
        reference = self._references.at(state.t_ns)
        if reference is None:
            first = self._references.first_ns
            if first is not None and state.t_ns < first:
                self._pending_state = None
                self._unreferenced(state.t_ns, f"the reference held starts later, at t = {first / 1e9:.9f} s")
            return  # else: wait for the window that covers it
        self._pending_state = None
        if self._next is not None:  # new gains or law, swapped in whole
            replaced = self._law
            (self._gains, self._torque_limit, self._theorem_ok, self._law_choice, self._law), self._next = (
                self._next, None)
            if hasattr(self._law, "take_integral_from"):  # implicit_integral: its integral torque carried
                self._law.take_integral_from(replaced)
            self._counters["gain_updates"] += 1
            if self._law_choice[1].period_s != self._error_window.period_s:  # bins of the new control period
                self._error_window = ErrorWindow(self._gains.n_joints, self._law_choice[1].period_s)
        q_dot = state.q_dot if self._velocity_estimate is None else self._velocity_estimate.update(state.t_ns, state.q)
        try:
            terms = self._law(state.q, q_dot, (reference.q_d, reference.q_dot_d, reference.q_ddot_d))
        except ValueError as error:  # a comparison law given a reference without accelerations
            self._counters["bad_references"] += 1
            self.get_logger().warning(f"no command: {error}", throttle_duration_sec=WARN_PERIOD_S)
            return
        if not np.all(np.isfinite(terms.tau)):  # only with torque_limit = inf and huge s
            self.get_logger().error(f"non-finite torque {terms.tau.tolist()}; no command",
                                    throttle_duration_sec=WARN_PERIOD_S)
            return
        command = wire.command_bytes(terms.tau, answers_ns=state.t_ns)
        self._command_pub.publish(command)
        self._answered = (state, command, terms.k)
        self._stamps.handled(state.t_ns)
        self._error_window.add(state.t_ns, terms.e)
        self._references.drop_before(state.t_ns)
        self._counters["commands"] += 1
        # The diagnostics after the command is on its way: a guard condition publishes them at the
        # next wake (composed with the plant, after the plant has taken the command).
        self._diagnostics_due.append((state.t_ns, terms, float(self._theorem_ok), self._law_choice[0],
                                      self._law_choice[1].variant, dict(self._counters)))
        self._diagnostics_guard.trigger()

    def _publish_diagnostics(self) -> None:
        """The diagnostics of the steps answered since the last call, in order."""
        due, self._diagnostics_due = self._diagnostics_due, []
        for t_ns, terms, theorem_ok, law, switching, counters in due:
            self._diagnostics_pub.publish(wire.diagnostics_bytes(
                t=t_ns / 1e9, e=terms.e, e_dot=terms.e_dot, s=terms.s, tau=terms.tau, k=terms.k,
                theorem_ok=theorem_ok, law=law, switching=switching, **counters))

    def _on_status_timer(self) -> None:
        """The status on /diagnostics: WARN when the gains are outside Theorem 1 or a refusal
        counter rose since the last status, else OK."""
        now_ns = self._status_clock.now().nanoseconds
        (last_ns, last_counters), counters = self._last_status, dict(self._counters)
        self._last_status = (now_ns, counters)
        law, switching = self._law_choice[0], self._law_choice[1].variant
        outside = [violation.split(":")[0] for violation in theorem_violations(self._gains)]  # the gains' names
        warnings = [f"outside Theorem 1: {', '.join(outside)}"] if outside else []
        warnings += [f"{name} +{counters[name] - last_counters[name]}" for name in REFUSAL_COUNTERS
                     if counters[name] > last_counters[name]]
        rms = self._error_window.rms()
        if self._answered is None:  # no state answered in this run yet
            t = k = "none"
            summary = f"no state answered yet, {law} {switching}"
        else:
            t, k = self._answered[0].t_ns / 1e9, self._answered[2]
            rms_text = "none" if rms is None else f"{rms.max():.2g} rad (max joint)"
            summary = f"rms e {rms_text} over {self._error_window.window_s:g} s, k {k:.3g}, {law} {switching}"
        values = {"t": t, "rms_e_rad": "none" if rms is None else rms, "joints": self._joints, "k": k,
                  "law": law, "switching": switching, **self._gains.as_dict(), "torque_limit": self._torque_limit,
                  "theorem_ok": str(not outside).lower(), **counters,
                  "commands_per_s": round((counters["commands"] - last_counters["commands"]) * 1e9
                                          / max(now_ns - last_ns, 1), 1)}
        level = fx.STATUS_WARN if warnings else fx.STATUS_OK
        self._status_pub.publish(
            fx.status_array(self.NODE_NAME, level, "; ".join([*warnings, summary]), values, time.time_ns()))


def main(args=None) -> None:
    spin_node(ControllerNode, args)


if __name__ == "__main__":
    main()
