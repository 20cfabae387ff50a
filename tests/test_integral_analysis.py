"""The implicit_integral variant (sampled_law, integral_analysis, docs/integral.md): its gains
follow the stated rule from sampled H(q); the coupled analysis says where it is stable; its
integral is controller state that is advanced once per state, reset, and carried over bumpless;
and in the closed loop it removes the implicit variant's offset, as the README prints."""

import numpy as np
import pytest

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.integral_analysis import coupled_spectral_radius, integral_gain_rule, surface_rate
from fxtsmc_controller.laws import make_law
from fxtsmc_controller.sampled_law import SurfaceIntegral, Switching
from fxtsmc_robots.robots import ARM3_ROBOT, IIWA7_ROBOT, controller_parameters
from fxtsmc_robots.urdf_model import sample_mass_matrices

LIMIT = np.array([1000.0, 800.0, 500.0])


@pytest.fixture(scope="module")
def arm3_mass():
    return sample_mass_matrices(ARM3_ROBOT, 2000, 0)


@pytest.mark.parametrize("robot", [ARM3_ROBOT, IIWA7_ROBOT], ids=lambda r: r.name)
def test_the_params_files_alpha_is_the_rule_on_2000_samples(robot):
    parameters = controller_parameters(robot.name)
    alpha = integral_gain_rule(sample_mass_matrices(robot, 2000, 0), parameters["inertia_bound"])
    assert parameters["integral_gain"] == pytest.approx(alpha.tolist(), rel=5e-4)  # 4 printed digits


def test_the_coupled_loop_is_stable_with_the_rule_and_bounds_joint_1(arm3_mass):
    parameters = controller_parameters("arm3")
    rate = surface_rate(parameters["lambda_diag"], parameters["k_e"])
    alpha = np.array(parameters["integral_gain"])
    radius = coupled_spectral_radius(arm3_mass, parameters["inertia_bound"], alpha, rate, 1e-3)
    assert radius.max() == pytest.approx(0.99705, abs=5e-5) and radius.max() < 1  # docs/integral.md
    faster = alpha.copy()
    faster[0] = 0.0145  # joint 1 at the edge: unstable somewhere in the workspace
    assert coupled_spectral_radius(arm3_mass, parameters["inertia_bound"], faster, rate, 1e-3).max() > 1
    assert coupled_spectral_radius(arm3_mass[:300], parameters["inertia_bound"], alpha, rate, 4e-3).max() > 1  # 250 Hz


def test_the_integral_is_advanced_once_per_state_reset_and_carried_bumpless():
    law = make_law("fxtsmc", gains=Gains(), torque_limit=LIMIT, switching=Switching("implicit_integral"))
    ref = (np.zeros(3), np.zeros(3), np.zeros(3))
    q, q_dot = np.array([1e-4, -2e-4, 5e-5]), np.zeros(3)
    first = law(q, q_dot, ref, key=1)
    x_after_one = law.integral.x.copy()
    assert np.any(x_after_one != 0)
    again = law(q, q_dot, ref, key=1)  # the same state again: restarts from the state before it
    assert np.array_equal(again.tau, first.tau) and np.array_equal(law.integral.x, x_after_one)
    second = law(q, q_dot, ref, key=2)
    assert not np.array_equal(second.tau, first.tau)  # the integral torque grew
    heavier = make_law("fxtsmc", gains=Gains(), torque_limit=LIMIT,
                       switching=Switching("implicit_integral", inertia_bound=(0.2, 0.8, 0.32)))
    heavier.take_integral_from(law)
    torque = lambda lawful: -lawful.switching.integral_weight(3) * lawful.integral.x  # noqa: E731
    assert np.allclose(torque(heavier), torque(law), rtol=1e-15)  # the same integral torque
    law.reset()
    assert not law.integral.x.any() and np.array_equal(law(q, q_dot, ref).tau, first.tau)
    with pytest.raises(ValueError, match="it needs a SurfaceIntegral of 3 joints"):
        from fxtsmc_controller.sampled_law import sampled_control_torque
        sampled_control_torque(q, q_dot, *ref[:2], Gains(), LIMIT, Switching("implicit_integral"), SurfaceIntegral(2))


@pytest.mark.parametrize("scenario, settling", [("paper68", 0.368), ("paper69", 0.986)])
def test_it_removes_the_implicit_offset_at_1_khz_as_the_readme_prints(scenario, settling):
    """Smooth figures (no switching near s = 0): golden 1 %; the issue's targets held as well.
    Settling at 15 ms: 1e-15 rad added to q(0) moved paper68's from 0.364 to 0.373 s (pinned,
    2026-12-22: from 0.368 to 0.374 s)."""
    from fxtsmc_sim.metrics import tape_metrics
    from fxtsmc_sim.scenarios import get_scenario
    from fxtsmc_studies.compare import chattering_index, run_law

    tape = run_law("fxtsmc", get_scenario(scenario), 1000.0, 10000.0, Switching("implicit_integral"))
    metrics = tape_metrics(tape)
    assert metrics.rmse_position_rad == pytest.approx([5.45e-5, 2.59e-6, 1.60e-6], rel=0.01)
    assert max(metrics.rmse_position_rad[1:]) <= 1e-5 < metrics.rmse_position_rad[0]  # joint 1: docs/integral.md
    assert max(chattering_index(tape.t, tape.tau)) <= 100.0
    assert metrics.settling_time_s == pytest.approx(settling, abs=15e-3) and metrics.settling_time_s <= 2.0
