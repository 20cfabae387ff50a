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
human rate: the sim time `t` of the last state answered, `rms_e_rad` and `peak_e_rad` (the RMS and
the largest |e| per joint over the last second of sim time, error_window.ErrorWindow), `k`, the
law, its switching, the gains in force (under their parameter names), `theorem_ok`, the counters,
`commands_per_s` (wall, over the last status period) and the protective stop's state and bounds.
It comes from the start: until the first state of a run is answered, `t`, `rms_e_rad`,
`peak_e_rad` and `k` read "none". WARN when the gains are outside Theorem 1, a refusal counter
(REFUSAL_COUNTERS) rose since the last status, or the tracking is bad (error_window.tracking_warnings:
the RMS above `warn_rms_e_rad`, or more than `warn_rms_rise` times the one a second of sim time
before; approach_warning: some |e_i| of the last second past `warn_error_fraction` of its stop
bound), the message saying which; else OK. A control step only adds its e to the window; the
status is built in the timer.

Protective stop (protective_stop.ProtectiveStop, the `stop_*` parameters): every control step's
e, k and τ are checked against their bounds; the first breach trips it, in lockstep and free
mode alike (the node cannot tell them apart). From that step on every state is answered with the
stop's hold (`stop_hold`: brake, τ = −D q̇, or torque off; its diagnostics carry that τ), the
status is ERROR with the trip (quantity, joint, value, bound; published at once, then every
period), the trip is logged once and counted (`protective_stops`). It stays tripped, across a plant reset too, until `~/reset`
(std_srvs/Trigger) re-arms it: the law is built afresh and commands from the next state, the
error bound's rule taken from that state's error. A step that does not trip changes no float of
the command.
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
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_controller.error_window import ErrorWindow, RmsHistory, approach_warning, tracking_warnings
from fxtsmc_controller.gains import Gains, theorem_violations
from fxtsmc_controller.laws import law_for_robot
from fxtsmc_controller.parameters import (PARAMETERS, SPECS, STOP_PARAMETERS, WARN_PARAMETERS,
                                          configuration_from_parameters, gains_from_parameters, law_from_parameters,
                                          stop_limits_from_parameters, torque_limit_from_parameter,
                                          warn_from_parameters)
from fxtsmc_controller.protective_stop import ProtectiveStop, brake_damping
from fxtsmc_controller.reference_points import ReferencePoints
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_controller.velocity_estimate import FilteredDifference, velocity_filter_problem
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_node.node_main import spin_node
from fxtsmc_node.parameter_table import ParameterError, declare_table, integers_as_floats
from fxtsmc_node.reset_epoch import stamp_rule_following_the_plant

WARN_PERIOD_S = 2.0
REFUSAL_COUNTERS = ("bad_joint_states", "bad_references", "unreferenced_states")  # a rise makes the status WARN


class ControllerNode(Node):
    NODE_NAME = "fxtsmc_controller"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        # parameters, from the one table, checked together (ParameterError: one line, exit 2)
        config = configuration_from_parameters(declare_table(self, PARAMETERS))
        joints, gains, limit, law = config.joints, config.gains, config.torque_limit, config.law
        # q̇ estimated from the positions (None: the joint state's velocity)
        self._velocity_estimate = (FilteredDifference(config.velocity[1], gains.n_joints)
                                   if config.velocity[0] == "filtered_difference" else None)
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
        self._rms_history = RmsHistory()  # the status's RMS a second of sim time ago
        self._warn = config.warn  # {warn_rms_e_rad, warn_rms_rise, warn_error_fraction}
        self._stop = ProtectiveStop(joints, config.stop_limits, limit, self._brake_damping(law[1]))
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
        self.create_service(Trigger, "~/reset", self._on_reset)  # re-arms the protective stop
        self._stamps = stamp_rule_following_the_plant(self)  # over the states answered
        # timers
        self.create_timer(fx.STATUS_PERIOD_S, self._on_status_timer, clock=self._status_clock)

    def _brake_damping(self, switching: Switching):
        """The stop's brake from the law's inertia bound and control period (None: torque off)."""
        return brake_damping(switching.inertia_bound, switching.period_s, len(self._joints))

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
        try:
            stop_limits = stop_limits_from_parameters(self._stop.limits, changes, self._gains.n_joints)
            warn = warn_from_parameters(self._warn, changes)
            if set(changes) - set(STOP_PARAMETERS) - set(WARN_PARAMETERS):  # the law's: swapped in at the next step
                self._next = self._next_law(changes)
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._stop.configure(stop_limits)  # checked from the next step on
        self._warn = warn
        last = self._stamps.last_ns
        self.get_logger().info(
            f"{', '.join(sorted(changes))} accepted; in force from the next control step (the last state answered: "
            + ("none" if last is None else f"t = {last / 1e9:.9f} s") + ")")
        return SetParametersResult(successful=True)

    def _next_law(self, changes: dict) -> tuple:
        """Gains, torque limit or law in `changes` validated and built: the next (gains, torque_limit,
        theorem_ok, law choice, law), swapped in at the next control step; ParameterError with the
        reason they are refused."""
        gains, limit, _, law = (
            (self._gains, self._torque_limit, None, self._law_choice) if self._next is None else self._next[:4])
        gains = gains_from_parameters(gains, changes)
        if "torque_limit" in changes:
            limit = torque_limit_from_parameter(changes["torque_limit"], gains.n_joints)
        law = law_from_parameters(law, changes, gains.n_joints)
        if self._velocity_estimate is not None:  # a new control period keeps the filter below Nyquist
            if velocity_filter_problem(self._velocity_estimate.cutoff_hz, law[1].period_s):
                raise ParameterError(f"control_period_s: {law[1].period_s:g} s puts the Nyquist frequency at or "
                                     f"below velocity_filter_hz ({self._velocity_estimate.cutoff_hz:g} Hz, read-only)")
        try:
            built = self._build_law(gains, limit, law)
        except ValueError as error:  # a comparison law on a robot without a model
            raise ParameterError(str(error)) from None
        return gains, limit, self._check_theorem(gains), law, built

    def _new_run(self, t_ns: int) -> None:
        """The plant was reset (StampRule NEW_RUN): nothing of the last run is kept."""
        self._publish_diagnostics()  # the last run's, before the new run's
        self._answered, self._pending_state = None, None
        self._references.clear()
        self._error_window.clear()
        self._rms_history.clear()
        self._stop.new_run()  # the error rule from this run's e(0); a trip stays until ~/reset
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
            self._stop.configure(torque_limit=self._torque_limit, damping=self._brake_damping(self._law_choice[1]))
        q_dot = state.q_dot if self._velocity_estimate is None else self._velocity_estimate.update(state.t_ns, state.q)
        try:
            terms = self._law(state.q, q_dot, (reference.q_d, reference.q_dot_d, reference.q_ddot_d))
        except ValueError as error:  # a comparison law given a reference without accelerations
            self._counters["bad_references"] += 1
            self.get_logger().warning(f"no command: {error}", throttle_duration_sec=WARN_PERIOD_S)
            return
        trip = self._stop.check(state.t_ns, terms.e, terms.k, terms.tau)  # a non-finite τ trips it too
        if self._stop.tripped is not None:  # the stop's hold, for this state and every one until ~/reset
            terms = terms._replace(tau=self._stop.hold_torque(q_dot))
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
        if trip is not None:
            self.get_logger().error(
                f"{trip.message()}; {self._stop.hold} until re-armed: ros2 service call "
                f"/{self.NODE_NAME}/reset std_srvs/srv/Trigger ({self._stop.trips} protective stops so far)")
            self._on_status_timer()  # ERROR now, not at the next period

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        """Re-arm the protective stop: the law afresh (any memory of the tripped run gone), from the
        next state answered; its error rule from that state's error."""
        cleared = self._stop.arm()
        response.success = True
        if cleared is None:
            response.message = f"armed already: nothing to clear ({self._stop.trips} protective stops so far)"
        else:
            self._law = self._build_law(self._gains, self._torque_limit, self._law_choice)
            response.message = (f"re-armed: cleared the {cleared.message()}; the law commands again from the next "
                                "state")
        self.get_logger().info(response.message)
        return response

    def _publish_diagnostics(self) -> None:
        """The diagnostics of the steps answered since the last call, in order."""
        due, self._diagnostics_due = self._diagnostics_due, []
        for t_ns, terms, theorem_ok, law, switching, counters in due:
            self._diagnostics_pub.publish(wire.diagnostics_bytes(
                t=t_ns / 1e9, e=terms.e, e_dot=terms.e_dot, s=terms.s, tau=terms.tau, k=terms.k,
                theorem_ok=theorem_ok, law=law, switching=switching, **counters))

    def _on_status_timer(self) -> None:
        """The status on /diagnostics: ERROR while the protective stop is tripped; else WARN when
        the gains are outside Theorem 1, a refusal counter rose since the last status, or the RMS
        of e is above warn_rms_e_rad or rose by more than warn_rms_rise in a second, or |e| came past
        warn_error_fraction of its stop bound; else OK."""
        now_ns = self._status_clock.now().nanoseconds
        (last_ns, last_counters), counters = self._last_status, dict(self._counters)
        self._last_status = (now_ns, counters)
        law, switching = self._law_choice[0], self._law_choice[1].variant
        outside = [violation.split(":")[0] for violation in theorem_violations(self._gains)]  # the gains' names
        warnings = [f"outside Theorem 1: {', '.join(outside)}"] if outside else []
        warnings += [f"{name} +{counters[name] - last_counters[name]}" for name in REFUSAL_COUNTERS
                     if counters[name] > last_counters[name]]
        rms, peak = self._error_window.rms(), self._error_window.peak()
        if self._answered is None:  # no state answered in this run yet
            t = k = "none"
            summary = f"no state answered yet, {law} {switching}"
        else:
            t_ns, k = self._answered[0].t_ns, self._answered[2]
            t = t_ns / 1e9
            rms_text = "none" if rms is None else f"{rms.max():.2g} rad (max joint)"
            if rms is not None:
                earlier = self._rms_history.earlier(t_ns)
                self._rms_history.add(t_ns, float(rms.max()))
                warnings += tracking_warnings(float(rms.max()), earlier, self._warn["warn_rms_e_rad"],
                                              self._warn["warn_rms_rise"])
                bound = self._stop.error_bound
                near = None if bound is None else approach_warning(
                    peak, bound, self._warn["warn_error_fraction"], self._joints)
                warnings += [near] if near else []
            summary = f"rms e {rms_text} over {self._error_window.window_s:g} s, k {k:.3g}, {law} {switching}"
        values = {"t": t, "rms_e_rad": "none" if rms is None else rms, "peak_e_rad": "none" if peak is None else peak,
                  "joints": self._joints, "k": k,
                  "law": law, "switching": switching, **self._gains.as_dict(), "torque_limit": self._torque_limit,
                  "theorem_ok": str(not outside).lower(), **counters,
                  "commands_per_s": round((counters["commands"] - last_counters["commands"]) * 1e9
                                          / max(now_ns - last_ns, 1), 1),
                  **self._stop_values()}
        trip = self._stop.tripped
        level = fx.STATUS_ERROR if trip is not None else fx.STATUS_WARN if warnings else fx.STATUS_OK
        stopped = [] if trip is None else [f"{trip.message()}, {self._stop.hold} until ~/reset"]
        self._status_pub.publish(fx.status_array(
            self.NODE_NAME, level, "; ".join([*stopped, *warnings, summary]), values, time.time_ns()))

    def _stop_values(self) -> dict:
        """The status's key/values of the protective stop and the tracking warnings: its state, the
        bounds in force ("none" for the error's before the first state when by rule), the trip."""
        stop, bound = self._stop, self._stop.error_bound
        trip = {} if stop.tripped is None else stop.tripped.values()
        return {"protective_stop": "armed" if stop.tripped is None else "tripped", "protective_stops": stop.trips,
                "stop_error_rad": "none" if bound is None else bound, "stop_k_max": stop.k_bound,
                "stop_torque_rate": stop.limits.torque_rate, "stop_hold": stop.hold, **self._warn, **trip}


def main(args=None) -> None:
    spin_node(ControllerNode, args)


if __name__ == "__main__":
    main()
