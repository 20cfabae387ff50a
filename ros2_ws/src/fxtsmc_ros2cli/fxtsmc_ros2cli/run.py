"""`ros2 run PKG EXE [args...]`: run `<prefix>/lib/PKG/EXE`, the prefix found in the ament index.

Like ros2run: "Package 'x' not found" and "No executable found" exit with 1; otherwise the exit
code is the executable's own.
"""

from __future__ import annotations

import argparse
import os
import shlex
import signal
import subprocess


def executable_paths(package_name: str) -> list[str]:
    """Executable files under `<prefix>/lib/<package>/`, hidden folders skipped (ros2run's walk)."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package_name)
    except (PackageNotFoundError, ValueError):
        raise RuntimeError(f"Package '{package_name}' not found") from None
    paths = []
    for folder, subfolders, files in os.walk(os.path.join(prefix, "lib", package_name)):
        subfolders[:] = sorted(d for d in subfolders if not d.startswith("."))
        paths += [os.path.join(folder, f) for f in sorted(files) if os.access(os.path.join(folder, f), os.X_OK)]
    return paths


def _run(args: argparse.Namespace):
    matches = [p for p in executable_paths(args.package_name) if os.path.basename(p) == args.executable_name]
    if not matches:
        return "No executable found"
    if len(matches) > 1:
        return "Multiple executables found:" + "".join(f"\n- {p}" for p in matches)
    prefix = shlex.split(args.prefix) if args.prefix is not None else []
    process = subprocess.Popen(prefix + [matches[0]] + args.argv)
    # A Ctrl-C reaches the whole process group, the child included; a SIGTERM (a supervisor
    # stopping us) is passed on, so that the child never outlives us.
    signal.signal(signal.SIGTERM, lambda signum, frame: process.send_signal(signal.SIGTERM))
    while True:
        try:
            return process.wait()
        except KeyboardInterrupt:
            pass  # the child got the same SIGINT; wait for it to shut down cleanly


def add_command(commands) -> None:
    parser = commands.add_parser("run", help="Run a package specific executable",
                                 description="Run a package specific executable")
    parser.add_argument("--prefix", help="Prefix command, which should go before the executable. "
                        "Command must be wrapped in quotes if it contains spaces "
                        "(e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument("package_name", help="Name of the ROS package")
    parser.add_argument("executable_name", help="Name of the executable")
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")
    parser.set_defaults(handler=_run)
