"""Node `fxtsmc_trajectory`: the scenario's reference q_d, q̇_d, q̈_d on /reference.

Driven by /clock, not by a timer: for every clock tick t (the plant publishes one with each
joint state) it publishes the reference at exactly t, stamped t (or the next one, see lead_s),
so the controller finds the reference of each state by its stamp and lockstep runs stay exact.

With `time_grid_hz` > 0 the stamp is snapped to the plant's physics grid before sampling:
t = round(t_ns · f / 1e9) · (1/f), the same float the plant's clock `step · (1/f)` holds, so
the reference is bit-identical to the in-process loop's `reference.sample(plant.time)`.

With `lead_s` > 0 (bring-up sets one control period) each tick t also publishes the reference
at t + lead_s, so the controller holds the next state's reference before that state exists and
a lockstep step waits on two hops (plant -> controller -> plant), not three. The reference at t
itself goes out only when it was not sent ahead: on the first tick, on the first tick after a
reset, when the clock ran past the lead, and again whenever the plant republishes a tick.
Ticks follow the one stamp rule of the loop (interface.StampRule): a tick before t = 0, or
older than the last one without a new reset epoch from the plant, is refused (counted,
warned); a reset is the plant's epoch changing, never guessed from time going back.
With `horizon_s` > 0 (bring-up sets the run's duration) nothing is sent ahead past it, so a
run's bag holds exactly one reference per state.
Parameters: the table in fxtsmc_sim.node_parameters; `lead_s` and `horizon_s` set at run time
apply from the next tick, `scenario` and `time_grid_hz` are read-only.
"""

from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_msgs_py.node_main import spin_node
from fxtsmc_msgs_py.parameter_table import ParameterError, check_values, declare_table, integers_as_floats
from fxtsmc_msgs_py.reset_epoch import stamp_rule_following_the_plant
from fxtsmc_sim.node_parameters import TRAJECTORY_PARAMETERS, horizon_ns
from fxtsmc_sim.scenarios import get_scenario

WARN_PERIOD_S = 2.0


def sample_time_s(t_ns: int, time_grid_hz: float) -> float:
    """The sim time (s) at which to sample the reference for a stamp of t_ns."""
    if time_grid_hz > 0.0:
        return round(t_ns * time_grid_hz / 1e9) * (1.0 / time_grid_hz)
    return t_ns / 1e9


class TrajectoryNode(Node):
    NODE_NAME = "fxtsmc_trajectory"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME, parameter_overrides=[Parameter("use_sim_time", value=True)])
        # parameters, from the one table (fxtsmc_sim.node_parameters)
        values = check_values(TRAJECTORY_PARAMETERS, declare_table(self, TRAJECTORY_PARAMETERS))
        if isinstance(values, str):
            raise ParameterError(values)
        scenario = get_scenario(values["scenario"])
        self._time_grid_hz = values["time_grid_hz"]
        self._lead_s, self._horizon_s = values["lead_s"], values["horizon_s"]
        self._lead_ns = fx.time_to_ns(self._lead_s)
        self._horizon_ns = horizon_ns(self._horizon_s, self._lead_ns)
        self.add_pre_set_parameters_callback(lambda parameters: integers_as_floats(TRAJECTORY_PARAMETERS, parameters))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        # the last stamp sent ahead (the last tick handled and the reset epoch: the stamp rule, below)
        self._ahead_ns = None
        self._refused_ticks = 0
        self._joints = scenario.robot.joint_names
        self._reference = scenario.reference
        # publishers
        self._reference_pub = self.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.STREAM_QOS)
        # subscriptions
        self.create_subscription(Clock, fx.TOPIC_CLOCK, self._on_clock, fx.LOOP_QOS, raw=True)
        self._ticks = stamp_rule_following_the_plant(self)  # the last tick handled, the reset epoch

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate, then apply from the next clock tick (scenario and time_grid_hz are
        read-only: rclpy refuses them before this is called)."""
        checked = check_values(TRAJECTORY_PARAMETERS, {p.name: p.value for p in parameters})
        if isinstance(checked, str):
            return SetParametersResult(successful=False, reason=checked)
        self._lead_s = checked.get("lead_s", self._lead_s)
        self._horizon_s = checked.get("horizon_s", self._horizon_s)
        self._lead_ns = fx.time_to_ns(self._lead_s)
        self._horizon_ns = horizon_ns(self._horizon_s, self._lead_ns)
        return SetParametersResult(successful=True)

    def _on_clock(self, raw: bytes) -> None:
        t_ns = wire.clock_ns(raw)
        verdict = self._ticks.verdict(t_ns)
        if verdict in (fx.NEGATIVE, fx.OLDER):
            self._refused_ticks += 1
            self.get_logger().warning(
                f"clock tick refused ({self._refused_ticks} so far): {self._ticks.reason(t_ns, verdict)}",
                throttle_duration_sec=WARN_PERIOD_S)
            return
        if verdict == fx.NEW_RUN:  # the plant was reset: a first tick again
            self._ahead_ns = None
            self.get_logger().info(f"new run (reset epoch {self._ticks.run_epoch}) from t = {t_ns / 1e9:.9f} s")
        if verdict == fx.REPEAT or self._ahead_ns != t_ns:  # the plant republished it, or not sent ahead
            self._publish(t_ns)
        if self._lead_ns:  # the stamp the plant will give that time (its grid, when it has one)
            ahead_ns = t_ns + self._lead_ns
            if self._time_grid_hz > 0.0:
                ahead_ns = fx.time_to_ns(sample_time_s(ahead_ns, self._time_grid_hz))
            if self._horizon_ns is None or ahead_ns <= self._horizon_ns:
                self._ahead_ns = ahead_ns
                self._publish(ahead_ns)
        self._ticks.handled(t_ns)

    def _publish(self, t_ns: int) -> None:
        sample = self._reference.sample(sample_time_s(t_ns, self._time_grid_hz))
        self._reference_pub.publish(
            wire.reference_bytes(self._joints, sample.q_d, sample.q_dot_d, sample.q_ddot_d, t_ns))


def main(args=None) -> None:
    spin_node(TrajectoryNode, args)


if __name__ == "__main__":
    main()
