"""`ros2` entry point: one sub-command per verb group, like ros2cli's `ros2 <command> <verb>`.

Handlers return what ros2cli's verbs return: None or 0 for success, an int exit code, or a
message string, which `sys.exit` prints to stderr with exit code 1.
"""

from __future__ import annotations

import argparse
import signal

from fxtsmc_arithmetic.pinning import pin_this_process
from fxtsmc_bag import COMMAND_HELP
from fxtsmc_ros2cli import node, param, run, topic
from fxtsmc_ros2cli.topic import SpinInterrupted

COMMANDS = (node, param, run, topic)  # and `bag`, imported only where it may run (it loads mcap)
COMMANDS_HINT = "Call `ros2 <command> -h` for more detailed usage."


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The `ros2` parser; for an `argv` whose command is another than `bag`, `bag`'s verbs are
    left out (a listing's start-up then skips importing the bag storage)."""
    parser = argparse.ArgumentParser(
        prog="ros2", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="ros2 is an extensible command-line tool for ROS 2.\n"
                    "(fxtsmc's wheel-only subset: bag, node, param, run, topic)",
    )
    # ros2cli's usage line names the commands so; an unrecognized argument is refused with it
    parser.add_argument("--use-python-default-buffering", action="store_true",
                        help="Do not force line buffering in stdout and instead use the python default "
                             "buffering (every verb here flushes what it prints)")
    commands = parser.add_subparsers(title="Commands", metavar=COMMANDS_HINT, dest="_command")
    command_given = next((part for part in argv or [] if not part.startswith("-")), None)
    if command_given in (None, "bag"):
        from fxtsmc_bag import main as bag

        bag.add_command(commands)
    else:
        commands.add_parser("bag", help=COMMAND_HELP)
    for command in COMMANDS:
        command.add_command(commands)
    return parser


def main(argv: list[str] | None = None) -> int | str | None:
    import sys

    if argv is None:  # the process's own command line (a recorder's numbers too: fxtsmc_arithmetic.pinning)
        try:
            pin_this_process()
        except ValueError as error:
            return str(error)
    argv = sys.argv[1:] if argv is None else argv
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    handler = getattr(args, "handler", None)
    if handler is None:
        (getattr(args, "command_parser", None) or parser).print_help()
        return 0
    try:
        return handler(args)
    except SpinInterrupted:
        return signal.SIGTERM
    except KeyboardInterrupt:
        return signal.SIGINT
    except RuntimeError as error:
        return str(error)
