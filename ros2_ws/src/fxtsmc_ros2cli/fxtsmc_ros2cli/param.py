"""`ros2 param get|set|list|describe|dump|load`, through a node's rcl_interfaces services, with
the arguments, output and exit codes of Jazzy's ros2param (tests/data/ros2cli_jazzy.yaml).

Values given on the command line are parsed as YAML (rclpy's `get_parameter_value`, which
ros2cli uses too): "[300.0, 100.0, 35.0]" is a double array, "3" an integer, "abc" a string.
"""

from __future__ import annotations

import argparse
import re
import sys

import yaml

from fxtsmc_ros2cli.direct_node import (
    DEFAULT_NODE_TIMEOUT_S, absolute_name, add_hidden_nodes_argument, add_node_timeout_argument, add_strategy_arguments, cli_node,
    node_names, wait_for_node,
)

PARAMETER_SEPARATOR = "."
PARAMETER_NOT_SET = 0  # rcl_interfaces/msg/ParameterType
SERVICE_WAIT_S = 5.0  # ros2param's busy wait for the parameter services

_TYPE_NAMES = {  # ros2param.api.get_parameter_type_string
    0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array",
    6: "boolean array", 7: "integer array", 8: "double array", 9: "string array",
}
_GET_LABELS = {  # ros2param's `get`: ParameterType -> (label, ParameterValue field)
    1: ("Boolean value is:", "bool_value"),
    2: ("Integer value is:", "integer_value"),
    3: ("Double value is:", "double_value"),
    4: ("String value is:", "string_value"),
    5: ("Byte values are:", "byte_array_value"),
    6: ("Boolean values are:", "bool_array_value"),
    7: ("Integer values are:", "integer_array_value"),
    8: ("Double values are:", "double_array_value"),
    9: ("String values are:", "string_array_value"),
}


class Remote:
    """The parameter services of one remote node, called from the CLI node."""

    def __init__(self, node, node_name: str):
        from rclpy.parameter_client import AsyncParameterClient

        self.node, self.node_name = node, node_name
        self.client = AsyncParameterClient(node, node_name)

    def call(self, method: str, *call_args):
        """`AsyncParameterClient.<method>(*call_args)`, waited for; its response."""
        import rclpy

        if not self.client.wait_for_services(timeout_sec=SERVICE_WAIT_S):
            raise RuntimeError("Could not reach parameter services")
        future = getattr(self.client, method)(*call_args)
        rclpy.spin_until_future_complete(self.node, future)  # as ros2param: until the node answers
        if future.result() is None:
            problem = future.exception() if future.done() else "timed out"
            raise RuntimeError(f"Exception while calling service of node '{self.node_name}': {problem}")
        return future.result()


def _on_node(verb):
    """A handler that finds NODE in the graph (or returns "Node not found") and runs `verb`."""
    def handler(args: argparse.Namespace):
        with cli_node(use_sim_time=args.use_sim_time) as node:
            node_name = absolute_name(args.node_name)
            if not wait_for_node(node, node_name, include_hidden=args.include_hidden_nodes,
                                 timeout_s=args.timeout):
                return "Node not found"
            return verb(Remote(node, node_name), args)
    return handler


def _get(remote: Remote, args: argparse.Namespace):
    response = remote.call("get_parameters", [args.parameter_name])
    if not response.values:
        return "Parameter not set"
    value_msg = response.values[0]
    if value_msg.type == PARAMETER_NOT_SET:
        print("None" if args.hide_type else "Parameter not set.")
        return None
    if value_msg.type not in _GET_LABELS:
        return f"Unknown parameter type '{value_msg.type}'"
    label, field = _GET_LABELS[value_msg.type]
    value = getattr(value_msg, field)
    if not isinstance(value, (bool, int, float, str)):
        value = list(value.tolist() if hasattr(value, "tolist") else value)  # a list, as Python prints one
    print(value if args.hide_type else f"{label} {value}")
    return None


def _set(remote: Remote, args: argparse.Namespace):
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    parameter = Parameter(name=args.parameter_name, value=get_parameter_value(args.value))
    result = remote.call("set_parameters", [parameter]).results[0]
    message = "Set parameter successful" if result.successful else "Setting parameter failed"
    if result.reason:
        message += ": " + result.reason
    print(message, file=sys.stdout if result.successful else sys.stderr)
    return None


def _list(args: argparse.Namespace):
    """One node's parameter names (NODE given), else every node's, each under its name (a node
    with none left out); sorted, those the --filter regex matches."""
    pattern = re.compile(args.filter) if args.filter is not None else None
    if args.node_name:
        return _on_node(lambda remote, args: _list_one(remote, args, pattern, header=False))(args)
    with cli_node(args.spin_time, args.use_sim_time) as node:
        services = {name for name, _ in node.get_service_names_and_types()}
        for name in sorted(n.full_name for n in node_names(node, include_hidden=args.include_hidden_nodes)):
            if name + "/list_parameters" in services:
                _list_one(Remote(node, name), args, pattern, header=True)
    return None


def _list_one(remote: Remote, args: argparse.Namespace, pattern, header: bool):
    response = remote.call("list_parameters", args.param_prefixes or None)
    names = [name for name in sorted(response.result.names) if pattern is None or pattern.match(name)]
    if header and names:
        print(f"{remote.node_name}:")
    if not args.param_type:
        for name in names:
            print(f"  {name}")
        return None
    types = remote.call("get_parameter_types", names).types if names else []
    for name, type_id in zip(names, types):
        print(f"  {name} (type: {_TYPE_NAMES.get(type_id, type_id)})")
    return None


def _describe(remote: Remote, args: argparse.Namespace):
    for descriptor in remote.call("describe_parameters", args.parameter_names).descriptors:
        print("Parameter name:", descriptor.name)
        print("  Type:", _TYPE_NAMES.get(descriptor.type, descriptor.type))
        if descriptor.description:
            print("  Description:", descriptor.description)
        print("  Constraints:")
        if descriptor.read_only:
            print("    Read only: true")
        ranges = list(descriptor.floating_point_range) + list(descriptor.integer_range)
        if ranges:
            print("    Min value:", ranges[0].from_value)
            print("    Max value:", ranges[0].to_value)
            if ranges[0].step:
                print("    Step:", ranges[0].step)
        if descriptor.additional_constraints:
            print("    Additional constraints:", descriptor.additional_constraints)
    return None


def _insert(tree: dict, dotted_name: str, value) -> None:
    head, _, rest = dotted_name.partition(PARAMETER_SEPARATOR)
    if rest:
        _insert(tree.setdefault(head, {}), rest, value)
    else:
        tree[dotted_name] = value


def parameters_of(remote: Remote) -> dict:
    """Every parameter of the remote node, nested at the dots, as plain Python values."""
    names = sorted(remote.call("list_parameters", None).result.names)
    return nested_parameters(names, remote.call("get_parameters", names).values)


def nested_parameters(names: list[str], values: list) -> dict:
    """ParameterValue messages by name, nested at the dots, as plain Python values (as
    `ros2 param dump` writes them)."""
    from rclpy.parameter import parameter_value_to_python

    parameters: dict = {}
    for name, value in zip(names, values):
        plain = parameter_value_to_python(value)
        _insert(parameters, name, plain if isinstance(plain, (bool, int, float, str)) else list(plain))
    return parameters


def _dump(remote: Remote, args: argparse.Namespace):
    print(yaml.dump({remote.node_name: {"ros__parameters": parameters_of(remote)}}, default_flow_style=False))
    return None


def parameters_from_file(path: str, node_name: str, use_wildcard: bool) -> list:
    """Parameter messages for `node_name` from a params file (`{node: {ros__parameters: ...}}`).

    The node's section may be keyed with or without the leading slash; with `use_wildcard` the
    `/**` section is applied first, so that the node's own section overrides it.
    """
    from rclpy.parameter import Parameter

    try:
        with open(path) as stream:
            document = yaml.safe_load(stream)
    except OSError as error:
        raise RuntimeError(f"Could not open parameter file '{path}': {error.strerror}") from None
    except yaml.YAMLError as error:
        raise RuntimeError(f"Could not parse parameter file '{path}': {error}") from None
    if not isinstance(document, dict):
        raise RuntimeError(f"YAML file is not a valid ROS parameter file: '{path}'")
    keys = (["/**"] if use_wildcard and "/**" in document else []) + \
        [key for key in (node_name, node_name.lstrip("/")) if key in document]
    if not keys:
        raise RuntimeError(f"Param file does not contain parameters for {node_name}, "
                           f"only for nodes: {list(document)}")
    flat: dict = {}
    for key in keys:
        section = document[key]
        if not isinstance(section, dict) or "ros__parameters" not in section:
            raise RuntimeError(f"YAML file is not a valid ROS parameter file for node {key}")
        flat.update(_flatten(section["ros__parameters"] or {}))
    try:
        return [Parameter(name, value=value).to_parameter_msg() for name, value in flat.items()]
    except (TypeError, ValueError) as error:
        raise RuntimeError(f"Invalid parameter value in '{path}': {error}") from None


def _flatten(tree: dict, prefix: str = "") -> dict:
    flat: dict = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}{PARAMETER_SEPARATOR}"))
        else:
            flat[prefix + str(key)] = value
    return flat


def _load(remote: Remote, args: argparse.Namespace):
    parameters = parameters_from_file(args.parameter_file, remote.node_name, not args.no_use_wildcard)
    response = remote.call("set_parameters", parameters)
    for parameter, result in zip(parameters, response.results):
        message = f"Set parameter {parameter.name} {'successful' if result.successful else 'failed'}"
        if result.reason:
            message += ": " + result.reason
        print(message, file=sys.stdout if result.successful else sys.stderr)
    return None


def _verb(verbs, name: str, summary: str, *, node: str | None = "required", timeout: bool = True,
          before_hidden=(), after_hidden=()) -> argparse.ArgumentParser:
    """A verb parser with ros2param's arguments in its order: the discovery options, NODE,
    (`before_hidden`), --include-hidden-nodes, (`after_hidden`), --timeout."""
    parser = verbs.add_parser(name, help=summary, description=summary)
    add_strategy_arguments(parser)
    if node is not None:
        parser.add_argument("node_name", nargs="?" if node == "optional" else None, help="Name of the ROS node")
    for adds in before_hidden:
        adds(parser)
    add_hidden_nodes_argument(parser)
    for adds in after_hidden:
        adds(parser)
    if timeout:
        add_node_timeout_argument(parser)
    return parser


def add_command(commands) -> None:
    parser = commands.add_parser("param", help="Various param related sub-commands",
                                 description="Various param related sub-commands")
    parser.set_defaults(command_parser=parser)
    verbs = parser.add_subparsers(title="Commands", metavar="VERB")
    parser.epilog = "Call `ros2 param <command> -h` for more detailed usage."

    get = _verb(verbs, "get", "Get parameter", after_hidden=[
        lambda p: p.add_argument("parameter_name", help="Name of the parameter"),
        lambda p: p.add_argument("--hide-type", action="store_true", help="Hide the type information")])
    get.set_defaults(handler=_on_node(_get))

    set_ = _verb(verbs, "set", "Set parameter", after_hidden=[
        lambda p: p.add_argument("parameter_name", help="Name of the parameter"),
        lambda p: p.add_argument("value", help="Value of the parameter")])
    set_.set_defaults(handler=_on_node(_set))

    list_ = _verb(verbs, "list", "Output a list of available parameters", node="optional", timeout=False,
                  before_hidden=[lambda p: p.add_argument(
                      "--filter", help="Only parameters matching the regex expression will be showed. "
                                       "Supports `re` regex syntax.")],
                  after_hidden=[
                      lambda p: p.add_argument("--param-prefixes", nargs="+", default=[],
                                               help="Only list parameters with the provided prefixes"),
                      lambda p: p.add_argument("--param-type", action="store_true",
                                               help="Print parameter types with parameter names")])
    list_.set_defaults(handler=_list, timeout=DEFAULT_NODE_TIMEOUT_S)

    describe = _verb(verbs, "describe", "Show descriptive information about declared parameters",
                     after_hidden=[lambda p: p.add_argument("parameter_names", nargs="+",
                                                            help="Names of the parameters")])
    describe.set_defaults(handler=_on_node(_describe))

    dump = _verb(verbs, "dump", "Show all of the parameters of a node in a YAML file format")
    dump.set_defaults(handler=_on_node(_dump))

    load = _verb(verbs, "load", "Load parameter file for a node", after_hidden=[
        lambda p: p.add_argument("parameter_file", help="Parameter file"),
        lambda p: p.add_argument("--no-use-wildcard", action="store_true",
                                 help="Do not load parameters in the '/**' namespace into the node")])
    load.set_defaults(handler=_on_node(_load))
