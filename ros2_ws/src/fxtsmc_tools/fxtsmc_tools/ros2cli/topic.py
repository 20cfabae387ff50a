"""`ros2 topic list|echo|hz`: graph look-ups and a subscription whose type comes from the graph.

The message class is imported from the topic's type name (`pkg/msg/Name` -> `pkg.msg.Name`);
messages print as YAML the way rosidl_runtime_py's `message_to_yaml` prints them, each followed
by `---`.
"""

from __future__ import annotations

import argparse
import array
import copy
import importlib
import math
import sys
import time

import yaml

from fxtsmc_tools.ros2cli._node import (
    DEFAULT_NODE_TIMEOUT_S, add_spin_time_argument, cli_node, wait_for,
)

DEFAULT_TRUNCATE_LENGTH = 128
DEFAULT_WINDOW_SIZE = 10000


def message_class(type_name: str):
    """`std_msgs/msg/Float64` (or `std_msgs/Float64`) -> the generated Python class."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts.insert(1, "msg")
    if len(parts) != 3 or not parts[0] or parts[1] != "msg" or not parts[2]:
        raise RuntimeError("The passed message type is invalid")
    package, _, name = parts
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (AttributeError, ImportError, ValueError):
        raise RuntimeError("The passed message type is invalid") from None


def topic_names_and_types(node, *, include_hidden: bool = False) -> list[tuple[str, list[str]]]:
    from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

    return [(name, types) for name, types in node.get_topic_names_and_types()
            if include_hidden or not topic_or_service_is_hidden(name)]


def _find_type(node, topic_name: str) -> str | None:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.expand_topic_name import expand_topic_name
    from rclpy.validate_full_topic_name import validate_full_topic_name

    try:
        expanded = expand_topic_name(topic_name, node.get_name(), node.get_namespace())
        validate_full_topic_name(expanded)
    except (ValueError, InvalidTopicNameException) as error:
        raise RuntimeError(str(error)) from None
    for name, types in topic_names_and_types(node, include_hidden=True):
        if name == expanded:
            if len(types) > 1:
                raise RuntimeError(f"Cannot echo topic '{topic_name}', as it contains more than one "
                                   f"type: [{', '.join(types)}]")
            return types[0]
    return None


def wait_for_message_class(node, topic_name: str, *, timeout_s: float | None):
    """The topic's message class once the graph shows it; None after `timeout_s` (None: forever).

    Warns like ros2topic's `get_msg_class` when the topic is not there after the usual
    discovery time; a blocking wait (`timeout_s=None`) keeps waiting after the warning.
    """
    found: list[str] = []

    def discovered() -> bool:
        type_name = _find_type(node, topic_name)
        found.extend([type_name] if type_name else [])
        return bool(found)

    if not wait_for(discovered, min(DEFAULT_NODE_TIMEOUT_S, math.inf if timeout_s is None else timeout_s)):
        print(f"WARNING: topic [{topic_name}] does not appear to be published yet", flush=True)
        remaining = math.inf if timeout_s is None else max(0.0, timeout_s - DEFAULT_NODE_TIMEOUT_S)
        if not wait_for(discovered, remaining):
            return None
    return message_class(found[0])


def _convert(value, truncate_length: int | None):
    """One field as plain YAML-able Python (rosidl_runtime_py's `_convert_value`)."""
    import numpy

    if isinstance(value, bytes):
        value = "".join(chr(c) for c in value)
    cut = truncate_length is not None and hasattr(value, "__len__") and len(value) > truncate_length
    if isinstance(value, str):
        return value[:truncate_length] + "..." if cut else value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        items = [_convert(v, truncate_length) for v in list(value)[:truncate_length]] + (["..."] if cut else [])
        return tuple(items) if isinstance(value, tuple) else items
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return message_to_dict(value, truncate_length)  # a nested message


def message_to_dict(msg, truncate_length: int | None = None) -> dict:
    """Fields in .msg order (rosidl_runtime_py's `message_to_ordereddict`)."""
    return {name: _convert(getattr(msg, name), truncate_length) for name in msg.get_fields_and_field_types()}


def message_to_yaml(msg, truncate_length: int | None = None, flow_style: bool = False) -> str:
    return yaml.dump(message_to_dict(msg, truncate_length), allow_unicode=True, width=sys.maxsize,
                     sort_keys=False, default_flow_style=flow_style)


def message_to_csv(msg, truncate_length: int | None = None) -> str:
    """All fields, depth first, comma-separated (rosidl_runtime_py's `message_to_csv`)."""
    def text(value) -> str:
        if isinstance(value, (list, tuple)):  # already truncated, '...' included
            return ",".join(text(v) for v in value)
        if isinstance(value, dict):
            return ",".join(text(v) for v in value.values())
        return str(value)
    return text(message_to_dict(msg, truncate_length))


def _subscription_qos(node, topic_name: str):
    """sensor_data, made reliable / transient-local when every publisher is (ros2topic's choose_qos)."""
    from rclpy.qos import QoSDurabilityPolicy, QoSReliabilityPolicy, qos_profile_sensor_data

    qos = copy.copy(qos_profile_sensor_data)
    publishers = node.get_publishers_info_by_topic(topic_name)
    if publishers:
        if all(p.qos_profile.reliability == QoSReliabilityPolicy.RELIABLE for p in publishers):
            qos.reliability = QoSReliabilityPolicy.RELIABLE
        if all(p.qos_profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL for p in publishers):
            qos.durability = QoSDurabilityPolicy.TRANSIENT_LOCAL
    return qos


def _list(args: argparse.Namespace):
    with cli_node(args.spin_time) as node:
        topics = sorted(topic_names_and_types(node, include_hidden=args.include_hidden_topics))
        counts = {name: (node.count_publishers(name), node.count_subscribers(name)) for name, _ in topics}
    if args.count_topics:
        print(len(topics))
    elif args.verbose:
        for title, side, noun in (("Published", 0, "publisher"), ("Subscribed", 1, "subscriber")):
            print(f"{title} topics:")
            for name, types in topics:
                count = counts[name][side]
                if count:
                    print(f" * {name} [{', '.join(types)}] {count} {noun}{'s' if count > 1 else ''}")
            print()
    else:
        for name, types in topics:
            print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return None


def _echo(args: argparse.Namespace):
    import rclpy

    truncate_length = None if args.full_length else args.truncate_length
    fields = [f for f in (args.field or "").split(".") if f]
    if args.field is not None and not fields:
        return f"Invalid field value '{args.field}'"
    done = []

    def on_message(msg) -> None:
        for field in fields:
            try:
                msg = getattr(msg, field)
            except AttributeError as error:
                raise RuntimeError(f"Invalid field '{args.field}': {error}") from None
        if not hasattr(msg, "get_fields_and_field_types"):
            print(_convert(msg, truncate_length), end="\n---\n")
        elif args.csv:
            print(message_to_csv(msg, truncate_length))
        else:
            print(message_to_yaml(msg, truncate_length, args.flow_style), end="---\n")
        sys.stdout.flush()  # one message at a time, also into a pipe
        done.extend([True] if args.once else [])

    with cli_node() as node:
        if args.message_type is None:
            msg_class = wait_for_message_class(
                node, args.topic_name, timeout_s=min(DEFAULT_NODE_TIMEOUT_S, args.timeout or math.inf))
        else:
            msg_class = message_class(args.message_type)
        if msg_class is None:
            return "Could not determine the type for the passed topic"
        node.create_subscription(msg_class, args.topic_name, on_message,
                                 _subscription_qos(node, args.topic_name))
        deadline = math.inf if args.timeout is None else time.monotonic() + args.timeout
        while rclpy.ok() and not done and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=min(0.1, max(0.0, deadline - time.monotonic())))
    return None


class RateMeter:
    """Inter-arrival statistics over a window of messages (ros2topic hz's ROSTopicHz)."""

    def __init__(self, window_size: int):
        self.window_size = window_size
        self.intervals_ns: list[int] = []
        self.last_ns: int | None = None
        self.last_printed_ns = 0

    def on_message(self, now_ns: int) -> None:
        if self.last_ns is None or now_ns < self.last_ns:
            self.intervals_ns = []
        else:
            self.intervals_ns.append(now_ns - self.last_ns)
            del self.intervals_ns[:-self.window_size]
        self.last_ns = now_ns

    def report(self) -> str | None:
        """The 'average rate' lines, at most once per second of message time, else None."""
        if not self.intervals_ns:
            return None
        if self.last_printed_ns == 0:
            self.last_printed_ns = self.last_ns
            return None
        if self.last_ns < self.last_printed_ns + 1_000_000_000:
            return None
        self.last_printed_ns = self.last_ns
        n = len(self.intervals_ns)
        mean = sum(self.intervals_ns) / n
        rate = 1e9 / mean if mean > 0 else 0.0
        std_dev = math.sqrt(sum((x - mean) ** 2 for x in self.intervals_ns) / n)
        return ("average rate: %.3f\n\tmin: %.3fs max: %.3fs std dev: %.5fs window: %s"
                % (rate, min(self.intervals_ns) * 1e-9, max(self.intervals_ns) * 1e-9, std_dev * 1e-9, n))


def _hz(args: argparse.Namespace):
    import rclpy
    from rclpy.clock import Clock, ClockType
    from rclpy.qos import qos_profile_sensor_data

    meter = RateMeter(args.window_size)
    deadline = math.inf if args.duration is None else time.monotonic() + args.duration
    with cli_node() as node:
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()
        msg_class = wait_for_message_class(
            node, args.topic_name, timeout_s=None if args.duration is None else args.duration)
        if msg_class is None:
            return None
        node.create_subscription(msg_class, args.topic_name, lambda _: meter.on_message(clock.now().nanoseconds),
                                 qos_profile_sensor_data, raw=True)
        while rclpy.ok() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=min(0.1, max(0.0, deadline - time.monotonic())))
            line = meter.report()
            if line:
                print(line, flush=True)
    return None


def _positive_int(text: str) -> int:
    if not text.isdigit() or int(text) <= 0:
        raise argparse.ArgumentTypeError("value must be a positive integer")
    return int(text)


def _unsigned_int(text: str) -> int:
    if not text.isdigit():
        raise argparse.ArgumentTypeError("value must be non-negative integer")
    return int(text)


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive float")
    return value


def add_command(commands) -> None:
    parser = commands.add_parser("topic", help="Various topic related sub-commands",
                                 description="Various topic related sub-commands")
    parser.set_defaults(command_parser=parser)
    verbs = parser.add_subparsers(title="Commands", metavar="VERB")
    parser.epilog = "Call `ros2 topic <command> -h` for more detailed usage."

    list_ = verbs.add_parser("list", help="Output a list of available topics",
                             description="Output a list of available topics")
    add_spin_time_argument(list_)
    list_.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    list_.add_argument("-c", "--count-topics", "--count", action="store_true",
                       help="Only display the number of topics discovered")
    list_.add_argument("--include-hidden-topics", "-a", "--all", action="store_true",
                       help="Consider hidden topics as well")
    list_.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")
    list_.set_defaults(handler=_list)

    echo = verbs.add_parser("echo", help="Output messages from a topic",
                            description="Output messages from a topic")
    echo.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    echo.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    echo.add_argument("--csv", action="store_true",
                      help="Output all recursive fields separated by commas (e.g. for plotting)")
    echo.add_argument("--field", type=str, default=None,
                      help="Echo a selected field of a message. Use '.' to select sub-fields.")
    echo.add_argument("--full-length", "-f", action="store_true",
                      help="Output all elements for arrays, bytes, and string with a length > "
                           "'--truncate-length', by default they are truncated after "
                           "'--truncate-length' elements with '...'")
    echo.add_argument("--truncate-length", "-l", type=_unsigned_int, default=DEFAULT_TRUNCATE_LENGTH,
                      help="The length to truncate arrays, bytes, and string to (default: %(default)s)")
    echo.add_argument("--flow-style", action="store_true", help="Print collections in the flow style")
    echo.add_argument("--once", action="store_true", help="Print the first message received and then exit.")
    echo.add_argument("--timeout", metavar="N", type=_positive_float, default=None,
                      help="Set a timeout in seconds for waiting")
    echo.set_defaults(handler=_echo)

    hz = verbs.add_parser(
        "hz", help="Print the average receiving rate to screen",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Print the average receiving rate to screen.\n\nnote:\n  This rate reflects the "
                    "receiving rate on subscription, which might be affected by platform resources "
                    "and QoS configuration, and may not exactly match the publisher's rate.")
    hz.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    hz.add_argument("--window", "-w", dest="window_size", type=_positive_int, default=DEFAULT_WINDOW_SIZE,
                    metavar="WINDOW", help="window size, in # of messages, for calculating rate "
                                           "(default: %(default)s)")
    hz.add_argument("--wall-time", dest="use_wtime", action="store_true",
                    help="calculates rate using wall time which can be helpful when clock is not "
                         "published during simulation")
    hz.add_argument("--duration", metavar="S", type=_positive_float, default=None,
                    help="stop after S seconds (an fxtsmc extension; default: run until Ctrl-C)")
    hz.set_defaults(handler=_hz)
