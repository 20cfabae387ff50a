"""`fxtsmc bringup`: a scenario through the ROS graph (fxtsmc_bringup), recorded, with the metrics of
`fxtsmc simulate` and, with --plots, the report of its bag."""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

from fxtsmc_bringup.bringup import Outcome, process_started_at, run_bringup
from fxtsmc_bringup.domains import claim_free_domain
from fxtsmc_bringup.plan import BringupPlan, default_bag_dir
from fxtsmc_bringup.view_model import DEFAULT_PORT, port_in_use
from fxtsmc_sim.free_running import MAX_REAL_TIME_FACTOR
from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_studies.tables import metrics_table
from fxtsmc_tools.arguments import (
    COMMANDS,
    EXIT_DONE,
    EXIT_FAILURE,
    EXIT_GRAPH_FAILED,
    EXIT_INTERRUPTED,
    EXIT_PROTECTIVE_STOP,
    domain_argument,
    folder_problem,
    whole_number,
)
from fxtsmc_tools.run_options import (
    add_run_arguments,
    controller_of,
    real_time_factor_argument,
    scenario_and_duration,
    sensing_options,
)

HELP = COMMANDS["bringup"]
VIEW_STOP_S = 10.0  # wall: the longest wait for the view to stop after the run
EXIT_OF = {Outcome.DONE: EXIT_DONE, Outcome.GRAPH_FAILED: EXIT_GRAPH_FAILED,
           Outcome.PROTECTIVE_STOP: EXIT_PROTECTIVE_STOP, Outcome.INTERRUPTED: EXIT_INTERRUPTED}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc bringup", description=HELP)
    add_run_arguments(parser, SCENARIOS)
    parser.add_argument("--mode", choices=("lockstep", "free"), default="lockstep",
                        help="plant stepping: lockstep (default, deterministic) or free-running")
    parser.add_argument("--real-time-factor", type=real_time_factor_argument, default=None, metavar="F",
                        help="with --mode free: sim seconds per wall second (default 1; at most "
                             f"{MAX_REAL_TIME_FACTOR:g})")
    parser.add_argument("--domain", type=domain_argument, metavar="ID|auto",
                        help="the ROS_DOMAIN_ID to run in (default: the environment's); auto: one no "
                             "participant on this host uses, printed so that ros2 commands can join it")
    parser.add_argument("--separate", action="store_true",
                        help="each node in a process of its own (default: the three composed in one "
                             "process, fxtsmc_bringup.graph; either way three nodes, the same topics)")
    parser.add_argument("--no-record", action="store_true", help="do not record a bag")
    parser.add_argument("--output", "-o", type=Path, metavar="DIR",
                        help="bag folder (default bags/<scenario>-<UTC timestamp>)")
    parser.add_argument("--view", nargs="?", type=whole_number(1, 65535, "a TCP port"), const=DEFAULT_PORT,
                        metavar="PORT", help=f"the live view beside the graph (fxtsmc view, docs/view.md), on "
                        f"127.0.0.1:PORT (default {DEFAULT_PORT})")
    parser.add_argument("--plots", nargs="?", const="", metavar="DIR",
                        help="after the run, report on the bag and write Figures 1-8 into DIR "
                             "(default <bag>/figures)")
    return parser


def free_run_line(result: dict) -> str:
    """What a free-running plant achieved (fxtsmc_sim.free_running's figures), in one line."""
    latency = {name: seconds * 1e3 for name, seconds in result["command_latency_s"].items()}
    return (f"free-running: real time x {result['real_time_factor']:.4f}; late ticks {result['late_ticks']:.2%} "
            f"(latest {result['max_tick_lateness_s'] * 1e3:.2f} ms late); late commands {result['late_commands']:.2%}; "
            f"watchdog trips {result['watchdog_trips']}; command latency p50 {latency['p50']:.3f} ms, "
            f"p99 {latency['p99']:.3f}, p99.9 {latency['p999']:.3f}, max {latency['max']:.3f} ms")


def join_domain(choice: int | str) -> int:
    """Set ROS_DOMAIN_ID for this process and the nodes it starts; the domain, printed."""
    domain = claim_free_domain() if choice == "auto" else choice
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    print(f"fxtsmc bringup: ROS_DOMAIN_ID={domain} (export ROS_DOMAIN_ID={domain} to join it)",
          file=sys.stderr, flush=True)
    return domain


def start_view(port: int) -> subprocess.Popen:
    """The view node (fxtsmc_bringup.view_node) in this process's domain, its URL printed by it."""
    return subprocess.Popen([sys.executable, "-m", "fxtsmc_bringup.view_node", "--ros-args", "-p", f"port:={port}"],
                            stdout=sys.stderr)


def stop_view(view: subprocess.Popen) -> None:
    view.send_signal(signal.SIGINT)
    try:
        view.wait(timeout=VIEW_STOP_S)
    except subprocess.TimeoutExpired:
        view.kill()
        view.wait()


def bringup_plan(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """(the BringupPlan of `fxtsmc bringup ARGS`, its scenario, its duration, the sensing options),
    every option resolved and checked (argparse's error otherwise); nothing started."""
    scenario, duration = scenario_and_duration(args, parser, in_process=False)  # the graph holds no tape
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
    controller_of(args, scenario, parser)
    if args.real_time_factor is not None and args.mode != "free":
        parser.error("--real-time-factor paces a free-running plant; add --mode free (lockstep runs as fast "
                     "as the graph answers)")
    sensing = sensing_options(args, scenario, parser)
    if args.view is not None and port_in_use(args.view):
        parser.error(f"--view: port {args.view} on 127.0.0.1 is in use")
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
    return plan, scenario, duration, sensing


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    plan, scenario, duration, sensing = bringup_plan(args, parser)
    bag_dir = plan.bag_dir
    if args.domain is not None:
        try:
            join_domain(args.domain)
        except RuntimeError as error:
            print(f"fxtsmc bringup: {error}", file=sys.stderr)
            return EXIT_FAILURE
    view = start_view(args.view) if args.view is not None else None
    try:
        outcome = run_bringup(plan, started_at=process_started_at())  # start-up counts the interpreter's
    finally:
        if view is not None:
            stop_view(view)
    result = {**outcome.facts, **sensing}  # what the plant and controller were told, as simulate's --json says it
    if outcome.outcome is Outcome.DONE and bag_dir is not None and args.plots is not None:
        from fxtsmc_tools.report import ReportError, analyse_bag  # matplotlib (1.4 s here): with --plots only

        try:
            report = analyse_bag(str(bag_dir), Path(args.plots) if args.plots else bag_dir / "figures",
                                 args.settling_tolerance)
        except ReportError as error:
            print(f"fxtsmc bringup: the report of {bag_dir} failed: {error}", file=sys.stderr)
            return EXIT_FAILURE
        result["figures"] = report["figures"]
        keys = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
                "settling_time_s")
        result["report_matches_live"] = all(report[k] == result[k] for k in keys)
    if outcome.outcome is not Outcome.DONE:
        stopped = "; every process it started is stopped" if "exit_codes" in result else ""
        print(f"fxtsmc bringup: {result.get('error', 'failed')}{stopped}", file=sys.stderr)
        if args.json:
            print(json.dumps(result))
        return EXIT_OF[outcome.outcome]
    if args.json:
        print(json.dumps(result))
        return EXIT_DONE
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
    return EXIT_DONE
