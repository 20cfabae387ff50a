"""The in-process closed loop: convergence on the paper's scenarios, repeatability, metrics."""

import numpy as np
import pytest

from fxtsmc_controller.gains import Gains
from fxtsmc_sim.plant import physics_steps_per_control_step
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.metrics import rmse, settling_time, tape_metrics, tracking_metrics
from fxtsmc_sim.scenarios import get_scenario

# The criterion: with the paper's gains at 10 kHz control, |e_i| < 1e-3 rad on [2, 10] s.
TOLERANCE_RAD = 1e-3


# paper68_10khz, paper69_10khz: the session's tapes (conftest.py, shared with test_readme_numbers.py):
# control and physics at 10 kHz, 10 s, each run once per session.


def test_paper68_tape_starts_at_the_initial_error(paper68_10khz):
    tape = paper68_10khz
    np.testing.assert_allclose(tape.e[0], np.radians([-10.0, 10.0, 10.0]), atol=1e-12)
    assert tape.t.size == 100_000 and tape.t[-1] == pytest.approx(10.0 - 1e-4)


@pytest.mark.parametrize("fixture", ["paper68_10khz", "paper69_10khz"])
def test_every_error_below_1e_3_rad_from_2_s(fixture, request):
    tape = request.getfixturevalue(fixture)
    after_2s = tape.t >= 2.0
    assert np.max(np.abs(tape.e[after_2s])) < TOLERANCE_RAD
    assert not np.any(np.isnan(tape.tau))
    metrics = tape_metrics(tape)
    assert metrics.settling_time_s is not None and metrics.settling_time_s < 2.0


def test_k_tends_to_c0_and_s_to_zero(paper68_10khz):
    tape = paper68_10khz
    late = tape.t >= 5.0
    # Figure 8: k(t) → c0 = 1 as e, ė → 0; Figure 6: s near 0 (|s| ≲ 1e-1 rad/s when sampled).
    assert np.max(tape.k[late]) < 1.1
    assert np.max(np.abs(tape.s[late])) < 0.1


def test_torque_respects_the_effort_limits(paper69_10khz):
    limits = np.array(get_scenario("paper69").robot.effort_limits)
    assert np.all(np.abs(paper69_10khz.tau) <= limits)
    assert np.any(np.abs(paper69_10khz.tau) == limits)  # the start saturates, as expected


def test_runs_are_exactly_repeatable():
    kwargs = dict(scenario=get_scenario("paper68"), control_rate_hz=1000, physics_rate_hz=2000, duration_s=0.5)
    a, b = run_closed_loop(**kwargs), run_closed_loop(**kwargs)
    for name in ("q", "q_dot", "tau", "tau_p", "s", "k"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


def test_control_is_held_between_samples(monkeypatch):
    # README "Reference, perturbation, scenarios": the plant adds τ (held between commands,
    # saturated), τ_p and −Dq̇ at each step; "the law is sampled at the control rate and its
    # torque held". At make demo's rates (control 1 kHz, physics 10 kHz) record what the plant
    # hands PyBullet at each physics step, forces = (τ − D q̇) + τ_p with the q̇ it last read,
    # and recover the τ that acted: it must be the tape's τ_k on all 10 steps of period k.
    import fxtsmc_sim.plant as plant_module
    from fxtsmc_sim.perturbation import perturbation_table

    pybullet = plant_module.pybullet
    real_states, real_motors = pybullet.getJointStates, pybullet.setJointMotorControlArray
    last_q_dot, steps = [], []  # steps: (q̇ last read, forces) per physics step

    def get_joint_states(*args, **kwargs):
        states = real_states(*args, **kwargs)
        last_q_dot[:] = [state[1] for state in states]
        return states

    def set_joint_motor_control_array(body, joints, mode, *args, **kwargs):
        if mode == pybullet.TORQUE_CONTROL:
            steps.append((list(last_q_dot), list(kwargs["forces"])))
        return real_motors(body, joints, mode, *args, **kwargs)

    monkeypatch.setattr(pybullet, "getJointStates", get_joint_states)
    monkeypatch.setattr(pybullet, "setJointMotorControlArray", set_joint_motor_control_array)
    scenario = get_scenario("paper68")
    tape = run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=10_000, duration_s=0.5)
    monkeypatch.undo()
    assert tape.t.size == 500 and tape.physics_rate_hz == 10_000
    np.testing.assert_allclose(np.diff(tape.t), 1e-3)
    assert len(steps) == 500 * 10
    q_dot, forces = (np.array(x) for x in zip(*steps))
    tau_p = perturbation_table(scenario.perturbation, len(steps), 1e-4)
    applied = (forces - tau_p) + q_dot * np.asarray(scenario.robot.damping)  # τ, to rounding
    held = np.repeat(tape.tau, 10, axis=0)  # τ_k on every physics step of period k
    np.testing.assert_allclose(applied, held, rtol=0, atol=1e-9)  # |τ| ≤ 1000 N·m: ulps ~1e-13
    # ... while from one period to the next the law's torque does move (far beyond 1e-9 N·m, in
    # 88 % of the periods of this run), so a change within a period would show.
    assert np.mean(np.any(np.abs(np.diff(tape.tau, axis=0)) > 1e-3, axis=1)) > 0.8


def test_gains_change_the_result():
    scenario = get_scenario("paper68")
    base = run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=1000, duration_s=0.2)
    soft = run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=1000, duration_s=0.2,
                           gains=Gains(k_e=[0.0] * 3, k_v=[1.0] * 3))
    assert not np.allclose(base.q, soft.q)


@pytest.mark.parametrize("control, physics, message", [
    (1000, 1500, "whole multiple"), (2000, 1000, "whole multiple"), (0, 1000, "control rate"),
    (1000, float("nan"), "physics rate"), (1000, -5, "physics rate"),
])
def test_bad_rates_are_refused(control, physics, message):
    with pytest.raises(ValueError, match=message):
        physics_steps_per_control_step(control, physics)


def test_wrong_gain_size_is_refused():
    with pytest.raises(ValueError, match="gains are for 2 joints"):
        run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=1000, physics_rate_hz=1000,
                        gains=Gains.uniform(2))


def test_metrics_by_hand():
    t = np.arange(0, 10, 0.05)  # 200 samples
    e = np.zeros((t.size, 2))
    e[t < 1.0] = 0.5
    e[(t >= 2.0) & (t <= 10.0), 0] = 3e-4 * np.where(np.arange(((t >= 2.0)).sum()) % 2, 1, -1)
    e_dot = np.full_like(e, 2.0)
    tau = np.zeros_like(e)
    tau[1] = [-7.0, 3.0]  # t = 0.05 s, inside [0, 0.1]
    tau[192] = [1.5, -2.5]  # t = 9.6 s, inside [9.5, 9.6]
    m = tracking_metrics(t, e, e_dot, tau)
    assert m.rmse_position_rad == pytest.approx([3e-4, 0.0])  # alternating ±3e-4
    assert m.rmse_velocity_rad_s == pytest.approx([2.0, 2.0])
    assert m.peak_torque_start_nm == [7.0, 3.0]
    assert m.peak_torque_steady_nm == [1.5, 2.5]
    assert m.settling_time_s == pytest.approx(1.0)
    assert settling_time(t, np.ones((t.size, 1))) is None
    assert rmse(np.array([[3.0], [4.0]]))[0] == pytest.approx(np.sqrt(12.5))


def test_streamed_metrics_equal_the_whole_tape_metrics(paper68_10khz):
    from fxtsmc_sim.metrics import MetricsAccumulator

    tape = paper68_10khz
    whole = tape_metrics(tape)
    accumulator = MetricsAccumulator(3)
    rng = np.random.default_rng(0)
    edges = np.sort(rng.choice(np.arange(1, tape.t.size), size=300, replace=False))
    for chunk in np.split(np.arange(tape.t.size), edges):  # uneven batches, some of one sample
        accumulator.add(tape.t[chunk], tape.e[chunk], tape.e_dot[chunk], tape.tau[chunk])
    streamed = accumulator.result()
    # Sums in another order: equal to rounding (relative 1e-12 covers 1e5 float64 additions).
    np.testing.assert_allclose(streamed.rmse_position_rad, whole.rmse_position_rad, rtol=1e-12)
    np.testing.assert_allclose(streamed.rmse_velocity_rad_s, whole.rmse_velocity_rad_s, rtol=1e-12)
    assert streamed.peak_torque_start_nm == whole.peak_torque_start_nm
    assert streamed.peak_torque_steady_nm == whole.peak_torque_steady_nm
    assert streamed.settling_time_s == whole.settling_time_s


def test_streamed_settling_time_across_batches():
    from fxtsmc_sim.metrics import MetricsAccumulator

    acc = MetricsAccumulator(1)
    t = np.arange(0.0, 10.0, 0.05)
    e = np.where((t < 1.0) | ((t > 4.0) & (t < 4.2)), 0.5, 0.0)[:, None]
    for i in range(t.size):  # one sample at a time
        acc.add(t[i], e[i], np.zeros(1), np.zeros(1))
    assert acc.result().settling_time_s == pytest.approx(4.2)
    acc.add([10.0], [[0.5]], [[0.0]], [[0.0]])  # ends outside: never settled
    assert acc.result().settling_time_s is None
    with pytest.raises(ValueError, match="too short"):
        MetricsAccumulator(1).result()


def test_one_sample_at_a_time_gives_the_floats_of_add(paper68_10khz):
    """add_sample (a live run's path) against add with one-row batches: every metric equal."""
    from fxtsmc_sim.metrics import MetricsAccumulator

    tape = paper68_10khz
    by_add, by_sample = MetricsAccumulator(3), MetricsAccumulator(3)
    e, e_dot = tape.e.copy(), tape.e_dot  # e_dot is computed per access: once, not per sample
    e[5000, 1] = np.nan  # a NaN: neither path counts it outside the tolerance
    for i in range(tape.t.size):
        by_add.add(tape.t[i], e[i], e_dot[i], tape.tau[i])
        by_sample.add_sample(tape.t[i], e[i], e_dot[i], tape.tau[i])
    assert by_sample.result() == by_add.result()
    assert by_sample.sample_count == by_add.sample_count == tape.t.size


def test_another_controller_can_close_the_loop():
    from fxtsmc_controller.law import LawTerms

    calls = []

    def hold_still(q, q_dot, ref):  # zero torque: the arm falls under gravity
        calls.append(ref.q_d.copy())
        zero = np.zeros(3)
        return LawTerms(tau=zero, e=q - ref.q_d, e_dot=q_dot - ref.q_dot_d, s=zero, k=0.0)

    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=1000, physics_rate_hz=1000,
                           duration_s=0.2, controller=hold_still)
    assert len(calls) == 200 and np.all(tape.tau == 0.0)
    assert abs(tape.q[-1, 1] - tape.q[0, 1]) > 0.01  # the shoulder moved without a controller


def test_a_urdf_robot_without_a_params_file_runs_with_a_controller_of_its_own():
    """A robot row from any URDF (here the Panda of pybullet_data) needs a params file only for
    the default controller (its gains and torque limit): with a law of its own the loop runs
    (as a gain designer checks a proposal before writing any file); without one it is refused,
    naming the robot."""
    import os

    import pybullet_data

    from fxtsmc_controller.laws import law_for_robot
    from fxtsmc_robots.urdf_robot import robot_from_urdf
    from fxtsmc_sim.scenarios import scenario_from_urdf

    panda = robot_from_urdf(os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf"))
    scenario = scenario_from_urdf(panda)
    assert panda.params_file is None
    law = law_for_robot(panda, gains=Gains.uniform(panda.n_joints), torque_limit=panda.effort_limits)
    tape = run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=1000, duration_s=0.05,
                           controller=law)
    assert tape.q.shape == (50, 7) and np.all(np.isfinite(tape.tau))
    assert np.all(np.abs(tape.tau) <= np.array(panda.effort_limits))  # the law's saturation at the URDF's limits
    with pytest.raises(ValueError, match="panda: no params file"):
        run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=1000, duration_s=0.05)
