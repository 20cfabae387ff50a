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
"""

from __future__ import annotations

import os
from pathlib import Path

SWITCH = "FXTSMC_DDS"
CHOICES = ("loopback", "system")
PROFILE = Path(__file__).with_name("fxtsmc_loopback.xml")
PROFILES_VARIABLE = "FASTRTPS_DEFAULT_PROFILES_FILE"
RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"


class TransportError(RuntimeError):
    """FXTSMC_DDS names no choice, or the profile it asks for is missing."""


def configure_environment(environ=os.environ) -> bool:
    """Put the loopback profile in force for this process (and the children it starts);
    True when it is. A bad FXTSMC_DDS is a TransportError naming the choices."""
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
    return True


def init_rclpy(**init_arguments) -> None:
    """rclpy.init with the transport configured first."""
    import rclpy

    configure_environment()
    rclpy.init(**init_arguments)
