"""Golden checks of the README's in-process result numbers (a golden number names its
source). Every figure below is recomputed from the command the README gives, through the function
behind it: `fxtsmc simulate` / `fxtsmc compare [--rate-curve]` = fxtsmc_studies.compare.run_law
(run_closed_loop with the law of law_for_scenario; tapes shared per session, tests/conftest.py
SessionTapes), fxtsmc_sim.metrics.tape_metrics, compare.chattering_index, and
fxtsmc_studies.continuous.run_continuous. Physics is at 10 kHz in every row, as in the README.

How the tolerances were chosen (measured on this machine, 2026-12-16; the spreads measured again on
2026-12-22 with the arithmetic pinned, docs/portable_numbers.md):

- "chattering" = the figure is driven by the explicitly sampled switching term. Adding 1e-15 rad to
  q(0) (a rounding-level change, like a refactor that changes an operation's order, or numpy's SIMD
  tanh/log/exp on another CPU before the pin) moved the explicit law's RMSE by up to 3.2 % (1 kHz),
  1.1 % (10 kHz) and 2.9 % (iiwa7); pinned, 2026-12-22: 2.6 %, 1.3 % and 2.5 %. Held at EXPLICIT_RTOL = 10 %
  of the README's value: three times the spread, and still far below a real regression (losing the
  O(h) scaling, a wrong hold or a wrong gain moves them by factors).
- "smooth" = the same 1e-15 rad changed the figure by less than 1e-9 relative (the comparison laws,
  the boundary-layer and implicit samplings at 1 and 10 kHz, settling at 10 kHz, steady peaks).
  Held to a golden value measured here, at SMOOTH_RTOL = 0.5 %, and the README's printed figure must
  equal it to the printed digits (half a unit of the last digit: `assert_printed`).
- A 2 % error in the torque the plant applies moves the implicit RMSE by -1.96 % on every joint,
  computed torque's e2 by +20 %, boundary-layer SMC's e2 by +40 %, the 10 kHz settling times by
  3.4 and 17 ms, the 1 kHz ones by 27 and 69 ms: each of those tests fails under it.

| README line (short) | command | test | tolerance, why |
|---|---|---|---|
| Table 1 position RMSE, 4 columns (4.112e-5 ... 7.894e-6) | simulate --scenario paper68/69 --control-rate 1000/10000 --physics-rate 10000 | test_table_1_and_2_rmse | rel 10 %: chattering |
| Table 2 velocity RMSE, 4 columns (4.615e-2 ... 7.002e-3) | same | test_table_1_and_2_rmse | rel 10 %: chattering |
| Tables 1-2, column "paper68, 1 kHz": what `make demo` prints | bringup (= simulate) --scenario paper68 --control-rate 1000 --physics-rate 10000 | test_make_demos_tables_are_the_readmes_to_the_printed_digits | printed digits: the arithmetic is pinned, the same floats on every machine |
| "Settling time ... 0.344 s (1 kHz) and 0.309 s (10 kHz); paper69 1.047 s and 0.787 s" | same | test_settling_times | 10 kHz abs 1 ms (smooth; README's 3 decimals); 1 kHz abs 4 ms (1e-15 rad moved 0.344 to 0.347) |
| "Peak abs(τ) in [0, 0.1] s is the effort limit on every joint" | same | test_start_peaks_are_the_effort_limits | exact |
| "in [9.5, 9.6] s it is 201.0, 101.0, 36.0 N·m at 10 kHz, i.e. k + K_s" | same, 10 kHz | test_steady_peaks_are_c0_plus_k_s | printed digits (0.05 N·m), and c0 + K_s ≤ peak ≤ c0 + K_s + 0.05 |
| "1 to 10 kHz divides position RMSE by 7.9-14 and velocity RMSE by 10-11" | same | test_10_khz_divides_the_rmse | measured range 7.90-13.65 and 10.27-11.00, ±5 % (chattering ratio) |
| Comparison, paper68 and paper69, 1 kHz: RMSE and settling per law | compare --scenario paper68/69 --control-rate 1000 --physics-rate 10000 | test_comparison_laws_rmse_and_settling | paper's law: rel 10 % (chattering) and 4 ms; others: golden rel 0.5 % + printed digits (smooth); settling printed digits + 1 ms |
| "Every law converges on paper68 and paper69" | same | test_every_law_converges | max abs(e) on [2, 10] s < 1e-3 rad, settling < 2 s |
| "(201, 101, 36) N·m against (1.2, 55.8, 4.7) N·m for the smooth laws" | same | test_comparison_laws_steady_peaks | printed digits (smooth) |
| Rate curve rows: explicit 250 Hz, 1 kHz, 10 kHz | compare --scenario paper68 --rate-curve | test_rate_curve_explicit | rel 10 % (chattering; 250 Hz moved ≤ 3.6 %, pinned ≤ 3.1 %) |
| Rate curve rows: boundary_layer 250 Hz | same | test_rate_curve_boundary_layer_250_hz | rel 20 %: a limit cycle, 1e-15 rad moved e1 by 9.9 % (pinned: e3 by 3.1 %) |
| Rate curve rows: boundary_layer 1 kHz, 10 kHz; implicit 1 kHz, 10 kHz (RMSE, chattering index) | same | test_rate_curve_smooth_rows | golden rel 0.5 % + printed digits (smooth) |
| "the error falls as h, exactly" (implicit) | same | test_implicit_error_falls_as_h | ratio 1 kHz/10 kHz = 10 ± 2 % (measured 10.13, 10.004, 10.02) |
| "from 500 Hz up its torque varies by 11 N·m/s ... against 3.0e5 N·m/s for the explicit law at 1 kHz" | same | test_rate_curve_smooth_rows, test_rate_curve_explicit | printed digits / rel 10 % |
| "joint 2 ... 4.6e-4 rad, the measured 4.7e-4" | same | test_implicit_error_falls_as_h | printed digits |
| Rate curve row: implicit 250 Hz (4.7e-4, 1.9e-3, 4.8e-4, 33) | same | test_rate_curve_implicit_250_hz | not portable: with q(0) + 1e-15 rad it gives 3.9e-4, 1.9e-3, 4.8e-4 rad at 11 N·m/s, with + 2e-15 rad 8.8e-3, 3.6e-3, 4.7e-3 rad at 6.7e3 N·m/s (bistable); held: worse than at 1 kHz by > 3x on every joint, never settles |
| "The boundary layer gives the best joint 1 (2.0e-6 rad from 1 kHz up)" | same | test_rate_curve_smooth_rows | golden rel 0.5 % |
| Continuous: "on [2, 2.5] s ... e2 RMS 1.6e-5 ... at 1e-4" (MaxStep, rk45 Simulink defaults) | simulate --scenario paper68 --continuous --duration 2.5 | test_continuous_rk45_window_at_maxstep_1e_4 | rel 10 % = CONTINUOUS_RTOL: RK45's stage sums go through BLAS, and OpenBLAS's kernels (not pinned) moved it by up to 4.3 %; settling 0.3086 s abs 1 ms |
| iiwa7: "RMSE over [2, 10] s of 8.9e-5 to 3.7e-4 rad (joint 1 to joint 7)" | simulate --scenario iiwa7 --control-rate 1000 --physics-rate 10000 | test_iiwa7_1_khz | rel 10 % (chattering) |
| iiwa7: "abs(e) < 1.3e-3 rad from 0.767 s" | same | test_iiwa7_1_khz | abs 30 ms: q(0) ± 1e-15 rad gave 0.752 and 0.751 s (at 1.2e-3 rad, 0.768 s here, the + run reads 7.655 s: one wrist sample of 1.29 mrad) |
| iiwa7: "settling time reads 7.84 s, because 8 isolated wrist samples reach 1.15 mrad" | same | test_iiwa7_1_khz | not portable (q(0) + 1e-15 rad: 9.54 s, 15 samples, 1.29 mrad; − 1e-15: 9.71 s, 9 samples, 1.13 mrad); held: settles after 2 s only through wrist samples in [1e-3, 1.3e-3) rad |
| iiwa7: "At 10 kHz control the RMSE is 7.4e-6 to 3.6e-5 rad and it settles at 0.664 s" | same, --control-rate 10000 | test_iiwa7_10_khz | RMSE rel 10 % (chattering); settling abs 1 ms (smooth) |

`test_the_readme_tables_are_the_numbers_held_here` reads README.md: every table row held above
(Tables 1-2, the comparison tables, the rate curve's explicit and smooth rows) and the quoted
sentences must stand in it as printed, so a change to the README or to a number here shows.

Not held here (too long for the suite): the full 10 s continuous runs (rk45 8.1e-7, 2.1e-5, 5.5e-6;
rk4 at 1e-5 s; about 2 to 40 min each) and the [2, 2.5] s windows at MaxStep 3e-5 and 1e-5 s (500 000
and 1.5 million right-hand sides; the 3e-5 one was run once: e2 RMS 4.855e-6 rad, README 4.9e-6).
"""

from pathlib import Path

import numpy as np
import pytest
from helpers.numbers import assert_printed, half_unit

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_sim.metrics import settling_time, tape_metrics
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.compare import chattering_index
from fxtsmc_studies.tables import PAPER_TABLE_1_RAD as PAPER_TABLE_1, PAPER_TABLE_2_RAD_S as PAPER_TABLE_2

EXPLICIT_RTOL = 0.10  # chattering-driven figures: see the module docstring
SMOOTH_RTOL = 0.005  # smooth figures against the golden values measured here
SETTLING_ABS_10KHZ_S = 1e-3  # smooth at 10 kHz: 1e-15 rad moved none; a 2 % torque error moves 3.4 ms
SETTLING_ABS_1KHZ_S = 4e-3  # at 1 kHz 1e-15 rad moved 0.344 -> 0.347 s; a 2 % torque error 27 ms
IIWA7_SETTLING_ABS_S = 0.03  # iiwa7 at 1 kHz, |e| < 1.3e-3 rad: q(0) ± 1e-15 rad moved it by 16 ms
AFTER_2_S = 2.0 - 1e-9
# The continuous-time window: scipy's RK45 forms its stage sums with numpy.dot (OpenBLAS, whose kernel
# the pin leaves to the CPU). Measured 2026-12-22 under OPENBLAS_CORETYPE = Zen, Haswell / Nehalem,
# Prescott, Sandybridge: up to 4.3 % apart (e3; docs/portable_numbers.md). Held at about twice that.
CONTINUOUS_RTOL = 0.10


def assert_golden(measured, golden, printed) -> None:
    """A smooth figure: within SMOOTH_RTOL of the golden value measured here, and equal to the
    README's printed figure to its digits."""
    np.testing.assert_allclose(measured, golden, rtol=SMOOTH_RTOL)
    for value, text in zip(np.atleast_1d(measured), np.atleast_1d(printed)):
        assert_printed(float(value), text)


def metrics(session_tapes, *args, **kwargs):
    return tape_metrics(session_tapes.get(*args, **kwargs))


# --- Tables 1-2 (README "Results: Tables 1-2") -------------------------------------------------

# (scenario, control rate): README Table 1 [rad] and Table 2 [rad/s] columns
TABLE_1_RAD = {
    ("paper68", 1000): (4.112e-5, 1.143e-4, 1.063e-4),
    ("paper68", 10000): (5.207e-6, 9.111e-6, 7.783e-6),
    ("paper69", 1000): (4.209e-5, 1.111e-4, 1.071e-4),
    ("paper69", 10000): (5.187e-6, 9.161e-6, 7.894e-6),
}
TABLE_2_RAD_S = {
    ("paper68", 1000): (4.615e-2, 3.263e-2, 7.656e-2),
    ("paper68", 10000): (4.240e-3, 3.178e-3, 7.020e-3),
    ("paper69", 1000): (4.616e-2, 3.266e-2, 7.705e-2),
    ("paper69", 10000): (4.261e-3, 3.175e-3, 7.002e-3),
}
SETTLING_S = {("paper68", 1000): "0.344", ("paper68", 10000): "0.309",
              ("paper69", 1000): "1.047", ("paper69", 10000): "0.787"}
COLUMNS = list(TABLE_1_RAD)


@pytest.mark.parametrize("scenario, rate", COLUMNS)
def test_table_1_and_2_rmse(session_tapes, scenario, rate):
    m = metrics(session_tapes, scenario, rate)
    np.testing.assert_allclose(m.rmse_position_rad, TABLE_1_RAD[scenario, rate], rtol=EXPLICIT_RTOL)
    np.testing.assert_allclose(m.rmse_velocity_rad_s, TABLE_2_RAD_S[scenario, rate], rtol=EXPLICIT_RTOL)


def readme_table_cell(row_label: str, column: int) -> str:
    """The cell of README Table 1 or 2 in the row whose first cell is `row_label` ("e1", "ė3"),
    `column` cells to its right (1: the paper's, 2: paper68 at 1 kHz, ...), as printed."""
    rows = [line for line in README_TEXT.splitlines() if line.startswith(f"| {row_label} | ")]
    assert len(rows) == 1, (row_label, rows)
    return [cell.strip() for cell in rows[0].strip("|").split("|")][column]


def test_make_demos_tables_are_the_readmes_to_the_printed_digits(session_tapes):
    """README Tables 1-2, column "paper68, 1 kHz", are what `make demo` prints (`fxtsmc bringup
    --scenario paper68 --control-rate 1000 --physics-rate 10000`, the paper's law sampled
    explicitly), whose lockstep graph is this in-process run bit for bit (tests/test_bringup.py).
    The arithmetic is pinned in every process (docs/portable_numbers.md), so those floats are the
    same on every machine and the column is held here to its printed digits (`assert_printed`),
    not to EXPLICIT_RTOL: `make demo` prints the README's digits."""
    m = metrics(session_tapes, "paper68", 1000)
    for joint in range(3):
        assert_printed(m.rmse_position_rad[joint], readme_table_cell(f"e{joint + 1}", 2), f"Table 1 e{joint + 1}")
        assert_printed(m.rmse_velocity_rad_s[joint], readme_table_cell(f"ė{joint + 1}", 2), f"Table 2 ė{joint + 1}")


def test_the_front_page_shows_make_demos_table_1_as_it_prints_it(session_tapes):
    """README.md's table under "The two commands": Table 1 as `make demo` prints it (`%.4e`, the
    paper's column beside it), from the run that test_make_demos_tables... holds."""
    m = metrics(session_tapes, "paper68", 1000)
    for joint in range(3):
        row = f"| e{joint + 1} | {m.rmse_position_rad[joint]:.4e} | {PAPER_TABLE_1[joint]:.4e} |"
        assert row in FRONT_PAGE.splitlines(), row


@pytest.mark.parametrize("scenario, rate", COLUMNS)
def test_settling_times(session_tapes, scenario, rate):
    settle = metrics(session_tapes, scenario, rate).settling_time_s
    tolerance = SETTLING_ABS_10KHZ_S if rate == 10000 else SETTLING_ABS_1KHZ_S
    assert settle == pytest.approx(float(SETTLING_S[scenario, rate]), abs=tolerance)


@pytest.mark.parametrize("scenario, rate", COLUMNS)
def test_start_peaks_are_the_effort_limits(session_tapes, scenario, rate):
    limits = get_scenario(scenario).robot.effort_limits
    assert metrics(session_tapes, scenario, rate).peak_torque_start_nm == list(limits)


@pytest.mark.parametrize("scenario", ["paper68", "paper69"])
def test_steady_peaks_are_c0_plus_k_s(session_tapes, scenario):
    """README: "in [9.5, 9.6] s it is 201.0, 101.0, 36.0 N·m at 10 kHz, i.e. k + K_s". At the steady
    state k(t) → c0 (Figure 8) and |τ_s| → 1 near s = 0, so the peak is c0 + K_s plus a little."""
    peaks = metrics(session_tapes, scenario, 10000).peak_torque_steady_nm
    gains = Gains()
    expected = gains.k_poly[0] + np.asarray(gains.k_s)  # c0 + K_s = 201, 101, 36 N·m
    for peak, text in zip(peaks, ("201.0", "101.0", "36.0")):
        assert_printed(peak, text)
    assert np.all(peaks >= expected) and np.all(peaks <= expected + 0.05), (peaks, expected)


def test_10_khz_divides_the_rmse(session_tapes):
    """README: "going from 1 kHz to 10 kHz divides our position RMSE by 7.9–14 and our velocity RMSE
    by 10–11". Measured (2026-12-22, pinned; and from the README's own Table 1): 7.90-13.65 for the
    position (paper68 e1: 4.112e-5 / 5.207e-6 = 7.90) and 10.27-11.00 for the velocity. Held: the
    measured range, ±5 % (a ratio of two chattering RMSEs)."""
    position, velocity = [], []
    for scenario in ("paper68", "paper69"):
        slow, fast = metrics(session_tapes, scenario, 1000), metrics(session_tapes, scenario, 10000)
        position += list(np.divide(slow.rmse_position_rad, fast.rmse_position_rad))
        velocity += list(np.divide(slow.rmse_velocity_rad_s, fast.rmse_velocity_rad_s))
    assert 7.90 * 0.95 <= min(position) and max(position) <= 13.65 * 1.05, position
    assert 10.27 * 0.95 <= min(velocity) and max(velocity) <= 11.00 * 1.05, velocity


# --- Comparison with other laws (README "Comparison with other laws"), 1 kHz --------------------

# law: (RMSE e1, e2, e3 [rad] as printed, settling [s] as printed, golden RMSE measured here)
COMPARISON = {
    "paper68": {
        "fxtsmc": (("4.11e-5", "1.14e-4", "1.06e-4"), "0.34", None),
        "computed_torque": (("4.56e-5", "4.90e-5", "1.42e-4"), "0.085", (4.5570e-5, 4.8972e-5, 1.4220e-4)),
        "boundary_layer_smc": (("2.56e-5", "1.91e-5", "3.19e-5"), "0.103", (2.5642e-5, 1.9147e-5, 3.1941e-5)),
        "ntsm": (("1.58e-5", "1.55e-5", "1.61e-5"), "0.257", (1.5752e-5, 1.5525e-5, 1.6065e-5)),
    },
    "paper69": {
        "fxtsmc": (("4.21e-5", "1.11e-4", "1.07e-4"), "1.05", None),
        "computed_torque": (("4.56e-5", "4.90e-5", "1.42e-4"), "0.46", (4.5570e-5, 4.8972e-5, 1.4220e-4)),
        "boundary_layer_smc": (("2.56e-5", "1.91e-5", "3.19e-5"), "0.41", (2.5642e-5, 1.9147e-5, 3.1941e-5)),
        "ntsm": (("1.58e-5", "1.54e-5", "1.60e-5"), "0.70", (1.5820e-5, 1.5400e-5, 1.5995e-5)),
    },
}
COMPARISON_CASES = [(scenario, law) for scenario, laws in COMPARISON.items() for law in laws]


@pytest.mark.parametrize("scenario, law", COMPARISON_CASES)
def test_comparison_laws_rmse_and_settling(session_tapes, scenario, law):
    printed, settle_printed, golden = COMPARISON[scenario][law]
    m = metrics(session_tapes, scenario, 1000, law=law)
    if golden is None:  # the paper's law, sampled explicitly: chattering
        np.testing.assert_allclose(m.rmse_position_rad, [float(x) for x in printed], rtol=EXPLICIT_RTOL)
        assert m.settling_time_s == pytest.approx(float(settle_printed), abs=0.005 + SETTLING_ABS_1KHZ_S)
    else:
        assert_golden(m.rmse_position_rad, golden, printed)
        # smooth: the printed digits, plus one 1 ms sample
        assert m.settling_time_s == pytest.approx(float(settle_printed), abs=half_unit(settle_printed) + 1e-3)


@pytest.mark.parametrize("scenario, law", COMPARISON_CASES)
def test_every_law_converges(session_tapes, scenario, law):
    """README: "Every law converges on paper68 and paper69"."""
    tape = session_tapes.get(scenario, 1000, law=law)
    assert np.max(np.abs(tape.e[tape.t >= AFTER_2_S])) < 1e-3
    settle = tape_metrics(tape).settling_time_s
    assert settle is not None and settle < 2.0


@pytest.mark.parametrize("law", ["computed_torque", "boundary_layer_smc"])
def test_comparison_laws_steady_peaks(session_tapes, law):
    """README: "steady torque peaks of (201, 101, 36) N·m against (1.2, 55.8, 4.7) N·m for the smooth
    laws" (paper68, 1 kHz)."""
    for peak, text in zip(metrics(session_tapes, "paper68", 1000, law=law).peak_torque_steady_nm,
                          ("1.2", "55.8", "4.7")):
        assert_printed(peak, text)
    for peak, text in zip(metrics(session_tapes, "paper68", 1000).peak_torque_steady_nm, ("201", "101", "36")):
        assert_printed(peak, text)


# --- Sampling the switching term: the rate curve (fxtsmc compare --scenario paper68 --rate-curve) ---

def rate_row(session_tapes, variant: str, rate: float):
    """(position RMSE per joint, max chattering index over joints) of one row of the rate curve."""
    tape = session_tapes.get("paper68", rate, switching=variant)
    return np.array(tape_metrics(tape).rmse_position_rad), max(chattering_index(tape.t, tape.tau))


RATE_CURVE_EXPLICIT = [
    (250, ("9.0e-4", "1.4e-3", "1.4e-3", "5.4e4")),
    (1000, ("4.1e-5", "1.1e-4", "1.1e-4", "3.0e5")),
    (10000, ("5.2e-6", "9.1e-6", "7.8e-6", "3.7e6")),
]


@pytest.mark.parametrize("rate, printed", RATE_CURVE_EXPLICIT)
def test_rate_curve_explicit(session_tapes, rate, printed):
    rmse, chattering = rate_row(session_tapes, "explicit", rate)
    np.testing.assert_allclose([*rmse, chattering], [float(x) for x in printed], rtol=EXPLICIT_RTOL)


def test_rate_curve_boundary_layer_250_hz(session_tapes):
    # At 250 Hz the boundary layer limit-cycles: 1e-15 rad on q(0) moved e1 by 9.9 %, the index by 6 %
    # (pinned, 2026-12-22: e3 by 3.1 %, the index by 1.4 %).
    rmse, chattering = rate_row(session_tapes, "boundary_layer", 250)
    np.testing.assert_allclose([*rmse, chattering], [6.7e-4, 1.2e-3, 1.2e-3, 5.7e4], rtol=0.20)


# (variant, rate): golden RMSE e1, e2, e3 [rad] and max chattering index [N·m/s] measured here;
# the README's row as printed
SMOOTH_ROWS = {
    ("boundary_layer", 1000): ((1.9566e-6, 9.4141e-5, 5.8401e-5, 6.3086e4), ("2.0e-6", "9.4e-5", "5.8e-5", "6.3e4")),
    ("boundary_layer", 10000): ((1.9573e-6, 9.3757e-5, 2.6683e-5, 10.883), ("2.0e-6", "9.4e-5", "2.7e-5", "11")),
    ("implicit", 1000): ((9.6764e-5, 4.7093e-4, 1.2017e-4, 10.886), ("9.7e-5", "4.7e-4", "1.2e-4", "11")),
    # The README prints e1 = 9.6e-6 here; measured 9.5496e-6 rounds to 9.5e-6 (README to correct).
    ("implicit", 10000): ((9.5496e-6, 4.7075e-5, 1.1990e-5, 10.883), ("9.5e-6", "4.7e-5", "1.2e-5", "11")),
}


@pytest.mark.parametrize("variant, rate", list(SMOOTH_ROWS))
def test_rate_curve_smooth_rows(session_tapes, variant, rate):
    rmse, chattering = rate_row(session_tapes, variant, rate)
    golden, printed = SMOOTH_ROWS[variant, rate]
    assert_golden([*rmse, chattering], golden, printed)


def test_implicit_error_falls_as_h(session_tapes):
    """README: "s ≈ hτ_eq/m̂ ... For joint 2 ... 4.6e-4 rad, the measured 4.7e-4; the error falls as
    h, exactly, along the curve". 1 kHz / 10 kHz measured: 10.13, 10.004, 10.02."""
    slow, _ = rate_row(session_tapes, "implicit", 1000)
    fast, _ = rate_row(session_tapes, "implicit", 10000)
    np.testing.assert_allclose(slow / fast, 10.0, rtol=0.02)
    assert_printed(slow[1], "4.7e-4")
    # the README's estimate for joint 2: h τ_eq / m̂_2 / (Λ + K_e/tanh 1) = 1e-3 · 55 / 0.4 / 297
    gains = Gains()
    estimate = 1e-3 * 55.0 / controller_config("arm3").inertia_bound[1] / (gains.lambda_diag[1]
                                                                          + gains.k_e[1] / np.tanh(1.0))
    assert_printed(estimate, "4.6e-4")


def test_rate_curve_implicit_250_hz(session_tapes):
    """README row "implicit | 250 Hz | 4.7e-4 | 1.9e-3 | 4.8e-4 | 33": measured 4.68e-4, 1.885e-3,
    4.83e-4 rad, 33 N·m/s (2026-12-22, pinned), but not portable: with q(0) + 1e-15 rad the same
    command gives 3.9e-4, 1.9e-3, 4.8e-4 rad at 11 N·m/s, with q(0) + 2e-15 rad 8.8e-3, 3.6e-3,
    4.7e-3 rad at 6.7e3 N·m/s (two regimes at h = 4 ms; before the pin, this machine's digits gave a
    chattering one: 6.3e-3, 2.2e-3, 2.7e-3 rad at 3.2e3 N·m/s). Held: what both share."""
    slow, _ = rate_row(session_tapes, "implicit", 250)
    at_1khz, _ = rate_row(session_tapes, "implicit", 1000)
    assert np.all(slow > 3.0 * at_1khz), (slow, at_1khz)
    assert tape_metrics(session_tapes.get("paper68", 250, switching="implicit")).settling_time_s is None


# --- The continuous-time reference (README, docs/continuous.md) ---------------------------------

def test_continuous_rk45_window_at_maxstep_1e_4():
    """README: "on [2, 2.5] s the error falls in proportion to MaxStep: e2 RMS 1.6e-5 ... at 1e-4"
    (docs/continuous.md: 1.57e-5); rk45 with Simulink's defaults, MaxStep 1e-4 s, from t = 0 (the
    solver's AbsTol auto keeps the transient's max |x|, so the window cannot start later). Measured
    2026-12-22 on the EPYC (OpenBLAS's Zen kernel; the same under Haswell): 5.118e-7, 1.5694e-5,
    4.997e-6 rad; under the Nehalem, Prescott and Sandybridge kernels 5.229e-7, 1.5543e-5, 4.784e-6
    rad. 150 014 right-hand sides, about 25 s. The 10 s run's settling time 0.3086 s is reached in
    this run too. The figure depends on OpenBLAS's kernel, which the pin does not fix (RK45's stage
    sums are numpy.dot): held at CONTINUOUS_RTOL, about twice the spread across kernels."""
    from fxtsmc_studies.continuous import SolverOptions, run_continuous

    tape, stats = run_continuous(scenario=get_scenario("paper68"), options=SolverOptions(), duration_s=2.5)
    window = tape.t >= AFTER_2_S
    rms = np.sqrt(np.mean(np.square(tape.e[window]), axis=0))
    assert rms[1] == pytest.approx(1.6e-5, rel=CONTINUOUS_RTOL)
    np.testing.assert_allclose(rms, [5.118e-7, 1.5694e-5, 4.997e-6], rtol=CONTINUOUS_RTOL)
    assert stats.rejected_steps == 0 and stats.accepted_steps == pytest.approx(25_000, rel=0.001)  # MaxStep-bound
    assert settling_time(tape.t, tape.e) == pytest.approx(0.3086, abs=SETTLING_ABS_10KHZ_S)


# --- A 7-DOF arm: the KUKA iiwa (README "A 7-DOF arm") -------------------------------------------

def test_iiwa7_1_khz(session_tapes):
    tape = session_tapes.get("iiwa7", 1000)
    m = tape_metrics(tape)
    rmse = np.array(m.rmse_position_rad)
    # "a position RMSE over [2, 10] s of 8.9e-5 to 3.7e-4 rad (joint 1 to joint 7)"
    assert np.argmin(rmse) == 0 and np.argmax(rmse) == 6
    np.testing.assert_allclose(rmse[[0, 6]], [8.9e-5, 3.7e-4], rtol=EXPLICIT_RTOL)
    # "|e| < 1.3e-3 rad from 0.767 s": at 1 kHz the wrist's last crossings chatter; q(0) ± 1e-15 rad
    # gave 0.752 and 0.751 s (measured 2026-12-22). Held at IIWA7_SETTLING_ABS_S, twice that spread.
    assert settling_time(tape.t, tape.e, tolerance=1.3e-3) == pytest.approx(0.767, abs=IIWA7_SETTLING_ABS_S)
    # "with the 1e-3 rad tolerance the settling time reads 7.84 s, because 8 isolated wrist samples
    # reach 1.15 mrad": 7.842 s, 8 samples (joints 6, 7), 1.153 mrad here; 9.543 s, 15 samples (joints
    # 5-7), 1.291 mrad with q(0) + 1e-15 rad; 9.708 s, 9 samples, 1.134 mrad with q(0) − 1e-15 rad.
    # Held: it settles late only through a few isolated wrist samples below 1.3e-3.
    assert m.settling_time_s is not None and m.settling_time_s > 2.0
    late = tape.t > 1.0
    outside = np.abs(tape.e[late]) >= 1e-3
    rows, joints = np.nonzero(outside)
    assert 1 <= np.unique(rows).size <= 20 and set(joints.tolist()) <= {4, 5, 6}, (rows, joints)
    assert np.max(np.abs(tape.e[late])) < 1.3e-3


def test_iiwa7_10_khz(session_tapes):
    m = tape_metrics(session_tapes.get("iiwa7", 10000))
    rmse = np.array(m.rmse_position_rad)
    # "At 10 kHz control the RMSE is 7.4e-6 to 3.6e-5 rad and it settles at 0.664 s"
    assert np.argmin(rmse) == 0 and np.argmax(rmse) == 6
    np.testing.assert_allclose(rmse[[0, 6]], [7.4e-6, 3.6e-5], rtol=EXPLICIT_RTOL)
    assert m.settling_time_s == pytest.approx(0.664, abs=SETTLING_ABS_10KHZ_S)


# --- The README prints what these tests hold ---------------------------------------------------

DOCS = Path(__file__).resolve().parents[1] / "docs"
# The README's result sections are pages now: Tables 1-2, comparisons (results), the samplings
# and the rate curve (law), iiwa7 (robots), the continuous window (results, law).
README_TEXT = "\n".join((DOCS / page).read_text() for page in ("results.md", "law.md", "robots.md"))
FRONT_PAGE = (DOCS.parent / "README.md").read_text()
RATE_LABELS = {250: "250 Hz", 1000: "1 kHz", 10000: "10 kHz"}
COMPARISON_LABELS = {"fxtsmc": "the paper's law (8), no model", "computed_torque": "computed torque, exact model",
                     "boundary_layer_smc": "boundary-layer SMC, exact model", "ntsm": "NTSM (Feng et al.), exact model"}


def readme_number(value: float, digits: int = 4) -> str:
    """A Table 1-2 figure as the README prints it: 4.031e-5 (four significant digits; the
    paper's column with five)."""
    mantissa, exponent = f"{value:.{digits - 1}e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def test_the_readme_tables_are_the_numbers_held_here():
    """A change to the README's tables, or to the numbers held above, shows here: each row of
    Tables 1-2, the comparison tables and the rate curve's rows held above stands in the README."""
    rows = []
    for joint in range(3):
        rows.append(f"| e{joint + 1} | " + " | ".join(
            [readme_number(PAPER_TABLE_1[joint], 5)] + [readme_number(TABLE_1_RAD[c][joint]) for c in COLUMNS]) + " |")
        rows.append(f"| ė{joint + 1} | " + " | ".join(
            [readme_number(PAPER_TABLE_2[joint], 5)] + [readme_number(TABLE_2_RAD_S[c][joint]) for c in COLUMNS]) + " |")
    for scenario, laws in COMPARISON.items():
        for law, (printed, settle, _) in laws.items():
            rows.append(f"| {COMPARISON_LABELS[law]} | {' | '.join(printed)} | {settle} s |")
    for (variant, rate), (_, printed) in SMOOTH_ROWS.items():
        rows.append(f"| {variant} | {RATE_LABELS[rate]} | {' | '.join(printed)} |")
    for rate, printed in RATE_CURVE_EXPLICIT:
        rows.append(f"| explicit | {RATE_LABELS[rate]} | {' | '.join(printed)} |")
    for text in ("0.344 s (1 kHz) and 0.309 s", "paper69 1.047 s and 0.787 s", "201.0, 101.0, 36.0 N·m",
                 "(1.2, 55.8, 4.7) N·m", "8.9e-5 to 3.7e-4 rad", "7.4e-6 to 3.6e-5 rad and it settles at 0.664 s",
                 "|e| < 1.3e-3 rad from 0.767 s", "by 7.9–14 and our velocity RMSE by 10–11"):
        rows.append(text)
    missing = [row for row in rows if row not in README_TEXT]
    assert not missing, missing
