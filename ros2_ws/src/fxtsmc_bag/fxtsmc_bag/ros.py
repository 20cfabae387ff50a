"""rclpy adapters shared by record and play: QoS dicts <-> QoSProfile, message classes, init."""

from __future__ import annotations

import importlib

from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile, ReliabilityPolicy

from fxtsmc_bag import layout
from fxtsmc_node.dds_transport import init_rclpy

_NS_PER_S = 1_000_000_000


def _duration_dict(duration: Duration) -> dict:
    nanoseconds = duration.nanoseconds
    return {"sec": nanoseconds // _NS_PER_S, "nsec": nanoseconds % _NS_PER_S}


def _duration(value: dict) -> Duration:
    return Duration(nanoseconds=min(value["sec"] * _NS_PER_S + value["nsec"], 2**63 - 1))


def qos_dict(profile: QoSProfile) -> dict:
    """An rclpy QoS profile in metadata v9 form."""
    return layout.normalized_qos({
        "history": profile.history.name, "depth": profile.depth,
        "reliability": profile.reliability.name, "durability": profile.durability.name,
        "deadline": _duration_dict(profile.deadline), "lifespan": _duration_dict(profile.lifespan),
        "liveliness": profile.liveliness.name,
        "liveliness_lease_duration": _duration_dict(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    })


def _policy(enum, name: str, default):
    return enum.__members__.get(name.upper(), default)


def qos_profile(qos: dict) -> QoSProfile:
    """A metadata v9 QoS dict as an rclpy profile (unknown policies become system defaults)."""
    qos = layout.normalized_qos(qos)
    return QoSProfile(
        history=_policy(HistoryPolicy, qos["history"], HistoryPolicy.KEEP_LAST),
        depth=max(1, qos["depth"]),
        reliability=_policy(ReliabilityPolicy, qos["reliability"], ReliabilityPolicy.SYSTEM_DEFAULT),
        durability=_policy(DurabilityPolicy, qos["durability"], DurabilityPolicy.SYSTEM_DEFAULT),
        deadline=_duration(qos["deadline"]), lifespan=_duration(qos["lifespan"]),
        liveliness=_policy(LivelinessPolicy, qos["liveliness"], LivelinessPolicy.SYSTEM_DEFAULT),
        liveliness_lease_duration=_duration(qos["liveliness_lease_duration"]),
        avoid_ros_namespace_conventions=qos["avoid_ros_namespace_conventions"],
    )


def message_class(type_name: str):
    """The rclpy class of `pkg/msg/Type`; LookupError naming the package if not installed."""
    package, namespace, short = layout.split_type_name(type_name)
    try:
        return getattr(importlib.import_module(f"{package}.{namespace}"), short)
    except (ImportError, AttributeError):
        raise LookupError(f"message type '{type_name}' is not installed "
                          f"(no Python package '{package}' providing {namespace}/{short})") from None


def init_without_signal_handlers() -> None:
    from rclpy.signals import SignalHandlerOptions

    init_rclpy(args=[], signal_handler_options=SignalHandlerOptions.NO)
