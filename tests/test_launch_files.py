"""The launch files of fxtsmc_tools (`ros2 launch fxtsmc_tools ...`), checked without launch_ros
(it has no wheel): each installed one parses and defines generate_launch_description, and
every Node in it names an installed executable, a parameter file that is installed, and
parameters its node declares with values its table accepts, so that on a full install they run.
Nothing else in the suite imports them."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import pybullet_data
import pytest
import yaml
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from fxtsmc_controller.laws import LAW_NAMES
from fxtsmc_controller.parameters import SPECS as CONTROLLER_SPECS
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS
from fxtsmc_msgs_py.parameter_table import check_value
from fxtsmc_sim.node_parameters import PLANT_PARAMETERS, TRAJECTORY_PARAMETERS
from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_tools.bringup import BringupPlan, node_parameters, params_file_for

PANDA_URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
PANDA_GAINS = Path(__file__).with_name("panda_test_gains.yaml")

LAUNCH_FILES = ("paper68_lockstep.launch.py", "free_running.launch.py", "robot.launch.py")
TABLES = {"fxtsmc_plant": {spec.name: spec for spec in PLANT_PARAMETERS},
          "fxtsmc_trajectory": {spec.name: spec for spec in TRAJECTORY_PARAMETERS},
          "fxtsmc_controller": CONTROLLER_SPECS}
# What bring-up sets for its own ends: the start handshake it drives (a launch file leaves the
# plant to start itself, min_subscribers a launch argument), and its --duration (0 in a launch
# file: the plant stops at the scenario's horizon in lockstep, never in free mode).
BRINGUP_ONLY = {"autostart", "min_subscribers", "duration_s", "horizon_s"}
# The controller's string parameters its table leaves to law_from_parameters.
CHOICES = {"law": LAW_NAMES, "switching": SWITCHING_VARIANTS}


def launch_path(name: str) -> Path:
    return Path(get_package_share_directory("fxtsmc_tools")) / "launch" / name


def called(node: ast.AST, name: str) -> bool:
    return isinstance(node, ast.Call) and getattr(node.func, "id", getattr(node.func, "attr", None)) == name


def keywords(call: ast.Call) -> dict[str, ast.expr]:
    return {keyword.arg: keyword.value for keyword in call.keywords if keyword.arg is not None}


def module_constants(tree: ast.Module) -> dict:
    """The module's NAME = literal assignments (rates and the like)."""
    constants = {}
    for statement in tree.body:
        if isinstance(statement, ast.Assign) and len(statement.targets) == 1:
            try:
                constants[statement.targets[0].id] = ast.literal_eval(statement.value)
            except (ValueError, AttributeError):
                pass
    return constants


def launch_arguments(tree: ast.Module) -> dict[str, dict]:
    """{name: {"default": value as launch_ros reads it (YAML), "choices": [...]}} of every
    DeclareLaunchArgument."""
    arguments = {}
    for call in (node for node in ast.walk(tree) if called(node, "DeclareLaunchArgument")):
        given = keywords(call)
        default = ast.literal_eval(given["default_value"]) if "default_value" in given else None
        arguments[ast.literal_eval(call.args[0])] = {
            "default": yaml.safe_load(default) if default else None,
            "choices": ast.literal_eval(given["choices"]) if "choices" in given else None}
    return arguments


def value_of(node: ast.expr, constants: dict, arguments: dict):
    """A parameter's value as the node would get it, or None where only a run can say: a
    literal, an expression of module constants, or a LaunchConfiguration's default."""
    if called(node, "LaunchConfiguration"):
        return arguments[ast.literal_eval(node.args[0])]["default"]
    try:
        return eval(compile(ast.Expression(node), "<parameter>", "eval"), {"__builtins__": {}}, dict(constants))
    except NameError:
        return None


def assigned(tree: ast.Module, name: str) -> ast.expr | None:
    """The value last assigned to `name` anywhere in the file (a local of the launch function)."""
    values = [node.value for node in ast.walk(tree) if isinstance(node, ast.Assign) and len(node.targets) == 1
              and isinstance(node.targets[0], ast.Name) and node.targets[0].id == name]
    return values[-1] if values else None


def nodes(tree: ast.Module) -> list[dict]:
    """Every Node(...) call: package, executable, name, its parameters' dict literals ("dicts",
    a name assigned one included) and the dicts of which one is given ("branches": the two
    dicts of a `A if c else B` entry, e.g. the robot from `urdf` or from `scenario`)."""
    found = []
    for call in (node for node in ast.walk(tree) if called(node, "Node")):
        given = keywords(call)
        parameters = given["parameters"].elts if "parameters" in given else []
        entries = [assigned(tree, entry.id) if isinstance(entry, ast.Name) else entry for entry in parameters]
        branches = [branch for entry in entries if isinstance(entry, ast.IfExp)
                    for branch in (entry.body, entry.orelse) if isinstance(branch, ast.Dict)]
        found.append({**{key: ast.literal_eval(given[key]) for key in ("package", "executable", "name")},
                      "dicts": [entry for entry in entries if isinstance(entry, ast.Dict)], "branches": branches})
    return found


def keys_of(mapping: ast.Dict) -> set[str]:
    return {ast.literal_eval(key) for key in mapping.keys if key is not None}


def problems(entry: dict, name: str, value) -> list[str]:
    spec = TABLES[entry["name"]].get(name)
    if spec is None:
        return [f"{entry['name']}: no parameter {name}"]
    if value is None:
        return []
    error = check_value(spec, value)
    if error is None and name in CHOICES and value not in CHOICES[name]:
        error = f"{name}: must be one of {', '.join(CHOICES[name])}, got {value!r}"
    return [f"{entry['name']}: {error}"] if error else []


@pytest.fixture(scope="module", params=LAUNCH_FILES)
def launch_file(request):
    path = launch_path(request.param)
    assert path.is_file(), f"{path} not installed (fxtsmc_tools/setup.py data_files)"
    return path, ast.parse(path.read_text(), str(path))


def test_defines_generate_launch_description(launch_file):
    _, tree = launch_file
    assert any(isinstance(s, ast.FunctionDef) and s.name == "generate_launch_description" for s in tree.body)


def test_launches_the_three_nodes_from_installed_executables(launch_file):
    _, tree = launch_file
    entries = nodes(tree)
    assert sorted(entry["name"] for entry in entries) == sorted(TABLES)
    for entry in entries:
        executable = Path(get_package_prefix(entry["package"])) / "lib" / entry["package"] / entry["executable"]
        assert executable.is_file() and os.access(executable, os.X_OK), f"{executable}: not installed"


def test_parameter_files_are_installed(launch_file):
    path, tree = launch_file
    for call in (node for node in ast.walk(tree) if called(node, "PathJoinSubstitution")):
        share, *parts = call.args[0].elts
        assert called(share, "FindPackageShare"), f"{path.name}: a path outside a package's share"
        installed = Path(get_package_share_directory(ast.literal_eval(share.args[0]))).joinpath(
            *map(ast.literal_eval, parts))
        assert installed.is_file(), f"{path.name}: {installed} not installed"
        controller_section = yaml.safe_load(installed.read_text())["fxtsmc_controller"]["ros__parameters"]
        assert set(controller_section) <= set(CONTROLLER_SPECS), f"{installed}: names the controller lacks"


def test_robot_launch_default_params_file_exists_for_every_scenario():
    """robot.launch.py's empty params_file means params_file_for(scenario), as in bring-up."""
    for scenario in SCENARIOS:
        assert params_file_for(scenario).is_file(), scenario


def test_parameters_are_declared_with_accepted_values(launch_file):
    path, tree = launch_file
    constants, arguments = module_constants(tree), launch_arguments(tree)
    found = []
    for entry in nodes(tree):
        for mapping in entry["dicts"] + entry["branches"]:
            for key, value in zip(mapping.keys, mapping.values):
                if key is not None:  # a ** entry: its keys are checked where its dict is written
                    found += problems(entry, ast.literal_eval(key), value_of(value, constants, arguments))
        # a launch argument named like a parameter of this node: its default and choices fit
        for name, argument in arguments.items():
            if name in TABLES[entry["name"]] and argument["default"] is not None:
                for value in [argument["default"], *(argument["choices"] or [])]:
                    found += problems(entry, name, yaml.safe_load(str(value)) if isinstance(value, str) else value)
    assert not found, f"{path.name}: {sorted(set(found))}"


SCENARIO_PLAN = BringupPlan(scenario="paper68", mode="lockstep", duration_s=10.0, control_rate_hz=1000.0,
                            physics_rate_hz=10000.0, bag_dir=None)
URDF_PLAN = BringupPlan(scenario="panda", mode="lockstep", duration_s=10.0, control_rate_hz=1000.0,
                        physics_rate_hz=10000.0, bag_dir=None, urdf=PANDA_URDF, params_file=PANDA_GAINS)


def test_each_node_gets_what_bringup_gives_it(launch_file):
    """The parameter names each node gets are bring-up's (node_parameters), less its own: with
    a branch that gives `urdf`, those of bring-up's plan of a URDF robot, else of a scenario."""
    path, tree = launch_file
    for entry in nodes(tree):
        always = set().union(*map(keys_of, entry["dicts"]))
        for branch in entry["branches"] or [ast.Dict(keys=[], values=[])]:
            given = always | keys_of(branch)
            plan = URDF_PLAN if "urdf" in given else SCENARIO_PLAN
            wanted = set(node_parameters(plan)[entry["name"]]) - BRINGUP_ONLY
            assert wanted <= given, f"{path.name}: {entry['name']} lacks {wanted - given}"
            assert given - wanted <= BRINGUP_ONLY | {"real_time_factor"}, (
                f"{path.name}: {entry['name']}: {given - wanted}")


def test_bringup_gives_a_urdf_robot_to_the_plant_and_trajectory_and_its_file_to_the_controller():
    """A URDF plan: `urdf` and no `scenario` (it then reads the robot's name) on the plant and
    the trajectory; the controller reads the plan's params file."""
    given = node_parameters(URDF_PLAN)
    for node in ("fxtsmc_plant", "fxtsmc_trajectory"):
        assert given[node]["urdf"] == str(PANDA_URDF) and "scenario" not in given[node]
    assert "urdf" not in given["fxtsmc_controller"]
    assert URDF_PLAN.controller_params_file() == PANDA_GAINS
    assert SCENARIO_PLAN.controller_params_file() == params_file_for("paper68")


def test_robot_launch_takes_a_urdf_with_a_params_file():
    """robot.launch.py: `urdf` and `params_file` arguments (empty by default: the scenario's robot
    and its gains file), `urdf` given to the plant and the trajectory in place of `scenario`, and
    a refusal of urdf without params_file that says how to get one."""
    path = launch_path("robot.launch.py")
    tree = ast.parse(path.read_text(), str(path))
    arguments = launch_arguments(tree)
    assert arguments["urdf"]["default"] is None and arguments["params_file"]["default"] is None  # ""
    for entry in nodes(tree):
        branches = [keys_of(branch) for branch in entry["branches"]]
        if entry["name"] == "fxtsmc_controller":
            assert branches == []
        else:
            assert branches == [{"urdf"}, {"scenario"}], entry["name"]
    refusals = [ast.literal_eval(node.exc.args[0]) for node in ast.walk(tree)
                if isinstance(node, ast.Raise) and called(node.exc, "RuntimeError")]
    assert any("params_file" in text and "fxtsmc design --urdf" in text for text in refusals), refusals
