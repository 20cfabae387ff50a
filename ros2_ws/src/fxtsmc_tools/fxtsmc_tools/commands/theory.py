"""`fxtsmc theory`: the guarantees of Theorem 1 for our arm and the configured gains, and the checks
of the paper's statements against runs (fxtsmc_studies.theory_report, docs/theory.md)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

from fxtsmc_controller import theory
from fxtsmc_sim.plant import physics_steps_per_control_step
from fxtsmc_studies import theory_report
from fxtsmc_studies.theory_report import (
    DEFAULT_MARGIN,
    UsageError,
    arm_inputs,
    jsonable,
    load_gains,
    measure_scenario,
    measure_sliding_rate,
    print_report,
    write_plots,
)
from fxtsmc_tools.arguments import COMMANDS, EXIT_USAGE
from fxtsmc_tools.run_options import analytic_model_refusal

HELP = COMMANDS["theory"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc theory", description=theory_report.__doc__.strip().splitlines()[0])
    parser.add_argument("--gains", metavar="FILE", help="YAML of gains or a ROS params file (default: the paper's)")
    parser.add_argument("--urdf", metavar="FILE", help="refused: the bounds need arm3's analytic model")
    parser.add_argument("--json", action="store_true", help="print one JSON object, quantities by name")
    parser.add_argument("--samples", type=int, default=200_000, help="sampled arm states (default 200000)")
    parser.add_argument("--margin", type=float, default=DEFAULT_MARGIN,
                        help=f"relative safety margin on the sampled bounds (default {DEFAULT_MARGIN})")
    parser.add_argument("--tolerance", type=float, default=1e-3, help="ε for the bound on |e_i| ≤ ε (rad)")
    parser.add_argument("--measure", action="store_true", help="run paper68 and paper69 and measure")
    parser.add_argument("--control-rate", type=float, default=10000.0, metavar="HZ")
    parser.add_argument("--physics-rate", type=float, default=10000.0, metavar="HZ")
    parser.add_argument("--duration", type=float, default=None, metavar="S", help="run length (default 10 s)")
    parser.add_argument("--rate-run-hz", type=float, default=100000.0, metavar="HZ",
                        help="with --measure: rate of the short paper68 run that fits the sliding-phase decay")
    parser.add_argument("--rate-run-duration", type=float, default=0.6, metavar="S")
    parser.add_argument("--plots", metavar="DIR", help="write theory_*.png there (with --measure: all four)")
    return parser


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.urdf is not None:
        parser.error(analytic_model_refusal("Theorem 1's bounds (16)-(22) need", f"the URDF robot of {args.urdf}"))
    try:
        if args.samples < 1:
            raise UsageError(f"--samples must be at least 1, got {args.samples}")
        if not (0.0 <= args.margin < 1.0):
            raise UsageError(f"--margin must be in [0, 1), got {args.margin}")
        if not (0.0 < args.tolerance < 1.0):
            raise UsageError(f"--tolerance must be in (0, 1) rad, got {args.tolerance}")
        if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
            raise UsageError(f"--duration must be a positive number of seconds, got {args.duration}")
        gains = load_gains(args.gains)
        if gains.n_joints != 3:
            raise UsageError(f"--gains: arm3 has 3 joints, the gains have {gains.n_joints} entries per joint")
        if args.measure:
            try:
                physics_steps_per_control_step(args.control_rate, args.physics_rate)
            except ValueError as error:
                raise UsageError(str(error)) from None
    except UsageError as error:
        print(f"fxtsmc theory: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    robot, sampled, reference, delta = arm_inputs(args.samples, args.margin)
    report = theory.theory_report(gains, robot, reference, delta, tolerance=args.tolerance)
    runs = {}
    if args.measure:
        for name in ("paper68", "paper69"):
            runs[name] = measure_scenario(name, gains, report, args.control_rate, args.physics_rate, args.duration)
    rate_run = None
    if args.measure:
        rate_run = measure_sliding_rate("paper68", gains, args.rate_run_hz, args.rate_run_duration)
    measured = [summary for summary, _, _ in runs.values()]
    written = write_plots(Path(args.plots), report, runs, rate_run) if args.plots else []
    if args.json:
        data = report.as_dict()
        data["sampled_bounds"] = dataclasses.asdict(sampled)
        data["margin"] = args.margin
        data["measured"] = {m["scenario"]: m for m in measured}
        data["sliding_rate_run"] = None if rate_run is None else rate_run[0]
        data["plots"] = [str(p) for p in written]
        print(json.dumps(jsonable(data)))
    else:
        print_report(report, sampled, args.margin, measured, None if rate_run is None else rate_run[0])
        for path in written:
            print(f"  wrote {path}")
    return 0
