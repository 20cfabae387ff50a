"""Shared fixtures. Processes started by tests keep DDS on this machine and get a ROS domain of
their own, claimed with a file lock, so parallel test runs do not hear each other."""

import itertools
import os
import subprocess
import tempfile
import time
from decimal import Decimal
from pathlib import Path

import pytest

from fxtsmc_tools.domains import lock_domain

# Domains 0-101 map to UDP ports below Linux's ephemeral range (ROS 2's domain ID guide);
# FXTSMC_TEST_DOMAINS=LO-HI sets another range (e.g. to leave room for a graph of your own), and
# FXTSMC_TEST_DOMAIN_LOCKS another folder for the locks.
_held_domains: list[tuple[int, int]] = []  # (domain, locked fd), held until this process exits
_domain_draws = itertools.count()


def _domain_range() -> range:
    low, high = (int(x) for x in os.environ.get("FXTSMC_TEST_DOMAINS", "1-101").split("-"))
    return range(low, high + 1)


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID that no other test process on this machine uses: each one is claimed by
    an exclusive lock on a file in the temp folder, held until this process exits, so that two
    test runs at once never hear each other (a domain shared by two runs mixes their graphs).
    When this process holds every free one, it reuses its own oldest (whose test has ended)."""
    domains = _domain_range()
    start = int(os.environ.get("FXTSMC_TEST_DOMAIN_BASE", os.getpid())) + next(_domain_draws)
    locks = Path(os.environ.get("FXTSMC_TEST_DOMAIN_LOCKS", Path(tempfile.gettempdir()) / "fxtsmc-test-domains"))
    held = {domain for domain, _ in _held_domains}
    for k in range(len(domains)):
        domain = domains[(start + k) % len(domains)]
        if domain in held:
            continue
        fd = lock_domain(domain, locks)
        if fd is not None:
            _held_domains.append((domain, fd))
            return domain
    mine = [entry for entry in _held_domains if entry[0] in domains]
    if not mine:
        raise RuntimeError(f"every ROS domain in {domains} is held by other test runs")
    _held_domains.remove(mine[0])
    _held_domains.append(mine[0])
    return mine[0][0]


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

    from fxtsmc_robots.arm3 import ARM3, ARM3_URDF_PATH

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


# Closed-loop tapes shared by the whole session (tests/test_readme_numbers.py, test_closed_loop.py):
# each 10 s run at most once, since one takes 1-15 s and several modules read the same ones.
README_PHYSICS_RATE_HZ = 10_000.0  # physics rate of every result row in the README


class SessionTapes:
    """In-process tapes, each run once per test session and then shared (read-only arrays).

    get(scenario, control_rate_hz, law, switching) runs what `fxtsmc simulate --scenario S
    --control-rate R --physics-rate 10000 [--law L] [--switching V]` runs, through the function
    behind `fxtsmc compare` (fxtsmc_tools.compare.run_law: run_closed_loop with the law of
    law_for_scenario). For the paper's law sampled explicitly that is bit for bit
    run_closed_loop's default controller (control_torque)."""

    def __init__(self) -> None:
        self._tapes: dict = {}

    def get(self, scenario: str, control_rate_hz: float, law: str = "fxtsmc", switching: str = "explicit",
            physics_rate_hz: float = README_PHYSICS_RATE_HZ):
        key = (scenario, float(control_rate_hz), law, switching, float(physics_rate_hz))
        if key not in self._tapes:
            from fxtsmc_controller.robot_gains import controller_config
            from fxtsmc_controller.sampled_law import Switching
            from fxtsmc_sim.scenarios import get_scenario
            from fxtsmc_tools.compare import run_law

            spec = get_scenario(scenario)
            sampling = Switching(switching, period_s=1.0 / control_rate_hz,
                                 inertia_bound=controller_config(spec.robot.name).inertia_bound)
            tape = run_law(law, spec, float(control_rate_hz), float(physics_rate_hz), sampling)
            for name in ("t", "q", "q_dot", "q_d", "q_dot_d", "tau", "tau_p", "s", "k"):
                getattr(tape, name).setflags(write=False)  # shared: no test may change it
            self._tapes[key] = tape
        return self._tapes[key]


@pytest.fixture(scope="session")
def session_tapes() -> SessionTapes:
    return SessionTapes()


@pytest.fixture(scope="session")
def paper68_10khz(session_tapes):
    """paper68, control and physics at 10 kHz, 10 s (README Tables 1-2, "paper68, 10 kHz")."""
    return session_tapes.get("paper68", 10_000.0)


@pytest.fixture(scope="session")
def paper69_10khz(session_tapes):
    """paper69, control and physics at 10 kHz, 10 s (README Tables 1-2, "paper69, 10 kHz")."""
    return session_tapes.get("paper69", 10_000.0)


@pytest.fixture
def probe(ros_env):
    """An rclpy node in the subprocesses' domain (ros_env's): (node, executor)."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fxtsmc_msgs_py.dds_transport import configure_environment

    configure_environment()  # this process's transport as the nodes' (loopback)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("fxtsmc_test_probe", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    yield node, executor
    executor.shutdown()
    node.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(executor, done, timeout_s: float = 120.0) -> bool:
    """Spin until done() or the deadline (which only bounds a failure); done()'s last answer."""
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.02)
    return done()


def half_unit(printed: str) -> float:
    """Half a unit of the last digit of a number as printed ("0.086530" -> 5e-7, "4.0e-5" -> 5e-7)."""
    return 0.5 * 10.0 ** Decimal(printed).as_tuple().exponent


def assert_printed(measured: float, printed: str, what: str = "") -> None:
    """`measured` equals a figure the README or docs print, to its printed digits (half a unit of
    the last digit, as "%.3g"-style rounding would print it)."""
    assert abs(measured - float(printed)) <= half_unit(printed) * (1 + 1e-9), f"{what}: {measured!r} vs {printed}"
