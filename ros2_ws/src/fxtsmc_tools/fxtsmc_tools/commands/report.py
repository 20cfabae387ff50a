"""`fxtsmc report BAG`: Tables 1-2, peak torques, settling time and Figures 1-8 of a recorded run,
from the bag alone (fxtsmc_tools.report); with --export, its signals as CSV or NPZ
(fxtsmc_tools.export)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fxtsmc_msgs_py.foxglove_layout import layout_text
from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_studies.tables import metrics_table
from fxtsmc_tools import report
from fxtsmc_tools.arguments import COMMANDS, EXIT_USAGE, output_folder
from fxtsmc_tools.export import EXPORT_FORMATS, ExportError, default_export_path, export_signals
from fxtsmc_tools.report import PARAMETERS_FILE, ReportError, analyse_bag, bag_foxglove_layout, recorded_scenario
from fxtsmc_tools.run_options import add_settling_tolerance_argument

HELP = COMMANDS["report"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc report", description=report.__doc__.strip().splitlines()[0])
    parser.add_argument("bag", help="bag folder (rosbag2 layout, MCAP) recorded from the graph")
    parser.add_argument("--json", action="store_true", help="print one JSON object (the keys of fxtsmc simulate)")
    parser.add_argument("--plots", type=output_folder, metavar="DIR", help="write Figures 1-8 as PNG files into DIR")
    parser.add_argument("--scenario", metavar="NAME",
                        help=f"the scenario that ran, for a bag whose folder has no {PARAMETERS_FILE} "
                             "(fxtsmc bringup writes it); refused when it contradicts the bag's")
    parser.add_argument("--foxglove-layout", type=Path, metavar="FILE",
                        help="write the Foxglove layout of the bag's robot (the arm in 3D; q and q_d, e, ė, s, τ, "
                             "k) to FILE, a JSON file for Foxglove's Import layout, instead of the report")
    parser.add_argument("--export", choices=EXPORT_FORMATS, metavar="csv|npz",
                        help="write the run's signals (t, q, q_d, e, e_dot, s, tau per joint, k), one row per "
                             "answered state, instead of the tables (fxtsmc_tools.export)")
    parser.add_argument("--export-to", type=Path, metavar="FILE",
                        help="where --export writes (default: BAGNAME_signals.FORMAT in the working directory)")
    add_settling_tolerance_argument(parser)
    return parser


def export(args) -> int:
    """--export: the signals file, one line on stdout naming it."""
    out = args.export_to or default_export_path(args.bag, args.export)
    try:
        written, rows = export_signals(args.bag, args.export, out)
    except ExportError as error:
        print(f"fxtsmc report: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    print(f"fxtsmc report: {rows} rows of {args.bag} written to {written}")
    return 0


def foxglove_layout_file(args) -> int:
    """--foxglove-layout: the layout of the bag's robot, one line on stderr naming the file."""
    try:
        args.foxglove_layout.write_text(layout_text(bag_foxglove_layout(args.bag)))
    except (ReportError, OSError) as error:
        print(f"fxtsmc report: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    print(f"fxtsmc report: Foxglove layout of {args.bag}'s robot written to {args.foxglove_layout}", file=sys.stderr)
    return 0


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if args.export_to is not None and args.export is None:
        build_parser().error("--export-to needs --export csv|npz")
    if args.export is not None and args.foxglove_layout is not None:
        build_parser().error("give --export or --foxglove-layout, not both")
    if args.export is not None:
        return export(args)
    if args.foxglove_layout is not None:
        return foxglove_layout_file(args)
    try:
        recorded = recorded_scenario(args.bag)
        if args.scenario is not None:
            if args.scenario not in SCENARIOS:
                raise ReportError(f"--scenario: unknown scenario {args.scenario!r}; "
                                  f"known: {', '.join(sorted(SCENARIOS))}")
            if recorded is not None and recorded != args.scenario:
                raise ReportError(f"--scenario {args.scenario}: the bag says it ran {recorded} "
                                  f"({Path(args.bag) / PARAMETERS_FILE})")
        result = analyse_bag(args.bag, args.plots, args.settling_tolerance)
    except ReportError as error:
        print(f"fxtsmc report: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    scenario = result["scenario"] = result["scenario"] or args.scenario
    if scenario is None:
        print(f"fxtsmc report: note: the bag does not say which scenario ran (no {PARAMETERS_FILE} naming it "
              f"beside the bag); the paper's columns are left out; pass --scenario NAME to name it",
              file=sys.stderr)
    if args.json:
        print(json.dumps(result))
        return 0
    title = (f"fxtsmc report: {args.bag}: scenario {scenario or 'not recorded'}, law {result['law']} "
             f"(switching {result['switching']})")
    print(metrics_table(result, title=title, paper_columns=scenario == "paper68"))
    for change in result["law_changes"]:
        print(f"from t = {change['t_s']:.6g} s: law {change['law']} (switching {change['switching']})")
    for figure in result.get("figures", []):
        print(f"figure: {figure}")
    return 0
