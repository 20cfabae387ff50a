"""`ros2 param get|set|list|describe|dump|load`, through a node's rcl_interfaces services.

Values given on the command line are parsed as YAML (rclpy's `get_parameter_value`, which
ros2cli uses too): "[300.0, 100.0, 35.0]" is a double array, "3" an integer, "abc" a string.
"""

from __future__ import annotations

import argparse
import sys

import yaml

from fxtsmc_tools.ros2cli._node import (
    absolute_name, add_node_arguments, add_spin_time_argument, cli_node, node_names, wait_for_node,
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

    def __init__(self, node, node_name: str, service_timeout_s: float | None):
        from rclpy.parameter_client import AsyncParameterClient

        self.node, self.node_name, self.service_timeout_s = node, node_name, service_timeout_s
        self.client = AsyncParameterClient(node, node_name)

    def call(self, method: str, *call_args):
        """`AsyncParameterClient.<method>(*call_args)`, waited for; its response."""
        import rclpy

        if not self.client.wait_for_services(timeout_sec=SERVICE_WAIT_S):
            raise RuntimeError("Could not reach parameter services")
        future = getattr(self.client, method)(*call_args)
        rclpy.spin_until_future_complete(self.node, future, timeout_sec=self.service_timeout_s)
        if future.result() is None:
            problem = future.exception() if future.done() else "timed out"
            raise RuntimeError(f"Exception while calling service of node '{self.node_name}': {problem}")
        return future.result()


def _on_node(verb):
    """A handler that finds NODE in the graph (or returns "Node not found") and runs `verb`."""
    def handler(args: argparse.Namespace):
        with cli_node() as node:
            node_name = absolute_name(args.node_name)
            if not wait_for_node(node, node_name, include_hidden=args.include_hidden_nodes,
                                 timeout_s=args.timeout):
                return "Node not found"
            return verb(Remote(node, node_name, getattr(args, "service_timeout", None)), args)
    return handler


def _get(remote: Remote, args: argparse.Namespace):
    response = remote.call("get_parameters", [args.parameter_name])
    if not response.values:
        return "Parameter not set"
    value_msg = response.values[0]
    if value_msg.type == PARAMETER_NOT_SET:
        print("Parameter not set.")
        return None
    if value_msg.type not in _GET_LABELS:
        return f"Unknown parameter type '{value_msg.type}'"
    label, field = _GET_LABELS[value_msg.type]
    value = getattr(value_msg, field)
    print(value if args.hide_type else f"{label} {value}")
    return None


def _check_pairs(args: argparse.Namespace):
    """ros2param's `set` refuses an odd name/value list before looking for the node."""
    if len(args.params_and_values) % 2:
        return ("Parameters must be provided as name/value pairs: name value [name value ...]. "
                f"Got {len(args.params_and_values)} argument(s).")
    return _on_node(_set)(args)


def _set(remote: Remote, args: argparse.Namespace):
    from rcl_interfaces.msg import Parameter
    from rclpy.parameter import get_parameter_value

    pairs = list(zip(args.params_and_values[::2], args.params_and_values[1::2]))
    parameters = [Parameter(name=name, value=get_parameter_value(text)) for name, text in pairs]
    response = remote.call("set_parameters", parameters)
    for (name, _), result in zip(pairs, response.results):
        message = "Set parameter successful" if result.successful else "Setting parameter failed"
        if result.reason:
            message += ": " + result.reason
        if len(pairs) > 1:
            message = f"{name}: {message}"
        print(message, file=sys.stdout if result.successful else sys.stderr)
    return None


def _list(args: argparse.Namespace):
    if args.node_name:
        return _on_node(_list_one)(args)
    with cli_node(args.spin_time) as node:
        services = {name for name, _ in node.get_service_names_and_types()}
        for name in sorted(n.full_name for n in node_names(node, include_hidden=args.include_hidden_nodes)):
            if name + "/list_parameters" in services:
                print(f"{name}:")
                _list_one(Remote(node, name, None), args)
    return None


def _list_one(remote: Remote, args: argparse.Namespace):
    response = remote.call("list_parameters", args.param_prefixes or None)
    names = sorted(response.result.names)
    if not args.param_type:
        for name in names:
            print(f"  {name}")
        return None
    types = remote.call("get_parameter_types", names).types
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
    parameters = parameters_from_file(args.parameter_file, remote.node_name, args.use_wildcard)
    response = remote.call("set_parameters", parameters)
    for parameter, result in zip(parameters, response.results):
        message = f"Set parameter {parameter.name} {'successful' if result.successful else 'failed'}"
        if result.reason:
            message += ": " + result.reason
        print(message, file=sys.stdout if result.successful else sys.stderr)
    return None


def add_command(commands) -> None:
    parser = commands.add_parser("param", help="Various param related sub-commands",
                                 description="Various param related sub-commands")
    parser.set_defaults(command_parser=parser)
    verbs = parser.add_subparsers(title="Commands", metavar="VERB")
    parser.epilog = "Call `ros2 param <command> -h` for more detailed usage."

    get = verbs.add_parser("get", help="Get parameter", description="Get parameter")
    add_node_arguments(get)
    get.add_argument("parameter_name", help="Name of the parameter")
    get.add_argument("--hide-type", action="store_true", help="Hide the type information")
    get.set_defaults(handler=_on_node(_get))

    set_ = verbs.add_parser("set", help="Set parameter", description="Set parameter")
    add_node_arguments(set_)
    set_.add_argument("params_and_values", nargs="+", metavar="name value",
                      help="Parameter name and value pair(s): name value [name value ...]")
    set_.add_argument("--service-timeout", metavar="N", type=float,
                      help="Maximum time to wait for service response in seconds "
                           "(default: waits indefinitely)")
    set_.set_defaults(handler=_check_pairs)

    list_ = verbs.add_parser("list", help="Output a list of available parameters",
                             description="Output a list of available parameters")
    add_node_arguments(list_, optional=True)
    list_.add_argument("--param-prefixes", nargs="+", default=[],
                       help="Only list parameters with the provided prefixes")
    list_.add_argument("--param-type", action="store_true",
                       help="Print parameter types with parameter names")
    add_spin_time_argument(list_)
    list_.set_defaults(handler=_list)

    describe = verbs.add_parser(
        "describe", help="Show descriptive information about declared parameters",
        description="Show descriptive information about declared parameters")
    add_node_arguments(describe)
    describe.add_argument("parameter_names", nargs="+", help="Names of the parameters")
    describe.set_defaults(handler=_on_node(_describe))

    dump = verbs.add_parser(
        "dump", help="Show all of the parameters of a node in a YAML file format",
        description="Show all of the parameters of a node in a YAML file format")
    add_node_arguments(dump)
    dump.set_defaults(handler=_on_node(_dump))

    load = verbs.add_parser("load", help="Load parameter file for a node",
                            description="Load parameter file for a node")
    add_node_arguments(load)
    load.add_argument("parameter_file", help="Parameter file")
    load.add_argument("--use-wildcard", action="store_true",
                      help="Load parameters in the '/**' namespace into the node")
    load.set_defaults(handler=_on_node(_load))
