"""`fxtsmc`: the suite's command line.

    fxtsmc simulate --scenario paper68 [--control-rate HZ] [--physics-rate HZ] [--duration S] [--json]
    fxtsmc simulate --scenario paper68 --continuous [--solver rk45|rk4] [--max-step S] [--rtol R]
                    [--zero-crossing] [--json]
    fxtsmc bringup --scenario paper68 [--mode lockstep|free [--real-time-factor F]] [--separate] [--duration S] [--json]
    fxtsmc simulate|bringup --urdf FILE --params gains.yaml [...]   (any URDF robot, instead of --scenario)
    fxtsmc report BAG [--json] [--plots DIR] [--scenario NAME]
    fxtsmc simulate --scenario paper68 [--law NAME] [--switching explicit|boundary_layer|implicit]
    fxtsmc bringup --scenario paper68 [--law NAME] [--switching VARIANT]
    fxtsmc compare --scenario paper68 [--control-rate HZ] [--json] [--plots DIR] [--rate-curve]
    fxtsmc compare --scenario paper68 --delay-study [--jitter FILE [--seed S]] [--json] [--plots DIR]
    fxtsmc sweep --scenario paper68 [--grid NAME=V1,V2 ...] [--monte-carlo N --seed S] --out DIR
    fxtsmc theory [--gains FILE] [--json]
    fxtsmc robot [--robot arm3|iiwa7 | --urdf FILE] [--samples N] [--seed S] [--json]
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

# Exit codes of every fxtsmc command (the README's table); bring-up adds FAILED_NODE_EXIT (3)
# and every command INTERRUPTED_EXIT (130), both in fxtsmc_tools.bringup.
EXIT_FAILURE = 1  # the work failed: a file not written, a solver stalled, out of memory
EXIT_USAGE = 2  # a refused argument, before any work (argparse's own code)

MAX_DURATION_S = 3600.0  # an hour of simulated time: the longest run any command takes
MAX_PHYSICS_STEPS = int(MAX_DURATION_S * 10_000)  # that hour at the paper's physics rate, 10 kHz
MAX_ROBOT_SAMPLES = 5_000_000  # `fxtsmc robot`: about 2.3 GB and 25 s for arm3, 10 min for iiwa7
RHS_EVALS_PER_STEP = {"rk4": 4, "rk45": 6}  # rk4's stages; Dormand-Prince's 7 less the reused one


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def positive_at_most(text: str, maximum: float, rule: str) -> float:
    """A positive finite number no larger than `maximum`; `rule` says the limit in words."""
    value = positive_number(text)
    if value > maximum:
        raise argparse.ArgumentTypeError(f"{rule}, got {text!r}")
    return value


def run_duration(text: str) -> float:
    """An argparse type: simulated seconds, positive, at most MAX_DURATION_S."""
    return positive_at_most(text, MAX_DURATION_S, f"at most {MAX_DURATION_S:g} s, the longest run any command "
                                                  "takes (an hour of simulated time)")


def real_time_factor_argument(text: str) -> float:
    """An argparse type: a free-running plant's real-time factor, in (0, MAX_REAL_TIME_FACTOR]."""
    from fxtsmc_sim.free_running import MAX_REAL_TIME_FACTOR

    return positive_at_most(text, MAX_REAL_TIME_FACTOR,
                            f"a real-time factor is at most {MAX_REAL_TIME_FACTOR:g} (sim s per wall s)")


def whole_number(minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse type: a whole number in [minimum, maximum]; `why` says where the maximum comes from."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"at most {maximum} ({why}), got {text!r}")
        return value
    return parse


def folder_problem(path: Path) -> str | None:
    """Why `path` cannot be, or become, a folder to write into; None if it can. A folder that
    does not exist yet is tried: its first missing ancestor is made and removed again."""
    if path.exists():
        if not path.is_dir():
            return f"{path} exists and is not a directory"
        return None if os.access(path, os.W_OK | os.X_OK) else f"{path} is not writable"
    missing = path.absolute()
    while not missing.parent.exists():
        missing = missing.parent
    try:
        missing.mkdir()
        missing.rmdir()
    except OSError as error:
        where = "" if missing == path.absolute() else f"{missing}: "
        return f"{path} cannot be created: {where}{error.strerror}"
    return None


def output_folder(text: str) -> Path:
    """An argparse type: a folder that exists or can be created, and can be written into."""
    problem = "expected a folder, got an empty string" if not text else folder_problem(Path(text))
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return Path(text)


def _missed_metric_window(duration_s: float, control_rate_hz: float) -> str | None:
    """The error of the metrics (fxtsmc_sim.metrics) on the tape's sample times t_k = k / f,
    k < round(duration · f), tried on the samples at each window's start; None if they cover it."""
    import numpy as np

    from fxtsmc_sim.metrics import RMSE_WINDOW_S, START_WINDOW_S, STEADY_WINDOW_S, MetricsAccumulator

    last = round(duration_s * control_rate_hz) - 1  # the tape's last sample
    if last < 0:
        return "no sample at all"
    windows = (RMSE_WINDOW_S, START_WINDOW_S, STEADY_WINDOW_S)
    # The first sample at or after a window's start is one of these two.
    candidates = {min(math.floor(start * control_rate_hz) + k, last) for start, _ in windows for k in (0, 1)}
    t = np.array(sorted(candidates)) / control_rate_hz
    accumulator, zeros = MetricsAccumulator(1), np.zeros((t.size, 1))
    accumulator.add(t, zeros, zeros, zeros)
    try:
        accumulator.result()
    except ValueError as error:
        return str(error)
    return None


def run_problem(n_joints: int, duration_s: float, control_rate_hz: float, physics_rate_hz: float, *,
                in_process: bool = True) -> str | None:
    """Why a run cannot be made: rates that do not fit, too few or too many steps, or (in
    process) more memory than closed_loop.MEMORY_BUDGET_BYTES; None if it can."""
    from fxtsmc_sim.metrics import STEADY_WINDOW_S
    from fxtsmc_sim.plant import physics_steps_per_control_step

    try:
        physics_steps_per_control_step(control_rate_hz, physics_rate_hz)
    except ValueError as error:
        return str(error)
    if duration_s < STEADY_WINDOW_S[1]:
        return f"--duration must be at least {STEADY_WINDOW_S[1]:g} s to cover the metric windows, got {duration_s:g}"
    if duration_s * physics_rate_hz > MAX_PHYSICS_STEPS:
        return (f"{duration_s:g} s at --physics-rate {physics_rate_hz:g} Hz is {duration_s * physics_rate_hz:.3g} "
                f"physics steps, more than {MAX_PHYSICS_STEPS:.3g} (an hour at the paper's 10 kHz); at this rate "
                f"at most {MAX_PHYSICS_STEPS / physics_rate_hz:.4g} s")
    missed = _missed_metric_window(duration_s, control_rate_hz)
    if missed:
        return (f"--control-rate {control_rate_hz:g} Hz for {duration_s:g} s: {missed}; a faster rate or a "
                f"longer --duration covers it")
    if in_process:
        from fxtsmc_tools.closed_loop import RunTooLarge, check_memory

        try:
            check_memory(n_joints, duration_s, control_rate_hz, physics_rate_hz)
        except RunTooLarge as error:
            return str(error)
    return None


def _resolve_control_rate(args: argparse.Namespace) -> None:
    """--control-rate when not given: RUN_CONTROL_RATE_HZ, or with --continuous the tape's default
    grid (SolverOptions.sample_rate_hz)."""
    if args.control_rate is None:
        if getattr(args, "continuous", False):
            from fxtsmc_tools.continuous import SolverOptions

            args.control_rate = SolverOptions.sample_rate_hz
        else:
            args.control_rate = RUN_CONTROL_RATE_HZ


DESIGN_HINT = "`fxtsmc design --urdf FILE --out gains.yaml` writes one, then pass --params gains.yaml"


def analytic_model_refusal(what_needs: str, robot: str) -> str:
    """The one refusal of what needs a robot's analytic model (H, C, g in closed form);
    `what_needs` says what, with its verb ("--continuous needs")."""
    from fxtsmc_robots.robots import ROBOTS

    having = ", ".join(r.name for r in ROBOTS.values() if r.analytic_model is not None)
    return f"{what_needs} the analytic model, which only {having} has, not {robot}"


def run_scenario(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The scenario of --scenario NAME or --urdf FILE (fxtsmc_sim.robot_source.scenario_of),
    the robot's controller parameters from --params FILE when given (required with --urdf),
    and the file checked (robot_gains.controller_config); argparse's error otherwise."""
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_sim.robot_source import scenario_of

    if args.urdf is not None and args.params is None:
        parser.error(f"--urdf needs --params FILE, the controller's parameters for the robot's joints: {DESIGN_HINT}")
    try:
        scenario = scenario_of(args.scenario, urdf=args.urdf, params_file=args.params)
    except ValueError as error:  # an unusable URDF, or a joint too narrow for scenario_from_urdf
        parser.error(f"--urdf: {error}")
    try:
        controller_config(scenario.robot)
    except (OSError, ValueError) as error:
        path = str(scenario.robot.params_file)
        reason = str(error.strerror if isinstance(error, OSError) and error.strerror else error)
        parser.error(f"--params {reason if reason.startswith(path) else f'{path}: {reason}'}")
    return scenario


def _scenario_and_duration(args: argparse.Namespace, parser: argparse.ArgumentParser, *, in_process: bool = True):
    """The scenario (run_scenario) and horizon of a run, checked by run_problem; argparse's error otherwise."""
    _resolve_control_rate(args)

    scenario = run_scenario(args, parser)
    duration = scenario.duration_s if args.duration is None else args.duration
    problem = run_problem(scenario.robot.n_joints, duration, args.control_rate, args.physics_rate,
                          in_process=in_process)
    if problem:
        parser.error(problem)
    return scenario, duration


def _simulate(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    # Imported here so that `fxtsmc --help` does not load PyBullet.
    from fxtsmc_tools.closed_loop import run_closed_loop
    from fxtsmc_sim.metrics import tape_metrics

    from fxtsmc_tools.tables import metrics_table

    if args.continuous and args.urdf is not None:
        parser.error(analytic_model_refusal("--continuous needs", f"the URDF robot of {args.urdf}"))
    scenario, duration = _scenario_and_duration(args, parser, in_process=not args.continuous)
    if args.continuous and (args.encoder_counts or args.coulomb_friction is not None
                            or args.velocity_estimate != "measured" or args.velocity_filter_hz is not None):
        parser.error("--continuous integrates the analytic model with the exact state; it takes no "
                     "--encoder-counts, --coulomb-friction, --velocity-estimate or --velocity-filter-hz")
    if args.continuous:
        if (args.law, args.switching) != (None, None):
            parser.error("--continuous evaluates the paper's law as printed; it takes no --law or --switching")
        if scenario.robot.analytic_model is None:
            parser.error(analytic_model_refusal("--continuous needs", scenario.robot.name))
        return _simulate_continuous(args, parser, scenario, duration)
    if (args.solver, args.max_step, args.rtol, args.zero_crossing) != ("rk45", 1e-4, 1e-3, False):
        parser.error("--solver, --max-step, --rtol and --zero-crossing need --continuous")
    controller = _controller(args, scenario, parser)
    sensing = sensing_options(args, scenario, parser)
    start = time.perf_counter()
    tape = run_closed_loop(
        scenario=scenario, control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate,
        duration_s=duration, controller=controller, **sensing,
    )
    wall = time.perf_counter() - start
    result = {
        "scenario": scenario.name,
        **robot_facts(args, scenario),
        "control_rate_hz": args.control_rate,
        "physics_rate_hz": args.physics_rate,
        "duration_s": duration,
        "law": args.law,
        "switching": args.switching,
        **sensing,
        **tape_metrics(tape, args.settling_tolerance).as_dict(),
        "settling_tolerance_rad": args.settling_tolerance,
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
    from fxtsmc_tools.closed_loop import RunTooLarge, check_memory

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
        return 1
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


def robot_facts(args: argparse.Namespace, scenario) -> dict:
    """What a run's --json says of its robot: its name, the URDF (None: a built-in scenario's
    robot) and the controller's params file."""
    return {"robot": scenario.robot.name, "urdf": args.urdf, "params_file": str(scenario.robot.params_file)}


def domain_argument(text: str) -> int | str:
    if text == "auto":
        return text
    try:
        domain = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a ROS domain ID (0-232) or auto, got {text!r}") from None
    if not 0 <= domain <= 232:
        raise argparse.ArgumentTypeError(f"a ROS domain ID is 0-232, got {domain}")
    return domain


def free_run_line(result: dict) -> str:
    """What a free-running plant achieved (fxtsmc_sim.free_running's figures), in one line."""
    latency = {name: seconds * 1e3 for name, seconds in result["command_latency_s"].items()}
    return (f"free-running: real time x {result['real_time_factor']:.4f}; late ticks {result['late_ticks']:.2%} "
            f"(latest {result['max_tick_lateness_s'] * 1e3:.2f} ms late); late commands {result['late_commands']:.2%}; "
            f"watchdog trips {result['watchdog_trips']}; command latency p50 {latency['p50']:.3f} ms, "
            f"p99 {latency['p99']:.3f}, p99.9 {latency['p999']:.3f}, max {latency['max']:.3f} ms")


def _join_domain(choice: int | str) -> int:
    """Set ROS_DOMAIN_ID for this process and the nodes it starts; the domain, printed."""
    from fxtsmc_tools.domains import claim_free_domain

    domain = claim_free_domain() if choice == "auto" else choice
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    print(f"fxtsmc bringup: ROS_DOMAIN_ID={domain} (export ROS_DOMAIN_ID={domain} to join it)",
          file=sys.stderr, flush=True)
    return domain


def _bringup(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from fxtsmc_tools.bringup import BringupPlan, default_bag_dir, process_started_at, run_bringup
    from fxtsmc_tools.tables import metrics_table

    scenario, duration = _scenario_and_duration(args, parser, in_process=False)  # the graph holds no tape
    bag_dir = None if args.no_record else (args.output or default_bag_dir(scenario.name))
    if bag_dir is not None and bag_dir.exists():
        parser.error(f"--output {bag_dir} exists already; rosbag2 does not overwrite a bag")
    for option, folder in (("--output", bag_dir), ("--plots", args.plots and Path(args.plots))):
        problem = folder and folder_problem(folder)  # before the graph starts, not after the run
        if problem:
            parser.error(f"{option}: {problem}")
    if any(getattr(args, name) is not None for name in ("boundary_width", "inertia_bound", "integral_gain")):
        parser.error("--boundary-width, --inertia-bound and --integral-gain are for simulate; through the graph, "
                     "set the controller's parameters (ros2 param set /fxtsmc_controller boundary_width ...)")
    # A law the robot cannot run is refused here, not in the node; --law and --switching resolved.
    _controller(args, scenario, parser)
    if args.real_time_factor is not None and args.mode != "free":
        parser.error("--real-time-factor paces a free-running plant; add --mode free (lockstep runs as fast "
                     "as the graph answers)")
    sensing = sensing_options(args, scenario, parser)
    plan = BringupPlan(scenario=scenario.name, mode=args.mode, duration_s=duration,
                       control_rate_hz=args.control_rate, physics_rate_hz=args.physics_rate, bag_dir=bag_dir,
                       law=args.law, switching=args.switching, composed=not args.separate,
                       real_time_factor=args.real_time_factor or 1.0,
                       urdf=None if args.urdf is None else Path(args.urdf),
                       params_file=None if args.params is None else Path(args.params),
                       encoder_counts_per_rev=sensing["encoder_counts_per_rev"],
                       coulomb_friction=tuple(sensing["coulomb_friction"]),
                       velocity_filter_hz=sensing["velocity_filter_hz"],
                       settling_tolerance_rad=args.settling_tolerance)
    if args.domain is not None:
        try:
            _join_domain(args.domain)
        except RuntimeError as error:
            print(f"fxtsmc bringup: {error}", file=sys.stderr)
            return 1
    code, result = run_bringup(plan, started_at=process_started_at())  # start-up counts the interpreter's
    result.update(sensing)  # what the plant and controller were told, as simulate's --json says it
    if code == 0 and bag_dir is not None and args.plots is not None:
        from fxtsmc_tools.report import ReportError, analyse_bag

        try:
            report = analyse_bag(str(bag_dir), Path(args.plots) if args.plots else bag_dir / "figures",
                                 args.settling_tolerance)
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
    print(f"wall time {result['wall_time_s']:.2f} s in all (start-up {result['startup_s']:.2f} s; the run "
          f"{result['run_wall_time_s']:.2f} s, {result['steps_per_s']:.0f} physics steps/s)")
    if "real_time_factor" in result:
        print(free_run_line(result))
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
    """The law of --law and --switching, each the params file's (law, switching) when not given."""
    from fxtsmc_controller.laws import PAPER_LAW
    from fxtsmc_controller.robot_gains import controller_config
    from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS

    in_file = controller_config(scenario.robot).parameters
    args.law = args.law or in_file.get("law", PAPER_LAW)
    args.switching = args.switching or in_file.get("switching", SWITCHING_VARIANTS[0])
    try:
        return law_for_scenario(args.law, scenario, _switching(args, scenario, parser))
    except ValueError as error:
        parser.error(str(error))


def _switching(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser):
    """The Switching of --switching/--boundary-width/--inertia-bound/--integral-gain at
    1/--control-rate (the robot's params file's by default)."""
    from fxtsmc_controller.robot_gains import controller_config

    config = controller_config(scenario.robot)
    try:
        switching = config.switching(1.0 / args.control_rate, variant=args.switching, inertia_bound=args.inertia_bound,
                                     boundary_width=args.boundary_width, integral_gain=args.integral_gain)
        switching.sampler(scenario.robot.n_joints)  # its checks against the robot, before the run
    except ValueError as error:
        parser.error(str(error))
    return switching


def sensing_options(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser) -> dict:
    """run_closed_loop's sensing keywords from --encoder-counts, --coulomb-friction, --velocity-estimate
    and --velocity-filter-hz (docs/sensing.md), each checked by the module that uses it; argparse's
    error otherwise. coulomb_friction: one value per joint."""
    from fxtsmc_controller.velocity_estimate import DEFAULT_VELOCITY_FILTER_HZ, velocity_filter_problem
    from fxtsmc_sim.plant import coulomb_friction_per_joint

    try:
        friction = coulomb_friction_per_joint(args.coulomb_friction, scenario.robot.n_joints)
    except ValueError as error:
        parser.error(f"--{error}".replace("coulomb_friction", "coulomb-friction", 1))
    cutoff = None
    if args.velocity_estimate == "filtered_difference":
        cutoff = DEFAULT_VELOCITY_FILTER_HZ if args.velocity_filter_hz is None else args.velocity_filter_hz
        if velocity_filter_problem(cutoff, 1.0 / args.control_rate):
            parser.error(f"--velocity-filter-hz must be below the Nyquist frequency of --control-rate "
                         f"{args.control_rate:g} Hz ({0.5 * args.control_rate:g} Hz), got {cutoff:g}")
    elif args.velocity_filter_hz is not None:
        parser.error("--velocity-filter-hz goes with --velocity-estimate filtered_difference")
    return {"encoder_counts_per_rev": args.encoder_counts, "coulomb_friction": friction.tolist(),
            "velocity_filter_hz": cutoff}


def add_sensing_arguments(command: argparse.ArgumentParser) -> None:
    """--encoder-counts, --coulomb-friction, --velocity-estimate, --velocity-filter-hz (sensing_options)."""
    from fxtsmc_controller.velocity_estimate import DEFAULT_VELOCITY_FILTER_HZ, VELOCITY_SOURCES

    command.add_argument("--encoder-counts", type=whole_number(0), default=0, metavar="N",
                         help="the plant quantises q as an encoder of N counts per revolution (2^20 = 1048576: "
                              "6.0e-6 rad); default 0, exact")
    command.add_argument("--coulomb-friction", type=_non_negative_list, default=None, metavar="F1,F2,...",
                         help="Coulomb friction of the joints, N·m: one value for every joint or one per joint "
                              "(default none)")
    command.add_argument("--velocity-estimate", choices=VELOCITY_SOURCES, default=VELOCITY_SOURCES[0],
                         help="the controller's q̇: measured (the plant's) or filtered_difference (from the "
                              "positions; default measured)")
    command.add_argument("--velocity-filter-hz", type=positive_number, default=None, metavar="F",
                         help=f"with --velocity-estimate filtered_difference: the low-pass cutoff, below half "
                              f"the control rate (default {DEFAULT_VELOCITY_FILTER_HZ:g})")


def _non_negative_list(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers >= 0, got {text!r}")
    return values


def _number_list(text: str) -> tuple[float, ...]:
    try:
        return tuple(positive_number(part) for part in text.split(","))
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}") from error


RUN_CONTROL_RATE_HZ = 1000.0  # simulate's and bringup's default control rate: what `make demo` runs


def add_rate_arguments(command: argparse.ArgumentParser, control_rate_hz: float = 10000.0) -> None:
    """--control-rate (default `control_rate_hz`) and --physics-rate (default 10 kHz), as every
    run command takes them."""
    command.add_argument("--control-rate", type=positive_number, default=control_rate_hz, metavar="HZ",
                         help=f"law sampling rate; the torque is held in between (default {control_rate_hz:g})")
    command.add_argument("--physics-rate", type=positive_number, default=10000.0, metavar="HZ",
                         help="PyBullet step rate, a whole multiple of the control rate (default 10000); "
                              f"a run takes at most {MAX_PHYSICS_STEPS:.3g} physics steps")


def add_settling_tolerance_argument(command: argparse.ArgumentParser) -> None:
    """--settling-tolerance RAD: the band the settling time is measured against."""
    from fxtsmc_sim.metrics import SETTLING_TOLERANCE_RAD

    command.add_argument("--settling-tolerance", type=positive_number, default=SETTLING_TOLERANCE_RAD, metavar="RAD",
                         help=f"settling: every |e_i| below this from then on (default {SETTLING_TOLERANCE_RAD:g}; "
                              "`fxtsmc design` states the one its gains are for)")


def add_duration_argument(command: argparse.ArgumentParser, what: str = "simulated time") -> None:
    """--duration S, with the limits of run_problem in its help."""
    command.add_argument("--duration", type=run_duration, default=None, metavar="S",
                         help=f"{what} (default: the scenario's, 10 s); at most {MAX_DURATION_S:g} s, "
                              f"{MAX_PHYSICS_STEPS:.3g} physics steps and, in process, what fits the memory budget")


def add_robot_arguments(command: argparse.ArgumentParser, scenarios) -> None:
    """--scenario NAME or --urdf FILE (exactly one), and --params FILE (run_scenario reads them)."""
    robot = command.add_mutually_exclusive_group(required=True)
    robot.add_argument("--scenario", choices=sorted(scenarios), help="a built-in scenario (fxtsmc_sim.scenarios)")
    robot.add_argument("--urdf", metavar="FILE",
                       help="any fixed-base URDF instead: its revolute joints controlled, prismatic ones held, "
                            "the scenario by scenario_from_urdf's rule (q_d mid-range, e(0) = ±10°); needs --params")
    command.add_argument("--params", metavar="FILE",
                         help="the controller's params file (gains, torque_limit, inertia_bound, law, switching); "
                              "required with --urdf (fxtsmc design writes one), else it replaces the robot's "
                              "default file")


def _add_run_arguments(command: argparse.ArgumentParser, scenarios) -> None:
    add_robot_arguments(command, scenarios)
    add_rate_arguments(command, control_rate_hz=RUN_CONTROL_RATE_HZ)  # one default for both: the same tables
    command.set_defaults(control_rate=None)  # resolved by _resolve_control_rate (--continuous has its own)
    add_duration_argument(command)
    command.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    add_settling_tolerance_argument(command)
    from fxtsmc_controller.laws import LAW_NAMES
    from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS

    command.add_argument("--law", choices=LAW_NAMES, default=None,
                         help="the control law (default: the params file's law, else the paper's, fxtsmc)")
    command.add_argument("--switching", choices=SWITCHING_VARIANTS, default=None,
                         help="how fxtsmc samples its switching term (default: the params file's, else "
                              "explicit, as printed)")
    command.add_argument("--boundary-width", type=positive_number, default=None, metavar="RAD_S",
                         help="φ of --switching boundary_layer (default: the params file's, else 0.05)")
    command.add_argument("--inertia-bound", type=_number_list, default=None, metavar="M1,M2,...",
                         help="m̂ per joint of --switching implicit, kg·m² (default: the robot's, robot_gains)")
    command.add_argument("--integral-gain", type=_number_list, default=None, metavar="A1,A2,...",
                         help="α per joint of --switching implicit_integral, in (0, 1) (default: the robot's, "
                              "docs/integral.md)")
    add_sensing_arguments(command)


def _robot(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    import dataclasses

    from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds

    samples = args.samples if args.samples is not None else (200_000 if args.robot == "arm3" else 20_000)
    if args.urdf is not None:
        from fxtsmc_robots.urdf_robot import UnusableUrdf, robot_from_urdf

        try:
            row = robot_from_urdf(args.urdf)
        except UnusableUrdf as error:
            parser.error(str(error))
        return _robot_from_urdf(args, row, samples, f"{row.name}: {row.n_joints} controlled joints ({args.urdf})")
    if args.robot == "iiwa7":
        from fxtsmc_robots.robots import IIWA7_ROBOT

        return _robot_from_urdf(args, IIWA7_ROBOT, samples,
                                "iiwa7: KUKA LBR iiwa, 7 revolute joints (pybullet_data kuka_iiwa/model.urdf)")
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


def _robot_from_urdf(args: argparse.Namespace, robot, samples: int, title: str) -> int:
    """The row of a robot the plant loads from its URDF, and its model bounds sampled through
    PyBullet (urdf_model.sample_urdf_property_bounds)."""
    import dataclasses

    from fxtsmc_robots.urdf_model import sample_urdf_property_bounds

    bounds = sample_urdf_property_bounds(robot, n_samples=samples, seed=args.seed)
    spec = {"urdf_path": str(robot.urdf_path), "joint_names": list(robot.joint_names),
            "damping": list(robot.damping), "effort_limits": list(robot.effort_limits),
            "position_limits": [list(x) for x in robot.position_limits], "held_joints": list(robot.held_joints)}
    if args.json:
        print(json.dumps({"parameters": spec, "bounds": dataclasses.asdict(bounds)}))
        return 0
    print(title)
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
                               "sampling); --control-rate is then the tape's sample grid (default 10000)")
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
        "bringup", help="run a scenario through the ROS graph (plant, trajectory and controller nodes)",
    )
    _add_run_arguments(bringup, SCENARIOS)
    bringup.add_argument("--mode", choices=("lockstep", "free"), default="lockstep",
                         help="plant stepping: lockstep (default, deterministic) or free-running")
    from fxtsmc_sim.free_running import MAX_REAL_TIME_FACTOR

    bringup.add_argument("--real-time-factor", type=real_time_factor_argument, default=None, metavar="F",
                         help="with --mode free: sim seconds per wall second (default 1; at most "
                              f"{MAX_REAL_TIME_FACTOR:g})")
    bringup.add_argument("--domain", type=domain_argument, metavar="ID|auto",
                         help="the ROS_DOMAIN_ID to run in (default: the environment's); auto: one no "
                              "participant on this host uses, printed so that ros2 commands can join it")
    bringup.add_argument("--separate", action="store_true",
                         help="each node in a process of its own (default: the three composed in one "
                              "process, fxtsmc_tools.graph; either way three nodes, the same topics)")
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
        ("design", "gains for any URDF from its sampled bounds (docs/design.md), checked in process"),
    ):
        commands.add_parser(name, help=summary, add_help=False)
    robot = commands.add_parser("robot", help="a robot's parameters and sampled model bounds (arm3, iiwa7)")
    robot.add_argument("--robot", choices=("arm3", "iiwa7"), default="arm3",
                       help="which robot (default arm3)")
    robot.add_argument("--samples", type=whole_number(1, MAX_ROBOT_SAMPLES, "about 2.3 GB of memory for arm3"),
                       default=None, help=f"sampled states (default 200000 for arm3, 20000 for iiwa7; "
                                          f"at most {MAX_ROBOT_SAMPLES})")
    robot.add_argument("--urdf", metavar="FILE",
                       help="any fixed-base URDF instead: its revolute joints controlled, prismatic ones held "
                            "(fxtsmc_robots.urdf_robot); a URDF it cannot use is refused with the reason")
    robot.add_argument("--seed", type=whole_number(0), default=0)
    robot.add_argument("--json", action="store_true")
    robot.set_defaults(handler=_robot, parser=robot)
    return parser


# Commands with parsers of their own: everything after the command name is theirs.
DELEGATED = {"report": "fxtsmc_tools.report", "compare": "fxtsmc_tools.compare",
             "theory": "fxtsmc_tools.theory_report", "sweep": "fxtsmc_tools.sweep", "design": "fxtsmc_tools.design"}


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
    prog = " ".join(["fxtsmc", *argv[:1]])
    try:
        with _stdout_for_python_only() if "--json" in argv else contextlib.nullcontext():
            if argv and argv[0] in DELEGATED:
                code = _delegate(DELEGATED[argv[0]], argv[1:])
            else:
                parser = build_parser()
                args = parser.parse_args(argv)
                code = args.handler(args, args.parser)
            sys.stdout.flush()  # a reader that has gone shows here, not at exit
        return code
    # What any command may meet, as one line on stderr and an exit code (the README's table).
    except KeyboardInterrupt:
        from fxtsmc_tools.bringup import INTERRUPTED_EXIT

        print(f"{prog}: interrupted", file=sys.stderr)
        return INTERRUPTED_EXIT
    except BrokenPipeError:  # the reader has gone (`| head`): nothing to say, nowhere to say it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_FAILURE
    except OSError as error:  # a file or folder that cannot be read or written
        where = f"{error.filename}: " if error.filename else ""
        print(f"{prog}: error: {where}{error.strerror or error}", file=sys.stderr)
        return EXIT_FAILURE
    except MemoryError as error:
        print(f"{prog}: error: out of memory: {error}", file=sys.stderr)
        return EXIT_FAILURE
    except ValueError as error:  # a run too large for memory, from a command that did not check first
        closed_loop = sys.modules.get("fxtsmc_tools.closed_loop")
        if closed_loop is None or not isinstance(error, closed_loop.RunTooLarge):
            raise
        print(f"{prog}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
