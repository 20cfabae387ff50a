"""The documentation site's reference pages, generated from their one source:

    python tools/reference.py     # writes docs/parameters.md and docs/cli.md

docs/parameters.md from the parameter tables the nodes declare from (fxtsmc_controller.parameters,
fxtsmc_sim.node_parameters), docs/cli.md from the `fxtsmc` subcommands' argparse parsers.
tests/test_docs_site.py fails when a committed page is not what this writes.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1] / "docs"
HELP_COLUMNS = "100"  # argparse wraps its help to the terminal: fixed, so the page is the same everywhere


def _value(value) -> str:
    if isinstance(value, (tuple, list)):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, float):
        return "inf" if value == math.inf else repr(value)
    if isinstance(value, str):
        return f'"{value}"' if value else '""'
    return str(value).lower() if isinstance(value, bool) else str(value)


def _range(spec) -> str:
    from fxtsmc_node.parameter_table import range_rule

    if spec.choices:
        return "one of " + ", ".join(f"`{c}`" for c in spec.choices)
    return range_rule(spec) if spec.range else ""


def parameters_page() -> str:
    from fxtsmc_controller.parameters import PARAMETERS
    from fxtsmc_sim.node_parameters import PLANT_PARAMETERS, TRAJECTORY_PARAMETERS

    lines = ["# Parameters", "",
             "Every parameter of the three nodes, generated from the tables they declare from",
             "(`python tools/reference.py`; do not edit by hand). Read-only ones are set at start-up",
             "(`--ros-args -p NAME:=VALUE` or a params file); the others are live: `ros2 param set`",
             "applies them at the next step, and refuses a value outside its range with the reason.", ""]
    for node, table in (("fxtsmc_plant", PLANT_PARAMETERS), ("fxtsmc_trajectory", TRAJECTORY_PARAMETERS),
                        ("fxtsmc_controller", PARAMETERS)):
        lines += [f"## `{node}`", "", "| name | type | default | units | range | read-only | description |",
                  "|---|---|---|---|---|---|---|"]
        for spec in table:
            description = " ".join(spec.description.split()).replace("|", "\\|")
            lines.append(f"| `{spec.name}` | {spec.type} | `{_value(spec.default)}` | {spec.units} | {_range(spec)} "
                         f"| {'yes' if spec.read_only else ''} | {description} |")
        lines.append("")
    return "\n".join(lines)


def cli_page() -> str:
    from fxtsmc_tools.arguments import COMMANDS
    from fxtsmc_tools.cli import build_parser, command_module

    saved = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = HELP_COLUMNS  # for this page only: put back below (a test process spawns others)
    try:
        lines = ["# The `fxtsmc` command", "",
                 "Every subcommand's `--help`, generated from its parser (`python tools/reference.py`; do not",
                 "edit by hand). Exit codes: [getting started](getting-started.md).", "",
                 "```", build_parser().format_help().rstrip(), "```", ""]
        for name in COMMANDS:
            lines += [f"## `fxtsmc {name}`", "", "```", command_module(name).build_parser().format_help().rstrip(),
                      "```", ""]
    finally:
        if saved is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = saved
    return "\n".join(lines)


PAGES = {"parameters.md": parameters_page, "cli.md": cli_page}


if __name__ == "__main__":
    for page, make in PAGES.items():
        (DOCS / page).write_text(make())
        print(f"wrote {DOCS / page}", file=sys.stderr)
