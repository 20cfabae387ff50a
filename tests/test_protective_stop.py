"""The protective stop's rule (fxtsmc_controller.protective_stop) and the status's tracking
warnings (fxtsmc_controller.error_window.tracking_warnings, RmsHistory), without ROS: the bounds
given and by rule, the trip (latched, counted, cleared by arm), what a new run keeps, the checks of
the controller's `stop_*` and `warn_*` parameters, and that the defaults do not trip on the
paper's scenarios, iiwa7 and the designed Panda and iiwa gains, while a run driven to diverge by a
command delay trips them (in-process tapes through the same classes the node applies)."""

import math
import subprocess

import numpy as np
import pybullet_data
import pytest
from helpers.numbers import refusal

from fxtsmc_controller.error_window import RISE_FLOOR_RAD, ErrorWindow, RmsHistory, approach_warning, tracking_warnings
from fxtsmc_controller.parameters import SPECS, stop_limits_from_parameters, warn_from_parameters
from fxtsmc_controller.protective_stop import (BRAKE_PERIODS, STOP_ERROR_FACTOR, STOP_ERROR_FLOOR_RAD,
                                               STOP_K_FACTOR, ProtectiveStop, StopLimits, Trip, brake_damping,
                                               error_bound_rule, k_bound_rule, trip_from_values)
from fxtsmc_msgs_py import interface as fx
from helpers.cli import FXTSMC

JOINTS = ("joint1", "joint2", "joint3")
LIMIT = np.array([1000.0, 800.0, 500.0])  # arm3's effort limits
MS = 1_000_000
PANDA_URDF = f"{pybullet_data.getDataPath()}/franka_panda/panda.urdf"


def stop(limits=StopLimits(), torque_limit=LIMIT, damping=None) -> ProtectiveStop:
    return ProtectiveStop(JOINTS, limits, torque_limit, damping)


def test_the_error_bound_by_rule_comes_from_the_first_state_after_arming():
    s = stop()
    assert s.error_bound is None and s.k_bound == STOP_K_FACTOR * 1000.0  # no state yet
    e0 = np.radians([-10.0, 10.0, 10.0])  # paper68's e(0)
    assert s.check(0, e0, 3.5, np.zeros(3)) is None
    assert s.first_error_rad == pytest.approx(math.radians(10.0))
    np.testing.assert_array_equal(s.error_bound, [STOP_ERROR_FACTOR * math.radians(10.0)] * 3)
    assert error_bound_rule(0.0) == STOP_ERROR_FLOOR_RAD and error_bound_rule(1.0) == STOP_ERROR_FACTOR
    # given per joint, one for every joint, 0 for the rule's, inf for none
    s = stop(StopLimits(error_rad=(0.1, 0.0, math.inf)))
    s.check(0, np.array([0.05, 0.2, 0.0]), 1.0, np.zeros(3))
    assert s.error_bound.tolist() == [0.1, 3.0 * 0.2, math.inf]
    assert stop(StopLimits(error_rad=(0.3,))).error_bound.tolist() == [0.3] * 3  # known before any state


def test_the_first_breach_trips_names_joint_value_and_bound_and_latches():
    s = stop()
    s.check(0, np.array([0.1, 0.1, 0.1]), 1.0, np.zeros(3))  # bound 0.3 rad
    assert s.check(MS, np.array([0.1, -0.29, 0.1]), 1.0, np.zeros(3)) is None
    trip = s.check(2 * MS, np.array([0.1, -0.31, 0.35]), 1.0, np.zeros(3))
    assert trip == Trip(2 * MS, "e", "joint3", 0.35, pytest.approx(0.3)) and s.tripped is trip and s.trips == 1
    assert trip.message() == ("protective stop at t = 0.002000 s: |e| of joint3 = 0.35 rad > 0.3 rad "
                              "(stop_error_rad)")
    assert s.check(3 * MS, np.full(3, 5.0), 1e9, np.zeros(3)) is None and s.tripped is trip  # latched, not recounted
    s.new_run()  # a plant reset does not clear it
    assert s.tripped is trip and s.first_error_rad is None
    assert s.arm() is trip and s.tripped is None and s.trips == 1
    # re-armed: the rule from the error of the first state after arming
    assert s.check(4 * MS, np.array([0.0, 1.0, 0.0]), 1.0, np.zeros(3)) is None
    np.testing.assert_allclose(s.error_bound, [3.0] * 3)
    assert s.arm() is None  # nothing to clear


def test_k_and_the_torque_rate_and_a_non_finite_torque():
    s = stop(StopLimits(k_max=50.0))
    assert s.check(0, np.zeros(3), 50.0, np.zeros(3)) is None
    assert s.check(MS, np.zeros(3), 50.5, np.zeros(3)) == Trip(MS, "k", None, 50.5, 50.0)
    assert k_bound_rule([87.0, 12.0, math.inf]) == STOP_K_FACTOR * 87.0 and k_bound_rule([math.inf]) == math.inf
    # the torque rate: none by default; given, against the state answered before (its stamp)
    s = stop()
    for k in range(3):
        assert s.check(k * MS, np.zeros(3), 1.0, np.full(3, (-1.0) ** k * 500.0)) is None  # ±500 N·m every 1 ms
    s = stop(StopLimits(torque_rate=(1e3, 1e3, 2e5)))
    assert s.check(0, np.zeros(3), 1.0, np.zeros(3)) is None  # the first state has no rate
    assert s.check(2 * MS, np.zeros(3), 1.0, np.array([1.9, -1.9, 390.0])) is None  # 950, 950, 1.95e5 N·m/s
    trip = s.check(3 * MS, np.zeros(3), 1.0, np.array([1.9, 0.0, 0.0]))
    assert (trip.quantity, trip.joint, trip.bound) == ("torque_rate", "joint3", 2e5)
    assert trip.value == pytest.approx(3.9e5) and trip.message().endswith("N·m/s > 2e+05 N·m/s (stop_torque_rate)")
    # a non-finite τ trips only where a torque limit is infinite (a saturated τ is finite)
    s = stop(torque_limit=np.array([1000.0, math.inf, 500.0]))
    trip = s.check(0, np.zeros(3), 1.0, np.array([0.0, math.inf, 0.0]))
    assert (trip.quantity, trip.joint, trip.value) == ("tau", "joint2", math.inf)


def test_the_hold_brakes_with_the_inertia_bound_or_turns_the_torque_off():
    m_hat = np.array([0.0865, 0.4, 0.16])  # config/paper.yaml's inertia bound
    damping = brake_damping(m_hat, 1e-3, 3)
    np.testing.assert_allclose(damping, m_hat / (BRAKE_PERIODS * 1e-3))  # 4.3, 20, 8 N·m·s/rad
    assert brake_damping(m_hat, 1e-3, 7) is None  # not one entry per joint
    s = stop(damping=damping)
    assert s.hold == "brake"
    q_dot = np.array([2.0, -1.0, 100.0])
    assert s.hold_torque(q_dot).tolist() == [-damping[0] * 2.0, damping[1], -500.0]  # saturated at the limit
    s.configure(StopLimits(hold="torque_off"))
    assert s.hold == "torque_off" and s.hold_torque(q_dot).tolist() == [0.0] * 3
    s.configure(StopLimits(), damping=None)  # a brake without damping: torque off
    assert s.hold == "torque_off" and s.hold_torque(q_dot).tolist() == [0.0] * 3
    s.configure(damping=damping)
    assert s.hold == "brake"


def test_new_limits_are_in_force_from_the_next_check():
    s = stop()
    s.check(0, np.full(3, 0.1), 1.0, np.zeros(3))  # the rule: 0.3 rad
    s.configure(StopLimits(error_rad=(0.0, 0.2, 0.0)))
    np.testing.assert_allclose(s.error_bound, [0.3, 0.2, 0.3])  # the rule's first error kept
    assert s.check(MS, np.array([0.0, 0.25, 0.0]), 1.0, np.zeros(3)).joint == "joint2"
    s.configure(torque_limit=np.array([10.0, 10.0, 10.0]))
    assert s.k_bound == STOP_K_FACTOR * 10.0


def test_the_trip_reads_back_from_the_status_strings():
    trip = Trip(1_234_567_891, "e", "joint2", 0.61234567, 0.5235987755982988)
    values = {"protective_stop": "tripped", **trip.values()}
    strings = fx.status_values(fx.status_array("fxtsmc_controller", fx.STATUS_ERROR, "", values, 0),
                               "fxtsmc_controller")
    assert trip_from_values(strings) == trip
    k_trip = Trip(5 * MS, "k", None, 2.6e7, 1e5)
    assert trip_from_values({"protective_stop": "tripped", **{k: str(v) for k, v in k_trip.values().items()}}) == k_trip
    assert trip_from_values({"protective_stop": "armed"}) is None and trip_from_values({}) is None


def test_the_parameters_are_checked_with_the_reason():
    current = StopLimits()
    assert stop_limits_from_parameters(current, {"stop_error_rad": [0.5]}, 3) == StopLimits(error_rad=(0.5,))
    assert stop_limits_from_parameters(current, {"stop_hold": "torque_off"}, 3).hold == "torque_off"
    assert stop_limits_from_parameters(current, {"stop_error_rad": [0.5, 0, math.inf], "stop_k_max": 200,
                                                 "k_s": [1.0]}, 3) == StopLimits((0.5, 0.0, math.inf), 200.0)
    for changes, message in (
            ({"stop_error_rad": [0.5, 0.5]}, "stop_error_rad: needs one entry (every joint) or one per joint (3), got 2"),
            ({"stop_error_rad": [-0.1]}, "stop_error_rad: every entry must be >= 0"),
            ({"stop_error_rad": [math.nan]}, "stop_error_rad: every entry must be >= 0"),
            ({"stop_k_max": math.inf}, "stop_k_max: must be a finite number >= 0 N·m"),
            ({"stop_k_max": "big"}, "stop_k_max: must be a real number"),
            ({"stop_torque_rate": [0.0]}, "stop_torque_rate: every entry must be > 0"),
            ({"stop_torque_rate": [1.0] * 4}, "stop_torque_rate: needs one entry (every joint) or one per joint"),
            ({"stop_hold": "freeze"}, "stop_hold: must be one of brake, torque_off")):
        refused = refusal(stop_limits_from_parameters, current, changes, 3)
        assert refused.startswith(message), refused
    defaults = {name: SPECS[name].default for name in ("warn_rms_e_rad", "warn_rms_rise", "warn_error_fraction")}
    assert warn_from_parameters(defaults, {"warn_rms_e_rad": 0.01}) == {
        "warn_rms_e_rad": 0.01, "warn_rms_rise": 10.0, "warn_error_fraction": 0.2}
    assert refusal(warn_from_parameters, defaults, {"warn_error_fraction": 1.5}).startswith("warn_error_fraction: must be")
    assert refusal(warn_from_parameters, defaults, {"warn_rms_rise": 1.0}).startswith(
        "warn_rms_rise: must be a finite number > 1")
    assert refusal(warn_from_parameters, defaults, {"warn_rms_e_rad": 0.0}).startswith(
        "warn_rms_e_rad: must be a finite number > 0")


def test_tracking_warnings_threshold_and_rise():
    assert tracking_warnings(0.04, None, 0.05, 10.0) == []
    assert tracking_warnings(0.06, None, 0.05, 10.0) == ["rms e 0.06 rad > warn_rms_e_rad 0.05"]
    assert tracking_warnings(0.011, 1e-3, 0.05, 10.0) == ["rms e rose 11x in 1 s (> warn_rms_rise 10)"]
    assert tracking_warnings(0.009, 1e-3, 0.05, 10.0) == []  # 9x
    assert tracking_warnings(0.9 * RISE_FLOOR_RAD, 1e-6, 0.05, 10.0) == []  # below the floor: tracking
    assert len(tracking_warnings(math.nan, 1e-3, 0.05, 10.0)) == 1
    history = RmsHistory()
    assert history.earlier(500 * MS) is None
    for k in range(0, 2500, 100):  # a status every 0.1 s of sim time, the RMS equal to its time in s
        history.add(k * MS, k / 1000.0)
    assert history.earlier(2450 * MS) == pytest.approx(1.4)  # the latest at or before t − 1 s
    assert history.earlier(2500 * MS) == pytest.approx(1.5)
    history.add(2400 * MS, 99.0)  # no newer state: not recorded
    assert history.earlier(3400 * MS) == pytest.approx(2.4)
    # near the stop: the largest |e| of the window against the bound, the joint furthest along
    bound = np.array([0.5, 0.5, 1.0])
    assert approach_warning(np.array([0.09, 0.1, 0.15]), bound, 0.2, JOINTS) is None  # 20 % is not past it
    assert approach_warning(np.array([0.11, 0.12, 0.15]), bound, 0.2, JOINTS) == (
        "|e| of joint2 reached 0.12 rad in 1 s, 24% of the stop's 0.5 rad (> warn_error_fraction 0.2)")
    assert approach_warning(np.array([0.0, 0.0, 5.0]), np.array([0.5, 0.5, math.inf]), 0.2, JOINTS) is None


def test_the_window_peak_is_the_largest_error_of_its_states():
    window = ErrorWindow(2, 1e-3)
    assert window.peak() is None
    for k, e in enumerate([[0.3, -0.1], [0.0, 0.2], [-0.1, 0.0]]):
        window.add(k * MS, np.array(e))
    assert window.peak().tolist() == [0.3, 0.2]
    window.add(int(2.5 * MS), np.array([0.0, -0.25]))  # two states in one bin: the larger of each joint
    assert window.peak().tolist() == [0.3, 0.25]
    window.add(1001 * MS, np.array([0.01, 0.0]))  # the first two states are out of the window now
    assert window.peak().tolist() == [0.1, 0.25]


def stop_and_status_over(tape, limits=StopLimits(), torque_limit=LIMIT, joints=JOINTS, status_every=10):
    """The stop checked at every control step of an in-process tape (the law's e, k and τ; the
    tape's τ is the one held, which is the command without delay), and the tracking warnings at a
    status every `status_every` steps: (the trip or None, [(t, warnings)]), the bound, max |e|."""
    s = ProtectiveStop(joints, limits, torque_limit)
    window, history = ErrorWindow(len(joints), 1.0 / tape.control_rate_hz), RmsHistory()
    warnings, t_ns = [], np.round(tape.t * 1e9).astype(np.int64)
    e = tape.e
    for i in range(len(tape.t)):
        trip = s.check(int(t_ns[i]), e[i], tape.k[i], tape.tau[i])
        window.add(int(t_ns[i]), e[i])
        if i % status_every == status_every - 1:
            rms = float(window.rms().max())
            near = approach_warning(window.peak(), s.error_bound, 0.2, joints)
            warnings.append((tape.t[i], tracking_warnings(rms, history.earlier(int(t_ns[i])), 0.05, 10.0)
                             + ([near] if near else [])))
            history.add(int(t_ns[i]), rms)
        if trip is not None:
            return trip, warnings, s
    return None, warnings, s


@pytest.mark.parametrize("scenario, rate, switching", [
    ("paper68", 10_000, "explicit"), ("paper69", 10_000, "explicit"), ("paper68", 1000, "explicit"),
    ("paper69", 1000, "explicit"), ("paper69", 1000, "implicit"), ("iiwa7", 1000, "explicit")])
def test_the_defaults_do_not_trip_on_the_scenarios_and_their_status_settles_ok(session_tapes, scenario, rate,
                                                                                switching):
    """No trip, with margin: |e| stays below 0.6 of the bound (paper69's 2.99 rad against 5.24),
    k below 0.1 of its bound; no tracking warning after 2.5 s (the transient from e(0) warns
    while its RMS is above 0.05 rad: until 1.7 s on paper69), and the rise rule never fires."""
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_sim.scenarios import get_scenario

    tape = session_tapes.get(scenario, rate, switching=switching)
    config = controller_config(get_scenario(scenario).robot)
    trip, warnings, s = stop_and_status_over(tape, torque_limit=np.array(config.torque_limit),
                                             joints=config.joints, status_every=rate // 100)
    assert trip is None, trip.message()
    assert np.abs(tape.e).max() < 0.6 * s.error_bound.min() and tape.k.max() < 0.1 * s.k_bound
    assert not [w for t, w in warnings if t >= 2.5 and w], [w for t, w in warnings if t >= 2.5 and w][:3]
    assert not [w for _, w in warnings if any("rose" in x for x in w)]
    print(f"\n{scenario} {rate} {switching}: max |e| {np.abs(tape.e).max():.3g} rad of {s.error_bound.min():.3g}, "
          f"max k {tape.k.max():.4g} of {s.k_bound:g}, last warning at t = "
          f"{max((t for t, w in warnings if w), default=0.0):.2f} s")


@pytest.mark.parametrize("source", [["--urdf", PANDA_URDF], ["--robot", "iiwa7"]], ids=["panda", "iiwa7"])
def test_the_defaults_do_not_trip_on_the_designed_gains(tmp_path, source):
    """`fxtsmc design --out FILE` (the README's Panda and iiwa designs), that file's 10 s scenario
    in process: no trip (the Panda's peak |e| 0.28 rad against 0.52)."""
    from fxtsmc_controller.laws import law_for_robot
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_sim.robot_source import scenario_of
    from fxtsmc_studies.closed_loop import run_closed_loop

    out = tmp_path / "designed.yaml"
    done = subprocess.run([*FXTSMC, "design", *source, "--no-check", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    scenario = (scenario_of(urdf=PANDA_URDF, params_file=out) if source[0] == "--urdf"
                else scenario_of("iiwa7", params_file=out))
    config = controller_config(scenario.robot)
    law = law_for_robot(scenario.robot, gains=config.gains, torque_limit=config.torque_limit,
                        switching=config.switching(1e-3))
    tape = run_closed_loop(scenario=scenario, control_rate_hz=1000.0, physics_rate_hz=10_000.0, controller=law)
    trip, _, s = stop_and_status_over(tape, torque_limit=np.array(config.torque_limit), joints=config.joints)
    assert trip is None, trip.message()
    print(f"\n{scenario.name} designed: max |e| {np.abs(tape.e).max():.3g} rad of {s.error_bound.min():.3g}")


def test_a_command_delay_that_drives_the_run_away_warns_then_trips():
    """paper68 with the implicit variant, converged by 2 s, then every command 6 control periods
    late (60 physics steps, as a loaded machine delays them): |e| runs away (k past 1e6 N·m by
    5 s without a stop). The rise rule warns first, and the stop trips at the first state whose
    |e| passes 3 e(0) = 0.52 rad, after it."""
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_sim.scenarios import get_scenario
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_controller.laws import law_for_robot

    scenario = get_scenario("paper68")
    config = controller_config(scenario.robot)
    law = law_for_robot(scenario.robot, gains=config.gains, torque_limit=config.torque_limit,
                        switching=config.switching(1e-3, variant="implicit"))
    delays = [0] * 2000 + [60] * 1500
    tape = run_closed_loop(scenario=scenario, control_rate_hz=1000.0, physics_rate_hz=10_000.0, duration_s=3.5,
                           controller=law, command_delay_steps=delays)
    trip, warnings, s = stop_and_status_over(tape)
    assert trip is not None and trip.quantity == "e"
    first_over = int(np.flatnonzero(np.abs(tape.e).max(axis=1) > s.error_bound[0])[0])
    assert trip.t_ns == round(tape.t[first_over] * 1e9) and trip.value == np.abs(tape.e[first_over]).max()
    assert not [w for t, w in warnings if 1.5 <= t <= 2.0 and w]  # converged, OK, before the delay
    warned = [t for t, w in warnings if w and t > 2.0]
    assert warned and warned[0] < trip.t_ns / 1e9, (warned[:1], trip.message())
    assert all(w for t, w in warnings if t >= warned[0])  # no OK status from the first warning to the trip
    print(f"\n{trip.message()}; first warning at t = {warned[0]:.2f} s")
