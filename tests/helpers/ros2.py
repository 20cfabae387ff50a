"""The `ros2` command as a user types it (our stand-in, or a real ros2cli where one is installed)."""

from __future__ import annotations

import subprocess

PARAM_NODE_TIMEOUT = "30"  # s, --timeout of ros2param's verbs: how long each CLI process looks for the node


def ros2(env: dict, *args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    """`ros2 ARGS...` run to its end, its output captured as text."""
    return subprocess.run(["ros2", *args], env=env, capture_output=True, text=True, timeout=timeout)


def ros2_param(env: dict, verb: str, *args: str) -> subprocess.CompletedProcess:
    """`ros2 param VERB ARGS... --timeout 30`."""
    return ros2(env, "param", verb, *args, "--timeout", PARAM_NODE_TIMEOUT)


def assert_param_refused(env: dict, node: str, name: str, value: str, reason: str) -> None:
    """`ros2 param set` refuses with `reason`, and `ros2 param get` shows the value unchanged."""
    before = ros2_param(env, "get", node, name)
    refused = ros2_param(env, "set", node, name, value)
    assert refused.returncode != 0 or "Setting parameter failed" in refused.stderr + refused.stdout
    assert reason in refused.stderr + refused.stdout, refused
    assert ros2_param(env, "get", node, name).stdout == before.stdout
