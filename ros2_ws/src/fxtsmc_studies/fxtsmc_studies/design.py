"""`fxtsmc design --urdf FILE | --robot NAME [--out gains.yaml] [--runs N] [--json]`: gains of the
paper's law for a robot nobody tuned, by the rule of `fxtsmc_controller.gain_design`
(docs/design.md), checked in process.

1. The robot's row (any URDF, `robot_from_urdf`, --repair-inertia as there; or a built-in) and its
   scenario (`scenario_from_urdf`; a built-in robot's own scenario).
2. Sampled within its joint limits: Properties 1-4 (`sample_urdf_property_bounds`), per joint the
   smallest effective inertia, the inertia coupling and the largest gravity torque, and along the
   scenario's reference the largest |(H q̈_d + C q̇_d + D q̇_d)_i| (`sample_joint_loads`).
3. `design_gains`; refused (no gains, `GainDesign.infeasible`) where no gains can.
4. Unless --no-check: the scenario in process, and a seeded Monte-Carlo of --runs runs, each with
   e_i(0) uniform in ±10° and its own perturbation phases, each run (the scenario's too) of
   --check-duration s (default the scenario's): per joint the settling time (the design's
   tolerance, stated before the runs), RMSE over [2 s, end], peak |τ| after 0.1 s, and the
   fraction of time after 0.1 s that any joint is saturated; `check_failure` says whether it passed.
5. With --out, the controller node's params file, loaded unchanged by `--ros-args --params-file`
   (and by `fxtsmc simulate/bringup --params`), its header saying checked, NOT CHECKED or FAILED
   (`params_yaml`); `design_and_check` is steps 2-4, the command the rest.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import yaml

from fxtsmc_controller.gain_design import DesignInputs, design_gains
from fxtsmc_controller.laws import law_for_robot
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_controller.theory import RobotBounds, sinusoid_sum_bounds
from fxtsmc_robots.urdf_model import sample_joint_loads, sample_urdf_property_bounds
from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD, rmse, settling_time
from fxtsmc_sim.perturbation import SmoothPerturbation
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_studies.tables import column_table

SATURATION_AFTER_S = 0.1  # the start, where the law saturates by design, is not counted
SATURATION_ALLOWED = 0.01  # of the time after SATURATION_AFTER_S, in the scenario and in every run
MONTE_CARLO_ERROR_RAD = math.radians(10.0)  # e_i(0) uniform in ±this
CHECK_RMSE_FROM_S = 2.0
REFERENCE_SAMPLE_HZ = 100.0  # the grid the reference's dynamics are sampled on


def design_inputs(robot, scenario, control_period_s: float, samples: int, seed: int):
    """`DesignInputs` of a robot and its scenario, sampled (module docstring, step 2)."""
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


def check_failure(check: dict, tolerance_rad: float) -> str | None:
    """Why a design failed its own check (one line), None if it passed: the scenario or a
    Monte-Carlo run that does not settle within the stated tolerance, is not finite, or is
    saturated more than SATURATION_ALLOWED of the time after SATURATION_AFTER_S."""
    for label, run in [("scenario", check["scenario"])] + [(f"Monte-Carlo run {i + 1}", r)
                                                          for i, r in enumerate(check["monte_carlo"])]:
        if not run["finite"]:
            return f"{label}: the state is not finite"
        if run["settling_time_s"] is None:
            worst = max(range(len(run["rmse_position_rad"])), key=lambda i: run["rmse_position_rad"][i])
            return (f"{label} does not settle within the stated {tolerance_rad:.2g} rad (RMSE up to "
                    f"{run['rmse_position_rad'][worst]:.2g} rad on joint {worst + 1})")
        if run["saturated_fraction"] > SATURATION_ALLOWED:
            return (f"{label} is saturated {100 * run['saturated_fraction']:.2f} % of the time after "
                    f"{SATURATION_AFTER_S:g} s (at most {100 * SATURATION_ALLOWED:g} %)")
    return None


def params_yaml(design, source: str, command: str, verdict: str) -> str:
    """The controller node's params file of a design, with a header saying where it came from and
    how it fared: `verdict` is "checked", "not checked" or the reason it FAILED its check."""
    status = {"checked": "# Checked: the scenario and the Monte-Carlo settle within the tolerance, saturated at "
                         f"most {100 * SATURATION_ALLOWED:g} % after {SATURATION_AFTER_S:g} s.\n",
              "not checked": "# NOT CHECKED (--no-check): these gains were not run; run fxtsmc design without "
                             "--no-check.\n"}.get(verdict, f"# FAILED its check, do not use as good gains: {verdict}\n")
    header = (status + f"# Gains for {source}, designed by\n#   {command}\n"
              f"# by the rule of docs/design.md (fxtsmc_controller/gain_design.py), not by hand.\n"
              f"# Predicted steady error {design.predicted_error_rad.max():.2g} rad ({design.switching}); "
              f"settling tolerance {design.tolerance_rad:.2g} rad.\n"
              + "".join(f"#   {reason}\n" for reason in design.tolerance_reasons)
              + f"#   ros2 run fxtsmc_controller controller --ros-args --params-file THIS_FILE\n")
    body = yaml.safe_dump({"fxtsmc_controller": {"ros__parameters": design.parameters()}},
                          default_flow_style=None, sort_keys=False, width=110)
    return header + body


def run_metrics(tape, torque_limit: np.ndarray, tolerance: float) -> dict:
    """Settling time (max over joints, None if a joint does not settle), RMSE of e over
    [CHECK_RMSE_FROM_S, end], peak |τ| after SATURATION_AFTER_S and the saturated fraction."""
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
    switching = Switching(design.switching, period_s=1.0 / args.control_rate,
                          inertia_bound=tuple(design.inertia_bound), integral_gain=tuple(design.integral_gain))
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
    return {"scenario": run(scenario, args.check_duration), "monte_carlo": runs,
            "monte_carlo_worst": worst_case(runs) if runs else None}


def design_and_check(robot, scenario, args):
    """(the design, the command's result: inputs, gains, conditions, the check unless
    args.no_check, and the verdict: "checked", "not checked", "FAILED its check: ..." or
    "refused: ..."). `args` as `fxtsmc design` parses them (urdf, out, control_rate, samples, seed,
    paper_surface, no_check, and for the check: runs, check_duration, physics_rate)."""
    inputs, loads = design_inputs(robot, scenario, 1.0 / args.control_rate, args.samples, args.seed)
    proposal = design_gains(inputs, paper_surface=args.paper_surface)
    result = {
        "robot": robot.name, "urdf": str(args.urdf) if args.urdf else None, "n_joints": robot.n_joints,
        "joints": list(robot.joint_names), "control_rate_hz": args.control_rate, "samples": args.samples,
        "seed": args.seed, "effective_inertia": loads.effective_inertia.tolist(),
        "inertia_coupling": loads.inertia_coupling, "gravity_peak": loads.gravity_peak.tolist(),
        "reference_peak": loads.reference_peak.tolist(), "joint_load": inputs.joint_load.tolist(),
        "perturbation_bound": inputs.perturbation_bound, "design": proposal.parameters(),
        "predicted_error_rad": proposal.predicted_error_rad.tolist(), "tolerance_rad": proposal.tolerance_rad,
        "conditions": proposal.conditions(), "tolerance_reasons": list(proposal.tolerance_reasons),
        "inertia_repairs": list(robot.inertia_repairs), "infeasible": list(proposal.infeasible),
        "out": str(args.out) if args.out and not proposal.infeasible else None,
    }
    if proposal.infeasible:
        result["verdict"] = "refused: " + proposal.infeasible[0]
    elif args.no_check:
        result["verdict"] = "not checked"
    else:
        result["check"] = check_design(proposal, scenario, args)
        failure = check_failure(result["check"], proposal.tolerance_rad)
        result["verdict"] = "checked" if failure is None else f"FAILED its check: {failure}"
    return proposal, result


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
    lines += [f"  tolerance: {reason}" for reason in result.get("tolerance_reasons", ())]
    lines += [f"inertia repaired (--repair-inertia): {repair}" for repair in result.get("inertia_repairs", ())]
    lines += [f"NO GAINS: {reason}" for reason in result.get("infeasible", ())]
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
    if "verdict" in result:
        lines.append(f"verdict: {result['verdict']}")
    return "\n".join(lines)
