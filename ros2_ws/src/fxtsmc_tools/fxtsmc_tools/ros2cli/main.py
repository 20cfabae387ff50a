"""`ros2` entry point: one sub-command per verb group, like ros2cli's `ros2 <command> <verb>`.

Handlers return what ros2cli's verbs return: None or 0 for success, an int exit code, or a
message string, which `sys.exit` prints to stderr with exit code 1.
"""

from __future__ import annotations

import argparse
import signal

from fxtsmc_tools.bag import main as bag
from fxtsmc_tools.ros2cli import node, param, run, topic

COMMANDS = (bag, node, param, run, topic)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="ros2 is an extensible command-line tool for ROS 2.\n"
                    "(fxtsmc's wheel-only subset: bag, node, param, run, topic)",
    )
    commands = parser.add_subparsers(title="Commands", metavar="COMMAND", dest="_command")
    for command in COMMANDS:
        command.add_command(commands)
    parser.epilog = "Call `ros2 <command> -h` for more detailed usage."
    return parser


def main(argv: list[str] | None = None) -> int | str | None:
    parser = build_parser()
    args = parser.parse_args(argv)
    handler = getattr(args, "handler", None)
    if handler is None:
        (getattr(args, "command_parser", None) or parser).print_help()
        return 0
    try:
        return handler(args)
    except KeyboardInterrupt:
        return signal.SIGINT
    except RuntimeError as error:
        return str(error)
