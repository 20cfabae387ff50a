"""`fxtsmc compare`: the paper's law and every comparison law on one scenario, side by side
(fxtsmc_studies.compare); or, with --rate-curve, each sampling of its switching term against the
control rate; with --delay-study, every law with its command late (fxtsmc_studies.delay_study); with
--sensing, each sampling under realistic sensing (fxtsmc_studies.sensing_study, docs/sensing.md)."""

from __future__ import annotations

import argparse
import json

from fxtsmc_sim.scenarios import SCENARIOS, get_scenario
from fxtsmc_studies.compare import RATE_CURVE_HZ, compare, comparison_table, rate_curve, rate_curve_table
from fxtsmc_studies.delay_study import (
    JitterFileError,
    delay_study,
    delay_table,
    read_delay_histogram,
    write_delay_figure,
)
from fxtsmc_studies.sensing_study import sensing_study, sensing_table
from fxtsmc_tools.arguments import COMMANDS, output_folder, whole_number
from fxtsmc_tools.run_options import add_rate_arguments, analytic_model_refusal, run_problem

HELP = COMMANDS["compare"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc compare", description=HELP)
    robot = parser.add_mutually_exclusive_group(required=True)
    robot.add_argument("--scenario", choices=sorted(SCENARIOS))
    robot.add_argument("--urdf", metavar="FILE", help="refused: the comparison laws need arm3's analytic model")
    add_rate_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    parser.add_argument("--plots", type=output_folder, metavar="DIR",
                        help="write the overlay Figures 2, 3 and 5 into DIR")
    parser.add_argument("--rate-curve", action="store_true",
                        help="instead: the paper's law with each switching variant at 250 Hz..10 kHz")
    parser.add_argument("--delay-study", action="store_true",
                        help="instead: every law with its command delayed 0..2 control periods "
                             "(fxtsmc_studies.delay_study)")
    parser.add_argument("--sensing", action="store_true",
                        help="instead: every switching variant with an encoder of 2^20 counts, q̇ from filtered "
                             "differences and Coulomb friction (fxtsmc_studies.sensing_study)")
    parser.add_argument("--jitter", metavar="FILE",
                        help="with --delay-study: one more run per law replaying the command delays that "
                             "FILE (the output of fxtsmc bringup --mode free --json, at these rates) counted, "
                             "drawn per control step")
    parser.add_argument("--seed", type=whole_number(0), default=None, metavar="S",
                        help="with --jitter: the seed of the draws (default 0)")
    return parser


def _delay_study(args, scenario, parser: argparse.ArgumentParser) -> int:
    jitter = None
    if args.jitter is not None:
        try:
            jitter = read_delay_histogram(args.jitter, args.control_rate, args.physics_rate)
        except JitterFileError as error:
            parser.error(f"--jitter {error}")
    result = delay_study(scenario, args.control_rate, args.physics_rate, jitter=jitter, seed=args.seed or 0)
    if args.plots:
        result["figures"] = [str(write_delay_figure(result, args.plots))]
    if args.json:
        print(json.dumps(result))
        return 0
    title = (f"fxtsmc compare --delay-study: {scenario.name}, control {args.control_rate:g} Hz, physics "
             f"{args.physics_rate:g} Hz, {scenario.duration_s:g} s, each command taking effect d physics steps late")
    print(delay_table(result, title=title))
    for path in result.get("figures", []):
        print(f"figure: {path}")
    return 0


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.urdf is not None:
        parser.error(analytic_model_refusal("the comparison laws need", f"the URDF robot of {args.urdf}"))
    scenario = get_scenario(args.scenario)
    problem = run_problem(scenario.robot.n_joints, scenario.duration_s, args.control_rate, args.physics_rate)
    if problem:
        parser.error(problem)
    if args.jitter is not None and not args.delay_study:
        parser.error("--jitter goes with --delay-study")
    if args.seed is not None and args.jitter is None:
        parser.error("--seed goes with --jitter")
    if args.sensing:
        if args.rate_curve or args.delay_study or args.plots:
            parser.error("--sensing goes alone (no --rate-curve, --delay-study or --plots)")
        result = sensing_study(scenario, args.control_rate, args.physics_rate)
        title = (f"fxtsmc compare --sensing: {scenario.name}, the paper's law (8) with each sampling of its switching "
                 f"term, control {args.control_rate:g} Hz, physics {args.physics_rate:g} Hz, {scenario.duration_s:g} s")
        print(json.dumps(result) if args.json else sensing_table(result, title=title))
        return 0
    if args.rate_curve:
        for rate in RATE_CURVE_HZ:
            problem = run_problem(scenario.robot.n_joints, scenario.duration_s, rate, args.physics_rate)
            if problem:
                parser.error(f"--rate-curve: {problem}")
        result = rate_curve(scenario, args.physics_rate, plots=args.plots)
        title = (f"fxtsmc compare --rate-curve: {scenario.name}, the paper's law (8) with each sampling of "
                 f"its switching term, physics {args.physics_rate:g} Hz, {scenario.duration_s:g} s")
        print(json.dumps(result) if args.json else rate_curve_table(result, title=title))
        for path in [] if args.json else result.get("figures", []):
            print(f"figure: {path}")
        return 0
    if scenario.robot.analytic_model is None:
        parser.error(analytic_model_refusal("the comparison laws need", scenario.robot.name))
    if args.delay_study:
        return _delay_study(args, scenario, parser)
    result = compare(scenario, args.control_rate, args.physics_rate, args.plots)
    if args.json:
        print(json.dumps(result))
        return 0
    title = (f"fxtsmc compare: {scenario.name} ({scenario.description}), control {args.control_rate:g} Hz, "
             f"physics {args.physics_rate:g} Hz, {scenario.duration_s:g} s\n"
             f"fxtsmc = the paper's law (8), no model; the others have the exact model")
    print(comparison_table(result, title=title))
    for path in result.get("figures", []):
        print(f"figure: {path}")
    return 0
