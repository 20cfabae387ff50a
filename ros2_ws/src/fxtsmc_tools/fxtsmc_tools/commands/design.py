"""`fxtsmc design --urdf FILE | --robot NAME [--out gains.yaml] [--runs N] [--json]`: gains of the
paper's law for a robot nobody tuned, by the rule of `fxtsmc_controller.gain_design` (docs/design.md),
checked in process (fxtsmc_studies.design).

Exit codes: 0 when the gains passed the check (or --no-check: the file's header says they were not
checked); EXIT_DESIGN_FAILED, with the reason in one line on stderr, when they failed it (the
scenario or a Monte-Carlo run does not settle within the stated tolerance, is saturated more than
1 % of the time after 0.1 s, or is not finite) - --out is then still written, its first line saying
that it FAILED its check and why - or when the design itself finds no gains can do (a joint's load
above its effort limit, or a predicted error no stated tolerance below |e(0)|/2 covers): the
joint, the bound and the numbers, and no file."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fxtsmc_robots.robots import get_robot
from fxtsmc_robots.urdf_robot import robot_from_urdf
from fxtsmc_sim.scenarios import SCENARIOS, scenario_from_urdf
from fxtsmc_studies import design
from fxtsmc_studies.design import CHECK_RMSE_FROM_S, design_and_check, design_table, params_yaml
from fxtsmc_tools.arguments import EXIT_DESIGN_FAILED, EXIT_DONE, COMMANDS, folder_problem, positive_number, whole_number
from fxtsmc_tools.run_options import add_rate_arguments, run_problem

HELP = COMMANDS["design"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc design", description=design.__doc__.split("\n\n")[0])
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
                        help="simulated time of the scenario's run and of each Monte-Carlo run (default: the "
                             "scenario's, 10 s)")
    parser.add_argument("--paper-surface", action="store_true",
                        help="keep the paper's surface (Λ = 100, K_e = 150) on every joint instead of the one "
                             "the actuators allow; the start may saturate (for comparison)")
    parser.add_argument("--no-check", action="store_true", help="design only, no runs (the file's header says so)")
    parser.add_argument("--repair-inertia", action="store_true",
                        help="repair inertia tensors PyBullet rejects (raise the smallest principal moment to the "
                             "triangle inequality; docs/design.md) instead of refusing the URDF")
    parser.add_argument("--json", action="store_true")
    return parser


def robot_and_scenario(args, parser):
    """The robot row and the scenario the design is for; argparse's error for an unusable URDF."""
    if args.robot is not None:
        robot = get_robot(args.robot)
        return robot, next(s for s in SCENARIOS.values() if s.robot is robot)
    try:
        robot = robot_from_urdf(args.urdf, repair_inertia=args.repair_inertia)
        return robot, scenario_from_urdf(robot)
    except ValueError as error:  # UnusableUrdf, or a joint too narrow for the scenario
        parser.error(str(error))


def main(argv: list[str]) -> int:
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
    proposal, result = design_and_check(robot, scenario, args)
    if result["out"] is not None:
        source = robot.name if args.robot else f"{robot.name} ({args.urdf})"
        verdict = result["verdict"].removeprefix("FAILED its check: ")
        args.out.write_text(params_yaml(proposal, source, "fxtsmc design " + " ".join(argv), verdict))
    print(json.dumps(result) if args.json else design_table(result))
    if result["verdict"] in ("checked", "not checked"):
        return EXIT_DONE
    print(f"fxtsmc design: {result['verdict']}", file=sys.stderr)
    return EXIT_DESIGN_FAILED
