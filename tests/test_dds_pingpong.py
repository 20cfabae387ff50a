"""The bench's DDS ping-pong limit (benchmarks/dds_pingpong.py), both payloads, over real DDS
between two processes: every round trip answered."""

import json
import pathlib
import subprocess
import sys

import pytest

from helpers.processes import terminate

MODULE = [sys.executable, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "dds_pingpong.py")]


@pytest.mark.parametrize("payload", ["serialized", "objects"])
def test_every_ping_is_answered(ros_env, payload):
    pong = subprocess.Popen([*MODULE, "pong", "--payload", payload], env=ros_env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        ping = subprocess.run([*MODULE, "ping", "--count", "200", "--payload", payload, "--timeout", "60"],
                              env=ros_env, capture_output=True, text=True, timeout=120)
    finally:
        terminate(pong, 10.0)
    assert ping.returncode == 0, ping.stderr
    result = json.loads(ping.stdout)
    assert result["round_trips"] == 200 and result["round_trips_per_s"] > 0
