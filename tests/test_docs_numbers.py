"""Golden checks of the numbers README.md ("Our robot", "A 7-DOF arm", "The law", "Sweeps and
the Monte-Carlo", "What the theory guarantees") and docs/theory.md print, each computed by the
command or function the text names, with a tolerance a regression fails.

Tolerances. Quantities that are pure arithmetic on a deterministic sample (the sampled bounds,
Theorem 1's constants) are held to half a unit of the last digit printed. Run figures are held
the same way where they are smooth in the model (settling and reaching times on the 1e-4 s grid,
±0.6 ms; the sliding-phase decay rates, fitted on a smooth exponential, ±0.2 /s); chattering
statistics (steady max|s|, the floor of e, fractions of samples) to the digits printed, which a
rounding-level change of the explicit law (1-5 %) does not cross but a model error does.

Held elsewhere already (not repeated here): s_m = 0.58308 and μ_s = 0.70238 (README "The law";
tests/test_theory.py::test_s_m_is_the_root..., ::test_mu_s_and_mu_e..., ::test_json_gives...),
1.5/tanh 1 = 1.9696 and 1/tanh 1 = 1.3130 (tests/test_gains.py, LAMBDA_*_THEOREM_MIN),
τ_e/e → 1.313035 (test_theory::test_tau_e_over_e...), g∞ = 35.2180 as summed in float64 and the
zero terms from i = 52 (test_theory::test_naive_float64_sum..., ::test_json_gives...),
G_n = n ln 2 − C (test_theory::test_series_diverges...), θ_e = 2.569565
(test_theory::test_theta_e...), R = π√3 (test_theory::test_report_lists...), Remark 8's
12.3 < T_e,max < 12.5 and 1000 (T_e1 + T_e2) ≈ 207.9035 (test_theory::test_papers_robot...).

| number (where stated) | measured | tolerance | test |
|---|---|---|---|
| λ_h 0.086530, λ_H 4.646136, k_c 2.538(333), k_g 67.833 (README "Our robot"; theory.md §1) | 0.0865303, 4.6461364, 2.5383335, 67.832692 | ½ last digit | test_arm3_sampled_bounds |
| exact λ_h 0.0865, arm pointing up (README "Our robot") | 0.086530 | 5e-5 | test_arm3_sampled_bounds |
| iiwa7 λ_h 0.000892, λ_H 3.857, k_c 2.055, k_g 55.51 (README "A 7-DOF arm") | 0.00089177, 3.85701, 2.05530, 55.5132 | ½ last digit | test_iiwa7_sampled_bounds |
| theory.md §1 table: λ_h … T_e,tol, b0..b7, (16) scale 33 799 | see test | ½ last digit | test_theory_table_of_section_1 |
| T_s,max = 14.5 s (README; 14.506 theory.md) | 14.5061 | 5e-4 s | test_theory_table_of_section_1 |
| T_s1 = 12.473 s without the margin; (λ_H/λ_h)² ≈ 3500 (theory.md §1) | 12.4737, 3522 | 5e-4 s, 2 digits | test_t_s1_without_the_margin |
| LAMBDA_E_LEMMA1 = 1.5 + 1/tanh 1 = 2.813 (README; 2.8130 theory.md §6); p = 2.187 | 2.81304, 2.18696 | 5e-5, 5e-4 | test_lemma1_lambda_e_and_growth |
| G_n table, C = 0.344013, off by 2e-10 at n = 20, terms 0.6914 … 1.0 (theory.md §2) | see test | ½ last digit | test_g_series_table_of_section_2 |
| T_e,max 12.4 s vs 207.9: T_s1 12.187, T_s2 0.026, T_e1 0.0085, T_e2 0.1994, 12.42 (README; theory.md §5) | 12.1872, 0.0258, 0.00849, 0.19943, 12.4209 | ½ last digit | test_remark_8_with_the_papers_robot |
| rate 296.955 /s (≈ 297), 7.75 ms per decade, 24.9 ms from 1 to 1e-3 rad, 250 /s if (A37) (README; theory.md §4) | 296.9553, 7.754 ms, 24.91 ms, 250 | ½ last digit | test_sliding_phase_rate_and_times |
| fitted rates 298.6, 297.1, 323.9 /s: "297–299 /s on two joints and 324 /s on the third" (README; theory.md §4) | 298.59, 297.07, 323.90 | 0.2 /s | test_measured_sliding_phase_rates |
| V ≤ 1 0.307 / 0.793 s, s settled 0.308 / 0.797 s (README: reaching 0.31 / 0.80 s), e settled 0.309 / 0.787 s (theory.md §5) | 0.3070/0.7931, 0.3083/0.7965, 0.3085/0.7874 | 0.6 ms | test_measured_settling_against_the_bounds |
| bounds hold with a factor 18–47 to spare (theory.md §5) | 18.2, 47.1 | floor | test_measured_settling_against_the_bounds |
| torque saturated 2.3 % / 7.5 % of samples; steady max|s| ≈ 0.02 rad/s; e floor 1.5e-5 rad (theory.md §5, summary) | 2.3 %/7.5 %, 0.0196/0.0200, 1.51e-5/1.54e-5 (2026-12-22, pinned) | printed digits | test_measured_settling_against_the_bounds |
| max ‖τ_a‖/b = 0.041 / 0.039; max ‖e‖ = 3.07 rad (paper69) (theory.md §1, §6) | 0.04144/0.03910, 3.0692 | ½ last digit | test_lumped_torque_along_the_runs |
| (16) held on 0 % of paper68; combined < 0.1 %; per joint 99.9 % (theory.md §7) | 0 %, 0.032 %, 99.93 % | printed digits | test_lumped_torque_along_the_runs |
| Monte-Carlo draws 0 and 101, rows of docs/montecarlo/runs.csv (README "Sweeps") | equal | byte for byte | test_monte_carlo_draws_reproduce_runs_csv |
| 200 settle, 191 by 2 s, 2.005–2.40 s, |e_1(0)| ≥ 80.9° (80.95°), |e_i(0)| ≥ 49.8°, run 101 at 2.398 s, e(0) = [−94.3, −68.5, −86.6]°, median 1.06 s, median RMSE 4.2e-5/1.1e-4/1.1e-4, worst 2.4e-2 (joint 2, run 101), saturation in [0, 0.1] s (README "Sweeps") | as stated | printed digits | test_monte_carlo_summary_claims |

Corrected in the docs after these tests measured them: README "Sweeps" said the 9 late runs "all
have |e_1(0)| ≥ 81°" (the smallest is 80.95°, run 89; now "≥ 80.9°"); theory.md §7 said ‖τ_a‖ ≈ 45–60
N·m in steady state (on [5, 10] s of paper68 at 10 kHz it spans 40.7–66.1 N·m; now "41–66").

Time (measured, 2 cores shared with other test runs): 37-38 s. About 20 s is the two 10 s runs
at 10 kHz and their measurement, 4 s the 0.6 s run at 100 kHz, 2.6 s the two Monte-Carlo draws,
3-4 s the iiwa7 sample, 2 s the two 200 000-state samples.
"""

import contextlib
import csv
import io
import json
import math
from pathlib import Path

import numpy as np
import pytest
from helpers.numbers import assert_printed

from fxtsmc_controller import theory
from fxtsmc_controller.gains import Gains

ROOT = Path(__file__).resolve().parents[1]
MONTE_CARLO_DIR = ROOT / "docs" / "montecarlo"


def command_json(handler_argv: list[str]) -> dict:
    """The JSON a `fxtsmc` command prints, run in this process through its own parser."""
    from fxtsmc_tools.cli import command_module

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = command_module(handler_argv[0]).main(handler_argv[1:])
    assert code == 0
    return json.loads(out.getvalue())


# --------------------------------------------------------------------------------------------
# Session data: the commands' JSON and the runs (each computed once per module)


@pytest.fixture(scope="module")
def theory_json():
    return command_json(["theory", "--json"])  # `fxtsmc theory --json`: 200 000 states, seed 0, margin 5 %


@pytest.fixture(scope="module")
def theory_report_for_runs():
    """The report `fxtsmc theory --measure` measures against (same defaults as the command)."""
    from fxtsmc_studies.theory_report import DEFAULT_MARGIN, arm_inputs

    robot, _, reference, delta = arm_inputs(200_000, DEFAULT_MARGIN)
    return theory.theory_report(Gains(), robot, reference, delta)


# paper68_10khz, paper69_10khz: the session tapes of conftest.py, the 10 s runs at 10 kHz control
# and physics of `fxtsmc theory --measure` (its defaults).
@pytest.fixture(scope="module")
def measured(theory_report_for_runs, paper68_10khz, paper69_10khz):
    """theory_report.measure_tape of both runs, as `fxtsmc theory --measure` prints them:
    {scenario: (summary, tape, extras)}."""
    from fxtsmc_studies.theory_report import measure_tape

    runs = {}
    for tape in (paper68_10khz, paper69_10khz):
        summary, extras = measure_tape(tape, Gains(), theory_report_for_runs)
        runs[tape.scenario] = (summary, tape, extras)
    return runs


# --------------------------------------------------------------------------------------------
# README "Our robot" and "A 7-DOF arm": sampled model bounds


def test_arm3_sampled_bounds():
    # README "Our robot": "Sampled bounds (`fxtsmc robot`, 200 000 states, seed 0)": λ_h 0.086530,
    # λ_H 4.646136, k_c 2.538, k_g 67.833; docs/theory.md §1 prints k_c 2.538333, k_g 67.8327.
    from fxtsmc_robots.arm3 import Arm3Model

    data = command_json(["robot", "--json"])
    bounds = data["bounds"]
    assert bounds["n_samples"] == 200_000 and bounds["seed"] == 0
    assert_printed(bounds["lambda_h"], "0.086530", "λ_h")
    assert_printed(bounds["lambda_H"], "4.646136", "λ_H")
    assert_printed(bounds["k_c"], "2.538333", "k_c")
    assert_printed(bounds["k_g"], "67.8327", "k_g")
    assert_printed(bounds["k_g"], "67.833", "k_g")
    # "exact minimum 0.0865, arm pointing up": λ_min(H) at q2 = π/2, q3 = 0 (any q1).
    up = np.linalg.eigvalsh(Arm3Model().mass_matrix([0.0, np.pi / 2, 0.0]))[0]
    assert_printed(up, "0.0865", "λ_min(H) pointing up")
    assert up <= bounds["lambda_h"]  # a sample estimate of an infimum lies above it
    # `fxtsmc theory` samples the same 200 000 states (seed 0) before its margin.
    assert data["parameters"]["damping"] == [0.5, 0.4, 0.2]  # README: D = diag(0.5, 0.4, 0.2)


def test_iiwa7_sampled_bounds():
    # README "A 7-DOF arm": "Sampled bounds (`fxtsmc robot --robot iiwa7`, 20 000 states within
    # the joint limits, seed 0): λ_h = 0.000892, λ_H = 3.857, k_c = 2.055 kg·m², k_g = 55.51 N·m."
    # The whole 20 000-state sample (about 3 s of PyBullet calls).
    bounds = command_json(["robot", "--robot", "iiwa7", "--json"])["bounds"]
    assert bounds["n_samples"] == 20_000 and bounds["seed"] == 0
    assert_printed(bounds["lambda_h"], "0.000892", "λ_h")
    assert_printed(bounds["lambda_H"], "3.857", "λ_H")
    assert_printed(bounds["k_c"], "2.055", "k_c")
    assert_printed(bounds["k_g"], "55.51", "k_g")


# --------------------------------------------------------------------------------------------
# docs/theory.md §1, from `fxtsmc theory --json`

SECTION_1 = {  # docs/theory.md §1 table, value column (JSON name: printed value)
    "lambda_h": "0.082204", "lambda_H": "4.878443", "k_c": "2.665250", "k_g": "71.2243",
    "lambda_D": "0.525", "v_d": "1.50226", "a_d": "4.41024", "delta": "3.74166",
    "s_m": "0.583080", "mu_s": "0.702376", "mu_e": "0.588647", "theta_e": "2.569565",
    "zeta": "243.30", "psi": "507.07", "T_s1": "14.476", "T_s2": "0.0304", "T_s_max": "14.506",
    "T_e1": "0.00849", "T_e2_paper_g": "0.1994", "T_e_max_paper_g": "14.714", "T_e_tolerance": "14.591",
}


def test_theory_table_of_section_1(theory_json):
    # docs/theory.md §1 "The quantities for our arm and the paper's gains", from `fxtsmc theory
    # --json`; README "What the theory guarantees": T_s,max = 14.5 s.
    data = theory_json
    for name, printed in SECTION_1.items():
        assert_printed(data[name], printed, name)
    assert_printed(data["T_s_max"], "14.5", "README T_s,max")
    assert_printed(data["theta_s_sup_per_joint"][0], "1.523188", "sup θ_s")
    assert data["sliding_rate_per_joint"] == [pytest.approx(296.955, abs=5e-4)] * 3  # (54) at e = 0
    # Sampled bounds before the 5 % margin (λ_h × 0.95; λ_H, k_c, k_g, λ_max(D) × 1.05).
    sampled = data["sampled_bounds"]
    assert data["margin"] == 0.05 and sampled["n_samples"] == 200_000 and sampled["seed"] == 0
    assert data["lambda_h"] == pytest.approx(0.95 * sampled["lambda_h"], rel=1e-15)
    assert data["k_g"] == pytest.approx(1.05 * sampled["k_g"], rel=1e-15)
    # b0 … b7 of (15) on ‖e‖ ≤ π√3: 2137.6, 452.9, 3673.1, 21077, 717.7, 20615, 11573, 23740.
    for value, printed in zip(data["b"], ("2137.6", "452.9", "3673.1", "21077", "717.7", "20615", "11573")):
        assert_printed(value, printed, "b")
    assert round(data["b"][7], -1) == 23740
    # Infinite where the series diverges; (6), (10), (17), (18) hold, (16) fails both ways.
    assert data["T_e2"] == data["T_e_max"] == data["g_infinity"] == "inf"
    assert data["condition_6"] and data["condition_10"] and data["condition_17"] and data["condition_18"]
    assert not data["condition_16_coefficientwise"] and not data["condition_16_at_origin"]
    # §7: "Meeting (16) with the appendix's b would take k(t) × 33 799"; δ/μ_s = 5.33 N·m.
    assert round(data["k_poly_scale_needed"]) == 33799
    assert_printed(data["k_s_min_needed"], "5.33", "δ/μ_s")


def test_t_s1_without_the_margin(theory_json):
    # docs/theory.md §1: "T_s1 = 14.476 s (12.473 s without the margin)" and "(λ_H/λ_h)² ≈ 3500".
    sampled = theory_json["sampled_bounds"]
    bounds = theory.settling_bounds(Gains(), sampled["lambda_h"], sampled["lambda_H"], theory_json["delta"])
    assert_printed(bounds.T_s1, "12.473", "T_s1 without margin")
    assert round((theory_json["lambda_H"] / theory_json["lambda_h"]) ** 2, -2) == 3500


def test_lemma1_lambda_e_and_growth(theory_json):
    # README "What the theory guarantees": "Lemma 1's polynomial bound needs λ_e ≤ 2.813 (14)";
    # docs/theory.md §6: λ_e = 3/2 + 1/tanh(1) ≈ 2.8130, and with λ_e = 3, |τ_e| ~ |e|^2.187.
    assert theory.LAMBDA_E_LEMMA1 == 1.5 + 1.0 / math.tanh(1.0)
    assert_printed(theory.LAMBDA_E_LEMMA1, "2.8130", "λ_e of (14)")
    assert_printed(theory_json["tau_e_growth"], "2.187", "p")
    assert theory_json["b_is_global"] is False  # the simulated λ_e = 3 > 2.813
    assert Gains().lambda_e.tolist() == [3.0, 3.0, 3.0]


def test_g_series_table_of_section_2(theory_json):
    # docs/theory.md §2 table: G_n exact (expm1), decimal, naive float64, from `fxtsmc theory --json`.
    series = theory_json["g_series"]
    exact = {"10": "6.590155", "20": "13.518935", "50": "34.313346", "60": "41.244817", "100": "68.970705",
             "1000": "692.803167"}
    for n, printed in exact.items():
        assert_printed(series["exact"][n], printed, f"G_{n}")
        if n != "1000":
            assert_printed(series["decimal"][n], printed, f"G_{n} decimal")
    naive = {"10": "6.590155", "20": "13.518935", "50": "34.217983", "60": "35.217983", "100": "35.217983",
             "1000": "35.217983"}
    for n, printed in naive.items():
        assert_printed(series["naive_float64"][n], printed, f"naive G_{n}")
    assert f"{series['naive_float64']['20'] - series['exact']['20']:.0e}" == "2e-10"  # "already off by 2e-10"
    assert_printed(series["offset"], "0.344013", "C")  # G_n = n ln 2 − C
    # "the terms drift from i ≈ 43 (0.6914, 0.6953, 0.6875 …) and are wild at i = 48–51 (0.75, 0.75, 0.5, 1.0)"
    for i, printed in zip(range(43, 46), ("0.6914", "0.6953", "0.6875")):
        assert_printed(theory.g_term_naive(i), printed, f"g({i})")
    assert [round(theory.g_term_naive(i), 4) for i in range(48, 52)] == [0.75, 0.75, 0.5, 1.0]
    assert abs(theory.g_term_naive(42) - theory.LN2) < 5e-4  # still ln 2 to 3 digits before i ≈ 43


def test_remark_8_with_the_papers_robot():
    # README: "We cannot reproduce Remark 8's T_e,max = 207.9 s: with the paper's λ_h, λ_H the
    # formula gives 12.4 s"; docs/theory.md §5: T_s1 = 12.187 s, T_s2 = 0.026 s (δ = 0),
    # T_e1 = 0.0085 s, T_e2 = 0.1994 s, T_e,max = 12.42 s; T_e1 + T_e2 = 0.20792 s.
    bounds = theory.settling_bounds(Gains(), theory.PAPER_LAMBDA_H_MIN, theory.PAPER_LAMBDA_H_MAX, delta=0.0)
    assert_printed(bounds.T_s1, "12.187", "T_s1")
    assert_printed(bounds.T_s2, "0.026", "T_s2")
    assert_printed(bounds.T_e1, "0.0085", "T_e1")
    assert_printed(bounds.T_e2_paper_g, "0.1994", "T_e2")
    assert_printed(bounds.T_e_max_paper_g, "12.42", "T_e,max")
    assert_printed(bounds.T_e_max_paper_g, "12.4", "README T_e,max")
    assert_printed(bounds.T_e1 + bounds.T_e2_paper_g, "0.20792", "T_e1 + T_e2")
    assert theory.PAPER_T_E_MAX == 207.9035


def test_sliding_phase_rate_and_times():
    # README: "e decays exponentially at λ + k_e/tanh(1) ≈ 297 /s"; docs/theory.md §4: 296.96 /s,
    # "e_i shrinks tenfold every 7.75 ms", "(With (A37)'s value the rate would be λ_i + k_e,i
    # = 250 /s.)", "The exact time of (54) from |e| = 1 to 1e-3 rad is 24.9 ms".
    gains = Gains()
    rate = theory.sliding_phase_rate(gains.lambda_diag, gains.k_e)
    assert_printed(rate[0], "296.96", "rate")
    assert round(rate[0]) == 297 and np.all(rate == rate[0])
    assert_printed(1e3 * math.log(10) / rate[0], "7.75", "ms per decade")
    assert theory.sliding_phase_rate_if_a37(gains.lambda_diag, gains.k_e).tolist() == [250.0] * 3
    t = theory.sliding_phase_time(float(gains.lambda_diag[0]), float(gains.k_e[0]), float(gains.lambda_e[0]),
                                  1.0, 1e-3)
    assert_printed(1e3 * t, "24.9", "ms from 1 to 1e-3 rad")


# --------------------------------------------------------------------------------------------
# Runs: docs/theory.md §4-§7 and README "What the theory guarantees"


def test_measured_sliding_phase_rates():
    # README: "(297–299 /s on two joints, 324 /s on the third)"; docs/theory.md §4 table: 298.6,
    # 297.1, 323.9 /s on a 0.6 s paper68 run at 100 kHz (control = physics), windows
    # 0.1337–0.1492, 0.3126–0.3281, 0.2824–0.2945 s. `fxtsmc theory --measure` runs
    # theory_report.measure_sliding_rate with --rate-run-hz 100000 --rate-run-duration 0.6.
    from fxtsmc_studies.theory_report import measure_sliding_rate

    summary, _ = measure_sliding_rate("paper68", Gains(), 100_000.0, 0.6)
    rates = [fit["rate_per_s"] for fit in summary["fits"]]
    for rate, printed in zip(rates, (298.6, 297.1, 323.9)):
        assert rate == pytest.approx(printed, abs=0.2)
    assert all(297 <= r <= 299 for r in rates[:2]) and round(rates[2]) == 324
    for fit, window in zip(summary["fits"], ((0.1337, 0.1492), (0.3126, 0.3281), (0.2824, 0.2945))):
        assert fit["window_s"] == pytest.approx(window, abs=1e-4)
    # |e_i − ē_i| over the windows: 9.9e-4 → 9.9e-6, 2.6e-4 → 2.6e-6, 1.6e-4 → 3.0e-6 rad.
    for fit, (start, end) in zip(summary["fits"], (("9.9e-4", "9.9e-6"), ("2.6e-4", "2.6e-6"), ("1.6e-4", "3.0e-6"))):
        assert f"{fit['e_start_rad']:.1e}" == f"{float(start):.1e}" and f"{fit['e_end_rad']:.1e}" == f"{float(end):.1e}"


def test_measured_settling_against_the_bounds(measured, theory_json):
    # README: "T_s,max = 14.5 s against a measured 0.31 s (paper68) and 0.80 s (paper69) at 10 kHz";
    # docs/theory.md §5 table (10 kHz, physics 10 kHz): V ≤ 1 from 0.307 / 0.793 s, s settled
    # from 0.308 / 0.797 s, e settled from 0.309 / 0.787 s; "factor 18–47 to spare"; torque
    # saturated on 2.3 % / 7.5 % of the samples; steady max|s_i| ≈ 0.02 rad/s, e ≈ 1.5e-5 rad.
    # The same functions as `fxtsmc theory --measure` (theory_report.measure_tape).
    table = {"paper68": ("0.307", "0.308", "0.309", "0.31", "2.3"),
             "paper69": ("0.793", "0.797", "0.787", "0.80", "7.5")}
    for name, (v_le_1, s_settled, e_settled, readme, saturated) in table.items():
        summary = measured[name][0]
        for key, printed in (("V_le_1_from_s", v_le_1), ("s_settled_from_s", s_settled),
                             ("e_settled_from_s", e_settled)):
            assert summary[key] == pytest.approx(float(printed), abs=6e-4), (name, key)
        assert_printed(summary["s_settled_from_s"], readme, f"README reaching time {name}")
        assert_printed(100 * summary["torque_saturated_fraction"], saturated, f"{name} saturated %")
        assert round(summary["s_steady_max_rad_s"], 2) == 0.02
        assert f"{summary['e_steady_max_rad']:.1e}" in ("1.6e-05", "1.5e-05")  # "≈ 1.5e-5 rad": 1.51e-5 / 1.54e-5
        assert summary["e_settled_from_s"] < 0.8  # README: "below 1e-3 rad within 0.8 s"
    t_s_max = theory_json["T_s_max"]
    factors = [t_s_max / measured[name][0]["s_settled_from_s"] for name in ("paper69", "paper68")]
    assert [math.floor(f) for f in factors] == [18, 47]
    for name in ("paper68", "paper69"):
        assert measured[name][0]["e_settled_from_s"] < theory_json["T_e_tolerance"]  # 14.59 s


def test_lumped_torque_along_the_runs(measured):
    # docs/theory.md §1: "along the paper68/69 runs max ‖τ_a‖/b(t) = 0.041 / 0.039"; §6: "max
    # ‖e‖ = 3.07 rad, in paper69"; §7: along paper68 μ_s k(t) ≥ ‖τ_a‖ "never held (0 % of
    # samples)", the combined condition "held on < 0.1 % of samples", the per-joint version
    # "on 99.9 % of the samples with V ≤ 1".
    s68, tape68, extras68 = measured["paper68"]
    s69, tape69, _ = measured["paper69"]
    assert_printed(s68["tau_a_over_b_max"], "0.041", "τ_a/b paper68")
    assert_printed(s69["tau_a_over_b_max"], "0.039", "τ_a/b paper69")
    assert_printed(float(np.max(np.linalg.norm(tape69.e, axis=1))), "3.07", "max ‖e‖ paper69")
    assert np.max(np.linalg.norm(tape68.e, axis=1)) < 3.07
    assert s68["fraction_16_with_actual_tau_a"] == 0.0
    assert 0 < s68["fraction_combined_after_V_le_1"] < 1e-3
    assert round(min(s68["fraction_per_joint_after_V_le_1"]), 3) == 0.999
    # §7 "‖τ_a‖ ≈ 41–66 N·m in steady state": measured 40.7–66.1 N·m on [5, 10] s.
    steady = tape68.t >= 5.0
    tau_a = extras68["tau_a"][steady]
    assert_printed(float(tau_a.min()), "41", "min ‖τ_a‖ on [5, 10] s")
    assert_printed(float(tau_a.max()), "66", "max ‖τ_a‖ on [5, 10] s")


# --------------------------------------------------------------------------------------------
# README "Sweeps and the Monte-Carlo of initial errors": docs/montecarlo/

README_SWEEP = ["--scenario", "paper68", "--monte-carlo", "200", "--seed", "0", "--initial-error-deg", "100",
                "--control-rate", "1000", "--physics-rate", "10000", "--duration", "10"]


def test_monte_carlo_draws_reproduce_runs_csv(tmp_path):
    # README: `fxtsmc sweep --scenario paper68 --monte-carlo 200 --seed 0 --initial-error-deg 100
    # --control-rate 1000 --physics-rate 10000 --duration 10 --out docs/montecarlo`. Draws 0 and
    # 101 (the worst case, "settles at 2.398 s"), through the sweep's own parser, build_sweep,
    # run_spec and table_csv, give docs/montecarlo/runs.csv's header and rows byte for byte.
    from fxtsmc_studies import sweep
    from fxtsmc_tools.commands.sweep import build_parser
    from fxtsmc_tools.run_options import scenario_and_duration

    parser = build_parser()
    args = parser.parse_args([*README_SWEEP, "--out", str(tmp_path)])
    scenario, duration = scenario_and_duration(args, parser)
    specs = sweep.build_sweep(scenario, monte_carlo=args.monte_carlo, seed=args.seed,
                              initial_error_deg=args.initial_error_deg)
    settings = sweep.SweepSettings(scenario=scenario.name, control_rate_hz=args.control_rate,
                                   physics_rate_hz=args.physics_rate, duration_s=duration)
    committed = (MONTE_CARLO_DIR / "runs.csv").read_bytes().split(b"\n")
    assert len(specs) == 200 and len(committed) == 202 and committed[-1] == b""
    for j in (0, 101):
        header, row, end = sweep.table_csv([sweep.run_spec(settings, specs[j])]).encode().split(b"\n")
        assert header == committed[0] and end == b""
        assert row == committed[1 + j], f"draw {j}"
    assert committed[102].split(b",")[-3:] == [b"2.398", b"True", b"False"]


def _committed_rows() -> list[dict]:
    """docs/montecarlo/runs.csv read back into the types run_spec writes."""
    with open(MONTE_CARLO_DIR / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    typed = []
    for row in rows:
        out = {}
        for key, text in row.items():
            if key in ("index", "seed", "draw"):
                out[key] = int(text)
            elif key in ("settled", "converged"):
                out[key] = {"True": True, "False": False}[text]
            elif text == "":
                out[key] = None
            else:
                out[key] = float(text)
        typed.append(out)
    return typed


def test_monte_carlo_summary_claims():
    # README "Sweeps": "all 200 settle ... and 191 by 2 s. The other 9 settle at 2.005–2.40 s; all
    # have |e_1(0)| ≥ 80.9° and every |e_i(0)| ≥ 49.8°. The worst case is run 101, e(0) = [−94.3°,
    # −68.5°, −86.6°], which settles at 2.398 s. The median settling time is 1.06 s. The median
    # RMSE(e) over [2, 10] s is 4.2e-5, 1.1e-4 and 1.1e-4 rad; the worst is 2.4e-2 rad (joint 2,
    # run 101) ... Every run saturates the torque in [0, 0.1] s." From the committed runs.csv,
    # and summary.json equal to sweep.summarize of it.
    from fxtsmc_studies import sweep

    rows = _committed_rows()
    summary = json.loads((MONTE_CARLO_DIR / "summary.json").read_text())
    recomputed = sweep.summarize(rows)
    for key, value in recomputed.items():
        assert summary[key] == value, key
    assert summary["runs"] == len(rows) == 200 and [r["index"] for r in rows] == list(range(200))
    assert summary["settled"] == 200 and summary["converged"] == 191
    late = [r for r in rows if not r["converged"]]
    assert len(late) == 9
    assert_printed(min(r["settling_time_s"] for r in late), "2.005", "earliest late run")
    assert_printed(max(r["settling_time_s"] for r in late), "2.40", "latest run")
    e0_deg = {r["index"]: np.degrees([r["e0_rad_1"], r["e0_rad_2"], r["e0_rad_3"]]) for r in rows}
    # "|e_1(0)| ≥ 80.9°": the smallest is 80.95° (run 89).
    assert 80.9 <= min(abs(e0_deg[r["index"]][0]) for r in late) < 81.0
    assert 49.8 <= min(np.min(np.abs(e0_deg[r["index"]])) for r in late) < 49.9  # 49.85° (run 105)
    worst = summary["worst_settling_time"]
    assert worst == {"settling_time_s": 2.398, "index": 101}
    assert np.round(e0_deg[101], 1).tolist() == [-94.3, -68.5, -86.6]
    assert_printed(summary["median_settling_time_s"], "1.06", "median settling")
    for median, printed in zip(summary["median_rmse_e_rad"], ("4.2e-5", "1.1e-4", "1.1e-4")):
        assert f"{median:.1e}" == f"{float(printed):.1e}"
    worst_rmse = max(summary["worst_rmse_e_rad"], key=lambda entry: entry["rmse_rad"])
    assert (worst_rmse["joint"], worst_rmse["index"], f"{worst_rmse['rmse_rad']:.1e}") == (2, 101, "2.4e-02")
    for r in rows:  # the effort limits 1000, 800, 500 N·m in [0, 0.1] s
        assert (r["peak_tau_start_nm_1"], r["peak_tau_start_nm_2"], r["peak_tau_start_nm_3"]) == (1000.0, 800.0, 500.0)
    # The command that made them (summary.json records its settings).
    assert (summary["scenario"], summary["monte_carlo"], summary["seed"], summary["initial_error_deg"],
            summary["control_rate_hz"], summary["physics_rate_hz"], summary["duration_s"]) == (
        "paper68", 200, 0, 100.0, 1000.0, 10000.0, 10.0)
