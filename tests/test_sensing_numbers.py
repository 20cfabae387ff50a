"""Golden checks of docs/sensing.md: its paper68 table, every row, and the implicit rows
of its paper69 table, recomputed through the function behind `fxtsmc compare --scenario S
--sensing --control-rate 1000 --physics-rate 10000` (fxtsmc_studies.sensing_study.sensing_study;
about 30 s for paper68 and 10 s for paper69's implicit rows on this machine). The variants are the
table's rows: a variant added to SWITCHING_VARIANTS joins the command, not this test.

How the tolerances were chosen, as tests/test_readme_numbers.py chooses them (measured here,
2026-12-16, by rerunning the paper68 study with 1e-15 rad added to q(0)):

- smooth: the boundary-layer and implicit rows under ideal sensing and friction moved by less than
  1e-9 relative. Held to the printed digits (half a unit of the last one, about 0.5 %).
- quantised: the encoder's rounding makes the implicit rows (and the boundary layer's `encoder`)
  nearly smooth: RMSE moved by at most 1.6e-4 relative, held to the printed digits; their
  chattering index (quantisation noise times m̂/h) moved by up to 1.4 %, held at 5 %.
- chattering: the explicit rows and the boundary layer's rows with filtered differences moved by
  up to 4.3 % (RMSE) and 4.1 % (chattering index), held at CHATTERING_RTOL = 15 % of the printed
  value, three times the spread; the explicit row at 100 Hz moved by 8.7 %, held at 30 %. A lost
  encoder (q exact), a filter at another cutoff or friction missing moves them by factors (the
  table's own rows differ by 1.5-45×).
- settling: 4 ms as the README's 1 kHz settling times (1e-15 rad moved the explicit ideal row by
  3 ms, every other row by 0); the explicit row at 100 Hz, which stays within 1e-3 rad only from
  8.9 s, is held as settling later than 2 s.
- the q̇ error column moved by at most 0.5 %, held at 5 %.
- implicit_integral (its rows added with the variant; the same rerun): ideal and friction moved by
  at most 1.1e-7 relative (RMSE, chattering), held to the printed digits; the rows with the encoder
  by up to 2.7 % (RMSE) and 1.0 % (chattering), held at INTEGRAL_QUANTISED_RTOL = 10 % and 5 %; its
  settling times moved by up to 9 ms (the ideal row: 0.364 → 0.373 s; pinned, 2026-12-22:
  0.368 → 0.374 s), held at 15 ms.
"""

import math
import re
from pathlib import Path

import pytest
from helpers.numbers import assert_printed

from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.sensing_study import sensing_study

DOC = Path(__file__).resolve().parents[1] / "docs" / "sensing.md"
SMOOTH = {("boundary_layer", "ideal"), ("boundary_layer", "friction"), ("implicit", "ideal"), ("implicit", "friction")}
CHATTERING_RTOL = 0.15
EXPLICIT_FD100_RTOL = 0.30
QUANTISED_CHATTERING_RTOL = 0.05
VELOCITY_ERROR_RTOL = 0.05
SETTLING_ABS_S = 4e-3
INTEGRAL = "implicit_integral"
INTEGRAL_QUANTISED_RTOL = 0.10
INTEGRAL_SETTLING_ABS_S = 15e-3


def doc_rows(heading: str) -> dict:
    """{(variant, sensing): [e1, e2, e3, settling, chattering, q̇ error] as printed} of the table
    after the line starting with `heading`."""
    text = DOC.read_text()
    table = text[text.index(heading):].split("\n\n")[1]
    rows = {}
    for line in table.splitlines()[2:]:
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        rows[(cells[0], cells[1])] = cells[2:]
    return rows


@pytest.fixture(scope="module")
def paper68():
    rows = doc_rows("paper68, control 1 kHz")
    return rows, sensing_study(get_scenario("paper68"), 1000.0, 10000.0,
                               variants=list(dict.fromkeys(v for v, _ in rows)))


def check_row(key, printed, measured) -> None:
    variant, sensing = key
    what = f"{variant} {sensing}"
    rmse, chattering = measured["rmse_position_rad"], max(measured["chattering_index_nm_per_s"])
    smooth = key in SMOOTH or key in ((INTEGRAL, "ideal"), (INTEGRAL, "friction"))
    quantised = variant in ("implicit", INTEGRAL) or key == ("boundary_layer", "encoder")
    if variant == INTEGRAL and not smooth:
        for value, figure in zip(rmse, printed[:3]):
            assert value == pytest.approx(float(figure), rel=INTEGRAL_QUANTISED_RTOL), what
    elif smooth or quantised:
        for value, figure in zip(rmse, printed[:3]):
            assert_printed(value, figure, what)
    else:
        rtol = EXPLICIT_FD100_RTOL if key == ("explicit", "encoder+fd100") else CHATTERING_RTOL
        for value, figure in zip(rmse, printed[:3]):
            assert value == pytest.approx(float(figure), rel=rtol), what
    if smooth:
        assert_printed(chattering, printed[4], what)
    else:
        rtol = QUANTISED_CHATTERING_RTOL if quantised else (
            EXPLICIT_FD100_RTOL if key == ("explicit", "encoder+fd100") else CHATTERING_RTOL)
        assert chattering == pytest.approx(float(printed[4]), rel=rtol), what
    settle = measured["settling_time_s"]
    if key == ("explicit", "encoder+fd100"):
        assert settle is None or settle > 2.0, what
    else:
        limit = INTEGRAL_SETTLING_ABS_S if variant == INTEGRAL else SETTLING_ABS_S
        assert abs(settle - float(printed[3])) <= limit, what
    velocity_error = max(measured["velocity_estimate_rms_error_rad_s"])
    if printed[5] == "—":
        assert velocity_error == 0.0, what  # the true q̇
    else:
        assert velocity_error == pytest.approx(float(printed[5]), rel=VELOCITY_ERROR_RTOL), what


def test_every_row_of_the_paper68_table(paper68):
    rows, result = paper68
    assert len(rows) == 24  # four variants, six conditions
    for key, printed in rows.items():
        check_row(key, printed, result["variants"][key[0]][key[1]])


def test_the_implicit_rows_of_the_paper69_table():
    rows = {key: cells for key, cells in doc_rows("paper69 (errors of 100°)").items() if key[0] == "implicit"}
    result = sensing_study(get_scenario("paper69"), 1000.0, 10000.0, variants=["implicit"])
    assert len(rows) == 6
    for key, printed in rows.items():
        check_row(key, printed, result["variants"]["implicit"][key[1]])


def test_the_friction_offset_of_the_implicit_variant_is_the_analysis(paper68):
    """docs/sensing.md: on joint 1 friction sets e ≈ h F_c / (m̂_1 (Λ + K_e/tanh 1)) = 3.9e-4 rad;
    measured 4.2e-4 RMS (the offset's sign follows the velocity's): within 15 %."""
    _, result = paper68
    predicted = 1e-3 * 10.0 / (0.0865 * (100 + 150 / math.tanh(1)))
    assert predicted == pytest.approx(3.9e-4, abs=0.05e-4)
    measured = result["variants"]["implicit"]["friction"]["rmse_position_rad"][0]
    assert measured == pytest.approx(predicted, rel=0.15)


def test_the_quoted_sentences_stand_in_the_doc():
    text = re.sub(r"\s+", " ", DOC.read_text())
    for sentence in ("Δ = 5.99e-6 rad", "RMS Δ/√12 = 1.73e-6 rad", "Δ/h = 6.0e-3 rad/s at 1 kHz",
                     "9.2e-4 rad/s at 100 Hz and 1.76e-3 rad/s at 250 Hz",
                     "= 1e-3·10/(0.0865·297) = 3.9e-4 rad, the measured 4.2e-4"):
        assert sentence in text, sentence


def test_the_filters_noise_figures_are_its_formula():
    """(1 − a)·√(2/(1 + a))·σ_q/h, σ_q = Δ/√12, h = 1 ms: the RMS of white position noise after
    the difference and the low-pass (the impulse response's energy, docs/sensing.md)."""
    delta, h = 2 * math.pi / 2**20, 1e-3
    assert_printed(delta, "5.99e-6")
    assert_printed(delta / math.sqrt(12), "1.73e-6")
    assert_printed(delta / h, "6.0e-3")
    for cutoff, printed in ((100.0, "9.2e-4"), (250.0, "1.76e-3")):
        a = math.exp(-2 * math.pi * cutoff * h)
        assert_printed((1 - a) * math.sqrt(2 / (1 + a)) * delta / math.sqrt(12) / h, printed, f"{cutoff} Hz")
