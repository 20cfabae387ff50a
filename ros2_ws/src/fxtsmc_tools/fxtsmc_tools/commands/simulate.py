"""`fxtsmc simulate`: a scenario in process (PyBullet plant, the law sampled at the control rate)
and its metrics; with --continuous, the analytic model integrated with the law in every RHS call."""

from __future__ import annotations

import argparse
import json
import sys
import time

from fxtsmc_sim.metrics import tape_metrics
from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_studies.closed_loop import RunTooLarge, check_memory, run_closed_loop
from fxtsmc_studies.tables import metrics_table
from fxtsmc_tools.arguments import COMMANDS, EXIT_FAILURE, positive_number
from fxtsmc_tools.run_options import (
    add_run_arguments,
    analytic_model_refusal,
    controller_of,
    robot_facts,
    scenario_and_duration,
    sensing_options,
)

HELP = COMMANDS["simulate"]
RHS_EVALS_PER_STEP = {"rk4": 4, "rk45": 6}  # rk4's stages; Dormand-Prince's 7 less the reused one


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc simulate", description=HELP)
    add_run_arguments(parser, SCENARIOS)
    parser.add_argument("--continuous", action="store_true",
                        help="integrate the analytic model with the law in every RHS call (no PyBullet, no "
                             "sampling); --control-rate is then the tape's sample grid (default 10000)")
    parser.add_argument("--solver", choices=("rk45", "rk4"), default="rk45",
                        help="with --continuous: rk45 = Dormand-Prince (Simulink ode45, default) or "
                             "fixed-step rk4 (Simulink ode4)")
    parser.add_argument("--max-step", type=positive_number, default=1e-4, metavar="S",
                        help="with --continuous: rk45's MaxStep or rk4's step (default 1e-4, the paper's)")
    parser.add_argument("--rtol", type=positive_number, default=1e-3, metavar="R",
                        help="with --continuous --solver rk45: RelTol (default 1e-3, Simulink's); "
                             "AbsTol is Simulink's auto")
    parser.add_argument("--zero-crossing", action="store_true",
                        help="with --continuous --solver rk45: Simulink's zero-crossing detection on sign(s)")
    parser.add_argument("--repair-inertia", action="store_true",
                        help="with --urdf: repair the inertia tensors PyBullet rejects, as `fxtsmc design "
                             "--repair-inertia` did (docs/design.md), instead of refusing the URDF")
    return parser


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.continuous:
        return _continuous(args, parser)
    scenario, duration = scenario_and_duration(args, parser)
    if (args.solver, args.max_step, args.rtol, args.zero_crossing) != ("rk45", 1e-4, 1e-3, False):
        parser.error("--solver, --max-step, --rtol and --zero-crossing need --continuous")
    controller = controller_of(args, scenario, parser)
    sensing = sensing_options(args, scenario, parser)
    start = time.perf_counter()
    tape = run_closed_loop(
        scenario=scenario, control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate,
        duration_s=duration, controller=controller, **sensing,
    )
    wall = time.perf_counter() - start
    result = {
        "scenario": scenario.name, **robot_facts(args, scenario), "control_rate_hz": args.control_rate,
        "physics_rate_hz": args.physics_rate, "duration_s": duration, "law": args.law, "switching": args.switching,
        **sensing, **tape_metrics(tape, args.settling_tolerance).as_dict(),
        "settling_tolerance_rad": args.settling_tolerance, "wall_time_s": wall,
        "steps_per_s": round(duration * args.physics_rate) / wall,
    }
    if args.json:
        print(json.dumps(result))
        return 0
    title = (
        f"fxtsmc simulate: {scenario.name} ({scenario.description}), control {args.control_rate:g} Hz, "
        f"physics {args.physics_rate:g} Hz, {duration:g} s, law {args.law} ({args.switching})"
    )
    print(metrics_table(result, title=title, paper_columns=scenario.name == "paper68"))
    print(f"wall time {wall:.2f} s, {result['steps_per_s']:.0f} physics steps/s")
    return 0


def _continuous(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """`simulate --continuous`: the model (1) integrated with the law (8) in every RHS call
    (fxtsmc_studies.continuous); --control-rate is the tape's sample grid."""
    from fxtsmc_studies.continuous import SolverOptions, SolverStalled, run_continuous  # scipy: --continuous only

    if args.urdf is not None:
        parser.error(analytic_model_refusal("--continuous needs", f"the URDF robot of {args.urdf}"))
    scenario, duration = scenario_and_duration(args, parser, in_process=False,
                                               control_rate_hz=SolverOptions.sample_rate_hz)
    if (args.encoder_counts or args.coulomb_friction is not None or args.velocity_estimate != "measured"
            or args.velocity_filter_hz is not None):
        parser.error("--continuous integrates the analytic model with the exact state; it takes no "
                     "--encoder-counts, --coulomb-friction, --velocity-estimate or --velocity-filter-hz")
    if (args.law, args.switching) != (None, None):
        parser.error("--continuous evaluates the paper's law as printed; it takes no --law or --switching")
    if scenario.robot.analytic_model is None:
        parser.error(analytic_model_refusal("--continuous needs", scenario.robot.name))
    try:
        options = SolverOptions(solver=args.solver, max_step_s=args.max_step, rtol=args.rtol,
                                zero_crossing=args.zero_crossing, sample_rate_hz=args.control_rate)
    except ValueError as error:
        parser.error(str(error))
    try:
        check_memory(scenario.robot.n_joints, duration, args.control_rate)
    except RunTooLarge as error:
        parser.error(str(error))
    evaluations = duration / args.max_step * RHS_EVALS_PER_STEP[args.solver]  # at least: no step is longer
    if evaluations > options.max_rhs_evals:
        parser.error(f"--max-step {args.max_step:g} s for {duration:g} s takes at least {evaluations:.3g} "
                     f"right-hand-side evaluations with {args.solver}, more than the solver's budget of "
                     f"{options.max_rhs_evals:.3g}; at this step at most "
                     f"{options.max_rhs_evals / RHS_EVALS_PER_STEP[args.solver] * args.max_step:.4g} s")
    try:
        tape, stats = run_continuous(scenario=scenario, options=options, duration_s=duration)
    except SolverStalled as error:
        print(f"fxtsmc simulate --continuous: {error}", file=sys.stderr)
        return EXIT_FAILURE
    result = {"scenario": scenario.name, **robot_facts(args, scenario), "continuous": True,
              "sample_rate_hz": args.control_rate, "duration_s": duration,
              **tape_metrics(tape, args.settling_tolerance).as_dict(), "settling_tolerance_rad": args.settling_tolerance,
              **stats.as_dict()}
    if args.json:
        print(json.dumps(result))
        return 0
    rtol = f", RelTol {args.rtol:g}, AbsTol auto" if args.solver == "rk45" else ""
    title = (f"fxtsmc simulate --continuous: {scenario.name} ({scenario.description}), {stats.solver}, "
             f"{'MaxStep' if args.solver == 'rk45' else 'step'} {args.max_step:g} s{rtol}, {duration:g} s")
    print(metrics_table(result, title=title, paper_columns=scenario.name == "paper68"))
    print(f"wall time {stats.wall_time_s:.2f} s, {stats.rhs_evals} RHS evaluations, {stats.accepted_steps} "
          f"steps ({stats.rejected_steps} rejected, smallest {stats.min_step_s:.3g} s)")
    return 0
