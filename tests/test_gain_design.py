"""The gain designer (`fxtsmc_controller.gain_design`, `fxtsmc design`): each gain follows its rule
(docs/design.md) from the bounds; the written params file is what the controller node's parameter
table accepts; unusable inputs are one-line refusals."""

import math
import os
import subprocess
import sys

import numpy as np
import pybullet_data
import pytest
import yaml

from fxtsmc_controller.gain_design import (LOAD_MARGIN, PAPER_SURFACE_RATE, SIGNIFICANT_DIGITS, SURFACE_RATE_STEP_MAX,
                                          DesignInputs, design_gains, significant, two_digits_up)
from fxtsmc_controller.gains import Gains, theorem_violations
from fxtsmc_controller.parameters import (PARAMETERS, gains_from_parameters, joints_from_parameter,
                                          law_from_parameters, torque_limit_from_parameter)
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_node.parameter_table import check_values
from fxtsmc_controller.theory import TAU_E_SLOPE_AT_ZERO, ReferenceBounds, RobotBounds, mu_s
from helpers.cli import FXTSMC

PANDA_URDF = os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf")
ROUNDED = 10.0 ** (1 - SIGNIFICANT_DIGITS)  # relative: a unit of the last digit kept, at worst


def inputs(**changes) -> DesignInputs:
    """Two joints: a strong shoulder with a heavy load, a light wrist with a tiny one."""
    values = dict(
        joints=("shoulder", "wrist"), effort_limits=np.array([100.0, 10.0]),
        effective_inertia=np.array([0.5, 4e-4]), inertia_coupling=1.6, inertia_peak=np.array([2.0, 5e-4]),
        inverse_inertia_floor=np.array([0.5, 2000.0]),
        joint_load=np.array([40.0, 0.2]), scenario_load=np.array([30.0, 0.1]), perturbation_bound=0.5,
        initial_error=np.radians([-10.0, 10.0]), initial_error_rate=np.zeros(2), control_period_s=1e-3,
        settling_tolerance_rad=1e-3,
        robot_bounds=RobotBounds(lambda_h=0.01, lambda_H=2.5, k_c=0.5, k_g=40.0, lambda_D=0.0, n_joints=2),
        reference_bounds=ReferenceBounds(v_d=0.5, a_d=1.0))
    values.update(changes)
    return DesignInputs(**values)


def test_each_gain_follows_its_rule_from_the_bounds():
    # Every gain is the rule's value rounded toward zero to SIGNIFICANT_DIGITS (gain_design.significant):
    # held to a unit of the 4th digit, 1e-3 relative at worst; the rounding itself is held below.
    design = design_gains(inputs())
    gains, mu = design.gains, mu_s(design.gains.lambda_s)
    # K_s: the load with margin, or (17)'s floor δ/μ_s, never above the effort limit
    assert gains.k_s.tolist() == pytest.approx(rel=ROUNDED, expected=[LOAD_MARGIN * 40.0 / mu, LOAD_MARGIN * 0.5 / mu])
    assert gains.k_s.min() * mu > 0.5 and np.all(gains.k_s <= [100.0, 10.0])
    # the surface: r_i = min(paper's, √(a_i/|e_i(0)|), 0.3/h), K_e = 1.5 Λ
    rate = gains.lambda_diag + gains.k_e * TAU_E_SLOPE_AT_ZERO
    authority = (np.array([100.0, 10.0]) - [40.0, 0.2]) / [2.0, 5e-4]
    expected = np.minimum(np.minimum(PAPER_SURFACE_RATE, np.sqrt(authority / math.radians(10.0))),
                          SURFACE_RATE_STEP_MAX / 1e-3)
    assert rate.tolist() == pytest.approx(rel=ROUNDED, expected=expected.tolist())
    assert expected[0] < PAPER_SURFACE_RATE and expected[1] == pytest.approx(PAPER_SURFACE_RATE)
    assert gains.k_e.tolist() == pytest.approx(rel=ROUNDED, expected=(1.5 * gains.lambda_diag).tolist())
    # K_v: the cubic term at s_0 reaches the effort limit and its one-period gain stays in bounds
    s0 = float(np.linalg.norm(design.initial_surface))
    assert np.all(gains.k_v * s0**3 <= np.array([100.0, 10.0]) * (1 + 1e-12))
    assert np.all(3 * gains.k_v * s0**2 * 1e-3 / np.array([0.5, 4e-4]) <= 1 + 1e-12)
    # k(t): the shape of b(t) (15), 1 % of the smallest K_s at e = 0
    assert gains.k_poly[0] == pytest.approx(rel=ROUNDED, expected=0.01 * gains.k_s.min())
    assert gains.k_poly.tolist() == pytest.approx(rel=ROUNDED, expected=(design.b.b * gains.k_poly[0] / design.b.b[0]).tolist())
    # m̂ = w / c: every eigenvalue of H⁻¹ diag m̂ at most 1 where the sampled coupling holds
    assert design.inertia_bound.tolist() == pytest.approx(rel=ROUNDED, expected=[0.5 / 1.6, 4e-4 / 1.6])
    assert design.torque_limit.tolist() == [100.0, 10.0]
    assert design.integral_gain.tolist() == pytest.approx(rel=ROUNDED, expected=(design.inertia_bound * [0.5, 2000.0] / 4).tolist())
    assert not theorem_violations(gains)


def test_every_designed_gain_has_four_significant_digits():
    design = design_gains(inputs())
    values = [v for name in ("lambda_diag", "k_s", "k_v", "k_poly", "inertia_bound", "integral_gain")
              for v in design.parameters()[name]]
    assert all(v == float(f"{v:.{SIGNIFICANT_DIGITS}g}") for v in values)
    assert significant([1234.5678, 1.23456e-7, 0.0, 9.5e-4, 99.999999]).tolist() == [1234.0, 1.234e-7, 0.0, 9.5e-4,
                                                                                      99.99]  # toward zero


def test_the_switching_variant_and_tolerance_follow_the_predicted_error():
    light = design_gains(inputs())  # the wrist's explicit band K_s h / (w r) is far above 0.5 mrad
    assert light.switching == "implicit"
    assert light.explicit_band_rad[1] > 5e-4
    assert light.predicted_error_rad.tolist() == light.implicit_offset_rad.tolist()
    assert light.tolerance_rad >= 2 * light.implicit_offset_rad.max() > 1e-3  # rounded up to 2 digits
    assert light.tolerance_rad == float(f"{light.tolerance_rad:.1e}")
    assert two_digits_up(4.563e-2) == 4.6e-2 and two_digits_up(4.6e-2) == 4.6e-2 and two_digits_up(1.01e-3) == 1.1e-3
    assert two_digits_up(math.inf) == math.inf  # a joint without inertia or authority: no bound, no gains
    heavy = design_gains(inputs(effective_inertia=np.array([50.0, 20.0]), inertia_peak=np.array([60.0, 25.0]),
                                effort_limits=np.array([1000.0, 1000.0])))
    assert heavy.switching == "explicit" and np.all(heavy.explicit_band_rad <= 5e-4)
    assert heavy.tolerance_rad == 1e-3


def test_the_conditions_say_which_hold():
    design = design_gains(inputs())
    rows = {name.split(" ")[0]: (holds, detail) for name, holds, detail in design.conditions()}
    assert rows["(17)"][0] and rows["(6),"][0]
    assert rows["(16)"][0] is False and "K_s carries the load joint by joint" in rows["(16)"][1]
    capped = design_gains(inputs(joint_load=np.array([90.0, 0.2])))  # 100 N·m cannot hold 90 at μ_s
    assert capped.gains.k_s[0] == 100.0
    assert capped.load_margin[0] == pytest.approx(100.0 * mu_s(capped.gains.lambda_s) / 90.0)
    assert capped.load_margin[0] < 1
    assert not dict((n.split(" ")[0], h) for n, h, _ in capped.conditions())["load"]


def test_the_params_file_is_what_the_controller_node_accepts(tmp_path):
    out = tmp_path / "panda.yaml"
    done = subprocess.run([*FXTSMC, "design", "--urdf", PANDA_URDF, "--samples",
                           "200", "--no-check", "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert f"written: {out}" in done.stdout and "NOT MET (16)" in done.stdout
    assert out.read_text().startswith("# NOT CHECKED (--no-check): these gains were not run")
    assert "verdict: not checked" in done.stdout
    parameters = yaml.safe_load(out.read_text())["fxtsmc_controller"]["ros__parameters"]
    assert parameters["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    assert parameters["torque_limit"] == [87.0] * 4 + [12.0] * 3
    # the controller node's own checks of its parameters, as at start (unknown names would be refused)
    assert set(parameters) <= {spec.name for spec in PARAMETERS}
    checked = check_values(PARAMETERS, parameters)
    assert isinstance(checked, dict), checked
    gains = gains_from_parameters(Gains.uniform(7), parameters)
    assert isinstance(gains, Gains) and gains.k_s.tolist() == parameters["k_s"]
    assert isinstance(torque_limit_from_parameter(parameters["torque_limit"], 7), np.ndarray)
    law, switching = law_from_parameters(("fxtsmc", Switching()), parameters, 7)
    assert (law, switching.variant) == ("fxtsmc", parameters["switching"])
    assert joints_from_parameter(parameters["joints"], 7) == tuple(parameters["joints"])


@pytest.mark.parametrize("argv, message", [
    (["--urdf", "/no/such.urdf"], "/no/such.urdf: no such file"),
    (["--robot", "iiwa7", "--urdf", PANDA_URDF], "not allowed with argument"),
    (["--robot", "iiwa7", "--check-duration", "1"], "--check-duration must be above 2 s"),
])
def test_refusals_are_one_line(argv, message):
    done = subprocess.run([*FXTSMC, "design", *argv], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and message in done.stderr
    assert done.stderr.strip().splitlines()[-1].startswith("fxtsmc design: error:")


def test_a_tolerance_above_the_suites_says_per_joint_why():
    design = design_gains(inputs())
    assert design.tolerance_rad > 1e-3 and design.tolerance_reasons
    named = {reason.split(":")[0] for reason in design.tolerance_reasons}
    assert named == {j for j, p in zip(design.inputs.joints, design.predicted_error_rad) if 2 * p > 1e-3}
    shoulder = next(r for r in design.tolerance_reasons if r.startswith("shoulder"))
    assert "its effort authority at e(0): a = (u − ℓ)/H̄ = (100 − 40) N·m / 2 kg·m² = 30 rad/s²" in shoulder
    heavy = design_gains(inputs(effective_inertia=np.array([50.0, 20.0]), inertia_peak=np.array([60.0, 25.0]),
                                effort_limits=np.array([1000.0, 1000.0])))
    assert heavy.tolerance_rad == 1e-3 and heavy.tolerance_reasons == () and heavy.infeasible == ()


def test_no_gains_where_the_load_exceeds_the_effort_limit_or_no_tolerance_is_worth_stating():
    held = design_gains(inputs(joint_load=np.array([120.0, 0.2])))
    assert held.infeasible[0] == ("shoulder: load 120 N·m (gravity and the reference's torque, + perturbation) above "
                                  "its effort limit 100 N·m: no gains within the limit can hold it")
    loose = design_gains(inputs(effective_inertia=np.array([0.5, 4e-6]), inertia_peak=np.array([2.0, 5e-2]),
                                inverse_inertia_floor=np.array([0.5, 20.0])))
    assert any(r.startswith("wrist: predicted steady error") and "0.5 |e(0)|" in r for r in loose.infeasible)


def test_the_integral_variant_is_chosen_only_where_the_implicit_offset_is_beyond_any_tolerance():
    # the light wrist's implicit offset is beyond |e(0)|/2; with its α the integral removes enough of it
    design = design_gains(inputs(effective_inertia=np.array([0.5, 4e-6]), inertia_peak=np.array([2.0, 5e-6]),
                                 inverse_inertia_floor=np.array([0.5, 2e5]), scenario_load=np.array([30.0, 0.5])))
    assert 2 * design.implicit_offset_rad.max() >= 0.5 * math.radians(10.0)
    assert design.switching == "implicit_integral" and not design.infeasible
    assert design.predicted_error_rad.max() < design.implicit_offset_rad.max()
    assert design_gains(inputs()).switching == "implicit"  # an offset a tolerance can state: no integral


def test_a_design_that_fails_its_check_exits_with_its_code_and_says_so_in_the_file(tmp_path):
    """A small arm of the population with the paper's surface forced on (--paper-surface): its start
    drives a joint into saturation for far more than 1 % of the check."""
    from fxtsmc_robots.random_arms import random_arm
    from fxtsmc_tools.arguments import EXIT_DESIGN_FAILED

    arm = random_arm(0, 8)
    urdf, out = tmp_path / f"{arm.name}.urdf", tmp_path / "gains.yaml"
    urdf.write_text(arm.urdf)
    done = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "design", "--urdf", str(urdf), "--paper-surface",
                           "--runs", "1", "--check-duration", "3", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == EXIT_DESIGN_FAILED == 5, done.stderr
    line = done.stderr.strip().splitlines()
    assert len(line) == 1 and line[0].startswith("fxtsmc design: FAILED its check: scenario is saturated")
    assert line[0].endswith("% of the time after 0.1 s (at most 1 %)")
    text = out.read_text()
    assert text.startswith("# FAILED its check, do not use as good gains: scenario is saturated")
    assert yaml.safe_load(text)["fxtsmc_controller"]["ros__parameters"]["joints"] == ["joint1", "joint2", "joint3"]
