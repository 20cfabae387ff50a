"""`fxtsmc simulate` as a user runs it: a real process, its stdout, stderr and exit code."""

import json

import pytest
from helpers.cli import fxtsmc

JSON_KEYS = {"rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
             "settling_time_s", "wall_time_s", "steps_per_s"}


@pytest.fixture(scope="module")
def paper68_json():
    result = fxtsmc("simulate", "--scenario", "paper68", "--control-rate", "1000", "--physics-rate", "1000", "--json")
    assert result.returncode == 0, result.stderr
    return result


def test_json_is_one_object_with_the_documented_keys(paper68_json):
    data = json.loads(paper68_json.stdout)  # stdout holds nothing else (no PyBullet banner)
    assert JSON_KEYS <= data.keys()
    assert len(data["rmse_position_rad"]) == 3 and len(data["rmse_velocity_rad_s"]) == 3
    assert all(0 < x < 1e-3 for x in data["rmse_position_rad"])
    assert data["steps_per_s"] > 0 and data["settling_time_s"] < 2.0


def test_json_matches_the_in_process_loop(paper68_json):
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_sim.metrics import tape_metrics
    from fxtsmc_sim.scenarios import get_scenario

    tape = run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=1000, physics_rate_hz=1000)
    data = json.loads(paper68_json.stdout)
    assert data["rmse_position_rad"] == tape_metrics(tape).rmse_position_rad  # same run, bit for bit


def test_table_shows_tables_1_and_2_with_the_papers_column():
    result = fxtsmc("simulate", "--scenario", "paper68", "--control-rate", "500", "--physics-rate", "1000")
    assert result.returncode == 0, result.stderr
    for text in ("Table 1", "Table 2", "8.9358e-08", "3.3078e-05", "peak |τ|", "settling time"):
        assert text in result.stdout


@pytest.mark.parametrize("args, message", [
    (["--scenario", "paper70"], "invalid choice: 'paper70'"),
    (["--scenario", "paper68", "--control-rate", "abc"], "expected a number, got 'abc'"),
    (["--scenario", "paper68", "--control-rate", "-5"], "expected a positive finite number"),
    (["--scenario", "paper68", "--physics-rate", "nan"], "expected a positive finite number"),
    (["--scenario", "paper68", "--control-rate", "3000", "--physics-rate", "10000"], "whole multiple"),
    (["--scenario", "paper68", "--duration", "3"], "--duration must be at least 9.6 s"),
])
def test_bad_input_is_a_clear_error_without_traceback(args, message):
    result = fxtsmc("simulate", *args)
    assert result.returncode == 2
    assert message in result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""


def test_robot_reports_the_sampled_bounds():
    result = fxtsmc("robot", "--samples", "5000", "--json")
    assert result.returncode == 0, result.stderr
    bounds = json.loads(result.stdout)["bounds"]
    # λ_h ≥ the exact minimum I1z + I2x + I3x = 0.0865 (arm pointing up), sampled from above.
    assert 0.0865 <= bounds["lambda_h"] < bounds["lambda_H"]
    assert bounds["n_samples"] == 5000 and bounds["k_c"] > 0 and bounds["k_g"] > 0
    assert fxtsmc("robot", "--samples", "0").returncode == 2


def test_commands_with_their_own_parsers_take_every_option():
    theory = fxtsmc("theory", "--json")
    assert theory.returncode == 0, theory.stderr
    assert "T_s_max" in theory.stdout or "lambda_h" in json.loads(theory.stdout)
    for command in ("report", "compare", "theory"):
        helped = fxtsmc(command, "--help")
        assert helped.returncode == 0 and f"fxtsmc {command}" in helped.stdout
    bad = fxtsmc("compare", "--scenario", "nope")
    assert bad.returncode == 2 and "invalid choice: 'nope'" in bad.stderr
