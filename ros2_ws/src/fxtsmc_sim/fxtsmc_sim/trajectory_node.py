"""Node `fxtsmc_trajectory`: the scenario's reference q_d, q̇_d, q̈_d on /reference, in windows.

Each /reference message is a window of points on the plant's control grid (time_from_start
from its header stamp), as ros2_control's JointTrajectoryController takes a trajectory: at
1 kHz with window_s = 0.1 s, one message per 100 states. It is driven by /clock, not by a
timer: at a tick t it publishes the next windows until the points sent reach t + window_s, so
the controller holds the reference of every state up to the plant's next tick before those
states exist (keep window_s at least the plant's clock period; a shorter one still runs, the
controller waiting for each late window). It takes its time from the ticks alone
(use_sim_time stays false: no second /clock subscription).

The points are the plant's times: control step k at the plant's physics step
round(k · time_grid_hz / control_rate_hz), t = step · (1/time_grid_hz), the same float the
plant's clock holds, sampled with the same floats as the in-process loop (SinusoidSum.
sample_many), so a lockstep run is bit-identical to it. With time_grid_hz = 0 the points are
at k / control_rate_hz.

A tick the plant republishes (the same stamp again: an answer was lost, perhaps a window during
discovery) brings the points from t on again; a tick past the points sent (a clock that jumped)
starts the windows at itself. Ticks follow the one stamp rule of the loop
(interface.StampRule): a tick before t = 0, or older than the last one without a new reset
epoch from the plant, is refused (counted, warned); a reset is the plant's epoch changing,
never guessed from time going back, and starts the windows afresh from its first tick. With
`horizon_s` > 0 (bring-up sets the run's duration) no point goes past it, so a run's bag holds
exactly one reference per state.
Parameters: the table in fxtsmc_sim.node_parameters; `window_s` and `horizon_s` set at run
time apply from the next tick, `scenario`, `urdf`, `robot_description`, `time_grid_hz` and
`control_rate_hz` are read-only (with a URDF, the reference is scenario_from_urdf's and its
joints the URDF's).
"""

from __future__ import annotations

import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_node.node_main import spin_node
from fxtsmc_node.parameter_table import ParameterError, check_values, integers_as_floats
from fxtsmc_node.reset_epoch import stamp_rule_following_the_plant
from fxtsmc_sim.node_parameters import TRAJECTORY_PARAMETERS, declare_scenario_table

WARN_PERIOD_S = 2.0


def point_times(first: int, count: int, control_rate_hz: float, time_grid_hz: float) -> np.ndarray:
    """The sim times (s) of control steps first .. first + count - 1: on the plant's physics
    grid (its step index times 1/time_grid_hz, the plant's own float) when time_grid_hz > 0."""
    k = np.arange(first, first + count)
    if time_grid_hz > 0.0:
        return np.rint(k * (time_grid_hz / control_rate_hz)).astype(np.int64) * (1.0 / time_grid_hz)
    return k * (1.0 / control_rate_hz)


class TrajectoryNode(Node):
    NODE_NAME = "fxtsmc_trajectory"

    def __init__(self) -> None:
        super().__init__(self.NODE_NAME)
        # parameters, from the one table (fxtsmc_sim.node_parameters)
        values, scenario = declare_scenario_table(self, TRAJECTORY_PARAMETERS)  # a built-in one, or a URDF's
        self._time_grid_hz, self._control_rate_hz = values["time_grid_hz"], values["control_rate_hz"]
        self._apply(values)
        self.add_pre_set_parameters_callback(lambda parameters: integers_as_floats(TRAJECTORY_PARAMETERS, parameters))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._next_k = None  # the first control step not yet sent (None: a run's first tick is to come)
        self._refused_ticks = 0
        self._joints = scenario.robot.joint_names
        self._reference = scenario.reference
        # publishers
        self._reference_pub = self.create_publisher(JointTrajectory, fx.TOPIC_REFERENCE, fx.PUBLISHER_QOS)
        # subscriptions
        self.create_subscription(Clock, fx.TOPIC_CLOCK, self._on_clock, fx.LOOP_QOS, raw=True)
        self._ticks = stamp_rule_following_the_plant(self)  # the last tick handled, the reset epoch

    def _apply(self, values: dict) -> None:
        """window_s and horizon_s, in control steps (a window holds at least one point)."""
        self._window_s, self._horizon_s = values["window_s"], values["horizon_s"]
        self._window_points = max(1, round(self._window_s * self._control_rate_hz))
        self._last_k = round(self._horizon_s * self._control_rate_hz) if self._horizon_s > 0.0 else None

    def _on_set_parameters(self, parameters) -> SetParametersResult:
        """Validate, then apply from the next clock tick (scenario and the grids are read-only:
        rclpy refuses them before this is called)."""
        try:
            checked = check_values(TRAJECTORY_PARAMETERS, {p.name: p.value for p in parameters})
        except ParameterError as error:
            return SetParametersResult(successful=False, reason=str(error))
        self._apply({"window_s": self._window_s, "horizon_s": self._horizon_s, **checked})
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
        k = round(t_ns * self._control_rate_hz / 1e9)  # the control step of the tick
        if verdict == fx.NEW_RUN:  # the plant was reset: a first tick again
            self._next_k = None
            self.get_logger().info(f"new run (reset epoch {self._ticks.run_epoch}) from t = {t_ns / 1e9:.9f} s")
        if verdict == fx.REPEAT:
            if self._next_k > k:  # republished: the points from t on again
                self._publish(k, self._next_k - k)
        else:  # nothing before the tick: its points are of no use any more
            self._next_k = k if self._next_k is None else max(self._next_k, k)
        while self._next_k <= k + self._window_points and (self._last_k is None or self._next_k <= self._last_k):
            count = self._window_points if self._last_k is None else min(
                self._window_points, self._last_k + 1 - self._next_k)
            self._publish(self._next_k, count)
            self._next_k += count
        self._ticks.handled(t_ns)

    def _publish(self, first: int, count: int) -> None:
        times = point_times(first, count, self._control_rate_hz, self._time_grid_hz)
        samples = self._reference.sample_many(times)
        self._reference_pub.publish(wire.reference_window_bytes(
            self._joints, [fx.time_to_ns(t) for t in times.tolist()], *samples))


def main(args=None) -> None:
    spin_node(TrajectoryNode, args)


if __name__ == "__main__":
    main()
