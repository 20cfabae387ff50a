"""`fxtsmc design` on a seeded population of random arms (fxtsmc_robots.random_arms): the rows of
docs/design.md, "A population of arms it was never shown" (benchmarks/design_population.py runs it).

Each arm's URDF is loaded with --repair-inertia (its rejected tensors repaired, the repairs
counted), designed and checked as `fxtsmc design --urdf ARM --repair-inertia --runs R
--check-duration D` does (`design_and_check`). The row: designed or refused, the load fraction
max_i max(gravity peak, reference torque peak)_i / u_i, and for the designed ones the tolerance,
the scenario's settling time and saturated fraction after 0.1 s, the worst Monte-Carlo run and
the largest RMSE; the verdict's reason otherwise. `summary` checks the issue's target: every arm
with a load fraction ≤ LOAD_TARGET passes its check, and none passes with gains that fail it.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

import numpy as np

from fxtsmc_robots.urdf_robot import robot_from_urdf
from fxtsmc_sim.scenarios import DEFAULT_PHYSICS_RATE_HZ, scenario_from_urdf
from fxtsmc_studies.design import design_and_check

CONTROL_RATE_HZ = 1000.0  # `fxtsmc design`'s default
SAMPLES = 2000  # `fxtsmc design`'s default
LOAD_TARGET = 0.8  # the arms whose designed joint load is at most this of the effort limits must pass


def arm_row(path: str, runs: int, check_duration: float) -> dict:
    """One arm's row (module docstring): `fxtsmc design --urdf PATH --repair-inertia --runs RUNS
    --check-duration CHECK_DURATION`, the command's defaults otherwise."""
    args = argparse.Namespace(urdf=path, out=None, control_rate=CONTROL_RATE_HZ, physics_rate=DEFAULT_PHYSICS_RATE_HZ,
                              samples=SAMPLES, seed=0, runs=runs, check_duration=check_duration, paper_surface=False,
                              no_check=False)
    try:
        robot = robot_from_urdf(path, repair_inertia=True)
        scenario = scenario_from_urdf(robot)
    except ValueError as error:
        return {"arm": Path(path).stem, "verdict": f"refused: {error}", "n_joints": None}
    _, result = design_and_check(robot, scenario, args)
    load = np.maximum(result["gravity_peak"], result["reference_peak"]) / np.asarray(robot.effort_limits)
    row = {"arm": robot.name, "n_joints": robot.n_joints, "repairs": len(robot.inertia_repairs),
           "load_fraction": float(load.max()), "verdict": result["verdict"], "tolerance_rad": result["tolerance_rad"],
           "switching": result["design"]["switching"]}
    if "check" in result:
        scenario_run, worst = result["check"]["scenario"], result["check"]["monte_carlo_worst"]
        row.update(settling_time_s=scenario_run["settling_time_s"],
                   saturated_fraction=scenario_run["saturated_fraction"],
                   mc_settled=f"{worst['settled']}/{worst['runs']}" if worst else "-",
                   mc_settling_time_s=worst["settling_time_s"] if worst else None,
                   mc_saturated_fraction=worst["saturated_fraction"] if worst else None,
                   rmse_max_rad=max(scenario_run["rmse_position_rad"]))
    return row


def short_verdict(row: dict) -> str:
    """The verdict for a table cell: "passed (variant)", or the reason without its derivation."""
    verdict = row["verdict"]
    if verdict == "checked":
        return f"passed ({row['switching']})"
    found = re.match(r"refused: (\S+): predicted steady error (\S+) rad.*?: r = (\S+) /s(.*?a = \(u − ℓ\)/H̄ = "
                     r"\((\S+) − (\S+)\) N·m / (\S+) kg·m²)?", verdict)
    if found is None:
        return verdict
    joint, error, rate, authority, u, load, peak = found.groups()
    bound = f", u {u}, ℓ {load} N·m, H̄ {peak} kg·m²" if authority else ""
    return f"refused: {joint} predicts {error} rad (r = {rate} /s{bound})"


def table(rows: list[dict]) -> str:
    """The markdown table of docs/design.md."""
    def number(value, spec):
        return "-" if value is None else format(value, spec)

    lines = ["| arm | joints | repaired tensors | load / u | verdict | tolerance, rad | settling, s | saturated | "
             "MC settled | MC worst settling, s | MC worst saturated | max RMSE, rad |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        short = short_verdict(row)
        lines.append(
            f"| {row['arm']} | {row.get('n_joints') or '-'} | {row.get('repairs', '-')} | "
            f"{number(row.get('load_fraction'), '.2f')} | {short} | {'-' if row['verdict'].startswith('refused') else number(row.get('tolerance_rad'), '.2g')} | "
            f"{number(row.get('settling_time_s'), '.3f')} | {number(row.get('saturated_fraction'), '.2%')} | "
            f"{row.get('mc_settled', '-')} | {number(row.get('mc_settling_time_s'), '.3f')} | "
            f"{number(row.get('mc_saturated_fraction'), '.2%')} | {number(row.get('rmse_max_rad'), '.2e')} |")
    return "\n".join(lines)


def summary(rows: list[dict]) -> dict:
    """Counts, and the target's two checks."""
    passed = [r for r in rows if r["verdict"] == "checked"]
    within = [r for r in rows if r.get("load_fraction") is not None and r["load_fraction"] <= LOAD_TARGET]
    return {"arms": len(rows), "passed": len(passed),
            "failed_check": sum(r["verdict"].startswith("FAILED") for r in rows),
            "refused": sum(r["verdict"].startswith("refused") for r in rows),
            "within_load_target": len(within),
            "within_load_target_not_passed": [r["arm"] for r in within if r["verdict"] != "checked"],
            "repaired_tensors": sum(r.get("repairs", 0) for r in rows)}
