"""Realistic sensing (issue 19; docs/sensing.md): the plant's encoder and Coulomb friction
(fxtsmc_sim.plant, real PyBullet), the controller's velocity estimate
(fxtsmc_controller.velocity_estimate, pure), their refusals, the CLI's options, and the figures
of docs/sensing.md (fxtsmc compare --sensing, through the function behind it).

Every expected number is derived in the test from the model it checks: the encoder's Δ = 2π/N,
the friction's deceleration from arm3's analytic H(q) and D, the filter's response from its
recursion.
"""

import json
import math
import subprocess

import numpy as np
import pytest
from helpers.numbers import refusal

from fxtsmc_controller.parameters import velocity_from_parameters
from fxtsmc_controller.velocity_estimate import FilteredDifference, velocity_choice, velocity_filter_problem
from fxtsmc_robots.arm3 import ARM3, Arm3Model
from fxtsmc_robots.robots import ROBOTS
from fxtsmc_sim.plant import PyBulletPlant, coulomb_friction_per_joint, encoder_resolution, quantised
from helpers.cli import FXTSMC

ARM3_ROBOT = ROBOTS["arm3"]
COUNTS = 2**20  # the encoder
DELTA = 2 * math.pi / COUNTS  # 5.99e-6 rad
PHYSICS_HZ = 10_000.0
H_S = 1e-3  # the control period of the estimator tests


# ------------------------------------------------------------------ the encoder

def test_the_encoder_quantises_q_exactly_and_keeps_the_true_state_inside():
    rng = np.random.default_rng(0)
    with PyBulletPlant.of_robot(ARM3_ROBOT, PHYSICS_HZ, encoder_counts_per_rev=COUNTS) as plant:
        assert plant.encoder_resolution == DELTA
        for _ in range(50):
            q, q_dot = rng.uniform(-3, 3, 3), rng.uniform(-5, 5, 3)
            plant.reset(q, q_dot)
            plant.step()
            true, measured = plant.state(), plant.measured_state()
            counts = measured.q / DELTA
            np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)  # a whole number of counts
            assert np.all(np.abs(measured.q - true.q) <= DELTA / 2 * (1 + 1e-9))  # round to nearest
            assert np.array_equal(measured.q_dot, true.q_dot)  # the velocity stays the true one
    with PyBulletPlant.of_robot(ARM3_ROBOT, PHYSICS_HZ) as plant:  # no encoder: the state itself
        plant.reset([0.1, 0.2, 0.3], [0, 0, 0])
        assert plant.measured_state() is plant.state()


def test_quantised_rounds_to_the_nearest_count():
    q = np.array([0.4, 0.6, -0.4, -0.6, 2.0]) * DELTA
    np.testing.assert_array_equal(quantised(q, DELTA) / DELTA, [0.0, 1.0, 0.0, -1.0, 2.0])
    assert quantised(q, 0.0) is q


@pytest.mark.parametrize("counts", [-1, 1.5, True, "1024", None])
def test_encoder_counts_refused_in_one_line(counts):
    with pytest.raises(ValueError, match=r"^encoder_counts_per_rev: must be a whole number >= 0") as error:
        encoder_resolution(counts)
    assert "\n" not in str(error.value)


# ------------------------------------------------------------------ Coulomb friction

@pytest.mark.parametrize("values, message", [
    ([1.0, 2.0], "needs one value (every joint) or one per joint (3), got 2"),
    ([1.0, -2.0, 3.0], "every entry must be finite and >= 0 N·m"),
    ([math.nan], "every entry must be finite and >= 0 N·m"),
    ([math.inf, 0, 0], "every entry must be finite and >= 0 N·m"),
    (["a"], "must be real numbers in N·m"),
])
def test_bad_friction_refused_in_one_line(values, message):
    with pytest.raises(ValueError, match=r"^coulomb_friction: ") as error:
        coulomb_friction_per_joint(values, 3)
    assert message in str(error.value) and "\n" not in str(error.value)


def test_friction_of_one_value_for_every_joint_none_for_nothing():
    np.testing.assert_array_equal(coulomb_friction_per_joint([2.5], 3), [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(coulomb_friction_per_joint(None, 3), [0, 0, 0])
    np.testing.assert_array_equal(coulomb_friction_per_joint((), 3), [0, 0, 0])


def _one_step(friction, q, q_dot, tau):
    with PyBulletPlant.of_robot(ARM3_ROBOT, PHYSICS_HZ, coulomb_friction=friction) as plant:
        plant.reset(q, q_dot)
        plant.set_torque(tau)
        plant.step()
        return plant.state().q_dot


def test_sliding_friction_is_f_c_against_the_motion():
    """One physics step from a sliding state, with and without friction: the difference in q̇ is
    −h H(q)⁻¹ F_c sign(q̇) (H from arm3's analytic model, at the step's start, as the
    semi-implicit Euler step uses it)."""
    friction = np.array([10.0, 8.0, 5.0])  # 1 % of the effort limits, the study's
    q, q_dot, tau = np.array([0.3, -0.4, 1.2]), np.array([0.5, -0.7, 0.9]), np.array([1.0, 20.0, 5.0])
    change = _one_step(friction, q, q_dot, tau) - _one_step(None, q, q_dot, tau)
    predicted = -np.linalg.solve(Arm3Model(ARM3).mass_matrix(q), friction * np.sign(q_dot)) / PHYSICS_HZ
    np.testing.assert_allclose(change, predicted, rtol=1e-6)


def test_a_coasting_joint_decelerates_as_predicted_then_sticks():
    """The arm straight up (q = [0, π/2, 0]: no gravity torque, no centrifugal coupling), the base
    coasting from 2 rad/s with no torque: I q̈ = −F_c − D q̇, I = H_11 = 0.0865 kg·m². The step
    applies −D q̇ from the step's start (the plant's explicit damping) and friction within it, so
    q̇_k = (q̇_0 + F/D)(1 − hD/I)^k − F/D until it would cross 0, where it stops and stays."""
    friction, inertia, damping = 10.0, Arm3Model(ARM3).mass_matrix(np.array([0, math.pi / 2, 0]))[0, 0], ARM3.damping[0]
    h, v0 = 1 / PHYSICS_HZ, 2.0
    with PyBulletPlant.of_robot(ARM3_ROBOT, PHYSICS_HZ, coulomb_friction=[friction]) as plant:
        plant.reset([0, math.pi / 2, 0], [v0, 0, 0])
        velocities = []
        for _ in range(400):  # 40 ms: stopped after about 16.5 ms
            plant.step()
            velocities.append(plant.state().q_dot.copy())
    velocities = np.array(velocities)
    k = np.arange(1, 401)
    predicted = (v0 + friction / damping) * (1 - h * damping / inertia) ** k - friction / damping
    sliding = predicted > 0
    np.testing.assert_allclose(velocities[sliding, 0], predicted[sliding], rtol=1e-9, atol=1e-12)
    stop_s = (inertia / damping) * math.log(1 + damping * v0 / friction)  # the continuous-time stop, 16.49 ms
    assert abs(np.argmax(~sliding) * h - stop_s) < 2 * h
    assert np.all(np.abs(velocities[~sliding]) < 1e-12)  # stuck: static friction holds it
    assert np.all(np.abs(velocities[:, 1:]) < 1e-12)  # the upright links stay


def test_a_torque_below_f_c_does_not_move_a_joint_at_rest_and_above_it_does():
    for tau, moves in ((4.9, False), (10.5, True)):
        with PyBulletPlant.of_robot(ARM3_ROBOT, PHYSICS_HZ, coulomb_friction=[5.0]) as plant:
            plant.reset([0, math.pi / 2, 0], [0, 0, 0])
            plant.set_torque([tau, 0, 0])
            for _ in range(100):
                plant.step()
            assert (abs(plant.state().q_dot[0]) > 1e-3) == moves


# ------------------------------------------------------------------ the velocity estimate

def _pole(cutoff_hz: float, h_s: float = H_S) -> float:
    return math.exp(-2 * math.pi * cutoff_hz * h_s)


def test_first_sample_gives_zero_and_a_ramp_gives_the_filters_step_response():
    """q = c·t from the first sample: v_0 = 0 (no spike however large q_0), then
    v_k = a v_{k−1} + (1 − a) c, i.e. c (1 − a^k)."""
    estimate, slope, a = FilteredDifference(100.0, 2), np.array([0.7, -2.0]), _pole(100.0)
    offset = np.array([1e3, -5.0])
    for k in range(30):
        v = estimate.update(k * 1_000_000, offset + slope * k * H_S)
        np.testing.assert_allclose(v, slope * (1 - a ** k), rtol=1e-9, atol=1e-12)


def test_a_position_step_decays_at_the_cutoff():
    """One count of step at sample 5: v_5 = (1 − a) Δ / h, then a^j of it (Δ/h = 6.0e-3 rad/s raw)."""
    estimate, a = FilteredDifference(250.0, 1), _pole(250.0)
    values = [estimate.update(k * 1_000_000, [DELTA if k >= 5 else 0.0])[0] for k in range(12)]
    assert values[:5] == [0.0] * 5
    np.testing.assert_allclose(values[5:], (1 - a) * DELTA / H_S * a ** np.arange(7), rtol=1e-9)


def test_the_same_stamp_again_is_not_counted_and_reset_starts_afresh():
    once, twice = FilteredDifference(100.0, 1), FilteredDifference(100.0, 1)
    for k in range(10):
        q = [math.sin(k * 0.1)]
        expected = once.update(k * 1_000_000, q)
        repeated = [twice.update(k * 1_000_000, q) for _ in range(3)]  # the plant republishing
        assert all(np.array_equal(v, expected) for v in repeated)
    with pytest.raises(ValueError, match="older than the last sample"):
        once.update(5_000_000, [0.0])
    once.reset()
    assert np.array_equal(once.update(5_000_000, [3.0]), [0.0])  # a first sample again


def test_the_interval_comes_from_the_stamps():
    """Off the control grid: h = 2.5 ms gives a = exp(−2π f h) and the difference over 2.5 ms."""
    estimate = FilteredDifference(50.0, 1)
    estimate.update(0, [0.0])
    v = estimate.update(2_500_000, [1e-3])
    assert v[0] == pytest.approx((1 - _pole(50.0, 2.5e-3)) * 1e-3 / 2.5e-3, rel=1e-12)


@pytest.mark.parametrize("cutoff", [0.0, -1.0, 500.0, 700.0, math.nan, math.inf, True, "100"])
def test_a_cutoff_at_or_above_nyquist_or_not_a_number_is_refused(cutoff):
    problem = velocity_filter_problem(cutoff, H_S)
    assert problem.startswith("velocity_filter_hz: must be a number > 0 and below the Nyquist frequency")
    assert "500 Hz" in problem


def test_velocity_parameters_checked_by_their_rows():
    assert velocity_from_parameters({"velocity_source": "measured", "velocity_filter_hz": 900.0}, H_S) == (
        "measured", 900.0)  # the cutoff matters only for filtered_difference
    assert velocity_from_parameters({"velocity_source": "filtered_difference", "velocity_filter_hz": 100}, H_S) == (
        "filtered_difference", 100.0)
    assert refusal(velocity_from_parameters, {"velocity_source": "tacho", "velocity_filter_hz": 100.0}, H_S).startswith(
        "velocity_source: must be one of measured, filtered_difference")
    assert refusal(velocity_from_parameters, {"velocity_source": "measured", "velocity_filter_hz": "x"}, H_S).startswith(
        "velocity_filter_hz: must be a real number")
    assert refusal(velocity_choice, "filtered_difference", 600.0, H_S).startswith("velocity_filter_hz:")


# ------------------------------------------------------------------ the CLI's refusals

@pytest.mark.parametrize("arguments, message", [
    (["--coulomb-friction", "1,2"], "--coulomb-friction: needs one value (every joint) or one per joint (3), got 2"),
    (["--coulomb-friction", "-1"], "argument --coulomb-friction: expected comma-separated numbers >= 0"),
    (["--encoder-counts", "1.5"], "argument --encoder-counts: expected a whole number"),
    (["--velocity-filter-hz", "100"], "--velocity-filter-hz goes with --velocity-estimate filtered_difference"),
    (["--velocity-estimate", "filtered_difference", "--velocity-filter-hz", "500"],
     "--velocity-filter-hz must be below the Nyquist frequency of --control-rate 1000 Hz (500 Hz), got 500"),
    (["--continuous", "--encoder-counts", "8"], "--continuous integrates the analytic model with the exact state"),
])
def test_bad_sensing_options_are_one_line_and_exit_2(arguments, message):
    run = subprocess.run([*FXTSMC, "simulate", "--scenario", "paper68", *arguments],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 2
    last = run.stderr.strip().splitlines()[-1]
    assert last.startswith("fxtsmc simulate: error: ") and message in last, run.stderr


def test_bringup_gives_the_nodes_the_sensing_parameters_only_when_asked():
    """fxtsmc bringup's plan: the plant's encoder and friction, the controller's velocity source;
    without them the nodes get what they always got (the launch files' check stays as it was)."""
    from fxtsmc_bringup.plan import BringupPlan, node_parameters

    plain = dict(scenario="paper68", mode="lockstep", duration_s=10.0, control_rate_hz=1000.0,
                 physics_rate_hz=10000.0, bag_dir=None)
    parameters = node_parameters(BringupPlan(**plain, encoder_counts_per_rev=COUNTS, coulomb_friction=(10.0, 8.0, 5.0),
                                             velocity_filter_hz=250.0))
    assert {k: parameters["fxtsmc_plant"][k] for k in ("encoder_counts_per_rev", "coulomb_friction")} == {
        "encoder_counts_per_rev": COUNTS, "coulomb_friction": [10.0, 8.0, 5.0]}
    assert {k: parameters["fxtsmc_controller"][k] for k in ("velocity_source", "velocity_filter_hz")} == {
        "velocity_source": "filtered_difference", "velocity_filter_hz": 250.0}
    without = node_parameters(BringupPlan(**plain))
    assert not {"encoder_counts_per_rev", "coulomb_friction"} & set(without["fxtsmc_plant"])
    assert not {"velocity_source", "velocity_filter_hz"} & set(without["fxtsmc_controller"])


def test_simulate_with_sensing_reports_it_and_defaults_the_cutoff():
    """--velocity-estimate filtered_difference alone takes the controller's default cutoff, and
    --json says what sensing ran (paper68 in process, 10 s: the shortest run simulate takes)."""
    run = subprocess.run([*FXTSMC, "simulate", "--scenario", "paper68", "--json",
                          "--encoder-counts", str(COUNTS), "--coulomb-friction", "2.5",
                          "--velocity-estimate", "filtered_difference", "--switching", "implicit"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    result = json.loads(run.stdout)
    assert (result["encoder_counts_per_rev"], result["coulomb_friction"], result["velocity_filter_hz"]) == (
        COUNTS, [2.5, 2.5, 2.5], 250.0)
    assert max(result["rmse_position_rad"]) < 1e-3  # it tracks (docs/sensing.md: 4.7e-4 on joint 2)
