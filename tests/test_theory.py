"""The theory of Theorem 1 (fxtsmc_controller.theory) against hand-derived values, and
`fxtsmc theory` (fxtsmc_studies.theory_report) as a user runs it."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from fxtsmc_controller import theory
from fxtsmc_controller.gains import TANH_1, Gains
from fxtsmc_controller.law import error_shaping, switching_term

PAPER_S_M_PRINTED = 0.5829  # (36) as printed; the root is 0.58308


# --------------------------------------------------------------------------------------------
# s_m, μ, θ


def test_s_m_is_the_root_of_36_and_the_minimiser_of_the_switching_exponential():
    s_m = theory.S_M
    assert abs(s_m - 0.58308) < 5e-6  # the brief's value (the paper prints 0.5829)
    assert abs(s_m - PAPER_S_M_PRINTED) > 1e-4
    bracket = 2 * s_m * math.log(s_m) / math.cosh(s_m**2) ** 2 + math.tanh(s_m**2) / s_m  # (36)
    assert abs(bracket) < 1e-12
    grid = np.linspace(1e-3, 1 - 1e-3, 200001)
    values = np.abs(switching_term(grid, np.full_like(grid, 2.0)))  # |s|^{2 tanh(s²)}, (37)
    assert abs(grid[np.argmin(values)] - s_m) < 1e-4
    assert abs(values.min() - theory.mu_s([2.0, 2.0, 2.0])) < 1e-9


def test_mu_s_and_mu_e_for_the_papers_lambdas():
    assert abs(theory.mu_s([2.0, 2.0, 2.0]) - 0.70238) < 5e-6  # (18), λ_s = 2
    assert theory.mu_s([2.0, 3.0, 2.5]) == pytest.approx(float(theory.mu(3.0)))  # max λ in (18)
    per_joint, mu_e = theory.mu_e([3.0, 3.0, 3.0])  # (62), (67), λ_e = 3
    by_hand = math.exp(3.0 * math.tanh(theory.S_M**2) * math.log(theory.S_M))
    assert mu_e == pytest.approx(by_hand, rel=1e-14)
    assert mu_e == pytest.approx(0.70238 ** 1.5, rel=1e-4)  # same base, exponent 3/2 of λ_s = 2's
    assert per_joint.shape == (3,)


def test_theta_e_is_the_largest_value_that_6_allows():
    per_joint, theta_e = theory.theta_e_max([3.0, 3.0, 3.0])
    assert theta_e == pytest.approx(2 * (3 * math.tanh(1) - 1))  # 2.5696
    assert abs(theta_e - 2.569565) < 1e-6
    assert (theta_e / 2 + 1) / TANH_1 == pytest.approx(3.0)  # (6) with equality
    assert theory.theta_e_max([1.5 / TANH_1])[1] == pytest.approx(1.0)  # θ_e > 1 ⇔ λ_e > 1.5/tanh 1
    assert theory.theta_s_sup([2.0])[1] == pytest.approx(2 * TANH_1)  # (10): θ_s < λ_s tanh 1


# --------------------------------------------------------------------------------------------
# (19)-(22)


def test_settling_bounds_with_simple_numbers():
    mu = theory.mu_s([2.0])
    delta = 0.5
    # λ_min(K_v) = 1, λ_h = 1, λ_H = 2: ζ = 2 (20), T_s1 = λ_H²/(ζ λ_h²) = 2 (45).
    # λ_min(K_s) μ_s − δ = 1: ψ = 2 (21), T_s2 = (2/ψ) √(λ_H/λ_h) = √2 (53).
    # λ_e = 2/tanh 1 ⇒ θ_e = 2; K_e = 2: T_e1 = 2/(2 (2 − 1)) = 1 (59).
    gains = Gains.uniform(3, k_v=1.0, k_s=(1.0 + delta) / mu, lambda_e=2.0 / TANH_1, k_e=2.0)
    bounds = theory.settling_bounds(gains, lambda_h=1.0, lambda_H=2.0, delta=delta)
    assert bounds.zeta == pytest.approx(2.0)
    assert bounds.psi == pytest.approx(2.0)
    assert bounds.T_s1 == pytest.approx(2.0)
    assert bounds.T_s2 == pytest.approx(math.sqrt(2.0))
    assert bounds.T_s_max == pytest.approx(2.0 + math.sqrt(2.0))  # (19)
    assert bounds.theta_e == pytest.approx(2.0)
    assert bounds.T_e1 == pytest.approx(1.0)
    mu_e = float(theory.mu(2.0 / TANH_1))
    assert bounds.T_e2_paper_g == pytest.approx(35.2180 / (2 * 2.0 * mu_e))  # (67) with the paper's g∞
    assert bounds.T_e2 == math.inf and bounds.T_e_max == math.inf  # g∞ diverges
    # The finite bound for |e_i| ≤ 1e-3: N = 20 halvings of e², G_20 = Σ_{i≤20} g(i).
    assert bounds.halvings == 20
    g20 = sum(theory.g_term(i) for i in range(1, 21))
    assert bounds.T_e_tolerance == pytest.approx(2.0 + math.sqrt(2.0) + 1.0 + g20 / (2 * 2.0 * mu_e))


def test_psi_not_positive_means_no_bound():
    gains = Gains.uniform(3, k_s=1.0)  # λ_min(K_s) μ_s < δ: (17) fails, ψ ≤ 0
    bounds = theory.settling_bounds(gains, lambda_h=1.0, lambda_H=1.0, delta=5.0)
    assert bounds.psi < 0 and bounds.T_s2 == math.inf


def test_papers_robot_gives_12_s_not_207_9_s():
    # Section 4's λ_h = 0.0873, λ_H = 4.6129 and gains; δ unknown (0 gives the smallest bound).
    bounds = theory.settling_bounds(Gains(), theory.PAPER_LAMBDA_H_MIN, theory.PAPER_LAMBDA_H_MAX, delta=0.0)
    assert bounds.T_s1 == pytest.approx(4.6129**2 / (2 * 10 * 0.0873))  # 12.19 s, independent of δ
    assert 12.3 < bounds.T_e_max_paper_g < 12.5
    assert abs(bounds.T_e_max_paper_g - theory.PAPER_T_E_MAX) > 190
    # T_e1 + T_e2 (with g∞ = 35.2180) is 0.20792 s: 1000 times the printed 207.9035, to 0.01 %.
    assert (bounds.T_e1 + bounds.T_e2_paper_g) * 1000 == pytest.approx(theory.PAPER_T_E_MAX, rel=2e-4)


# --------------------------------------------------------------------------------------------
# g∞ of (A7)-(A8)


def test_naive_float64_sum_is_the_papers_35_2180_and_stops_growing_at_i_52():
    naive = theory.g_partial_sums(1000, naive=True)
    assert round(naive[59], 4) == theory.PAPER_G_INFINITY == round(naive[999], 4)  # Remark 9's g_60 = g_1000
    assert theory.g_term_naive(51) > 0 and theory.g_term_naive(52) == 0.0  # 2^(1/2^53) == 1.0 in float64
    assert np.all(naive[51:] == naive[51])


def test_series_diverges_terms_tend_to_ln_2():
    assert abs(theory.g_term(200) - math.log(2)) < 1e-15
    assert abs(theory.g_term(60) - math.log(2)) < 1e-15
    exact = theory.g_partial_sums(1000)
    assert exact[999] > 690  # ≈ 1000 ln 2 − 0.344
    offset = theory.g_offset()
    for n in (60, 200, 1000):
        assert exact[n - 1] == pytest.approx(n * math.log(2) - offset, abs=1e-9)


def test_two_independent_evaluations_agree():
    decimal_sums = theory.g_partial_sums_decimal((10, 60, 200))
    exact = theory.g_partial_sums(200)
    for n, value in decimal_sums.items():
        assert float(value) == pytest.approx(exact[n - 1], rel=1e-13)
    # Where the naive formula has no cancellation trouble yet, the three agree too.
    for i in (1, 2, 5, 10):
        assert theory.g_term_naive(i) == pytest.approx(theory.g_term(i), rel=1e-12)


def test_lemma4_comparison_system_needs_infinite_time():
    # V̇ = −κ V^{1 − V/2} from V = 1: κ t(V) grows like ln(1/V) (each halving costs → ln 2).
    t20, t40 = theory.lemma4_comparison_time(2.0**-20), theory.lemma4_comparison_time(2.0**-40)
    assert t40 - t20 == pytest.approx(20 * math.log(2), rel=1e-4)
    # Σ_{i≤N} g(i) is the proof's upper bound on the time for N halvings.
    assert t40 <= theory.g_partial_sums(40)[-1]


# --------------------------------------------------------------------------------------------
# τ_e at zero (A37) and the sliding phase (54)


def test_tau_e_over_e_tends_to_one_over_tanh_1_not_one():
    e = np.array([1e-12, 1e-9, 1e-6])
    ratio = error_shaping(e, np.full(3, 3.0)) / e
    assert np.allclose(ratio, 1 / math.tanh(1), rtol=1e-5)  # 1.3130, not (A37)'s 1
    assert theory.TAU_E_SLOPE_AT_ZERO == pytest.approx(1.3130353, rel=1e-7)


def test_derivative_of_tau_e_matches_finite_differences():
    e = np.array([-2.0, -0.3, 1e-4, 0.5, 1.0, 1.7])
    lam = np.full_like(e, 3.0)
    h = 1e-7
    numeric = (error_shaping(e + h, lam) - error_shaping(e - h, lam)) / (2 * h)
    assert np.allclose(theory.error_shaping_derivative(e, lam), numeric, rtol=1e-6)
    assert theory.error_shaping_derivative(np.array([0.0]), np.array([3.0]))[0] == pytest.approx(1 / TANH_1)


def test_sliding_phase_is_exponential_at_rate_lambda_plus_k_e_over_tanh_1():
    rate = theory.sliding_phase_rate([100.0], [150.0])[0]
    assert rate == pytest.approx(100 + 150 / math.tanh(1))  # 296.96 1/s
    # Exact time of ė = −λe − k_e τ_e(e) for a decade near zero: ln(10)/rate, growing without bound.
    t = theory.sliding_phase_time(100.0, 150.0, 3.0, 1e-4, 1e-5)
    assert t == pytest.approx(math.log(10) / rate, rel=1e-4)
    assert theory.sliding_phase_time(100.0, 150.0, 3.0, 1e-4, 1e-12) == pytest.approx(8 * t, rel=1e-4)


# --------------------------------------------------------------------------------------------
# Lemma 1 and (16)-(18)


ROBOT = theory.RobotBounds(lambda_h=0.08, lambda_H=5.0, k_c=2.7, k_g=72.0, lambda_D=0.55, n_joints=3)
REFERENCE = theory.ReferenceBounds(v_d=1.6, a_d=4.5)


def test_lemma1_is_global_only_for_lambda_e_up_to_14():
    at_14 = Gains().replace(lambda_e=[theory.LAMBDA_E_LEMMA1] * 3)
    bound = theory.lemma1_bound(at_14, ROBOT, REFERENCE)
    assert bound.is_global and bound.tau_e_growth == pytest.approx(2.0)  # (A43)
    with pytest.raises(ValueError, match="no global b"):
        theory.lemma1_bound(Gains(), ROBOT, REFERENCE)  # λ_e = 3: |τ_e| ~ |e|^2.187
    local = theory.lemma1_bound(Gains(), ROBOT, REFERENCE, error_radius=3.0)
    assert not local.is_global and local.error_radius == 3.0
    assert np.all(local.b > 0)


def test_b_bounds_tau_a_of_our_arm():
    """Sampled states of the arm3 model: ‖τ_a‖ (13) ≤ b(t) (15) wherever b is valid."""
    from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds

    model = Arm3Model(ARM3)
    sampled = sample_property_bounds(model, n_samples=20000)
    robot = theory.RobotBounds(sampled.lambda_h, sampled.lambda_H, sampled.k_c, sampled.k_g,
                               float(max(ARM3.damping)), 3).with_margin(0.05)
    gains, radius = Gains(), 3.0
    bound = theory.lemma1_bound(gains, robot, REFERENCE, error_radius=radius)
    rng = np.random.default_rng(1)
    m = 20000
    q = rng.uniform(-np.pi, np.pi, (m, 3))
    e = rng.normal(size=(m, 3)) * rng.uniform(0, 1, (m, 1)) ** 2
    e *= np.minimum(1.0, radius / np.linalg.norm(e, axis=1, keepdims=True))
    e_dot = rng.normal(size=(m, 3)) * rng.choice([0.01, 1.0, 30.0], (m, 1))
    q_dot_d = rng.uniform(-1, 1, (m, 3)) * REFERENCE.v_d / np.sqrt(3)
    q_ddot_d = rng.uniform(-1, 1, (m, 3)) * REFERENCE.a_d / np.sqrt(3)
    q_dot = q_dot_d + e_dot
    q_dot_r, q_ddot_r = theory.reference_velocity(e, e_dot, q_dot_d, q_ddot_d, gains)
    tau_a = theory.lumped_torque(model.mass_matrix(q), model.coriolis_matrix(q, q_dot), model.damping_matrix(),
                                 model.gravity_torque(q), q_dot_r, q_ddot_r)
    b = bound.evaluate(np.linalg.norm(e, axis=1), np.linalg.norm(e_dot, axis=1))
    assert np.all(np.linalg.norm(tau_a, axis=1) <= b)


def test_conditions_for_the_papers_gains_and_the_scale_that_would_meet_16():
    bound = theory.lemma1_bound(Gains(), ROBOT, REFERENCE, error_radius=3.0)
    delta = 3.74
    conditions = theory.check_conditions(Gains(), delta, bound)
    assert conditions.condition_6 and conditions.condition_10 and conditions.condition_18
    assert conditions.condition_17  # 35 > 3.74/0.70238 = 5.33
    assert conditions.k_s_min_needed == pytest.approx(delta / 0.702376, rel=1e-5)
    assert not conditions.condition_16_at_origin and not conditions.condition_16_coefficientwise
    scaled = Gains().replace(k_poly=Gains().k_poly * conditions.k_poly_scale_needed * (1 + 1e-12))
    assert theory.check_conditions(scaled, delta, bound).condition_16_coefficientwise


def test_reference_and_perturbation_bounds():
    bounds = theory.sinusoid_sum_bounds([[1.0, 0.5]], [[2.0, 4.0]])
    assert bounds.v_d == pytest.approx(1 * 2 + 0.5 * 4) and bounds.a_d == pytest.approx(1 * 4 + 0.5 * 16)
    assert theory.perturbation_bound([3.0, 4.0]) == pytest.approx(5.0)


def test_report_lists_every_quantity_with_an_equation():
    report = theory.theory_report(Gains(), ROBOT, REFERENCE, delta=3.74)
    rows = report.quantities()
    names = {row[0] for row in rows}
    for name in ("s_m", "mu_s", "mu_e", "theta_e", "zeta", "psi", "T_s1", "T_s2", "T_s_max", "T_e1", "T_e2",
                 "T_e_max", "g_infinity", "b", "delta", "condition_16_coefficientwise", "condition_17"):
        assert name in names
    assert all(row[4] for row in rows)  # an equation number (or "—") for every row
    assert report.lemma1.error_radius == pytest.approx(math.pi * math.sqrt(3))
    json.dumps(report.as_dict(), default=str)


# --------------------------------------------------------------------------------------------
# Measurement helpers


def test_fit_decay_rate_on_a_synthetic_sliding_phase():
    from fxtsmc_studies.theory_report import fit_decay_rate, settled_from

    t = np.arange(0, 0.2, 1e-5)
    rng = np.random.default_rng(0)
    s = np.where(t < 0.05, 1.0, 1e-3 * rng.standard_normal(t.size))
    e = np.where(t < 0.05, 1e-2, 1e-2 * np.exp(-300 * (t - 0.05))) + 2e-9 + 1e-10 * rng.standard_normal(t.size)
    fit = fit_decay_rate(t, e, s, steady_from=0.15)
    assert fit["rate_per_s"] == pytest.approx(300, rel=0.01)
    assert settled_from(t, np.abs(s), 0.01) == pytest.approx(0.05)
    assert settled_from(t, np.abs(s), 1e-9) is None


def test_short_closed_loop_meets_the_bounds():
    from fxtsmc_studies.theory_report import arm_inputs, measure_scenario

    robot, _, reference, delta = arm_inputs(20000, 0.05)
    report = theory.theory_report(Gains(), robot, reference, delta)
    summary, _, _ = measure_scenario("paper68", Gains(), report, 1000.0, 1000.0, duration_s=1.0)
    assert summary["V_le_1_from_s"] < report.bounds.T_s1  # the T_s1 step (45)
    assert summary["e_settled_from_s"] < report.bounds.T_e_tolerance
    assert summary["tau_a_over_b_max"] < 1.0  # b(t) of Lemma 1 bounds τ_a along the run


# --------------------------------------------------------------------------------------------
# The command


def theory_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "theory", "--samples", "20000", *args],
                          capture_output=True, text=True, env=dict(os.environ), timeout=120)


def test_json_gives_the_quantities_by_name():
    result = theory_cli("--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert abs(data["s_m"] - 0.58308) < 5e-6 and abs(data["mu_s"] - 0.70238) < 5e-6
    assert data["g_infinity"] == "inf" and data["T_e_max"] == "inf"
    assert round(data["g_infinity_float64"], 4) == 35.2180
    assert data["equations"]["T_s_max"] == "(19)" and data["equations"]["mu_e"] == "(67)"
    assert 0 < data["T_s1"] < 100 and data["condition_17"] is True
    assert data["margin"] == 0.05 and len(data["b"]) == 8


def test_text_names_the_equations():
    result = theory_cli()
    assert result.returncode == 0, result.stderr
    for text in ("(19)", "(22)", "(36)", "(A7)-(A8)", "T_s,max", "35.218", "1/tanh(1)"):
        assert text in result.stdout


def test_ros_params_file_is_accepted(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text("fxtsmc_controller:\n  ros__parameters:\n    joints: [a, b, c]\n"
                      "    k_s: [250.0, 100.0, 35.0]\n    torque_limit: [1.0, 1.0, 1.0]\n")
    result = theory_cli("--json", "--gains", str(params))
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["gains"]["k_s"] == [250.0, 100.0, 35.0]


def test_gains_outside_the_theorem_are_reported_not_refused(tmp_path):
    path = tmp_path / "gains.yaml"
    path.write_text("lambda_e: [1.0, 1.0, 1.0]\nk_v: [0.0, 0.0, 0.0]\n")  # (6) fails; ζ = 0
    result = theory_cli("--json", "--gains", str(path))
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["condition_6"] is False and data["T_s1"] == "inf" and data["b"] == ["nan"] * 8


@pytest.mark.parametrize("content, message", [
    ("k_x: [1.0, 2.0, 3.0]\n", "unknown gain 'k_x'"),
    ("k_s: [-1.0, 2.0, 3.0]\n", "k_s: every entry must be >= 0"),
    ("k_s: [1.0, 2.0]\n", "k_s: needs one entry per joint"),
    ("k_v: fast\n", "k_v: must be a list of real numbers"),
    ("k_s: [1.0, 2.0\n", "not valid YAML"),
])
def test_bad_gains_file_is_exit_2_naming_the_gain(tmp_path, content, message):
    path = tmp_path / "gains.yaml"
    path.write_text(content)
    result = theory_cli("--gains", str(path))
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr


def test_a_binary_gains_file_is_exit_2(tmp_path):
    path = tmp_path / "gains.yaml"
    path.write_bytes(bytes(range(256)))
    result = theory_cli("--gains", str(path))
    assert result.returncode == 2
    assert "is not a text file" in result.stderr
    assert "Traceback" not in result.stderr


def test_missing_gains_file_is_exit_2(tmp_path):
    result = theory_cli("--gains", str(tmp_path / "none.yaml"))
    assert result.returncode == 2 and "cannot read" in result.stderr and "Traceback" not in result.stderr
