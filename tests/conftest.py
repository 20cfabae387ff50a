"""Shared fixtures. Processes started by tests keep DDS on this machine and get a ROS domain of
their own, claimed with a file lock, so parallel test runs do not hear each other."""

import os

import pytest

from fxtsmc_arithmetic.pinning import pin_this_process

pin_this_process()  # the suite's numbers are those of the pinned arithmetic (docs/portable_numbers.md)

# The helpers (tests/helpers) are imported by the tests themselves; these names stay here for
# test files written before the package existed.
from helpers.domains import fresh_domain_id  # noqa: E402,F401 (after the pin, as every entry point)
from helpers.numbers import assert_printed, half_unit, refusal  # noqa: E402,F401
from helpers.processes import terminate  # noqa: E402,F401
from helpers.waiting import spin_until  # noqa: E402,F401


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
    behind `fxtsmc compare` (fxtsmc_studies.compare.run_law: run_closed_loop with the law of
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
            from fxtsmc_studies.compare import run_law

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

    from fxtsmc_node.dds_transport import configure_environment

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


@pytest.fixture
def controller_args() -> tuple[str, ...]:
    """The controller's --ros-args (a test parametrizes it to start with other parameters)."""
    return ()


@pytest.fixture
def controller(probe, ros_env, tmp_path, controller_args):
    """One controller process, driven by the probe in the plant's and the trajectory's place
    (helpers.graph.ControllerDriver)."""
    from helpers.graph import ControllerDriver, start, stop

    process = start("fxtsmc_controller.controller_node", ros_env, tmp_path, *controller_args)
    try:
        yield ControllerDriver(*probe, tmp_path / "controller_node.log")
    finally:
        stop([process])



# ------------------------------------------------------------------ tiers (markers, pytest.ini)
# Given here by file and fixture, so that a test file needs no marker lines of its own (a file
# may still add pytestmark or @pytest.mark.X; these only add). `slow` is every test outside the
# inner loop: `make test-fast` runs `-m "not slow"`, i.e. FAST_FILES but their SLOW_TESTS, and
# of the graph only FAST_GRAPH_TESTS. A new test file is slow until it is listed in FAST_FILES.
GRAPH_FIXTURES = {"ros_env", "probe", "controller"}  # a test using one starts real processes over DDS
GRAPH_FILES = {  # files whose tests start processes or participants without those fixtures
    "test_bag.py", "test_bag_readers.py", "test_borrowed_internals.py", "test_dds_pingpong.py",
    "test_foxglove_decode.py", "test_graph_cpu.py", "test_iiwa7.py", "test_loop_executor.py", "test_processes.py",
    "test_ros2cli_jazzy.py", "test_urdf_graph.py",
}
GOLDEN_FIXTURES = {"session_tapes", "paper68_10khz", "paper69_10khz"}  # the README's 10 s tapes
GOLDEN_FILES = {  # files that hold numbers the README and docs print (or the pinned bits)
    "test_readme_numbers.py", "test_docs_numbers.py", "test_sensing_numbers.py", "test_portable_numbers.py",
    "test_design_readme.py", "test_integral_analysis.py", "test_delay_study.py",
}
FAST_FILES = {  # the inner loop's files: the pure law and its parts, the wire format, the checks of values
    "test_law.py", "test_sampled_law.py", "test_gains.py", "test_parameters.py", "test_wire.py", "test_interface.py",
    "test_transforms.py", "test_error_window.py", "test_free_running.py", "test_robot.py", "test_plant.py",
    "test_link_poses.py", "test_reference_points.py", "test_protective_stop.py", "test_launch_files.py",
    "test_viewer_description.py", "test_urdf_scenario.py",
}
SLOW_TESTS = (  # of FAST_FILES, those of seconds (closed-loop runs; --durations of a run): file::test
    "test_protective_stop.py::test_the_defaults_do_not_trip_on_",
    "test_protective_stop.py::test_a_command_delay_that_drives_the_run_away_warns_then_trips",
    "test_sampled_law.py::test_implicit_removes_the_chattering_in_the_closed_loop",
    "test_plant.py::test_the_panda_steps_with_its_fingers_held",
)
FAST_GRAPH_TESTS = (  # the graph's share of the fast subset: one bit-for-bit lockstep run, one refusal per node
    "test_graph_lockstep.py::test_lockstep_graph_reproduces_the_in_process_loop[physics-1kHz-windows-of-100]",
    "test_node_parameters.py::test_a_bad_parameter_at_start_up_is_one_line_and_exit_2[fxtsmc_sim-plant-scenario:=nope-",
    "test_node_parameters.py::test_a_bad_parameter_at_start_up_is_one_line_and_exit_2[fxtsmc_sim-trajectory-window_s:",
    "test_node_parameters.py::test_a_bad_parameter_at_start_up_is_one_line_and_exit_2[fxtsmc_controller-controller-law:",
)


# The longest files first (serial, `--durations=0` of a run, 2026-12-22, in seconds), so that
# with workers (`--dist loadfile`, files handed out in this order) none is left with a long
# file while the others are idle; the rest keep their order.
LONGEST_FILES = (
    "test_readme_numbers.py",  # 99
    "test_view.py",  # 93
    "test_bringup.py",  # 80
    "test_design_readme.py",  # 76
    "test_sensing_numbers.py",  # 72
    "test_protective_stop_graph.py",  # 62
    "test_ros2cli_jazzy.py",  # 53
    "test_urdf_cli.py",  # 45
    "test_bringup_domains.py",  # 43
    "test_node_parameters.py",  # 41
)


def _test_id(item) -> str:
    """file.py::test[params] (the node id without its folder)."""
    return item.nodeid.rsplit("/", 1)[-1]


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(LONGEST_FILES)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: the rest in order
    for item in items:
        file, test_id = item.path.name, _test_id(item)
        fixtures = set(getattr(item, "fixturenames", ()))
        graph = file in GRAPH_FILES or bool(fixtures & GRAPH_FIXTURES)
        if graph:
            item.add_marker(pytest.mark.graph)
        if file in GOLDEN_FILES or fixtures & GOLDEN_FIXTURES:
            item.add_marker(pytest.mark.golden)
        fast = (file in FAST_FILES and not graph and not test_id.startswith(SLOW_TESTS)) or \
            test_id.startswith(FAST_GRAPH_TESTS)
        if not fast:
            item.add_marker(pytest.mark.slow)
