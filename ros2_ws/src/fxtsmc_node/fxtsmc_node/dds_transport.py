"""Loopback-only DDS: every process of the suite calls `init_rclpy` instead of `rclpy.init`.

By default (FXTSMC_DDS unset or `loopback`) Fast DDS loads fxtsmc_loopback.xml: shared memory
and UDP on 127.0.0.1 only, discovery by unicast to 127.0.0.1, so no socket is bound to another
address and no other host can discover or reach the nodes. ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST is then read as SYSTEM_DEFAULT in this process: rmw_fastrtps (Jazzy) meets LOCALHOST
by adding a UDP transport of its own bound to 0.0.0.0, which would undo the profile; the
profile already keeps discovery on this host. Participants started with LOCALHOST elsewhere on
this host (a real ros2cli) still find the nodes: both announce to 127.0.0.1.

FXTSMC_DDS=system leaves the middleware as the environment configures it (multi-host use);
so does a FASTRTPS_DEFAULT_PROFILES_FILE of the user's own, or another RMW than Fast DDS.

A process whose nodes take each other's messages in-process (fxtsmc_node.intra_process) asks
for `ignore_local_endpoints`: the same profile with the participant property
fastdds.ignore_local_endpoints, so its own readers are not matched to its own writers (no DDS
copy of a message already delivered). Written once per content under the temporary directory
(Fast DDS reads a profile from a file named in the environment).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

SWITCH = "FXTSMC_DDS"
CHOICES = ("loopback", "system")
PROFILE = Path(__file__).with_name("fxtsmc_loopback.xml")
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
IGNORE_LOCAL_PROPERTY = "fastdds.ignore_local_endpoints"
_PARTICIPANT_RTPS = '<participant profile_name="fxtsmc_loopback" is_default_profile="true">\n      <rtps>'


class TransportError(RuntimeError):
    """FXTSMC_DDS names no choice, or the profile it asks for is missing."""


def configure_environment(environ=os.environ, *, ignore_local_endpoints: bool = False) -> bool:
    """Put the loopback profile in force for this process (and the children it starts), its
    participant matching no local endpoints with `ignore_local_endpoints` (see module); True
    when it is. A bad FXTSMC_DDS is a TransportError naming the choices."""
    choice = environ.get(SWITCH, "") or "loopback"
    if choice not in CHOICES:
        raise TransportError(f"{SWITCH}: expected one of {', '.join(CHOICES)}, got {choice!r}")
    if choice == "system" or environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return False
    if not PROFILE.is_file():
        raise TransportError(f"{SWITCH}=loopback: the Fast DDS profile {PROFILE} is missing")
    if Path(environ.setdefault(PROFILES_VARIABLE, str(PROFILE))).resolve() != PROFILE.resolve():
        return False  # the user's own Fast DDS profile
    if environ.get(RANGE_VARIABLE, "") in ("", "LOCALHOST"):
        environ[RANGE_VARIABLE] = "SYSTEM_DEFAULT"
    if ignore_local_endpoints:
        environ[PROFILES_VARIABLE] = str(ignoring_local_endpoints(PROFILE))
    return True


def ignoring_local_endpoints(profile: Path) -> Path:
    """A copy of `profile` whose participant matches no local endpoints (IGNORE_LOCAL_PROPERTY),
    under the temporary directory, named after its content."""
    text = profile.read_text()
    if text.count(_PARTICIPANT_RTPS) != 1:
        raise TransportError(f"{profile}: no participant <rtps> element to add {IGNORE_LOCAL_PROPERTY} to")
    text = text.replace(_PARTICIPANT_RTPS, _PARTICIPANT_RTPS + (
        "\n        <propertiesPolicy><properties><property>"
        f"<name>{IGNORE_LOCAL_PROPERTY}</name><value>true</value>"
        "</property></properties></propertiesPolicy>"))
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / f"fxtsmc-{os.getuid()}" / f"{profile.stem}-ignore-local-{digest}.xml"
    if not path.is_file() or path.read_text() != text:
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_suffix(f".{os.getpid()}.partial")
        partial.write_text(text)
        partial.replace(path)  # atomic: a process starting meanwhile reads it whole
    return path


def init_rclpy(*, ignore_local_endpoints: bool = False, **init_arguments) -> bool:
    """rclpy.init with the transport configured first; whether the participant ignores local
    endpoints (asked for, and fxtsmc's profile in force)."""
    import rclpy

    in_force = configure_environment(ignore_local_endpoints=ignore_local_endpoints)
    rclpy.init(**init_arguments)
    return in_force and ignore_local_endpoints
