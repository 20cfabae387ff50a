"""The README's and docs/design.md's figures of `fxtsmc design` (a golden number names
its source), recomputed through the command's own functions: the Franka Panda of pybullet_data and
the KUKA iiwa, designed and checked (the scenario and 8 Monte-Carlo runs, 1 kHz / 10 kHz, 10 s).

Tolerances: both designs choose the implicit variant, which does not switch near s = 0, so the
figures are smooth in the initial state (as the implicit rows of test_readme_numbers): RMSE held
at 2 % of the printed value, settling at 5 ms, the saturated fraction at 0.05 percentage points.
The targets of issue 18 are held as well: every run settles within the tolerance the design stated
before the runs, and no joint is saturated more than 1 % of the time after 0.1 s. The golden values are
`fxtsmc design --urdf PANDA` and `--robot iiwa7` as run on 2026-12-22, the arithmetic pinned and the
gains rounded to 4 digits (docs/portable_numbers.md)."""

import os
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from fxtsmc_controller.gain_design import design_gains
from fxtsmc_studies.design import check_design, design_inputs
from fxtsmc_tools.commands.design import build_parser, robot_and_scenario
from helpers.cli import FXTSMC

README = (Path(__file__).parents[1] / "docs" / "robots.md").read_text()  # the README's design section moved there
DESIGN_DOC = (Path(__file__).parents[1] / "docs" / "design.md").read_text()
PANDA_URDF = os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf")


def designed(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    robot, scenario = robot_and_scenario(args, parser)
    args.check_duration = scenario.duration_s
    inputs, _ = design_inputs(robot, scenario, 1.0 / args.control_rate, args.samples, args.seed)
    design = design_gains(inputs)
    return design, check_design(design, scenario, args)


@pytest.fixture(scope="module")
def panda():
    return designed(["--urdf", PANDA_URDF])


@pytest.fixture(scope="module")
def iiwa7():
    return designed(["--robot", "iiwa7"])


def test_the_panda_design_meets_issue_18s_targets_as_the_readme_prints(panda):
    design, check = panda
    assert design.switching == "implicit" and design.tolerance_rad == pytest.approx(4.6e-2, abs=5e-4)
    scenario, worst = check["scenario"], check["monte_carlo_worst"]
    assert scenario["settling_time_s"] == pytest.approx(0.738, abs=5e-3)
    assert scenario["saturated_fraction"] == pytest.approx(0.0054, abs=5e-4) and scenario["saturated_fraction"] <= 0.01
    assert scenario["rmse_position_rad"] == pytest.approx([2.1e-3, 1.32e-2, 3.87e-3, 1.82e-2, 3.95e-3, 2.25e-3,
                                                           9.95e-4], rel=0.02)
    assert scenario["peak_torque_nm"] == pytest.approx([28.1, 53.5, 22.5, 32.2, 12.0, 8.09, 5.82], rel=0.02)
    assert worst["settled"] == worst["runs"] == 8
    assert worst["settling_time_s"] == pytest.approx(0.795, abs=5e-3)
    assert worst["saturated_fraction"] == pytest.approx(0.0009, abs=5e-4) and worst["saturated_fraction"] <= 0.01
    assert max(worst["rmse_position_rad"]) == pytest.approx(1.82e-2, rel=0.02)
    assert all(np.isfinite(run["rmse_position_rad"]).all() for run in check["monte_carlo"])
    for printed in ("settles at 0.738 s; saturated 0.54 %", "worst settling 0.795 s", "worst saturation 0.09 %",
                    "2.1e-3, 1.3e-2, 3.9e-3, 1.8e-2, 4.0e-3, 2.3e-3, 1.0e-3 rad", "tolerance of 4.6e-2 rad"):
        assert printed in README, printed
    assert "| scenario RMSE [2, 10] s, rad | 2.10e-3 | 1.32e-2 | 3.87e-3 | 1.82e-2 | 3.95e-3 | 2.25e-3 | 9.95e-4 |" \
        in DESIGN_DOC


def test_the_iiwa7_design_as_the_readme_prints_it(iiwa7):
    design, check = iiwa7
    assert design.switching == "implicit" and design.tolerance_rad == pytest.approx(2.4e-2, abs=5e-4)
    scenario, worst = check["scenario"], check["monte_carlo_worst"]
    assert scenario["settling_time_s"] == pytest.approx(0.449, abs=5e-3)
    assert scenario["saturated_fraction"] == 0.0 and worst["saturated_fraction"] == 0.0
    assert scenario["rmse_position_rad"] == pytest.approx([2.50e-3, 3.58e-3, 3.34e-3, 3.71e-3, 3.45e-4, 2.28e-4,
                                                           1.27e-3], rel=0.02)
    assert worst["settled"] == worst["runs"] == 8 and worst["settling_time_s"] == pytest.approx(0.614, abs=5e-3)
    assert "| designed (implicit) | 0.449 s (tolerance 2.4e-2 stated; MC worst 0.614 s) | 2.5e-3, 3.6e-3, 3.3e-3, " \
           "3.7e-3, 3.4e-4, 2.3e-4, 1.3e-3 | 0.00 % |" in README


def test_simulate_with_the_written_file_gives_the_designs_figures(panda, tmp_path):
    """`fxtsmc design --out` then `fxtsmc simulate --urdf --params FILE --settling-tolerance` at the
    stated tolerance: the same run as the design's check, float for float."""
    import json
    import subprocess

    design, check = panda
    out = tmp_path / "panda.yaml"
    for argv in (["design", "--urdf", PANDA_URDF, "--no-check", "--out", str(out)],
                 ["simulate", "--urdf", PANDA_URDF, "--params", str(out), "--settling-tolerance",
                  f"{design.tolerance_rad:.1e}", "--json"]):
        done = subprocess.run([*FXTSMC, *argv], capture_output=True, text=True,
                              timeout=300)
        assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["settling_tolerance_rad"] == design.tolerance_rad == 4.6e-2
    assert result["settling_time_s"] == check["scenario"]["settling_time_s"]
    assert result["rmse_position_rad"] == check["scenario"]["rmse_position_rad"]
