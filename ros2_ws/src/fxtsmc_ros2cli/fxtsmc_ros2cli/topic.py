"""`ros2 topic list|echo|hz`: graph look-ups and a subscription whose type comes from the graph,
with the arguments, output and exit codes of Jazzy's ros2topic (tests/data/ros2cli_jazzy.yaml).

The message class is imported from the topic's type name (`pkg/msg/Name` -> `pkg.msg.Name`);
messages print as YAML the way rosidl_runtime_py's `message_to_yaml` prints them, each followed
by `---`; a selected field that is no message (`--field`) prints as Python prints it
(`array('d', [...])` for a float64 sequence, a list of message reprs for a sequence of messages).
"""

from __future__ import annotations

import argparse
import array
import contextlib
import copy
import importlib
import math
import re
import sys
import time

import yaml

from fxtsmc_ros2cli.direct_node import (
    DEFAULT_NODE_TIMEOUT_S, DIRECT_SPIN_TIME_S, add_strategy_arguments, cli_node, wait_for,
)

DEFAULT_TRUNCATE_LENGTH = 128
DEFAULT_WINDOW_SIZE = 10000
_SEQUENCE = re.compile(r"^sequence<(?P<type>[^,>]+)(, *\d+)?>$")  # sequence<T> or sequence<T, N>
_ARRAY = re.compile(r"^(?P<type>[^\[]+)\[(?P<size>\d+)\]$")  # T[N]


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


def wait_for_message_class(node, topic_name: str, *, timeout_s: float | None, look_first: bool = False):
    """The topic's message class once the graph shows it; None after `timeout_s` (None: forever).

    Warns like ros2topic's `get_msg_class` when the topic is not there after the usual
    discovery time (look_first: at the first look, as `topic hz` does after its spin time); a
    blocking wait (`timeout_s=None`) keeps waiting after the warning.
    """
    found: list[str] = []

    def discovered() -> bool:
        type_name = _find_type(node, topic_name)
        found.extend([type_name] if type_name else [])
        return bool(found)

    first_wait_s = 0.0 if look_first else min(DEFAULT_NODE_TIMEOUT_S, math.inf if timeout_s is None else timeout_s)
    if not wait_for(discovered, first_wait_s):
        print(f"WARNING: topic [{topic_name}] does not appear to be published yet", flush=True)
        remaining = math.inf if timeout_s is None else max(0.0, timeout_s - first_wait_s)
        if not wait_for(discovered, remaining):
            return None
    return message_class(found[0])


def _abbreviated(value, field_type: str) -> str:
    """An array field as --no-arr shows it: its element type and length."""
    sequence = _SEQUENCE.match(field_type)
    if sequence:
        package, _, name = sequence["type"].rpartition("/")  # a message type by its full name
        element = f"{package}/msg/{name}" if package and "/" not in package else sequence["type"]
        return f"<sequence type: {element}, length: {len(value)}>"
    fixed = _ARRAY.match(field_type)
    return f"<array type: {fixed['type']}[{fixed['size']}]>" if fixed else f"<array type: {field_type}>"


def _convert(value, truncate_length: int | None, no_arr: bool = False, no_str: bool = False,
             field_type: str | None = None):
    """One field as plain YAML-able Python (rosidl_runtime_py's conversion): strings and arrays
    cut at truncate_length with '...', arrays shown as their type and length with no_arr,
    strings as their length with no_str, nested messages as dicts."""
    import numpy

    if isinstance(value, bytes):
        value = "".join(chr(c) for c in value)
    cut = truncate_length is not None and hasattr(value, "__len__") and len(value) > truncate_length
    if isinstance(value, str):
        if no_str:
            return f"<string length: <{len(value)}>>"
        return value[:truncate_length] + "..." if cut else value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr and field_type is not None:
            return _abbreviated(value, field_type)
        items = [_convert(v, truncate_length, no_arr, no_str) for v in list(value)[:truncate_length]]
        items += ["..."] if cut else []
        return tuple(items) if isinstance(value, tuple) else items
    if isinstance(value, numpy.number):
        return value.item()
    if isinstance(value, (bool, int, float)):
        return value
    return message_to_dict(value, truncate_length, no_arr, no_str)  # a nested message


def message_to_dict(msg, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False) -> dict:
    """Fields in .msg order (rosidl_runtime_py's `message_to_ordereddict`)."""
    return {name: _convert(getattr(msg, name), truncate_length, no_arr, no_str, field_type)
            for name, field_type in msg.get_fields_and_field_types().items()}


class _FlowSequences(yaml.SafeDumper):
    """--flow-style: sequences on one line, mappings nested in blocks, as ros2topic prints them."""


_FlowSequences.add_representer(
    list, lambda dumper, data: dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=True))


def message_to_yaml(msg, truncate_length: int | None = None, flow_style: bool = False, no_arr: bool = False,
                    no_str: bool = False) -> str:
    if flow_style:
        return yaml.dump(message_to_dict(msg, truncate_length, no_arr, no_str), Dumper=_FlowSequences,
                         allow_unicode=True, width=sys.maxsize, sort_keys=False, default_flow_style=False)
    return yaml.dump(message_to_dict(msg, truncate_length, no_arr, no_str), allow_unicode=True, width=sys.maxsize,
                     sort_keys=False, default_flow_style=False)


def message_to_csv(msg, truncate_length: int | None = None, no_arr: bool = False, no_str: bool = False) -> str:
    """All fields, depth first, comma-separated (rosidl_runtime_py's `message_to_csv`)."""
    def text(value) -> str:
        if isinstance(value, (list, tuple)):  # already truncated, '...' included
            return ",".join(text(v) for v in value)
        if isinstance(value, dict):
            return ",".join(text(v) for v in value.values())
        return str(value)
    return text(message_to_dict(msg, truncate_length, no_arr, no_str))


QOS_PRESETS = ("unknown", "default", "system_default", "sensor_data", "services_default", "parameters",
               "parameter_events", "action_status_default", "best_available")  # ros2topic's --qos-profile
QOS_POLICIES = {  # --qos-OPTION: (the QoSProfile field, its policy class name, the short keys ros2topic offers)
    "history": ("history", "HistoryPolicy", ("system_default", "keep_last", "keep_all", "unknown")),
    "reliability": ("reliability", "ReliabilityPolicy",
                    ("system_default", "reliable", "best_effort", "unknown", "best_available")),
    "durability": ("durability", "DurabilityPolicy",
                   ("system_default", "transient_local", "volatile", "unknown", "best_available")),
    "liveliness": ("liveliness", "LivelinessPolicy",
                   ("system_default", "automatic", "manual_by_topic", "unknown", "best_available")),
}


def _subscription_qos(node, args: argparse.Namespace):
    """The --qos-* options applied to --qos-profile where any is given; otherwise the profile
    (sensor_data by default) made reliable / transient-local when every publisher is, with
    ros2topic's notes when only some are."""
    import rclpy.qos as qos_module
    from rclpy.duration import Duration
    from rclpy.qos import QoSDurabilityPolicy, QoSPresetProfiles, QoSReliabilityPolicy

    qos = copy.copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    overrides = {name: getattr(args, f"qos_{name}") for name in QOS_POLICIES}
    if any(value is not None for value in overrides.values()) or args.qos_depth is not None or \
            args.qos_liveliness_lease_duration_seconds is not None:
        for name, value in overrides.items():
            if value is not None:
                field, policy, _ = QOS_POLICIES[name]
                setattr(qos, field, getattr(qos_module, policy).get_from_short_key(value))
        if args.qos_depth is not None:
            qos.depth = args.qos_depth
        if args.qos_liveliness_lease_duration_seconds is not None:
            qos.liveliness_lease_duration = Duration(seconds=args.qos_liveliness_lease_duration_seconds)
        return qos
    publishers = node.get_publishers_info_by_topic(args.topic_name)
    if not publishers:
        return qos
    adapted = (("reliability", QoSReliabilityPolicy.RELIABLE, QoSReliabilityPolicy.BEST_EFFORT,
                "QoSReliabilityPolicy.RELIABLE", "QoSReliabilityPolicy.BEST_EFFORT"),
               ("durability", QoSDurabilityPolicy.TRANSIENT_LOCAL, QoSDurabilityPolicy.VOLATILE,
                "QoSDurabilityPolicy.TRANSIENT_LOCAL", "QoSDurabilityPolicy.VOLATILE"))
    for field, offered, fallback, offered_name, fallback_name in adapted:
        offering = sum(getattr(p.qos_profile, field) == offered for p in publishers)
        if 0 < offering < len(publishers):
            print(f"Some, but not all, publishers are offering {offered_name}. Falling back to {fallback_name} "
                  "as it will connect to all publishers")
        setattr(qos, field, offered if offering == len(publishers) else fallback)
    return qos


class SpinInterrupted(Exception):
    """Ctrl-C while a verb spins: ros2cli's exit code is then SIGTERM's, 15 (rclpy's SIGINT
    handler shuts the context down under the spin, which ends in ExternalShutdownException)."""


@contextlib.contextmanager
def interrupted_spin():
    try:
        yield
    except KeyboardInterrupt:
        raise SpinInterrupted from None


def _message_filter(expression: str | None):
    """--filter EXPR: a predicate of `m` (the message, or its --field), Python builtins in scope."""
    if expression is None:
        return None
    code = compile(expression, "<filter>", "eval")
    return lambda m: eval(code, {}, {"m": m})


def _list(args: argparse.Namespace):
    with cli_node(args.spin_time, args.use_sim_time) as node:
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
    from rclpy.event_handler import SubscriptionEventCallbacks

    truncate_length = None if args.full_length else args.truncate_length
    fields = [f for f in (args.field or "").split(".") if f]
    if args.field is not None and not fields:
        return f"Invalid field value '{args.field}'"
    keep = _message_filter(args.filter_expr)
    done = []

    def on_message(msg) -> None:
        for field in fields:
            try:
                msg = getattr(msg, field)
            except AttributeError as error:
                raise RuntimeError(f"Invalid field '{'.'.join(fields)}': {error}") from None
        if keep is not None and not keep(msg):
            return
        done.extend([True] if args.once else [])
        if not hasattr(msg, "get_fields_and_field_types"):  # a field that is no message, or --raw bytes
            print(msg, end="\n---\n")
        elif args.csv:
            print(message_to_csv(msg, truncate_length, args.no_arr, args.no_str))
        else:
            print(message_to_yaml(msg, truncate_length, args.flow_style, args.no_arr, args.no_str), end="---\n")
        sys.stdout.flush()  # one message at a time, also into a pipe

    def on_lost(status) -> None:
        print(f"A message was lost!!!\n\ttotal count change:{status.total_count_change}"
              f"\n\ttotal count: {status.total_count}", end="---\n", flush=True)

    with cli_node(use_sim_time=args.use_sim_time) as node:
        if args.message_type is None:
            msg_class = wait_for_message_class(
                node, args.topic_name, timeout_s=min(DEFAULT_NODE_TIMEOUT_S, args.timeout or math.inf))
        else:
            msg_class = message_class(args.message_type)
        if msg_class is None:
            return "Could not determine the type for the passed topic"
        qos = _subscription_qos(node, args)  # once the topic is discovered: its publishers' QoS with it
        events = None if args.no_lost_messages else SubscriptionEventCallbacks(message_lost=on_lost)
        node.create_subscription(msg_class, args.topic_name, on_message, qos, event_callbacks=events, raw=args.raw)
        deadline = math.inf if args.timeout is None else time.monotonic() + args.timeout
        with interrupted_spin():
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
    keep = _message_filter(args.filter_expr)
    deadline = math.inf if args.duration is None else time.monotonic() + args.duration
    with cli_node(args.spin_time, args.use_sim_time) as node:
        clock = Clock(clock_type=ClockType.SYSTEM_TIME) if args.use_wtime else node.get_clock()
        msg_class = wait_for_message_class(
            node, args.topic_name, timeout_s=None if args.duration is None else args.duration, look_first=True)
        if msg_class is None:
            return None

        def on_message(msg) -> None:
            if keep is None or keep(msg):
                meter.on_message(clock.now().nanoseconds)

        node.create_subscription(msg_class, args.topic_name, on_message, qos_profile_sensor_data, raw=keep is None)
        with interrupted_spin():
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
    add_strategy_arguments(list_)
    list_.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    list_.add_argument("-c", "--count-topics", action="store_true",
                       help="Only display the number of topics discovered")
    list_.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    list_.add_argument("-v", "--verbose", action="store_true", help="List full details about each topic")
    list_.set_defaults(handler=_list)

    echo = verbs.add_parser("echo", help="Output messages from a topic",
                            description="Output messages from a topic")
    add_strategy_arguments(echo)
    echo.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    echo.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    echo.add_argument("--qos-profile", choices=QOS_PRESETS, default="sensor_data",
                      help="Quality of service preset profile to subscribe with (default: %(default)s)")
    echo.add_argument("--qos-depth", metavar="N", type=int, default=None,
                      help="Queue size setting to subscribe with (overrides depth value of --qos-profile option)")
    for name, (_, _, keys) in QOS_POLICIES.items():
        echo.add_argument(f"--qos-{name}", choices=keys, default=None,
                          help=f"Quality of service {name} setting to subscribe with (overrides {name} value of "
                               "--qos-profile option; default: compatible with the running publishers)")
        if name == "liveliness":
            echo.add_argument("--qos-liveliness-lease-duration-seconds", type=float, default=None,
                              help="Quality of service liveliness lease duration setting to subscribe with "
                                   "(overrides liveliness lease duration value of --qos-profile option")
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
    echo.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    echo.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    echo.add_argument("--flow-style", action="store_true",
                      help="Print collections in the flow style (not available with csv format)")
    echo.add_argument("--no-lost-messages", action="store_true", help="Don't report when a message is lost")
    echo.add_argument("--raw", action="store_true", help="Echo the raw binary representation")
    echo.add_argument("--filter", dest="filter_expr",
                      help="Python expression to filter messages that are printed. Expression can use Python "
                           "builtins as well as m (the message).")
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
    hz.add_argument("--filter", dest="filter_expr", metavar="EXPR",
                    help="only measure messages matching the specified Python expression")
    hz.add_argument("--wall-time", dest="use_wtime", action="store_true",
                    help="calculates rate using wall time which can be helpful when clock is not "
                         "published during simulation")
    add_strategy_arguments(hz, daemon=False, spin_time_s=DIRECT_SPIN_TIME_S)
    hz.add_argument("--duration", metavar="S", type=_positive_float, default=None,
                    help="stop after S seconds (an fxtsmc extension; default: run until Ctrl-C)")
    hz.set_defaults(handler=_hz)
