"""Shared fixtures. Processes started by tests keep DDS on this machine and get a ROS domain of
their own, so parallel test runs do not hear each other."""

import itertools
import os

import pytest

_domains = itertools.count()


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID in 1..100 for this test process (FXTSMC_TEST_DOMAIN_BASE pins the base)."""
    base = int(os.environ.get("FXTSMC_TEST_DOMAIN_BASE", os.getpid()))
    return 1 + (base + next(_domains)) % 100


@pytest.fixture
def ros_env() -> dict:
    """Environment for a ROS 2 subprocess: localhost-only discovery, an isolated domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(fresh_domain_id())
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return env
