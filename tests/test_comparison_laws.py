"""The comparison laws (fxtsmc_controller.comparison_laws) and `fxtsmc compare`.

Unit tests use a toy model with constant H, C = 0, constant D and g, so every expected
torque below is worked out by hand from the equations in each law's docstring.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from fxtsmc_controller.comparison_laws import (
    COMPARISON_LAWS,
    BoundaryLayerSMC,
    ComputedTorquePD,
    NonsingularTerminalSMC,
    signed_power,
)
from fxtsmc_sim.reference import ReferenceSample
from fxtsmc_robots.arm3 import Arm3Model

LIMIT = np.array([1000.0, 800.0, 500.0])  # arm3's effort limits, N·m


class ToyModel:
    """H = diag(2, 3, 4) kg·m², C = 0, D = diag(0.5, 0.4, 0.2) N·m·s/rad, g = (1, 2, 3) N·m."""

    H = np.diag([2.0, 3.0, 4.0])
    D = np.diag([0.5, 0.4, 0.2])
    g = np.array([1.0, 2.0, 3.0])

    def mass_matrix(self, q):
        return self.H

    def coriolis_matrix(self, q, q_dot):
        return np.zeros((3, 3))

    def gravity_torque(self, q):
        return self.g

    def damping_matrix(self):
        return self.D


def ref(q_d=(0.0, 0.0, 0.0), q_dot_d=(0.0, 0.0, 0.0), q_ddot_d=(0.0, 0.0, 0.0)) -> ReferenceSample:
    return ReferenceSample(np.array(q_d, float), np.array(q_dot_d, float), np.array(q_ddot_d, float))


ZERO = np.zeros(3)


def test_registry_constructs_every_law_from_model_and_limit():
    assert set(COMPARISON_LAWS) == {"computed_torque", "boundary_layer_smc", "ntsm"}
    for make in COMPARISON_LAWS.values():
        terms = make(Arm3Model(), LIMIT)(ZERO, ZERO, ref())
        assert terms.k == 0.0 and terms.tau.shape == (3,)


# --- computed torque ---------------------------------------------------------------------------

def test_computed_torque_on_the_reference_is_the_inverse_dynamics_of_the_reference():
    model = Arm3Model()
    sample = ref((0.1, -0.2, 1.3), (0.5, -0.4, 0.3), (1.0, 2.0, -3.0))
    terms = ComputedTorquePD(model, LIMIT)(sample.q_d, sample.q_dot_d, sample)
    # e = ė = 0 ⇒ a = q̈_d ⇒ τ = H q̈_d + C q̇_d + D q̇_d + g (eq. 1 with τ_p = 0).
    np.testing.assert_allclose(terms.tau, model.inverse_dynamics(sample.q_d, sample.q_dot_d, sample.q_ddot_d),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(terms.s, ZERO)


def test_computed_torque_by_hand():
    law = ComputedTorquePD(ToyModel(), LIMIT)
    q, q_dot = np.array([0.01, -0.02, 0.0]), np.array([0.0, 0.1, -0.2])
    terms = law(q, q_dot, ref(q_ddot_d=(1.0, 0.0, 2.0)))
    # a = q̈_d − 200 ė − 1e4 e = (1 − 100, −20 + 200, 2 + 40) = (−99, 180, 42) rad/s²
    # τ = H a + D q̇ + g = (−198, 540, 168) + (0, 0.04, −0.04) + (1, 2, 3)
    np.testing.assert_allclose(terms.tau, [-197.0, 542.04, 170.96], rtol=1e-12)
    np.testing.assert_allclose(terms.s, q_dot + 100.0 * q, rtol=1e-12)  # s = ė + √K_P e


# --- boundary layer ----------------------------------------------------------------------------

def test_boundary_layer_inside_the_layer_is_linear_in_s():
    law = BoundaryLayerSMC(ToyModel(), LIMIT)
    e = np.array([1e-5, -2e-5, 0.0])
    e_dot = np.array([0.0, 0.0, 0.01])
    terms = law(e, e_dot, ref())
    # s = ė + 100 e = (1e-3, −2e-3, 1e-2), all inside Φ = 0.02 rad/s.
    s = np.array([1e-3, -2e-3, 1e-2])
    q_dot_r, q_ddot_r = -100.0 * e, -100.0 * e_dot
    expected = (ToyModel.H @ q_ddot_r + ToyModel.D @ q_dot_r + ToyModel.g
                - np.array([300.0, 300.0, 50.0]) * s - np.array([4.0, 3.0, 2.0]) * s / 0.02)
    np.testing.assert_allclose(terms.s, s, rtol=1e-12)
    np.testing.assert_allclose(terms.tau, expected, rtol=1e-12)
    # joint 3 by hand: 4·(−1) + 0.2·0 + 3 − 50·0.01 − 2·0.5 = −2.5 N·m
    assert terms.tau[2] == pytest.approx(-2.5, rel=1e-12)


def test_boundary_layer_outside_the_layer_switches_with_the_full_gain():
    law = BoundaryLayerSMC(ToyModel(), LIMIT)
    e_dot = np.array([0.5, -0.5, 0.0])  # s = ė = (0.5, −0.5, 0): |s_1|, |s_2| ≫ Φ
    terms = law(ZERO, e_dot, ref())
    # τ_i = H_ii·(−100 ė_i) + g_i − K_D,i s_i − K_i sign(s_i)
    np.testing.assert_allclose(terms.tau, [2 * -50 + 1 - 150 - 4, 3 * 50 + 2 + 150 + 3, 3.0], rtol=1e-12)


# --- NTSM --------------------------------------------------------------------------------------

def test_signed_power_is_the_real_odd_root():
    np.testing.assert_allclose(signed_power(np.array([-8.0, 0.0, 8.0]), 5 / 3), [-32.0, 0.0, 32.0], rtol=1e-12)
    np.testing.assert_allclose(signed_power(np.array([-8.0, 0.0, 8.0]), 1 / 3), [-2.0, 0.0, 2.0], rtol=1e-12)


def test_ntsm_at_zero_velocity_error_has_no_singularity():
    law = NonsingularTerminalSMC(ToyModel(), LIMIT)
    e = np.array([0.1, -0.1, 0.0])
    terms = law(e, ZERO, ref())
    # ė = 0: s = e, ė^{1/3} = 0, a = −30 sign(s) = (−30, 30, 0) rad/s², τ = H a + g.
    np.testing.assert_array_equal(terms.s, e)
    np.testing.assert_allclose(terms.tau, [-60.0 + 1.0, 90.0 + 2.0, 3.0], rtol=1e-12)
    assert np.all(np.isfinite(terms.tau))
    # and on a whole neighbourhood of ė = 0 the torque stays bounded (|ė|^{1/3} → 0):
    # |τ_i| ≤ H_ii (30 + 12|ė_i|^{1/3}) + |g_i| + D_ii|ė_i| ≤ 4·(30 + 1.2e-3) + 3 + 1e-12 for |ė| ≤ 1e-12
    # (joint 3, where s_3 = ė^{5/3}/β takes the sign of ė)
    for tiny in (1e-300, 1e-30, 1e-12, -1e-12, -1e-300):
        assert np.all(np.abs(law(e, np.full(3, tiny), ref()).tau) <= 123.0048 + 1e-9)


def test_ntsm_sign_handling_by_hand():
    law = NonsingularTerminalSMC(ToyModel(), LIMIT)
    e = np.array([0.0, 2.0, -2.0])
    e_dot = np.array([-8.0, -8.0, 8.0])
    terms = law(e, e_dot, ref())
    # s = e + ė^{5/3}/20 with (−8)^{5/3} = −32: s = (−1.6, 0.4, −0.4) rad
    np.testing.assert_allclose(terms.s, [-1.6, 0.4, -0.4], rtol=1e-12)
    # a = −20·(3/5)·ė^{1/3} − 30 sign(s) = −12·(−2, −2, 2) − 30·(−1, 1, −1) = (54, −6, 6)
    np.testing.assert_allclose(terms.tau, ToyModel.H @ [54.0, -6.0, 6.0] + ToyModel.D @ e_dot + ToyModel.g,
                               rtol=1e-12)


def test_ntsm_is_odd_without_gravity_and_reference():
    class Odd(ToyModel):
        g = np.zeros(3)

    law = NonsingularTerminalSMC(Odd(), LIMIT)
    e, e_dot = np.array([0.3, -0.01, 1e-4]), np.array([-0.7, 2.0, 0.0])
    np.testing.assert_allclose(law(-e, -e_dot, ref()).tau, -law(e, e_dot, ref()).tau, rtol=1e-12)


def test_ntsm_rejects_exponents_outside_feng_et_al():
    with pytest.raises(ValueError, match="odd positive integer"):
        NonsingularTerminalSMC(ToyModel(), LIMIT, p=4, q=3)
    with pytest.raises(ValueError, match=r"p/q must lie in \(1, 2\)"):
        NonsingularTerminalSMC(ToyModel(), LIMIT, p=7, q=3)


# --- every law: saturation, extreme and bad inputs ----------------------------------------------

@pytest.mark.parametrize("name", sorted(COMPARISON_LAWS))
def test_saturates_to_the_limit(name):
    law = COMPARISON_LAWS[name](Arm3Model(), LIMIT)
    terms = law(np.array([2.0, -2.0, 2.0]), np.array([1e4, -1e4, 1e4]), ref())
    # 2 rad and 1e4 rad/s of error: C(q, q̇)q̇ alone is of order 1e8 N·m, far beyond the limit
    np.testing.assert_array_equal(np.abs(terms.tau), LIMIT)


@pytest.mark.parametrize("name", sorted(COMPARISON_LAWS))
@pytest.mark.parametrize("scale", [1e-300, 1e10, 1e150, 1e200, 1e300, 1.7e308])
def test_no_nan_and_within_limits_on_extreme_inputs(name, scale):
    law = COMPARISON_LAWS[name](Arm3Model(), LIMIT)
    for q, q_dot in ((np.array([1.0, -1.0, 0.5]) * scale, np.array([-1.0, 1.0, 1.0]) * scale),
                     (np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 1.0]) * scale),
                     (np.array([1.0, 1.0, -1.0]) * scale, ZERO)):
        # pytest.ini turns any floating-point RuntimeWarning that escaped the law into an error
        terms = law(q, q_dot, ref((0.1, -0.2, 1.4), (-1.0, 0.0, 2.0), (3.0, 0.0, -3.0)))
        assert not np.any(np.isnan(terms.tau))
        assert np.all(np.abs(terms.tau) <= LIMIT)


@pytest.mark.parametrize("name", sorted(COMPARISON_LAWS))
def test_non_finite_or_misshapen_input_is_a_value_error(name):
    law = COMPARISON_LAWS[name](Arm3Model(), LIMIT)
    with pytest.raises(ValueError, match="finite"):
        law(np.array([np.nan, 0.0, 0.0]), ZERO, ref())
    with pytest.raises(ValueError, match="shape"):
        law(np.zeros(2), ZERO, ref())
    with pytest.raises(ValueError, match="torque_limit"):
        COMPARISON_LAWS[name](Arm3Model(), np.array([1.0, 0.0, 1.0]))


# --- closed loop: every law converges on paper68 at 1 kHz ----------------------------------------

@pytest.mark.parametrize("name", sorted(COMPARISON_LAWS))
def test_converges_on_paper68_at_1khz(name):
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_sim.scenarios import get_scenario

    scenario = get_scenario("paper68")
    law = COMPARISON_LAWS[name](Arm3Model(), np.asarray(scenario.robot.effort_limits))
    tape = run_closed_loop(scenario=scenario, control_rate_hz=1000, physics_rate_hz=1000, controller=law)
    # The criterion, as for the paper's law: |e_i| < 1e-3 rad on [2, 10] s.
    assert np.max(np.abs(tape.e[tape.t >= 2.0])) < 1e-3
    assert np.all(np.isfinite(tape.tau)) and np.all(np.abs(tape.tau) <= scenario.robot.effort_limits)


# --- fxtsmc compare ------------------------------------------------------------------------------

def test_chattering_index_and_control_energy_by_hand():
    from fxtsmc_studies.compare import chattering_index, control_energy

    t = np.arange(12) * 1.0  # 1 Hz; [2, 10] s holds samples 2..10
    tau = np.zeros((12, 2))
    tau[:, 0] = np.where(np.arange(12) % 2 == 0, 1.0, -1.0)  # a jump of 2 N·m at every step
    tau[:, 1] = np.arange(12)  # a ramp: variation 1 N·m per step
    # 8 steps in [2, 10] s: (8·2, 8·1) N·m over 8 s
    assert chattering_index(t, tau) == [2.0, 1.0]
    # ∫τ² dt at 1 Hz: Σ 1 = 12, Σ k² (k = 0..11) = 506
    assert control_energy(tau, 1.0) == [12.0, 506.0]


def compare_cli(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "compare", *args], capture_output=True, text=True,
                          env=env, timeout=300)


def test_compare_json_has_every_law_and_the_figures(tmp_path):
    result = compare_cli("--scenario", "paper68", "--control-rate", "500", "--physics-rate", "1000", "--json",
                         "--plots", str(tmp_path))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)  # stdout holds the JSON object alone
    assert set(data["laws"]) == {"fxtsmc", "computed_torque", "boundary_layer_smc", "ntsm"}
    keys = {"rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
            "settling_time_s", "chattering_index_nm_per_s", "control_energy_n2m2s", "max_abs_error_after_2s_rad",
            "wall_time_s"}
    for name, metrics in data["laws"].items():
        assert keys <= metrics.keys(), name
        assert len(metrics["chattering_index_nm_per_s"]) == 3 and all(x > 0 for x in metrics["control_energy_n2m2s"])
    for name in COMPARISON_LAWS:  # at 500 Hz too the comparison laws stay below 1e-3 rad after 2 s
        assert max(data["laws"][name]["max_abs_error_after_2s_rad"]) < 1e-3, name
    names = sorted(os.path.basename(path) for path in data["figures"])
    assert names == ["compare_fig2_errors.png", "compare_fig3_velocity_errors.png", "compare_fig5_torques.png"]
    assert all(os.path.getsize(path) > 10_000 for path in data["figures"])


@pytest.mark.parametrize("args, message", [
    (["--scenario", "paper70"], "invalid choice: 'paper70'"),
    (["--scenario", "paper68", "--control-rate", "abc"], "expected a number, got 'abc'"),
    (["--scenario", "paper68", "--control-rate", "-5"], "expected a positive finite number"),
    (["--scenario", "paper68", "--control-rate", "3000", "--physics-rate", "10000"], "whole multiple"),
    (["--control-rate", "1000"], "one of the arguments --scenario --urdf is required"),
])
def test_compare_bad_input_is_exit_2_without_traceback(args, message):
    result = compare_cli(*args)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_compare_plots_onto_a_file_is_exit_2(tmp_path):
    target = tmp_path / "file.png"
    target.write_bytes(b"")
    result = compare_cli("--scenario", "paper68", "--plots", str(target))
    assert result.returncode == 2 and "is not a directory" in result.stderr and "Traceback" not in result.stderr
