"""`ros2 node list`: the nodes in the graph, sorted by full name."""

from __future__ import annotations

import argparse
import sys

from fxtsmc_ros2cli.direct_node import add_strategy_arguments, cli_node, node_names


def _list(args: argparse.Namespace):
    with cli_node(args.spin_time, args.use_sim_time) as node:
        names = sorted(n.full_name for n in node_names(node, include_hidden=args.all))
    if args.count_nodes:
        print(len(names))
    elif names:
        if len(set(names)) < len(names):
            print("WARNING: Be aware that there are nodes in the graph that share an exact name, "
                  "which can have unintended side effects.", file=sys.stderr)
        print(*names, sep="\n")
    return None


def add_command(commands) -> None:
    parser = commands.add_parser("node", help="Various node related sub-commands",
                                 description="Various node related sub-commands")
    parser.set_defaults(command_parser=parser)
    verbs = parser.add_subparsers(title="Commands", metavar="VERB")
    parser.epilog = "Call `ros2 node <command> -h` for more detailed usage."
    list_ = verbs.add_parser("list", help="Output a list of available nodes",
                             description="Output a list of available nodes")
    add_strategy_arguments(list_)
    list_.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    list_.add_argument("-c", "--count-nodes", action="store_true",
                       help="Only display the number of nodes discovered")
    list_.set_defaults(handler=_list)
