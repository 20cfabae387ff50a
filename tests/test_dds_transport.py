"""DDS on the loopback only (fxtsmc_node.dds_transport, docs/reliability.md).

Every socket of the running nodes and of the recorder is inspected through /proc: its inode
(from /proc/<pid>/fd) is looked up in the network tables (/proc/<pid>/net/udp, tcp, udp6,
tcp6). Nothing may be bound to an address other than 127.0.0.1. The same inspection of a node
started with FXTSMC_DDS=system (rmw_fastrtps's own LOCALHOST transports) finds 0.0.0.0, so the
test sees a non-loopback bind where there is one. Nothing is sent to any address but loopback.
"""

from __future__ import annotations

import ipaddress
import os
import re
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path
from xml.etree import ElementTree

import pytest

from helpers.processes import terminate
from helpers.waiting import spin_until

NODES = ("fxtsmc_sim.plant_node", "fxtsmc_controller.controller_node", "fxtsmc_sim.trajectory_node")
NET_TABLES = {"udp": socket.AF_INET, "tcp": socket.AF_INET, "udp6": socket.AF_INET6, "tcp6": socket.AF_INET6}
DEADLINE_S = 60.0


def _address(hex_address: str, family: int) -> str:
    host, port = hex_address.split(":")
    raw = bytes.fromhex(host)
    if family == socket.AF_INET:
        packed = struct.pack("<I", int.from_bytes(raw, "big"))  # /proc prints the u32 in host order
    else:
        packed = b"".join(struct.pack("<I", int.from_bytes(raw[i:i + 4], "big")) for i in range(0, 16, 4))
    return f"{ipaddress.ip_address(packed)}:{int(port, 16)}"


def bound_addresses(pid: int) -> set[str]:
    """'address:port' of every IP socket the process holds."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    found = set()
    for table, family in NET_TABLES.items():
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[9] in inodes:
                found.add(_address(fields[1], family))
    return found


def non_loopback(addresses: set[str]) -> set[str]:
    return {a for a in addresses if not ipaddress.ip_address(a.rsplit(":", 1)[0].strip("[]")).is_loopback}


def start(argv: list[str], env: dict, log: Path) -> subprocess.Popen:
    with open(log, "w") as out:
        return subprocess.Popen(argv, env=env, stdout=out, stderr=subprocess.STDOUT)


def wait_for_sockets(process: subprocess.Popen, count: int = 2) -> set[str]:
    """The process's sockets once its participant has opened them (at least `count`)."""
    deadline = time.monotonic() + DEADLINE_S
    while time.monotonic() < deadline:
        assert process.poll() is None, f"exited with {process.returncode}"
        addresses = bound_addresses(process.pid)
        if len(addresses) >= count:
            return addresses
        time.sleep(0.05)
    raise AssertionError("no sockets opened")


def test_every_socket_of_the_graph_is_on_the_loopback(probe, ros_env, tmp_path):
    node, executor = probe
    processes = [start([sys.executable, "-m", module], ros_env, tmp_path / f"{module}.log") for module in NODES]
    processes.append(start([sys.executable, "-m", "fxtsmc_bag", "record", "-s", "mcap",
                            "-o", str(tmp_path / "bag"), "/joint_states"], ros_env, tmp_path / "recorder.log"))
    try:
        # the probe (loopback too) discovers all of them: discovery works on the loopback alone
        wanted = {"fxtsmc_plant", "fxtsmc_controller", "fxtsmc_trajectory", "rosbag2_recorder"}
        assert spin_until(executor, lambda: wanted <= {n for n, _ in node.get_node_names_and_namespaces()},
                          DEADLINE_S), node.get_node_names_and_namespaces()
        for process in processes:
            addresses = wait_for_sockets(process)
            assert not non_loopback(addresses), (process.args, addresses)
    finally:
        for process in processes:
            terminate(process, 10.0)


def test_the_system_switch_leaves_rmw_its_own_transports(ros_env, tmp_path):
    """FXTSMC_DDS=system with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST: rmw_fastrtps adds a UDP
    transport bound to 0.0.0.0 (what the profile exists to avoid), and the inspection sees it."""
    env = {**ros_env, "FXTSMC_DDS": "system"}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    process = start([sys.executable, "-m", "fxtsmc_sim.plant_node"], env, tmp_path / "plant.log")
    try:
        addresses = wait_for_sockets(process, count=3)
        assert any(a.startswith("0.0.0.0:") for a in addresses), addresses
    finally:
        terminate(process, 10.0)


def test_a_bad_switch_is_one_line_and_exit_code_2(ros_env, tmp_path):
    env = {**ros_env, "FXTSMC_DDS": "everywhere"}
    done = subprocess.run([sys.executable, "-m", "fxtsmc_sim.plant_node"], env=env, capture_output=True,
                          text=True, timeout=DEADLINE_S)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [
        "fxtsmc_plant: FXTSMC_DDS: expected one of loopback, system, got 'everywhere'"]


@pytest.mark.parametrize("before, after", [
    ({}, {"FASTRTPS_DEFAULT_PROFILES_FILE": "PROFILE", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
     {"FASTRTPS_DEFAULT_PROFILES_FILE": "PROFILE", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT"}),
    ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}, {"FASTRTPS_DEFAULT_PROFILES_FILE": "PROFILE",
                                               "ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"}),
    ({"FXTSMC_DDS": "system", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
     {"FXTSMC_DDS": "system", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}),
    ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"},
     {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}),
])
def test_the_environment_the_profile_leaves(before, after):
    from fxtsmc_node.dds_transport import PROFILE, configure_environment

    environ = dict(before)
    configure_environment(environ)
    assert environ == {k: str(PROFILE) if v == "PROFILE" else v for k, v in after.items()}


def test_the_composed_process_profile_is_the_loopback_one_ignoring_local_endpoints():
    from fxtsmc_node.dds_transport import IGNORE_LOCAL_PROPERTY, PROFILE, configure_environment

    environ = {}
    assert configure_environment(environ, ignore_local_endpoints=True)
    composed = Path(environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    assert composed != PROFILE and composed.is_file()
    text = composed.read_text()
    assert f"<name>{IGNORE_LOCAL_PROPERTY}</name><value>true</value>" in text
    assert ElementTree.fromstring(text) is not None  # still well-formed XML
    # the rest of the loopback profile, unchanged
    assert re.sub(r"\s*<propertiesPolicy>.*?</propertiesPolicy>", "", text) == PROFILE.read_text()
    again = {}
    configure_environment(again, ignore_local_endpoints=True)
    assert again == environ  # the same file, named after its content
    mine = {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}
    assert not configure_environment(mine, ignore_local_endpoints=True)  # a profile of the user's own: left alone
    assert mine == {"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}
