"""The options of the commands that run a scenario (simulate, bringup, compare, sweep, design,
theory) and their resolution: the robot and scenario, the horizon checked against the limits, the
law and its sampling, the sensing. Each resolution ends in argparse's error, one line and exit 2,
when an option cannot be honoured.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from fxtsmc_controller.laws import LAW_NAMES, PAPER_LAW, law_for_robot
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS
from fxtsmc_controller.velocity_estimate import DEFAULT_VELOCITY_FILTER_HZ, VELOCITY_SOURCES, velocity_filter_problem
from fxtsmc_robots.robots import ROBOTS
from fxtsmc_sim.free_running import MAX_REAL_TIME_FACTOR
from fxtsmc_sim.metrics import (
    RMSE_WINDOW_S,
    SETTLING_TOLERANCE_RAD,
    START_WINDOW_S,
    STEADY_WINDOW_S,
    MetricsAccumulator,
)
from fxtsmc_sim.plant import coulomb_friction_per_joint, physics_steps_per_control_step
from fxtsmc_sim.robot_source import scenario_of
from fxtsmc_sim.scenarios import DEFAULT_CONTROL_RATE_HZ, DEFAULT_PHYSICS_RATE_HZ
from fxtsmc_studies.closed_loop import RunTooLarge, check_memory
from fxtsmc_tools.arguments import (
    MAX_DURATION_S,
    MAX_PHYSICS_STEPS,
    non_negative_list,
    positive_at_most,
    positive_list,
    positive_number,
    run_duration,
    whole_number,
)

DESIGN_HINT = "`fxtsmc design --urdf FILE --out gains.yaml` writes one, then pass --params gains.yaml"


def real_time_factor_argument(text: str) -> float:
    """An argparse type: a free-running plant's real-time factor, in (0, MAX_REAL_TIME_FACTOR]."""
    return positive_at_most(text, MAX_REAL_TIME_FACTOR,
                            f"a real-time factor is at most {MAX_REAL_TIME_FACTOR:g} (sim s per wall s)")


def add_rate_arguments(command: argparse.ArgumentParser, control_rate_hz: float = 10000.0) -> None:
    """--control-rate (default `control_rate_hz`) and --physics-rate (default 10 kHz), as every
    run command takes them."""
    command.add_argument("--control-rate", type=positive_number, default=control_rate_hz, metavar="HZ",
                         help=f"law sampling rate; the torque is held in between (default {control_rate_hz:g})")
    command.add_argument("--physics-rate", type=positive_number, default=DEFAULT_PHYSICS_RATE_HZ, metavar="HZ",
                         help="PyBullet step rate, a whole multiple of the control rate "
                              f"(default {DEFAULT_PHYSICS_RATE_HZ:g}); "
                              f"a run takes at most {MAX_PHYSICS_STEPS:.3g} physics steps")


def add_duration_argument(command: argparse.ArgumentParser, what: str = "simulated time") -> None:
    """--duration S, with the limits of run_problem in its help."""
    command.add_argument("--duration", type=run_duration, default=None, metavar="S",
                         help=f"{what} (default: the scenario's, 10 s); at most {MAX_DURATION_S:g} s, "
                              f"{MAX_PHYSICS_STEPS:.3g} physics steps and, in process, what fits the memory budget")


def add_settling_tolerance_argument(command: argparse.ArgumentParser) -> None:
    """--settling-tolerance RAD: the band the settling time is measured against."""
    command.add_argument("--settling-tolerance", type=positive_number, default=SETTLING_TOLERANCE_RAD, metavar="RAD",
                         help=f"settling: every |e_i| below this from then on (default {SETTLING_TOLERANCE_RAD:g}; "
                              "`fxtsmc design` states the one its gains are for)")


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


def add_sensing_arguments(command: argparse.ArgumentParser) -> None:
    """--encoder-counts, --coulomb-friction, --velocity-estimate, --velocity-filter-hz (sensing_options)."""
    command.add_argument("--encoder-counts", type=whole_number(0), default=0, metavar="N",
                         help="the plant quantises q as an encoder of N counts per revolution (2^20 = 1048576: "
                              "6.0e-6 rad); default 0, exact")
    command.add_argument("--coulomb-friction", type=non_negative_list, default=None, metavar="F1,F2,...",
                         help="Coulomb friction of the joints, N·m: one value for every joint or one per joint "
                              "(default none)")
    command.add_argument("--velocity-estimate", choices=VELOCITY_SOURCES, default=VELOCITY_SOURCES[0],
                         help="the controller's q̇: measured (the plant's) or filtered_difference (from the "
                              "positions; default measured)")
    command.add_argument("--velocity-filter-hz", type=positive_number, default=None, metavar="F",
                         help=f"with --velocity-estimate filtered_difference: the low-pass cutoff, below half "
                              f"the control rate (default {DEFAULT_VELOCITY_FILTER_HZ:g})")


def add_run_arguments(command: argparse.ArgumentParser, scenarios) -> None:
    """The options of simulate and bringup: robot, rates, horizon, --json, settling, law, sampling, sensing."""
    add_robot_arguments(command, scenarios)
    add_rate_arguments(command, control_rate_hz=DEFAULT_CONTROL_RATE_HZ)  # one default for both: the same tables
    command.set_defaults(control_rate=None)  # resolved by resolve_control_rate (--continuous has its own)
    add_duration_argument(command)
    command.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    add_settling_tolerance_argument(command)
    command.add_argument("--law", choices=LAW_NAMES, default=None,
                         help="the control law (default: the params file's law, else the paper's, fxtsmc)")
    command.add_argument("--switching", choices=SWITCHING_VARIANTS, default=None,
                         help="how fxtsmc samples its switching term (default: the params file's, else "
                              "explicit, as printed)")
    command.add_argument("--boundary-width", type=positive_number, default=None, metavar="RAD_S",
                         help="φ of --switching boundary_layer (default: the params file's, else 0.05)")
    command.add_argument("--inertia-bound", type=positive_list, default=None, metavar="M1,M2,...",
                         help="m̂ per joint of --switching implicit, kg·m² (default: the robot's, robot_gains)")
    command.add_argument("--integral-gain", type=positive_list, default=None, metavar="A1,A2,...",
                         help="α per joint of --switching implicit_integral, in (0, 1) (default: the robot's, "
                              "docs/integral.md)")
    add_sensing_arguments(command)


def _missed_metric_window(duration_s: float, control_rate_hz: float) -> str | None:
    """The error of the metrics (fxtsmc_sim.metrics) on the tape's sample times t_k = k / f,
    k < round(duration · f), tried on the samples at each window's start; None if they cover it."""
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
        try:
            check_memory(n_joints, duration_s, control_rate_hz, physics_rate_hz)
        except RunTooLarge as error:
            return str(error)
    return None


def resolve_control_rate(args: argparse.Namespace, default_hz: float = DEFAULT_CONTROL_RATE_HZ) -> None:
    """--control-rate when not given: `default_hz` (simulate --continuous gives its tape's grid)."""
    if args.control_rate is None:
        args.control_rate = default_hz


def analytic_model_refusal(what_needs: str, robot: str) -> str:
    """The one refusal of what needs a robot's analytic model (H, C, g in closed form);
    `what_needs` says what, with its verb ("--continuous needs")."""
    having = ", ".join(r.name for r in ROBOTS.values() if r.analytic_model is not None)
    return f"{what_needs} the analytic model, which only {having} has, not {robot}"


def run_scenario(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The scenario of --scenario NAME or --urdf FILE (fxtsmc_sim.robot_source.scenario_of),
    the robot's controller parameters from --params FILE when given (required with --urdf),
    and the file checked (robot_gains.controller_config); argparse's error otherwise."""
    if args.urdf is not None and args.params is None:
        parser.error(f"--urdf needs --params FILE, the controller's parameters for the robot's joints: {DESIGN_HINT}")
    try:
        scenario = scenario_of(args.scenario, urdf=args.urdf, params_file=args.params,
                               repair_inertia=getattr(args, "repair_inertia", False))
    except ValueError as error:  # an unusable URDF, or a joint too narrow for scenario_from_urdf
        parser.error(f"--urdf: {error}")
    try:
        controller_config(scenario.robot)
    except (OSError, ValueError) as error:
        path = str(scenario.robot.params_file)
        reason = str(error.strerror if isinstance(error, OSError) and error.strerror else error)
        parser.error(f"--params {reason if reason.startswith(path) else f'{path}: {reason}'}")
    return scenario


def scenario_and_duration(args: argparse.Namespace, parser: argparse.ArgumentParser, *, in_process: bool = True,
                          control_rate_hz: float = DEFAULT_CONTROL_RATE_HZ):
    """The scenario (run_scenario) and horizon of a run, checked by run_problem, --control-rate
    `control_rate_hz` when not given; argparse's error otherwise."""
    resolve_control_rate(args, control_rate_hz)
    scenario = run_scenario(args, parser)
    duration = scenario.duration_s if args.duration is None else args.duration
    problem = run_problem(scenario.robot.n_joints, duration, args.control_rate, args.physics_rate,
                          in_process=in_process)
    if problem:
        parser.error(problem)
    return scenario, duration


def robot_facts(args: argparse.Namespace, scenario) -> dict:
    """What a run's --json says of its robot: its name, the URDF (None: a built-in scenario's
    robot) and the controller's params file."""
    return {"robot": scenario.robot.name, "urdf": args.urdf, "params_file": str(scenario.robot.params_file)}


def switching_of(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser):
    """The Switching of --switching/--boundary-width/--inertia-bound/--integral-gain at
    1/--control-rate (the robot's params file's by default)."""
    config = controller_config(scenario.robot)
    try:
        switching = config.switching(1.0 / args.control_rate, variant=args.switching, inertia_bound=args.inertia_bound,
                                     boundary_width=args.boundary_width, integral_gain=args.integral_gain)
        switching.sampler(scenario.robot.n_joints)  # its checks against the robot, before the run
    except ValueError as error:
        parser.error(str(error))
    return switching


def controller_of(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser):
    """The law of --law and --switching, each the params file's (law, switching) when not given
    (and written back into `args`)."""
    in_file = controller_config(scenario.robot).parameters
    args.law = args.law or in_file.get("law", PAPER_LAW)
    args.switching = args.switching or in_file.get("switching", SWITCHING_VARIANTS[0])
    try:
        return law_for_robot(scenario.robot, args.law, switching=switching_of(args, scenario, parser))
    except ValueError as error:
        parser.error(str(error))


def sensing_options(args: argparse.Namespace, scenario, parser: argparse.ArgumentParser) -> dict:
    """run_closed_loop's sensing keywords from --encoder-counts, --coulomb-friction, --velocity-estimate
    and --velocity-filter-hz (docs/sensing.md), each checked by the module that uses it; argparse's
    error otherwise. coulomb_friction: one value per joint."""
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
