"""`fxtsmc design --urdf FILE | --robot NAME [--out gains.yaml] [--runs N] [--json]`: gains of the
paper's law for a robot nobody tuned, by the rule of `fxtsmc_controller.gain_design`
(docs/design.md), checked in process.

1. The robot's row (any URDF, `robot_from_urdf`; or a built-in) and its scenario
   (`scenario_from_urdf`; a built-in robot's own scenario).
2. Sampled within its joint limits: Properties 1-4 (`sample_urdf_property_bounds`), per joint the
   smallest effective inertia, the inertia coupling and the largest gravity torque, and along the
   scenario's reference the largest |(H q̈_d + C q̇_d + D q̇_d)_i| (`sample_joint_loads`).
3. `design_gains`; with --out, the controller node's params file, loaded unchanged by
   `--ros-args --params-file` (and by `fxtsmc simulate/bringup --params`).
4. Unless --no-check: the scenario in process, and a seeded Monte-Carlo of --runs runs, each with
   e_i(0) uniform in ±10° and its own perturbation phases, of --check-duration s: per joint the
   settling time (the design's tolerance, stated before the runs), RMSE over [2 s, end],
   peak |τ| after 0.1 s, and the fraction of time after 0.1 s that any joint is saturated.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

SATURATION_AFTER_S = 0.1  # the start, where the law saturates by design, is not counted
MONTE_CARLO_ERROR_RAD = math.radians(10.0)  # e_i(0) uniform in ±this
CHECK_RMSE_FROM_S = 2.0
REFERENCE_SAMPLE_HZ = 100.0  # the grid the reference's dynamics are sampled on


def build_parser() -> argparse.ArgumentParser:
    from fxtsmc_tools.cli import add_rate_arguments, positive_number, whole_number

    parser = argparse.ArgumentParser(prog="fxtsmc design", description=__doc__.split("\n\n")[0])
    robot = parser.add_mutually_exclusive_group(required=True)
    robot.add_argument("--urdf", metavar="FILE", help="any fixed-base URDF (fxtsmc_robots.urdf_robot's rule)")
    robot.add_argument("--robot", choices=("arm3", "iiwa7"), help="a built-in robot, with its own scenario")
    parser.add_argument("--out", type=Path, metavar="YAML", help="write the controller's params file here")
    add_rate_arguments(parser, control_rate_hz=1000.0)
    parser.add_argument("--samples", type=whole_number(1, 200000), default=2000,
                        help="workspace samples of the model (default 2000)")
    parser.add_argument("--seed", type=whole_number(0), default=0, help="of the samples and the Monte-Carlo")
    parser.add_argument("--runs", type=whole_number(0, 1000), default=8, help="Monte-Carlo runs (default 8)")
    parser.add_argument("--check-duration", type=positive_number, default=None, metavar="S",
                        help="simulated time of each Monte-Carlo run (default: the scenario's, 10 s)")
    parser.add_argument("--paper-surface", action="store_true",
                        help="keep the paper's surface (Λ = 100, K_e = 150) on every joint instead of the one "
                             "the actuators allow; the start may saturate (for comparison)")
    parser.add_argument("--no-check", action="store_true", help="design only, no runs")
    parser.add_argument("--json", action="store_true")
    return parser


def robot_and_scenario(args, parser):
    """The robot row and the scenario the design is for; argparse's error for an unusable URDF."""
    from fxtsmc_robots.robots import get_robot
    from fxtsmc_robots.urdf_robot import robot_from_urdf
    from fxtsmc_sim.scenarios import SCENARIOS, scenario_from_urdf

    if args.robot is not None:
        robot = get_robot(args.robot)
        return robot, next(s for s in SCENARIOS.values() if s.robot is robot)
    try:
        robot = robot_from_urdf(args.urdf)
        return robot, scenario_from_urdf(robot)
    except ValueError as error:  # UnusableUrdf, or a joint too narrow for the scenario
        parser.error(str(error))


def design_inputs(robot, scenario, control_period_s: float, samples: int, seed: int):
    """`DesignInputs` of a robot and its scenario, sampled (module docstring, step 2)."""
    from fxtsmc_controller.gain_design import DesignInputs
    from fxtsmc_controller.theory import RobotBounds, sinusoid_sum_bounds
    from fxtsmc_robots.urdf_model import sample_joint_loads, sample_urdf_property_bounds
    from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD

    times = np.arange(0.0, scenario.duration_s, 1.0 / REFERENCE_SAMPLE_HZ)
    path = scenario.reference.sample_many(times)
    loads = sample_joint_loads(robot, path.q_d, path.q_dot_d, path.q_ddot_d, n_samples=samples, seed=seed)
    bounds = sample_urdf_property_bounds(robot, n_samples=samples, seed=seed)
    start = scenario.reference.sample(0.0)
    return DesignInputs(
        joints=robot.joint_names,
        effort_limits=np.asarray(robot.effort_limits, dtype=float),
        effective_inertia=loads.effective_inertia,
        inertia_coupling=loads.inertia_coupling,
        inertia_peak=loads.inertia_peak,
        inverse_inertia_floor=loads.inverse_inertia_floor,
        joint_load=np.maximum(loads.gravity_peak, loads.reference_peak) + scenario.perturbation.amplitude,
        scenario_load=loads.reference_peak + scenario.perturbation.amplitude,
        perturbation_bound=scenario.perturbation.bound,
        initial_error=scenario.initial_error,
        initial_error_rate=scenario.q_dot0 - start.q_dot_d,
        control_period_s=control_period_s,
        settling_tolerance_rad=SETTLING_TOLERANCE_RAD,
        robot_bounds=RobotBounds(lambda_h=bounds.lambda_h, lambda_H=bounds.lambda_H, k_c=bounds.k_c,
                                 k_g=bounds.k_g, lambda_D=max(robot.damping), n_joints=robot.n_joints),
        reference_bounds=sinusoid_sum_bounds(scenario.reference.amplitude, scenario.reference.frequency),
    ), loads


def params_yaml(design, source: str, command: str) -> str:
    """The controller node's params file of a design, with a header saying where it came from."""
    import yaml

    header = (f"# Gains for {source}, designed by\n#   {command}\n"
              f"# by the rule of docs/design.md (fxtsmc_controller/gain_design.py), not by hand.\n"
              f"# Predicted steady error {design.predicted_error_rad.max():.2g} rad ({design.switching}); "
              f"settling tolerance {design.tolerance_rad:.2g} rad.\n"
              f"#   ros2 run fxtsmc_controller controller --ros-args --params-file THIS_FILE\n")
    body = yaml.safe_dump({"fxtsmc_controller": {"ros__parameters": design.parameters()}},
                          default_flow_style=None, sort_keys=False, width=110)
    return header + body


def run_metrics(tape, torque_limit: np.ndarray, tolerance: float) -> dict:
    """Settling time (max over joints, None if a joint does not settle), RMSE of e over
    [CHECK_RMSE_FROM_S, end], peak |τ| after SATURATION_AFTER_S and the saturated fraction."""
    from fxtsmc_sim.metrics import rmse, settling_time

    after = tape.t >= SATURATION_AFTER_S - 1e-9
    tau = np.abs(tape.tau[after])
    saturated = np.any(tau >= torque_limit * (1.0 - 1e-9), axis=1)
    window = tape.t >= CHECK_RMSE_FROM_S - 1e-9
    return {
        "settling_time_s": settling_time(tape.t, tape.e, tolerance),
        "rmse_position_rad": rmse(tape.e[window]).tolist(),
        "peak_torque_nm": tau.max(axis=0).tolist(),
        "saturated_fraction": float(saturated.mean()),
        "finite": bool(np.all(np.isfinite(tape.q))),
    }


def check_design(design, scenario, args) -> dict:
    """The scenario and the Monte-Carlo with the design's controller (module docstring, step 4)."""
    from fxtsmc_controller.laws import law_for_robot
    from fxtsmc_controller.sampled_law import Switching
    from fxtsmc_sim.perturbation import SmoothPerturbation
    from fxtsmc_tools.closed_loop import run_closed_loop

    switching = Switching(design.switching, period_s=1.0 / args.control_rate,
                          inertia_bound=tuple(design.inertia_bound))
    law = law_for_robot(scenario.robot, gains=design.gains, torque_limit=design.torque_limit, switching=switching)

    def run(case, duration):
        tape = run_closed_loop(scenario=case, control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate,
                               gains=design.gains, duration_s=duration, controller=law)
        return run_metrics(tape, design.torque_limit, design.tolerance_rad)

    rng = np.random.default_rng(args.seed)
    n = scenario.robot.n_joints
    runs = []
    for index in range(args.runs):
        error = rng.uniform(-MONTE_CARLO_ERROR_RAD, MONTE_CARLO_ERROR_RAD, n)
        case = dataclasses.replace(
            scenario, q0=scenario.reference.offset + error,
            perturbation=SmoothPerturbation.seeded(scenario.perturbation.amplitude, args.seed + 1 + index))
        runs.append({"initial_error_deg": np.degrees(error).round(2).tolist(), **run(case, args.check_duration)})
    return {"scenario": run(scenario, scenario.duration_s), "monte_carlo": runs,
            "monte_carlo_worst": worst_case(runs) if runs else None}


def worst_case(runs: list[dict]) -> dict:
    """Over the runs: the latest settling (None if any run did not settle), the largest RMSE,
    peak torque and saturated fraction per joint."""
    settling = [run["settling_time_s"] for run in runs]
    return {
        "settled": sum(s is not None for s in settling), "runs": len(runs),
        "settling_time_s": None if None in settling else max(settling),
        "rmse_position_rad": np.max([run["rmse_position_rad"] for run in runs], axis=0).tolist(),
        "peak_torque_nm": np.max([run["peak_torque_nm"] for run in runs], axis=0).tolist(),
        "saturated_fraction": max(run["saturated_fraction"] for run in runs),
        "median_rmse_position_rad": np.median([run["rmse_position_rad"] for run in runs], axis=0).tolist(),
    }


def design_table(result: dict) -> str:
    """The design, its conditions and its check, as text."""
    from fxtsmc_tools.tables import column_table

    d = result["design"]
    lines = [f"fxtsmc design: {result['robot']} ({result['n_joints']} joints), control {result['control_rate_hz']:g} Hz; "
             f"{result['samples']} workspace samples, seed {result['seed']}"]
    joints = result["joints"]
    rows = [[j, f"{u:g}", f"{w:.3g}", f"{ld:.3g}", f"{lam:.3g}", f"{ks:.3g}", f"{kv:.3g}", f"{m:.3g}", f"{e:.2g}"]
            for j, u, w, ld, lam, ks, kv, m, e in zip(joints, d["torque_limit"], result["effective_inertia"],
                                                        result["joint_load"], d["lambda_diag"], d["k_s"], d["k_v"],
                                                        d["inertia_bound"], result["predicted_error_rad"])]
    lines.append(column_table(["joint", "u N·m", "w kg·m²", "load N·m", "Λ", "K_s", "K_v", "m̂", "pred. e rad"],
                              rows))
    lines.append(f"K_e = 1.5 Λ, λ_e = {d['lambda_e'][0]:g}, λ_s = {d['lambda_s'][0]:g}; "
                 f"k(t) coefficients {', '.join(f'{c:.3g}' for c in d['k_poly'])}")
    lines.append(f"switching {d['switching']}; inertia coupling {result['inertia_coupling']:.3g}; δ = "
                 f"{result['perturbation_bound']:.3g} N·m; settling tolerance {result['tolerance_rad']:.2g} rad")
    for name, holds, detail in result["conditions"]:
        lines.append(f"  {'met    ' if holds else 'NOT MET'} {name}: {detail}")
    if result.get("out"):
        lines.append(f"written: {result['out']}")
    check = result.get("check")
    if check:
        for label, run in [("scenario", check["scenario"])] + ([("Monte-Carlo worst", check["monte_carlo_worst"])]
                                                                 if check["monte_carlo_worst"] else []):
            settle, runs = run["settling_time_s"], "runs" in run
            settling = f"{settle:.3f} s" if settle is not None else ("never in some run" if runs else "never")
            settled = f" ({run['settled']}/{run['runs']} runs settled)" if runs else ""
            lines.append(f"{label}: settling {settling}{settled}, saturated "
                         f"{100 * run['saturated_fraction']:.2f} % of the time after 0.1 s")
            lines.append("  RMSE e rad " + ", ".join(f"{x:.2e}" for x in run["rmse_position_rad"]))
            lines.append("  peak |τ| N·m " + ", ".join(f"{x:.3g}" for x in run["peak_torque_nm"]))
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from fxtsmc_controller.gain_design import design_gains

    from fxtsmc_tools.cli import folder_problem, run_problem

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.out is not None and (problem := folder_problem(args.out.parent)):
        parser.error(f"--out: {problem}")
    robot, scenario = robot_and_scenario(args, parser)
    if not args.no_check:
        if problem := run_problem(robot.n_joints, scenario.duration_s, args.control_rate, args.physics_rate):
            parser.error(problem)
        args.check_duration = args.check_duration or scenario.duration_s
        if not CHECK_RMSE_FROM_S < args.check_duration <= scenario.duration_s:
            parser.error(f"--check-duration must be above {CHECK_RMSE_FROM_S:g} s (the RMSE window starts there) "
                         f"and at most the scenario's {scenario.duration_s:g} s, got {args.check_duration:g}")
    inputs, loads = design_inputs(robot, scenario, 1.0 / args.control_rate, args.samples, args.seed)
    design = design_gains(inputs, paper_surface=args.paper_surface)
    result = {
        "robot": robot.name, "urdf": str(args.urdf) if args.urdf else None, "n_joints": robot.n_joints,
        "joints": list(robot.joint_names), "control_rate_hz": args.control_rate, "samples": args.samples,
        "seed": args.seed, "effective_inertia": loads.effective_inertia.tolist(),
        "inertia_coupling": loads.inertia_coupling, "gravity_peak": loads.gravity_peak.tolist(),
        "reference_peak": loads.reference_peak.tolist(), "joint_load": inputs.joint_load.tolist(),
        "perturbation_bound": inputs.perturbation_bound, "design": design.parameters(),
        "predicted_error_rad": design.predicted_error_rad.tolist(), "tolerance_rad": design.tolerance_rad,
        "conditions": design.conditions(), "out": str(args.out) if args.out else None,
    }
    if args.out is not None:
        source = robot.name if args.robot else f"{robot.name} ({args.urdf})"
        args.out.write_text(params_yaml(design, source, "fxtsmc design " + " ".join(sys.argv[2:] if argv is None
                                                                                    else argv)))
    if not args.no_check:
        result["check"] = check_design(design, scenario, args)
    print(json.dumps(result) if args.json else design_table(result))
    return 0
