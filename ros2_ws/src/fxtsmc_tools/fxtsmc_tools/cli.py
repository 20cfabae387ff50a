"""`fxtsmc`: the suite's command line.

    fxtsmc simulate --scenario paper68 --control-rate HZ --physics-rate HZ [--duration S] [--json]
    fxtsmc simulate --scenario paper68 --continuous [--solver rk45|rk4] [--max-step S] [--rtol R]
                    [--zero-crossing] [--json]
    fxtsmc bringup --scenario paper68 [--mode lockstep|free] [--duration S] [--json]
    fxtsmc report BAG [--json] [--plots DIR] [--scenario NAME]
    fxtsmc simulate --scenario paper68 [--law NAME] [--switching explicit|boundary_layer|implicit]
    fxtsmc bringup --scenario paper68 [--law NAME] [--switching VARIANT]
    fxtsmc compare --scenario paper68 [--control-rate HZ] [--json] [--plots DIR] [--rate-curve]
    fxtsmc sweep --scenario paper68 [--grid NAME=V1,V2 ...] [--monte-carlo N --seed S] --out DIR
    fxtsmc theory [--gains FILE] [--json]
    fxtsmc robot [--robot arm3|iiwa7] [--samples N] [--seed S] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import time
from pathlib import Path


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def _scenario_and_duration(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The scenario and horizon of a run, the rates checked; argparse's error otherwise."""
    from fxtsmc_sim.plant import physics_steps_per_control_step
    from fxtsmc_sim.scenarios import get_scenario

    try:
        physics_steps_per_control_step(args.control_rate, args.physics_rate)
    except ValueError as error:
        parser.error(str(error))
    scenario = get_scenario(args.scenario)
    duration = scenario.duration_s if args.duration is None else args.duration
    if duration < 9.6:
        parser.error(f"--duration must be at least 9.6 s to cover the metric windows, got {duration:g}")
    return scenario, duration


def _simulate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    # Imported here so that `fxtsmc --help` does not load PyBullet.
    from fxtsmc_tools.closed_loop import run_closed_loop
    from fxtsmc_sim.metrics import tape_metrics

    from fxtsmc_tools.tables import metrics_table

    scenario, duration = _scenario_and_duration(args, parser)
    if args.continuous:
        if (args.law, args.switching) != ("fxtsmc", "explicit"):
            parser.error("--continuous evaluates the paper's law as printed; it takes no --law or --switching")
        if scenario.robot.name != "arm3":
            parser.error(f"--continuous needs the analytic model, which only arm3 has, not {scenario.robot.name}")
        return _simulate_continuous(args, parser, scenario, duration)
    if (args.solver, args.max_step, args.rtol, args.zero_crossing) != ("rk45", 1e-4, 1e-3, False):
        parser.error("--solver, --max-step, --rtol and --zero-crossing need --continuous")
    controller = _controller(args, scenario, parser)
    start = time.perf_counter()
    tape = run_closed_loop(
        scenario=scenario, control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate,
        duration_s=duration, controller=controller,
    )
    wall = time.perf_counter() - start
    result = {
        "scenario": scenario.name,
        "control_rate_hz": args.control_rate,
        "physics_rate_hz": args.physics_rate,
        "duration_s": duration,
        "law": args.law,
        "switching": args.switching,
        **tape_metrics(tape).as_dict(),
        "wall_time_s": wall,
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


def _simulate_continuous(args, parser, scenario, duration) -> int:
    """`simulate --continuous`: the model (1) integrated with the law (8) in every RHS call
    (fxtsmc_tools.continuous); --control-rate is the tape's sample grid."""
    from fxtsmc_tools.continuous import SolverOptions, SolverStalled, run_continuous
    from fxtsmc_sim.metrics import tape_metrics

    from fxtsmc_tools.tables import metrics_table

    try:
        options = SolverOptions(solver=args.solver, max_step_s=args.max_step, rtol=args.rtol,
                                zero_crossing=args.zero_crossing, sample_rate_hz=args.control_rate)
    except ValueError as error:
        parser.error(str(error))
    try:
        tape, stats = run_continuous(scenario=scenario, options=options, duration_s=duration)
    except SolverStalled as error:
        print(f"fxtsmc simulate --continuous: {error}", file=sys.stderr)
        return 1
    result = {"scenario": scenario.name, "continuous": True, "sample_rate_hz": args.control_rate,
              "duration_s": duration, **tape_metrics(tape).as_dict(), **stats.as_dict()}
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


def _bringup(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from fxtsmc_tools.bringup import BringupPlan, default_bag_dir, run_bringup
    from fxtsmc_tools.tables import metrics_table

    scenario, duration = _scenario_and_duration(args, parser)
    bag_dir = None if args.no_record else (args.output or default_bag_dir(scenario.name))
    if bag_dir is not None and bag_dir.exists():
        parser.error(f"--output {bag_dir} exists already; rosbag2 does not overwrite a bag")
    if args.boundary_width is not None or args.inertia_bound is not None:
        parser.error("--boundary-width and --inertia-bound are for simulate; through the graph, set the "
                     "controller's parameters (ros2 param set /fxtsmc_controller boundary_width ...)")
    _controller(args, scenario, parser)  # a law the robot cannot run is refused here, not in the node
    plan = BringupPlan(scenario=scenario.name, mode=args.mode, duration_s=duration,
                       control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate, bag_dir=bag_dir,
                       law=args.law, switching=args.switching)
    code, result = run_bringup(plan)
    if code == 0 and bag_dir is not None and args.plots is not None:
        from fxtsmc_tools.report import ReportError, analyse_bag

        try:
            report = analyse_bag(str(bag_dir), Path(args.plots) if args.plots else bag_dir / "figures")
        except ReportError as error:
            print(f"fxtsmc bringup: the report of {bag_dir} failed: {error}", file=sys.stderr)
            return 1
        result["figures"] = report["figures"]
        keys = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
                "settling_time_s")
        result["report_matches_live"] = all(report[k] == result[k] for k in keys)
    if code != 0:
        print(f"fxtsmc bringup: {result.get('error', 'failed')}; every process it started is stopped",
              file=sys.stderr)
        if args.json:
            print(json.dumps(result))
        return code
    if args.json:
        print(json.dumps(result))
        return 0
    title = (f"fxtsmc bringup: {scenario.name} ({scenario.description}), {args.mode}, control "
             f"{args.control_rate:g} Hz, physics {args.physics_rate:g} Hz, {duration:g} s, through the ROS graph")
    print(metrics_table(result, title=title, paper_columns=scenario.name == "paper68"))
    print(f"wall time {result['wall_time_s']:.2f} s, {result['steps_per_s']:.0f} physics steps/s")
    if bag_dir is not None:
        print(f"recorded: {bag_dir}  (fxtsmc report {bag_dir}; ros2 bag info {bag_dir})")
    if "figures" in result:
        agreement = "equals" if result["report_matches_live"] else "DIFFERS FROM"
        print(f"the report read back from the bag {agreement} the live metrics; figures:")
        for figure in result["figures"]:
            print(f"  {figure}")
    return 0


def _delegate(module: str, argv: list[str]) -> int:
    """Commands with parsers of their own (`fxtsmc report`, `fxtsmc compare`, `fxtsmc theory`)."""
    import importlib

    return importlib.import_module(module).main(argv)


def law_for_scenario(name: str, scenario, switching):
    """The controller for run_closed_loop: law `name` for the scenario's robot with its
    controller configuration (laws.law_for_robot); ValueError otherwise."""
    from fxtsmc_controller.laws import law_for_robot

    return law_for_robot(scenario.robot, name, switching=switching)


def _controller(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser):
    try:
        return law_for_scenario(args.law, scenario, _switching(args, scenario, parser))
    except ValueError as error:
        parser.error(str(error))


def _switching(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser):
    """The Switching of --switching/--boundary-width/--inertia-bound at 1/--control-rate (the
    robot's inertia bound by default)."""
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_controller.sampled_law import Switching

    bound = controller_config(scenario.robot.name).inertia_bound if args.inertia_bound is None else args.inertia_bound
    options = {} if args.boundary_width is None else {"boundary_width": args.boundary_width}
    try:
        return Switching(args.switching, period_s=1.0 / args.control_rate, inertia_bound=bound, **options)
    except ValueError as error:
        parser.error(str(error))


def _number_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(positive_number(part) for part in text.split(","))
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}") from error


def add_rate_arguments(command: argparse.ArgumentParser, control_rate_hz: float = 10000.0) -> None:
    """--control-rate and --physics-rate (default 10 kHz), as every run command takes them."""
    command.add_argument("--control-rate", type=positive_number, default=control_rate_hz, metavar="HZ",
                         help=f"law sampling rate; the torque is held in between (default {control_rate_hz:g})")
    command.add_argument("--physics-rate", type=positive_number, default=10000.0, metavar="HZ",
                         help="PyBullet step rate, a whole multiple of the control rate (default 10000)")


def _add_run_arguments(command: argparse.ArgumentParser, scenarios) -> None:
    command.add_argument("--scenario", required=True, choices=sorted(scenarios))
    add_rate_arguments(command)
    command.add_argument("--duration", type=positive_number, default=None, metavar="S",
                         help="simulated time (default: the scenario's, 10 s)")
    command.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    from fxtsmc_controller.laws import LAW_NAMES
    from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS

    command.add_argument("--law", choices=LAW_NAMES, default=LAW_NAMES[0],
                         help="the control law (default: the paper's, fxtsmc)")
    command.add_argument("--switching", choices=SWITCHING_VARIANTS, default=SWITCHING_VARIANTS[0],
                         help="how fxtsmc samples its switching term (default: explicit, as printed)")
    command.add_argument("--boundary-width", type=positive_number, default=None, metavar="RAD_S",
                         help="φ of --switching boundary_layer (default 0.05)")
    command.add_argument("--inertia-bound", type=_number_list, default=None, metavar="M1,M2,...",
                         help="m̂ per joint of --switching implicit, kg·m² (default: the robot's, robot_gains)")


def _robot(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    import dataclasses

    from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds

    samples = args.samples if args.samples is not None else (200_000 if args.robot == "arm3" else 20_000)
    if samples < 1:
        parser.error(f"--samples must be at least 1, got {samples}")
    if args.robot == "iiwa7":
        return _robot_iiwa7(args, samples)
    bounds = sample_property_bounds(Arm3Model(ARM3), n_samples=samples, seed=args.seed)
    if args.json:
        print(json.dumps({"parameters": dataclasses.asdict(ARM3), "bounds": dataclasses.asdict(bounds)}))
        return 0
    print("arm3: base yaw, shoulder pitch, elbow pitch (fxtsmc_sim/urdf/arm3.urdf)")
    for field in dataclasses.fields(ARM3):
        print(f"  {field.name:16s} {getattr(ARM3, field.name)}")
    print(f"sampled bounds ({bounds.n_samples} states, seed {bounds.seed}; estimates, see Remark 1):")
    print(f"  lambda_h = {bounds.lambda_h:.6f} kg·m²   (Property 1; paper's robot 0.0873)")
    print(f"  lambda_H = {bounds.lambda_H:.6f} kg·m²   (Property 1; paper's robot 4.6129)")
    print(f"  k_c      = {bounds.k_c:.6f} kg·m²   (Property 3)")
    print(f"  k_g      = {bounds.k_g:.6f} N·m     (Property 4)")
    return 0


def _robot_iiwa7(args: argparse.Namespace, samples: int) -> int:
    import dataclasses

    from fxtsmc_robots.robots import IIWA7_ROBOT
    from fxtsmc_robots.urdf_model import sample_urdf_property_bounds

    bounds = sample_urdf_property_bounds(IIWA7_ROBOT, n_samples=samples, seed=args.seed)
    spec = {"urdf_path": str(IIWA7_ROBOT.urdf_path), "joint_names": list(IIWA7_ROBOT.joint_names),
            "damping": list(IIWA7_ROBOT.damping), "effort_limits": list(IIWA7_ROBOT.effort_limits),
            "position_limits": [list(x) for x in IIWA7_ROBOT.position_limits]}
    if args.json:
        print(json.dumps({"parameters": spec, "bounds": dataclasses.asdict(bounds)}))
        return 0
    print("iiwa7: KUKA LBR iiwa, 7 revolute joints (pybullet_data kuka_iiwa/model.urdf)")
    for name, value in spec.items():
        print(f"  {name:16s} {value}")
    print(f"sampled bounds ({bounds.n_samples} states within the joint limits, seed {bounds.seed}; "
          "estimates, see Remark 1):")
    print(f"  lambda_h = {bounds.lambda_h:.6f} kg·m²   (Property 1)")
    print(f"  lambda_H = {bounds.lambda_H:.6f} kg·m²   (Property 1)")
    print(f"  k_c      = {bounds.k_c:.6f} kg·m²   (Property 3)")
    print(f"  k_g      = {bounds.k_g:.6f} N·m     (Property 4)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from fxtsmc_sim.scenarios import SCENARIOS

    parser = argparse.ArgumentParser(prog="fxtsmc", description=__doc__.strip().splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate = commands.add_parser(
        "simulate", help="run a scenario in-process (PyBullet plant, paper's law) and print its metrics",
    )
    _add_run_arguments(simulate, SCENARIOS)
    simulate.add_argument("--continuous", action="store_true",
                          help="integrate the analytic model with the law in every RHS call (no PyBullet, no "
                               "sampling); --control-rate is then the tape's sample grid")
    simulate.add_argument("--solver", choices=("rk45", "rk4"), default="rk45",
                          help="with --continuous: rk45 = Dormand-Prince (Simulink ode45, default) or "
                               "fixed-step rk4 (Simulink ode4)")
    simulate.add_argument("--max-step", type=positive_number, default=1e-4, metavar="S",
                          help="with --continuous: rk45's MaxStep or rk4's step (default 1e-4, the paper's)")
    simulate.add_argument("--rtol", type=positive_number, default=1e-3, metavar="R",
                          help="with --continuous --solver rk45: RelTol (default 1e-3, Simulink's); "
                               "AbsTol is Simulink's auto")
    simulate.add_argument("--zero-crossing", action="store_true",
                          help="with --continuous --solver rk45: Simulink's zero-crossing detection "
                               "on sign(s)")
    simulate.set_defaults(handler=_simulate, parser=simulate)
    bringup = commands.add_parser(
        "bringup", help="run a scenario through the ROS graph (plant, trajectory, controller processes)",
    )
    _add_run_arguments(bringup, SCENARIOS)
    bringup.add_argument("--mode", choices=("lockstep", "free"), default="lockstep",
                         help="plant stepping: lockstep (default, deterministic) or free-running")
    bringup.add_argument("--no-record", action="store_true", help="do not record a bag")
    bringup.add_argument("--output", "-o", type=Path, metavar="DIR",
                         help="bag folder (default bags/<scenario>-<UTC timestamp>)")
    bringup.add_argument("--plots", nargs="?", const="", metavar="DIR",
                         help="after the run, report on the bag and write Figures 1-8 into DIR "
                              "(default <bag>/figures)")
    bringup.set_defaults(handler=_bringup, parser=bringup)
    # Listed for --help only: main() hands their arguments to their own parsers (DELEGATED).
    for name, summary in (
        ("report", "Tables 1-2, peak torques, settling time and figures of a bag"),
        ("compare", "the paper's law and three comparison laws on one scenario, side by side"),
        ("theory", "the paper's bounds (16)-(22) for our arm and gains, with equation numbers"),
        ("sweep", "many in-process runs (gain grid, Monte-Carlo initial errors) on every core or Dask"),
    ):
        commands.add_parser(name, help=summary, add_help=False)
    robot = commands.add_parser("robot", help="a robot's parameters and sampled model bounds (arm3, iiwa7)")
    robot.add_argument("--robot", choices=("arm3", "iiwa7"), default="arm3",
                       help="which robot (default arm3)")
    robot.add_argument("--samples", type=int, default=None,
                       help="sampled states (default 200000 for arm3, 20000 for iiwa7)")
    robot.add_argument("--seed", type=int, default=0)
    robot.add_argument("--json", action="store_true")
    robot.set_defaults(handler=_robot, parser=robot)
    return parser


# Commands with parsers of their own: everything after the command name is theirs.
DELEGATED = {"report": "fxtsmc_tools.report", "compare": "fxtsmc_tools.compare",
             "theory": "fxtsmc_tools.theory_report", "sweep": "fxtsmc_tools.sweep"}


@contextlib.contextmanager
def _stdout_for_python_only():
    """With --json, stdout must hold the JSON alone, but the DDS library logs to file
    descriptor 1 (e.g. Fast DDS's "[RTPS_TRANSPORT_SHM Error]"). Point fd 1 at stderr and give
    Python's sys.stdout a private copy of the real stdout."""
    sys.stdout.flush()
    real_stdout = os.dup(1)
    os.dup2(2, 1)
    saved, sys.stdout = sys.stdout, open(real_stdout, "w", encoding="utf-8", closefd=True)
    try:
        yield
    finally:
        sys.stdout.flush()
        sys.stdout.close()
        sys.stdout = saved


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    with _stdout_for_python_only() if "--json" in argv else contextlib.nullcontext():
        if argv and argv[0] in DELEGATED:
            return _delegate(DELEGATED[argv[0]], argv[1:])
        parser = build_parser()
        args = parser.parse_args(argv)
        return args.handler(args, args.parser)


if __name__ == "__main__":
    sys.exit(main())
