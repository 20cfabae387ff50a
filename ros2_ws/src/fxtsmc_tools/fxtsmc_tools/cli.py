"""`fxtsmc`: the suite's command line, one subcommand module each (fxtsmc_tools.commands).

    fxtsmc simulate --scenario paper68 [--control-rate HZ] [--physics-rate HZ] [--duration S] [--json]
    fxtsmc simulate --scenario paper68 --continuous [--solver rk45|rk4] [--max-step S] [--rtol R]
    fxtsmc bringup --scenario paper68 [--mode lockstep|free [--real-time-factor F]] [--separate] [--json]
    fxtsmc simulate|bringup|sweep --urdf FILE --params gains.yaml [...]   (any URDF robot)
    fxtsmc report BAG [--json] [--plots DIR] [--scenario NAME] [--export csv|npz [--export-to FILE]]
    fxtsmc compare --scenario paper68 [--rate-curve | --delay-study | --sensing] [--json] [--plots DIR]
    fxtsmc sweep --scenario paper68 [--grid NAME=V1,V2 ...] [--monte-carlo N --seed S] --out DIR
    fxtsmc design --urdf FILE | --robot NAME [--out gains.yaml]
    fxtsmc theory [--gains FILE] [--json]
    fxtsmc robot [--robot arm3|iiwa7 | --urdf FILE] [--samples N] [--seed S] [--json]
    fxtsmc fingerprint [--json]
    fxtsmc view [--port N] [--domain ID]
    fxtsmc --version

A command's module is imported only when it runs: importing all of them loads PyBullet, rclpy,
matplotlib and scipy (about 3 s here), which `fxtsmc --help` and a refused option do not need.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.metadata
import os
import sys

from fxtsmc_arithmetic.pinning import pin_this_process
from fxtsmc_tools.arguments import COMMANDS, EXIT_FAILURE, EXIT_INTERRUPTED, EXIT_USAGE


def command_module(name: str):
    """The module of subcommand `name` (fxtsmc_tools.commands.NAME)."""
    return importlib.import_module(f"fxtsmc_tools.commands.{name}")


def installed_version() -> str:
    """The installed fxtsmc_tools' version (its setup.py; every package of the suite has the same)."""
    try:
        return importlib.metadata.version("fxtsmc_tools")
    except importlib.metadata.PackageNotFoundError:
        return "(not installed)"


def build_parser() -> argparse.ArgumentParser:
    """`fxtsmc`'s own parser: the list of commands; each command parses its own arguments."""
    parser = argparse.ArgumentParser(prog="fxtsmc", description=__doc__.strip().splitlines()[0])
    parser.add_argument("--version", action="version", version=f"fxtsmc {installed_version()}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name, summary in COMMANDS.items():
        commands.add_parser(name, help=summary, add_help=False)
    return parser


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
    if argv is None:  # the process's own command line: run it with the pinned arithmetic
        try:
            pin_this_process()
        except ValueError as error:
            print(f"fxtsmc: error: {error}", file=sys.stderr)
            return EXIT_USAGE
    argv = sys.argv[1:] if argv is None else argv
    prog = " ".join(["fxtsmc", *argv[:1]])
    try:
        with _stdout_for_python_only() if "--json" in argv else contextlib.nullcontext():
            if argv and argv[0] in COMMANDS:
                code = command_module(argv[0]).main(argv[1:])
            else:
                build_parser().parse_args(argv)  # --help, or argparse's error for an unknown command
                code = EXIT_USAGE
            sys.stdout.flush()  # a reader that has gone shows here, not at exit
        return code
    # What any command may meet, as one line on stderr and an exit code (the README's table).
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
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
        closed_loop = sys.modules.get("fxtsmc_studies.closed_loop")
        if closed_loop is None or not isinstance(error, closed_loop.RunTooLarge):
            raise
        print(f"{prog}: error: {error}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
