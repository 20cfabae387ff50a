"""rosbag2's MCAP layout as pure functions: message definitions, QoS as YAML, metadata.yaml v9.

Matches rosbag2_storage_mcap (Jazzy): profile `ros2`, schema encoding `ros2msg` whose data is
the type's .msg text with every dependency appended after an 80-character `=` line and a
`MSG: pkg/Type` header (the name as the .msg file spells it), message encoding `cdr`, channel
metadata `offered_qos_profiles` (YAML) and `topic_type_hash` (RIHS01_...), a Metadata record
named `rosbag2` holding `serialized_metadata` (the bag information as YAML) and `ROS_DISTRO`.
QoS policies are written as rmw's strings (`keep_last`, `reliable`, ...), as metadata v9 does.
"""

from __future__ import annotations

import json
import os
import re
from collections.abc import Callable, Iterable

import yaml

PROFILE = "ros2"
STORAGE_IDENTIFIER = "mcap"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
METADATA_RECORD_NAME = "rosbag2"
METADATA_VERSION = 9
METADATA_FILE = "metadata.yaml"
DEFINITION_SEPARATOR = "=" * 80
ROS_DISTRO = os.environ.get("ROS_DISTRO") or "jazzy"

# rmw's "infinite" duration, and the values Foxy-era RMWs reported instead (rosbag2 maps them).
DURATION_INFINITE = {"sec": 9223372036, "nsec": 854775807}
_FOXY_INFINITES = ({"sec": 2147483647, "nsec": 4294967295}, {"sec": 2147483647, "nsec": 2147483647})

_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/((?:msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                         "uint16", "int32", "uint32", "int64", "uint64", "string"})


class LayoutError(ValueError):
    """A type name or definition that cannot be resolved."""


# --- message definitions -------------------------------------------------------------------

def split_type_name(type_name: str) -> tuple[str, str, str]:
    """`pkg/msg/Type` or `pkg/Type` -> (pkg, "msg", Type)."""
    match = _TYPE_NAME.match(type_name)
    if not match:
        raise LayoutError(f"message type name '{type_name}' is not of the form pkg/msg/Type")
    return match[1], (match[2] or "msg/").rstrip("/"), match[3]


def msg_dependencies(text: str, package: str) -> list[str]:
    """Non-primitive field types of a .msg text, sorted, qualified with `package` if bare."""
    names = set()
    for field_type in _FIELD_TYPE.findall(text):
        if field_type in _PRIMITIVES:
            continue
        names.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(names)


def full_message_definition(type_name: str, read_msg: Callable[[str, str, str], str]) -> str:
    """The `ros2msg` schema text of `type_name`: its .msg text, then each dependency once.

    Dependencies are appended depth-first, each after `====...` and `MSG: <name>` lines, in the
    order rosbag2_storage_mcap's MessageDefinitionCache uses. `read_msg(pkg, ns, Type)` returns
    the .msg text.
    """
    seen: set[str] = set()

    def expand(name: str, depth: int) -> str:
        if depth <= 0:
            raise LayoutError(f"definition of {type_name} nests too deep")
        package, namespace, short = split_type_name(name)
        text = read_msg(package, namespace, short)
        for dependency in msg_dependencies(text, package):
            if dependency not in seen:
                seen.add(dependency)
                text += f"\n{DEFINITION_SEPARATOR}\nMSG: {dependency}\n" + expand(dependency, depth - 1)
        return text

    return expand(type_name, 50)


def read_installed_msg(package: str, namespace: str, short: str) -> str:
    """The .msg text of an installed interface (share/<pkg>/<ns>/<Type>.msg)."""
    path = os.path.join(_share_directory(package), namespace, short + ".msg")
    try:
        with open(path, encoding="utf-8") as msg_file:
            return msg_file.read()
    except OSError:
        raise LayoutError(f"no definition {path} for {package}/{namespace}/{short}") from None


def installed_type_hash(type_name: str) -> str:
    """The RIHS01 hash rosidl generated for an installed type ('' if not found)."""
    package, namespace, short = split_type_name(type_name)
    try:
        path = os.path.join(_share_directory(package), namespace, short + ".json")
        with open(path, encoding="utf-8") as description:
            return json.load(description)["type_hashes"][0]["hash_string"]
    except (LayoutError, OSError, KeyError, IndexError, ValueError):
        return ""


def _share_directory(package: str) -> str:
    from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

    try:
        return get_package_share_directory(package)
    except (PackageNotFoundError, ValueError, LookupError):
        raise LayoutError(f"package '{package}' is not installed") from None


def type_hash_string(version: int, value: bytes) -> str:
    """rosidl's string form of a type hash: `RIHS01_<64 hex>` ('' if unset)."""
    return f"RIHS{version:02d}_{value.hex()}" if version > 0 else ""


# --- QoS -----------------------------------------------------------------------------------

def _duration(value: dict | None) -> dict:
    value = {"sec": int((value or {}).get("sec", 0)), "nsec": int((value or {}).get("nsec", 0))}
    return dict(DURATION_INFINITE) if value in _FOXY_INFINITES else value


def _policy(value, names: tuple[str, ...]) -> str:
    """A policy as rmw's string; ints (metadata v8 and older) are rmw enum values."""
    if isinstance(value, int):
        return names[value] if 0 <= value < len(names) else "unknown"
    return str(value).lower()


# rmw enum values (index) -> rmw strings, for v8-and-older integer policies.
_HISTORY = ("system_default", "keep_last", "keep_all", "unknown")
_RELIABILITY = ("system_default", "reliable", "best_effort", "unknown", "best_available")
_DURABILITY = ("system_default", "transient_local", "volatile", "unknown", "best_available")
_LIVELINESS = ("system_default", "automatic", "unknown",  # 2 was the removed manual_by_node
               "manual_by_topic", "unknown", "best_available")


def normalized_qos(profile: dict) -> dict:
    """One offered QoS profile in metadata v9 form (field order of rosbag2_storage)."""
    return {
        "history": _policy(profile.get("history", "keep_last"), _HISTORY),
        "depth": int(profile.get("depth", 0)),
        "reliability": _policy(profile.get("reliability", "reliable"), _RELIABILITY),
        "durability": _policy(profile.get("durability", "volatile"), _DURABILITY),
        "deadline": _duration(profile.get("deadline")),
        "lifespan": _duration(profile.get("lifespan")),
        "liveliness": _policy(profile.get("liveliness", "automatic"), _LIVELINESS),
        "liveliness_lease_duration": _duration(profile.get("liveliness_lease_duration")),
        "avoid_ros_namespace_conventions": bool(profile.get("avoid_ros_namespace_conventions", False)),
    }


QOS_OVERRIDE_DEFAULT = {"history": "keep_last", "depth": 10}  # rosbag2's Rosbag2QoS(): rclcpp::QoS(10)
_OVERRIDE_CHOICES = {"history": _HISTORY[:3], "reliability": _RELIABILITY[:3] + _RELIABILITY[4:],
                     "durability": _DURABILITY[:3] + _DURABILITY[4:], "liveliness": ("system_default", "automatic",
                                                                                    "manual_by_topic", "best_available")}
_OVERRIDE_DURATIONS = ("deadline", "lifespan", "liveliness_lease_duration")


def qos_overrides(text: str, where: str) -> dict[str, dict]:
    """{topic: the QoS profile to use for it} from the YAML of `--qos-profile-overrides-path`
    (rosbag2's schema: topic name -> policy short names and values, durations as {sec, nsec}); a
    policy not given takes rosbag2's default (QOS_OVERRIDE_DEFAULT, then normalized_qos's).
    LayoutError naming `where`, the topic and the policy for anything else."""
    try:
        loaded = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise LayoutError(f"{where}: not YAML: {error}") from None
    if not isinstance(loaded, dict):
        raise LayoutError(f"{where}: expected a mapping of topic names to QoS policies")
    profiles = {}
    for topic, policies in loaded.items():
        if not isinstance(topic, str) or not isinstance(policies, dict):
            raise LayoutError(f"{where}: {topic!r}: expected a topic name and a mapping of QoS policies")
        for name, value in policies.items():
            problem = _override_problem(name, value)
            if problem:
                raise LayoutError(f"{where}: {topic}: {name}: {problem}")
        profiles[topic] = normalized_qos({**QOS_OVERRIDE_DEFAULT, **policies})
    return profiles


def _override_problem(name, value) -> str | None:
    """Why `value` is not a valid override of policy `name` (None if it is)."""
    if name in _OVERRIDE_CHOICES:
        if value not in _OVERRIDE_CHOICES[name]:
            return f"expected one of {', '.join(_OVERRIDE_CHOICES[name])}, got {value!r}"
    elif name == "depth":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            return f"expected an integer >= 0, got {value!r}"
    elif name in _OVERRIDE_DURATIONS:
        if not (isinstance(value, dict) and set(value) == {"sec", "nsec"}
                and all(isinstance(v, int) and not isinstance(v, bool) and v >= 0 for v in value.values())):
            return f"expected {{sec: int, nsec: int}} (both, >= 0), got {value!r}"
    elif name == "avoid_ros_namespace_conventions":
        if not isinstance(value, bool):
            return f"expected true or false, got {value!r}"
    else:
        return (f"not a QoS policy (one of {', '.join([*_OVERRIDE_CHOICES, 'depth', *_OVERRIDE_DURATIONS])}, "
                f"avoid_ros_namespace_conventions)")
    return None


def dump_qos_profiles(profiles: Iterable[dict]) -> str:
    """Channel metadata `offered_qos_profiles`: a YAML sequence of profiles."""
    return yaml.safe_dump([normalized_qos(p) for p in profiles], sort_keys=False,
                          default_flow_style=False).strip()


def parse_qos_profiles(text: str) -> list[dict]:
    """Inverse of `dump_qos_profiles`, tolerant of v8 integer policies and empty strings."""
    if not text or not text.strip():
        return []
    loaded = yaml.safe_load(text)
    if not isinstance(loaded, list):
        raise LayoutError("offered_qos_profiles is not a YAML sequence")
    return [normalized_qos(p) for p in loaded if isinstance(p, dict)]


def subscription_qos_for_offers(offers: list[dict]) -> dict:
    """What the recorder requests (rosbag2's adapt_request_to_offers).

    Reliable only if every publisher offers reliable, transient_local only if every one offers
    it; deadline and liveliness left unspecified so that every publisher matches.
    """
    every = (lambda key, value: bool(offers) and all(o[key] == value for o in offers))
    return normalized_qos({
        "history": "keep_last", "depth": 10,
        "reliability": "reliable" if every("reliability", "reliable") else "best_effort",
        "durability": "transient_local" if every("durability", "transient_local") else "volatile",
    })


def publisher_qos_for_recording(offers: list[dict]) -> dict:
    """What the player offers (rosbag2's adapt_offer_to_recorded_offers).

    The recorded profile with default history (keep_last 10) when every recorded publisher
    offered the same compatibility-relevant policies; the default profile otherwise.
    """
    keys = ("reliability", "durability", "deadline", "liveliness", "liveliness_lease_duration")
    if offers and all(all(o[k] == offers[0][k] for k in keys) for o in offers):
        return {**offers[0], "history": "keep_last", "depth": 10}
    return normalized_qos({"history": "keep_last", "depth": 10})


# --- metadata.yaml -------------------------------------------------------------------------

def bag_information(*, topics: list[dict], files: list[dict], ros_distro: str = ROS_DISTRO,
                    custom_data: dict | None = None) -> dict:
    """`rosbag2_bagfile_information` (version 9) for one or more files.

    `topics`: dicts with name, type, serialization_format, offered_qos_profiles (list),
    type_description_hash, message_count. `files`: dicts with path, start_ns, end_ns,
    message_count (start_ns/end_ns None for a file without messages).
    """
    starts = [f["start_ns"] for f in files if f["message_count"]]
    ends = [f["end_ns"] for f in files if f["message_count"]]
    start = min(starts) if starts else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": STORAGE_IDENTIFIER,
        "duration": {"nanoseconds": (max(ends) - start) if ends else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(f["message_count"] for f in files),
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t["name"],
                    "type": t["type"],
                    "serialization_format": t["serialization_format"],
                    "offered_qos_profiles": [normalized_qos(p) for p in t["offered_qos_profiles"]],
                    "type_description_hash": t["type_description_hash"],
                },
                "message_count": t["message_count"],
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [f["path"] for f in files],
        "files": [
            {
                "path": f["path"],
                "starting_time": {"nanoseconds_since_epoch": f["start_ns"] if f["message_count"] else 0},
                "duration": {"nanoseconds": (f["end_ns"] - f["start_ns"]) if f["message_count"] else 0},
                "message_count": f["message_count"],
            }
            for f in files
        ],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ros_distro,
    }


def dump_yaml(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def metadata_file_text(information: dict) -> str:
    """The text of metadata.yaml."""
    return dump_yaml({"rosbag2_bagfile_information": information})
