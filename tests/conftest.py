"""Shared fixtures. Processes started by tests keep DDS on this machine and get a ROS domain of
their own, so parallel test runs do not hear each other."""

import itertools
import os
import subprocess

import pytest

_domains = itertools.count()


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID in 1..100 for this test process (FXTSMC_TEST_DOMAIN_BASE pins the base)."""
    base = int(os.environ.get("FXTSMC_TEST_DOMAIN_BASE", os.getpid()))
    return 1 + (base + next(_domains)) % 100


def terminate(process: subprocess.Popen, timeout_s: float) -> None:
    """SIGTERM, then SIGKILL if the process has not exited within timeout_s."""
    process.terminate()
    try:
        process.wait(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@pytest.fixture
def ros_env() -> dict:
    """Environment for a ROS 2 subprocess: localhost-only discovery, an isolated domain."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(fresh_domain_id())
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    return env


@pytest.fixture(scope="module")
def arm3_bullet():
    """One PyBullet DIRECT client with arm3 loaded as the plant loads it: (client, body)."""
    import pybullet as p

    from fxtsmc_sim.robot import ARM3, ARM3_URDF_PATH

    cid = p.connect(p.DIRECT)
    try:
        p.setGravity(0, 0, -ARM3.gravity, physicsClientId=cid)
        body = p.loadURDF(str(ARM3_URDF_PATH), useFixedBase=True,
                          flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        for link in range(-1, p.getNumJoints(body, physicsClientId=cid)):
            p.changeDynamics(body, link, linearDamping=0, angularDamping=0, jointDamping=0,
                             physicsClientId=cid)
        yield cid, body
    finally:
        p.disconnect(cid)
