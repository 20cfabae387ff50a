"""The continuous-time reference run (fxtsmc_studies.continuous): its RHS against PyBullet, its
agreement with the sampled loop before sliding, its options and its CLI."""

import json

import numpy as np
import pybullet as p
import pytest

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_studies.continuous import ArmClosedLoopODE, SolverOptions, SolverStalled, run_continuous
from fxtsmc_robots.arm3 import ARM3
from fxtsmc_sim.scenarios import get_scenario
from helpers.cli import fxtsmc

PAPER68 = get_scenario("paper68")
# Both sides in double precision, different operation orders (as tests/test_robot.py): 1e-9
# relative allows for round-off only.
REL_TOL_PYBULLET = 1e-9
# paper68, 10 kHz: the first s_i to change sign is s_3 at t ≈ 16 ms (measured with rk4,
# h = 1e-5 s); before that every torque is saturated, so the comparison window has no sliding.
BEFORE_SLIDING_S = 0.015


def test_rhs_is_pybullets_forward_dynamics_with_the_law_and_perturbation(arm3_bullet):
    cid, body = arm3_bullet
    ode = ArmClosedLoopODE(PAPER68, Gains())
    rng = np.random.default_rng(7)
    damping = np.asarray(ARM3.damping)
    for _ in range(40):
        t = rng.uniform(0.0, 10.0)
        q, q_dot = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)
        x_dot = ode(t, np.concatenate([q, q_dot]))
        ref = PAPER68.reference.sample(t)
        tau = control_torque(q, q_dot, ref.q_d, ref.q_dot_d, Gains(), np.asarray(ARM3.effort_limits)).tau
        total = tau + PAPER68.perturbation.torque(t) - damping * q_dot
        # PyBullet: H(q) from calculateMassMatrix, C q̇ + g from inverse dynamics at q̈ = 0.
        H = np.array(p.calculateMassMatrix(body, q.tolist(), physicsClientId=cid))
        bias = np.array(p.calculateInverseDynamics(body, q.tolist(), q_dot.tolist(), [0.0] * 3,
                                                   physicsClientId=cid))
        q_ddot = np.linalg.solve(H, total - bias)
        np.testing.assert_array_equal(x_dot[:3], q_dot)
        assert np.linalg.norm(x_dot[3:] - q_ddot) <= REL_TOL_PYBULLET * np.linalg.norm(q_ddot)


@pytest.fixture(scope="module")
def early_runs():
    duration = 0.02
    continuous, _ = run_continuous(scenario=PAPER68, options=SolverOptions(solver="rk4", max_step_s=1e-5),
                                   duration_s=duration)
    sampled = {rate: run_closed_loop(scenario=PAPER68, control_rate_hz=rate, physics_rate_hz=rate,
                                     duration_s=duration) for rate in (10_000, 20_000)}
    return continuous, sampled


def test_before_sliding_the_sampled_loop_agrees_to_its_integration_error(early_runs):
    continuous, sampled = early_runs
    window = continuous.t <= BEFORE_SLIDING_S
    assert np.all(np.abs(continuous.tau[window]) == np.asarray(ARM3.effort_limits))  # saturated: no ZOH error
    h = 1e-4
    gap = np.max(np.abs(sampled[10_000].q[window] - continuous.q[window]), axis=0)
    # Semi-implicit Euler sums q̇ at the right end of each step: its position error grows as
    # (h/2)|q̇(t) − q̇(0)| plus as much again from the velocity's own error, so ≤ h max|q̇|.
    bound = h * np.max(np.abs(continuous.q_dot[window]), axis=0)
    assert np.all(gap <= bound), (gap, bound)
    assert np.all(gap > 1e-3 * bound)  # the comparison sees the O(h) error, not round-off
    # and the gap is first order: halving h halves it (2 up to the O(h²) remainder).
    gap_half = np.max(np.abs(sampled[20_000].q[::2][window] - continuous.q[window]), axis=0)
    ratio = gap / gap_half
    assert np.all((1.6 < ratio) & (ratio < 2.4)), ratio


def test_rk45_and_rk4_agree_before_sliding(early_runs):
    continuous, _ = early_runs
    rk45, stats = run_continuous(scenario=PAPER68, options=SolverOptions(), duration_s=0.02)
    window = continuous.t <= BEFORE_SLIDING_S
    # RelTol 1e-3 with AbsTol auto (≈ 1e-3·|q|, 1.6e-3 rad for q3 = 90°) allows per step far more
    # than either method makes; 1e-4 rad is 1 % of the 1e-2 rad (and more) each joint moves.
    assert np.max(np.abs(rk45.q[window] - continuous.q[window])) < 1e-4
    assert stats.rhs_evals >= 6 * stats.accepted_steps and stats.accepted_steps >= 200  # MaxStep 1e-4


@pytest.mark.parametrize("solver", ["rk45", "rk4"])
def test_a_short_run_completes_on_the_sampled_loops_grid(solver):
    tape, stats = run_continuous(scenario=get_scenario("paper69"), options=SolverOptions(solver=solver),
                                 duration_s=0.05)
    assert tape.t.size == 500 and tape.t[-1] == pytest.approx(0.05 - 1e-4)
    for name in ("q", "q_dot", "tau", "tau_p", "s", "k"):
        assert np.all(np.isfinite(getattr(tape, name))), name
    np.testing.assert_allclose(tape.e[0], np.radians([-100.0, 100.0, -100.0]), atol=1e-12)
    assert np.all(np.abs(tape.tau) <= np.asarray(ARM3.effort_limits))
    assert stats.rhs_evals > 0 and stats.wall_time_s > 0


@pytest.mark.parametrize("options, message", [
    (dict(solver="euler"), "solver: expected one of rk45, rk4"),
    (dict(max_step_s=0.0), "max_step_s: expected a positive finite number"),
    (dict(max_step_s=float("nan")), "max_step_s: expected a positive finite number"),
    (dict(rtol=-1e-3), "rtol: expected a positive finite number"),
    (dict(rtol=1e-17), "rtol: expected a value in"),
    (dict(atol=float("inf")), "atol: expected a positive finite number or None"),
    (dict(solver="rk4", max_step_s=3e-5), "must divide the sample period"),
    (dict(solver="rk4", zero_crossing=True), "zero_crossing: only the variable-step rk45"),
    (dict(max_rhs_evals=0), "max_rhs_evals: expected a positive integer"),
])
def test_bad_solver_options_are_refused(options, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        SolverOptions(**options)


def test_an_exhausted_budget_stops_with_the_step_statistics():
    with pytest.raises(SolverStalled, match=r"right-hand-side evaluations reached t = .* accepted steps"):
        run_continuous(scenario=PAPER68, options=SolverOptions(max_rhs_evals=600), duration_s=0.05)


def test_simulinks_zero_crossing_detection_on_sign_s_hits_the_consecutive_crossing_limit():
    # With the Sign block's zero-crossing detection (Simulink's default) the held mode pushes
    # s straight back across zero once the torques leave saturation and sliding starts
    # (t ≈ 0.146 s here): the crossings pile up at one instant and Simulink's default
    # diagnostic (1000 consecutive crossings) stops the run.
    with pytest.raises(SolverStalled, match=r"at t = 0\.1\d* s the simulation hits \(1000\) consecutive"):
        run_continuous(scenario=PAPER68, options=SolverOptions(zero_crossing=True), duration_s=0.2)


def test_cli_continuous_prints_the_tables_metrics():
    # rk4 at h = 1 ms on a 1 kHz grid keeps the run to seconds; the metrics are tape_metrics'.
    result = fxtsmc("simulate", "--scenario", "paper68", "--continuous", "--solver", "rk4",
                    "--max-step", "1e-3", "--control-rate", "1000", "--physics-rate", "1000", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["continuous"] and data["solver"] == "rk4" and data["rhs_evals"] == 4 * 10_000
    assert all(0 < x < 1e-3 for x in data["rmse_position_rad"]) and data["settling_time_s"] < 2.0


@pytest.mark.parametrize("args, message", [
    (["--solver", "rk4"], "need --continuous"),
    (["--continuous", "--solver", "ode23"], "invalid choice: 'ode23'"),
    (["--continuous", "--max-step", "0"], "expected a positive finite number"),
    (["--continuous", "--solver", "rk4", "--max-step", "3e-5"], "must divide the sample period"),
    (["--continuous", "--solver", "rk4", "--zero-crossing"], "only the variable-step rk45"),
])
def test_cli_bad_solver_options_are_a_clear_error(args, message):
    result = fxtsmc("simulate", "--scenario", "paper68", *args)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
