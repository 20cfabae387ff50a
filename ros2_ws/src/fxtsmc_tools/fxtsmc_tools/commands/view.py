"""`fxtsmc view [BAG]`: the arm and the controller live in a browser page (fxtsmc_bringup.view_node,
docs/view.md), or a recorded run replayed there (fxtsmc_bringup.view_replay), on 127.0.0.1 only;
the URL is printed. A port in use, or a bag that cannot be replayed, is one line and exit 2."""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from fxtsmc_bag.storage import BagError
from fxtsmc_bringup.view_model import DEFAULT_PORT, port_in_use, view_url
from fxtsmc_bringup.view_node import main as view_main
from fxtsmc_bringup.view_replay import Recording, Replay
from fxtsmc_tools.arguments import COMMANDS, EXIT_USAGE, whole_number

HELP = COMMANDS["view"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc view", description=HELP)
    parser.add_argument("bag", nargs="?", type=Path, metavar="BAG", help="replay this bag (folder or .mcap)")
    parser.add_argument("--port", type=whole_number(1, 65535, "a TCP port"), default=DEFAULT_PORT,
                        help=f"the page's port on 127.0.0.1 (default {DEFAULT_PORT})")
    parser.add_argument("--domain", type=whole_number(0, 232, "ROS 2's largest domain ID"), default=None,
                        metavar="ID", help="the graph's ROS_DOMAIN_ID (default: the environment's)")
    return parser


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    if port_in_use(args.port):
        print(f"fxtsmc view: error: port {args.port} on 127.0.0.1 is in use (give another with --port)",
              file=sys.stderr)
        return EXIT_USAGE
    if args.bag is not None:
        return replay(args.bag, args.port)
    if args.domain is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain)
    view_main(["--ros-args", "-p", f"port:={args.port}"])
    return 0


def replay(bag: Path, port: int) -> int:
    try:
        replay_page = Replay(Recording(str(bag)), port)
    except (BagError, ValueError) as error:
        print(f"fxtsmc view: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    print(f"fxtsmc view: replaying {bag}: open {view_url(port)} in a browser (Ctrl-C stops)", flush=True)
    try:
        replay_page.run()
    except KeyboardInterrupt:
        pass
    finally:
        replay_page.page.stop()
    return 0
