"""`fxtsmc sweep`: many in-process runs of one scenario (a gain grid, a Monte-Carlo set of initial
errors and perturbations, or both) on every core or a Dask cluster; one table of metrics
(fxtsmc_studies.sweep)."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_studies import sweep
from fxtsmc_studies.sweep import (
    EXECUTORS,
    MAX_RUNS,
    SweepError,
    SweepSettings,
    build_sweep,
    parse_grid,
    run_dask,
    run_local,
    summarize,
    table_csv,
    write_summary_figure,
)
from fxtsmc_tools.arguments import COMMANDS, EXIT_FAILURE, output_folder, positive_number, whole_number
from fxtsmc_tools.run_options import (
    add_duration_argument,
    add_rate_arguments,
    add_robot_arguments,
    scenario_and_duration,
)

HELP = COMMANDS["sweep"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc sweep",
                                     description="many in-process runs of one scenario, one table of metrics",
                                     formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="\n".join(sweep.__doc__.strip().splitlines()[2:6]))
    add_robot_arguments(parser, SCENARIOS)  # the scenario (or URDF) of every run: reference, τ_p, initial state
    parser.add_argument("--grid", action="append", default=[], metavar="GAIN=V1,V2,...",
                        help="gain values to sweep (a number fills every entry, a:b:c is per joint); "
                             "repeat for a product grid")
    parser.add_argument("--monte-carlo", type=whole_number(1, MAX_RUNS, "runs of one sweep"), metavar="N",
                        help=f"N random draws (per grid point; at most {MAX_RUNS} runs in all)")
    parser.add_argument("--seed", type=whole_number(0), default=0, help="seed of the Monte-Carlo draws (default 0)")
    parser.add_argument("--initial-error-deg", type=positive_number, metavar="DEG",
                        help="draw each e_i(0) uniform in ±DEG degrees (Remark 8: 100)")
    parser.add_argument("--random-perturbation", action="store_true",
                        help="draw τ_p's frequencies and phases (amplitudes of the scenario's τ_p)")
    add_rate_arguments(parser, control_rate_hz=1000.0)
    add_duration_argument(parser, "simulated time per run")
    parser.add_argument("--executor", choices=EXECUTORS, default="local",
                        help="local: a process pool (default); dask-local: a Dask LocalCluster on 127.0.0.1; "
                             "dask: the cluster at --scheduler")
    parser.add_argument("--workers", type=whole_number(1), default=os.cpu_count() or 1, metavar="N",
                        help="processes for local and dask-local (default: every core)")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="address of a running Dask scheduler")
    parser.add_argument("--out", type=output_folder, required=True, metavar="DIR",
                        help="write runs.csv, summary.json and summary.png into DIR")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    parser.add_argument("--json", action="store_true", help="print summary.json's object instead of lines")
    return parser


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    scenario, duration = scenario_and_duration(args, parser)
    if args.executor == "dask" and not args.scheduler:
        parser.error("--executor dask needs --scheduler tcp://HOST:PORT (or use --executor dask-local)")
    if args.scheduler and args.executor != "dask":
        parser.error(f"--scheduler is for --executor dask, not {args.executor}")
    if args.scheduler and not args.scheduler.startswith(("tcp://", "tls://")):
        parser.error(f"--scheduler: expected tcp://HOST:PORT, got {args.scheduler!r}")
    try:
        grid = parse_grid(args.grid)
        specs = build_sweep(scenario, grid=grid, monte_carlo=args.monte_carlo, seed=args.seed,
                            initial_error_deg=args.initial_error_deg,
                            random_perturbation=args.random_perturbation)
    except SweepError as error:
        parser.error(str(error))
    settings = SweepSettings(scenario=scenario.name, control_rate_hz=args.control_rate,
                             physics_rate_hz=args.physics_rate, duration_s=duration, urdf=args.urdf,
                             params_file=args.params)
    progress = not args.no_progress
    start = time.perf_counter()
    try:
        if args.executor == "local":
            rows = run_local(settings, specs, args.workers, progress)
        else:
            rows = run_dask(settings, specs, scheduler=args.scheduler, workers=args.workers,
                            progress=progress)
    except OSError as error:  # e.g. no scheduler at --scheduler
        print(f"fxtsmc sweep: {args.executor} executor failed: {error}", file=sys.stderr)
        return EXIT_FAILURE
    wall = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runs.csv").write_text(table_csv(rows))
    files = [args.out / "runs.csv"]
    summary = {
        **dataclasses.asdict(settings),
        "seed": args.seed if args.monte_carlo else None, "monte_carlo": args.monte_carlo,
        "initial_error_deg": args.initial_error_deg, "random_perturbation": args.random_perturbation,
        "grid": {name: [list(v) for v in values] for name, values in grid.items()},
        **summarize(rows),
        "executor": args.executor, "workers": args.workers if args.executor != "dask" else None,
        "wall_time_s": wall,
    }
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    files.append(args.out / "summary.json")
    title = (f"fxtsmc sweep: {scenario.name}, {len(rows)} runs"
             + (f", e_i(0) ~ U(±{args.initial_error_deg:g}°)" if args.initial_error_deg else "")
             + f", control {args.control_rate:g} Hz, physics {args.physics_rate:g} Hz, {duration:g} s"
             + f"; converged {summary['converged']}/{len(rows)}")
    files.append(write_summary_figure(rows, args.out / "summary.png", title=title))
    if args.json:
        print(json.dumps(summary))
        return 0
    print(title)
    worst = summary["worst_settling_time"]
    print(f"  converged (every |e_i| < 1e-3 rad on [2 s, T]): {summary['converged']} of {len(rows)}; "
          f"settled by the end: {summary['settled']}")
    if worst is not None:
        print(f"  settling time: median {summary['median_settling_time_s']:.4f} s, worst "
              f"{worst['settling_time_s']:.4f} s (run {worst['index']})")
    for entry, median in zip(summary["worst_rmse_e_rad"], summary["median_rmse_e_rad"]):
        print(f"  RMSE(e_{entry['joint']}) over [2, 10] s: median {median:.4e} rad, worst "
              f"{entry['rmse_rad']:.4e} rad (run {entry['index']})")
    print(f"  wall time {wall:.1f} s ({args.executor}"
          + (f", {args.workers} workers)" if args.executor != "dask" else f", {args.scheduler})"))
    for path in files:
        print(f"  wrote {path}")
    return 0
