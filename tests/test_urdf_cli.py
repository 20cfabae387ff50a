"""`fxtsmc simulate`, `bringup` and `sweep` with any URDF (`--urdf FILE --params gains.yaml`,
issue 18 item 1), on pybullet_data's Franka Panda: the in-process run is the loop of the URDF's
scenario with the file's controller, its --json names the robot and the files; a bring-up of it
records a bag that `fxtsmc report` reads alone; every refusal is argparse's one line and exit 2.
Real processes, as tests/test_cli_errors.py runs them."""

import json
import math
import os
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from fxtsmc_tools.arguments import EXIT_USAGE
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.metrics import tape_metrics
from fxtsmc_sim.robot_source import scenario_of
from helpers.cli import FXTSMC, assert_one_line, run_in_session as run

PANDA_URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
PANDA_GAINS = Path(__file__).with_name("panda_test_gains.yaml")  # not tuned: see its comment
URDF_RUN = ["--urdf", str(PANDA_URDF), "--params", str(PANDA_GAINS)]
DESIGN_HINT = "`fxtsmc design --urdf FILE --out gains.yaml` writes one, then pass --params gains.yaml"
NEEDS_THE_MODEL = "the analytic model, which only arm3 has, not the URDF robot of"


def _narrow_urdf(tmp_path: Path) -> Path:
    """A one-joint URDF whose range (±0.4 rad) is too narrow for e(0) = 10° and a 15° margin."""
    path = tmp_path / "narrow.urdf"
    path.write_text('<robot name="narrow"><link name="base"/><link name="l1"><inertial><mass value="1"/>'
                    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
                    '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
                    '<limit effort="5" lower="-0.4" upper="0.4" velocity="1"/></joint></robot>')
    return path


def _extra(command: str, tmp_path) -> list[str]:
    return {"bringup": ["--no-record"], "sweep": ["--out", str(tmp_path / "out")]}.get(command, [])


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep"])
def test_a_urdf_without_params_is_refused_saying_how_to_get_them(command, tmp_path, ros_env):
    result = run([*FXTSMC, command, "--urdf", str(PANDA_URDF), *_extra(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, "--urdf needs --params FILE", DESIGN_HINT)


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep", "compare"])
def test_a_urdf_and_a_scenario_together_are_refused(command, tmp_path, ros_env):
    result = run([*FXTSMC, command, *URDF_RUN, "--scenario", "paper68", *_extra(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, "argument --scenario: not allowed with argument --urdf")


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep"])
def test_neither_a_urdf_nor_a_scenario_is_refused(command, tmp_path, ros_env):
    result = run([*FXTSMC, command, *_extra(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, "one of the arguments --scenario --urdf is required")


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep"])
def test_a_bad_urdf_is_refused_naming_the_file(command, tmp_path, ros_env):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='broken'><joint")
    result = run([*FXTSMC, command, "--urdf", str(broken), "--params", str(PANDA_GAINS),
                  *_extra(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, f"--urdf: {broken}: does not parse as XML")
    missing = tmp_path / "missing.urdf"
    result = run([*FXTSMC, command, "--urdf", str(missing), "--params", str(PANDA_GAINS),
                  *_extra(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, f"--urdf: {missing}: no such file")


def test_a_joint_too_narrow_for_the_scenario_rule_is_refused_by_name(tmp_path):
    result = run([*FXTSMC, "simulate", "--urdf", str(_narrow_urdf(tmp_path)), "--params", str(PANDA_GAINS)])
    assert_one_line(result, EXIT_USAGE, "--urdf: narrow: joint 'j1' spans [-0.4, 0.4] rad, too narrow")


def test_a_params_file_for_other_joints_is_refused(tmp_path):
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--params", str(PANDA_GAINS)])
    assert_one_line(result, EXIT_USAGE, f"--params {PANDA_GAINS}: joints ['panda_joint1'", "are not arm3's")
    missing = tmp_path / "gains.yaml"
    result = run([*FXTSMC, "simulate", *URDF_RUN[:2], "--params", str(missing)])
    assert_one_line(result, EXIT_USAGE, f"--params {missing}: No such file or directory")
    unparsable = tmp_path / "unparsable.yaml"
    unparsable.write_text("fxtsmc_controller: [")
    result = run([*FXTSMC, "simulate", *URDF_RUN[:2], "--params", str(unparsable)])
    assert_one_line(result, EXIT_USAGE, f"--params {unparsable}: does not parse as YAML")


def test_a_comparison_law_on_a_urdf_robot_is_refused():
    result = run([*FXTSMC, "simulate", *URDF_RUN, "--law", "ntsm"])
    assert_one_line(result, EXIT_USAGE, "law: ntsm needs the robot's exact model", "robot panda has none")


@pytest.mark.parametrize("argv, fragment", [
    (["compare", "--urdf", str(PANDA_URDF)], "the comparison laws need"),
    (["compare", "--urdf", str(PANDA_URDF), "--rate-curve"], "the comparison laws need"),
    (["theory", "--urdf", str(PANDA_URDF)], "Theorem 1's bounds (16)-(22) need"),
    (["simulate", *URDF_RUN, "--continuous"], "--continuous needs"),
])
def test_what_needs_the_analytic_model_refuses_a_urdf_robot(argv, fragment):
    result = run([*FXTSMC, *argv])
    assert_one_line(result, EXIT_USAGE, fragment, NEEDS_THE_MODEL, str(PANDA_URDF))


def test_what_needs_the_analytic_model_says_the_same_for_iiwa7():
    for argv in (["compare", "--scenario", "iiwa7"], ["simulate", "--scenario", "iiwa7", "--continuous"]):
        assert_one_line(run([*FXTSMC, *argv]), EXIT_USAGE, "the analytic model, which only arm3 has, not iiwa7")


def test_simulate_runs_the_urdf_robot_with_the_files_controller():
    """The in-process run is run_closed_loop of scenario_from_urdf's scenario with the params
    file's gains and torque limit (metrics equal as floats), and --json names the robot and
    the files (law and switching: the file's, as none is given)."""
    result = run([*FXTSMC, "simulate", *URDF_RUN, "--control-rate", "1000", "--physics-rate", "1000", "--json"])
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert (out["scenario"], out["robot"], out["urdf"], out["params_file"]) == (
        "panda", "panda", str(PANDA_URDF), str(PANDA_GAINS))
    assert (out["law"], out["switching"]) == ("fxtsmc", "explicit")  # panda_test_gains.yaml's
    tape = run_closed_loop(scenario=scenario_of(urdf=PANDA_URDF, params_file=PANDA_GAINS), control_rate_hz=1000.0,
                           physics_rate_hz=1000.0)
    expected = tape_metrics(tape).as_dict()
    for key in ("rmse_position_rad", "peak_torque_start_nm", "peak_torque_steady_nm"):
        assert out[key] == expected[key], key
    # The file's torque limit (87 N·m, 12 N·m on the wrist), reached from e(0) = 10°.
    assert out["peak_torque_start_nm"] == [87.0] * 4 + [12.0] * 3


def test_a_switching_given_overrides_the_files():
    result = run([*FXTSMC, "simulate", *URDF_RUN, "--control-rate", "1000", "--physics-rate", "1000",
                  "--switching", "implicit", "--json"])
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["switching"] == "implicit"


def test_a_bringup_of_a_urdf_robot_reports_from_its_bag(tmp_path, ros_env):
    """10 s of the Panda through the composed graph (physics at 1 kHz, to stay short): --json
    names the robot and the files, the metrics are the in-process run's, and `fxtsmc report`
    of the bag alone (its diagnostics are self-describing) reads the same, scenario panda."""
    bag = tmp_path / "bag"
    result = run([*FXTSMC, "bringup", *URDF_RUN, "--physics-rate", "1000", "--output", str(bag), "--plots",
                  "--json"], env=ros_env, timeout_s=300)
    assert result.returncode == 0, result.stderr
    live = json.loads(result.stdout)
    assert (live["robot"], live["urdf"], live["params_file"], live["steps"]) == (
        "panda", str(PANDA_URDF), str(PANDA_GAINS), 10000)
    assert live["report_matches_live"] and len(live["figures"]) >= 7
    tape = run_closed_loop(scenario=scenario_of(urdf=PANDA_URDF, params_file=PANDA_GAINS), control_rate_hz=1000.0,
                           physics_rate_hz=1000.0)
    assert live["rmse_position_rad"] == tape_metrics(tape).as_dict()["rmse_position_rad"]
    report = run([*FXTSMC, "report", str(bag), "--json"])
    assert report.returncode == 0, report.stderr
    read = json.loads(report.stdout)
    assert read["scenario"] == "panda" and read["rmse_position_rad"] == live["rmse_position_rad"]
    assert len(read["rmse_position_rad"]) == 7 and all(math.isfinite(x) for x in read["rmse_position_rad"])


def test_a_sweep_of_a_urdf_robot_starts_from_its_gains(tmp_path):
    """Monte-Carlo draws over the Panda with its params file: the runs use the file's gains
    (a grid point overrides one of them, per joint), and summary.json names the files."""
    out = tmp_path / "sweep"
    result = run([*FXTSMC, "sweep", *URDF_RUN, "--monte-carlo", "2", "--initial-error-deg", "5", "--physics-rate",
                  "1000", "--grid", "k_s=20:60:8:30:1.5:2:0.5", "--workers", "1", "--no-progress", "--out", str(out),
                  "--json"], timeout_s=300)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert (summary["scenario"], summary["urdf"], summary["params_file"], summary["runs"]) == (
        "panda", str(PANDA_URDF), str(PANDA_GAINS), 2)
    rows = (out / "runs.csv").read_text().splitlines()
    assert len(rows) == 3 and "rmse_e_rad_7" in rows[0]  # a header, two runs, seven joints


def test_the_json_of_a_built_in_scenario_names_its_robot_and_default_file():
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--control-rate", "1000", "--physics-rate", "1000",
                  "--json"])
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert (out["robot"], out["urdf"]) == ("arm3", None) and out["params_file"].endswith("config/paper.yaml")
    assert np.isfinite(out["rmse_position_rad"]).all() and os.path.isfile(out["params_file"])
