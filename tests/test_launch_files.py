"""The launch files of fxtsmc_bringup (`ros2 launch fxtsmc_bringup ...`), checked without launch_ros
(it has no wheel): each installed one parses and builds its description with
fxtsmc_bringup.launch_nodes (the arguments it declares, the preset it fixes, read from its text);
for every combination of its arguments given or omitted, each node gets, once its params file
is read, the parameters `fxtsmc bringup` with the options of the same meaning gives it (and
where bring-up refuses, the launch refuses too); every node is an installed executable and
every parameter one its node declares, with a value its table accepts. Nothing else in the
suite imports them."""

from __future__ import annotations

import ast
import contextlib
import functools
import io
import itertools
import os
from pathlib import Path

import pybullet_data
import pytest
import yaml
from ament_index_python.packages import get_package_prefix, get_package_share_directory

from fxtsmc_controller.laws import LAW_NAMES
from fxtsmc_controller.parameters import SPECS as CONTROLLER_SPECS
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS
from fxtsmc_node.parameter_table import check_value
from fxtsmc_sim.node_parameters import PLANT_PARAMETERS, TRAJECTORY_PARAMETERS
from fxtsmc_sim.scenarios import SCENARIOS
from fxtsmc_bringup.plan import node_parameters, params_file_for
from fxtsmc_tools.commands.bringup import bringup_plan, build_parser
from fxtsmc_bringup.launch_nodes import ARGUMENTS, BRINGUP_ONLY, given_arguments, node_actions

PANDA_URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
PANDA_GAINS = Path(__file__).with_name("panda_test_gains.yaml")

LAUNCH_FILES = ("paper68_lockstep.launch.py", "free_running.launch.py", "robot.launch.py")
TABLES = {"fxtsmc_plant": {spec.name: spec for spec in PLANT_PARAMETERS},
          "fxtsmc_trajectory": {spec.name: spec for spec in TRAJECTORY_PARAMETERS},
          "fxtsmc_controller": CONTROLLER_SPECS}
# The controller's string parameters its table leaves to law_from_parameters.
CHOICES = {"law": LAW_NAMES, "switching": SWITCHING_VARIANTS}
# The oracle: each launch argument's `fxtsmc bringup` option (README, Launch files); None: none.
BRINGUP_OPTION = {"scenario": "--scenario", "urdf": "--urdf", "params_file": "--params", "mode": "--mode",
                  "control_rate_hz": "--control-rate", "physics_rate_hz": "--physics-rate", "law": "--law",
                  "switching": "--switching", "real_time_factor": "--real-time-factor", "min_subscribers": None,
                  "view_port": None}  # as --view: the view beside the graph, no node's parameter


def launch_path(name: str) -> Path:
    return Path(get_package_share_directory("fxtsmc_bringup")) / "launch" / name


def launch_call(name: str) -> dict:
    """The launch_description(...) call that the installed launch file's generate_launch_description
    returns: {"name", "arguments", "preset"} (its keyword values evaluated, ARGUMENTS in scope)."""
    tree = ast.parse(launch_path(name).read_text())
    functions = [s for s in tree.body if isinstance(s, ast.FunctionDef) and s.name == "generate_launch_description"]
    assert len(functions) == 1, f"{name}: no generate_launch_description"
    returned = functions[0].body[-1]
    assert isinstance(returned, ast.Return) and isinstance(returned.value, ast.Call)
    call = returned.value
    assert getattr(call.func, "id", None) == "launch_description", f"{name}: not built by launch_nodes"
    scope = {"ARGUMENTS": ARGUMENTS, "tuple": tuple}

    def value(node):
        return eval(compile(ast.Expression(node), name, "eval"), {"__builtins__": {}}, scope)

    keywords = {keyword.arg: value(keyword.value) for keyword in call.keywords}
    return {"name": value(call.args[0]), "arguments": tuple(keywords["arguments"]),
            "preset": keywords.get("preset") or {}}


@functools.cache
def params_document(path: str) -> dict:
    return yaml.safe_load(Path(path).read_text())


def params_with_switching(source: Path, folder: Path, switching: str) -> Path:
    """A copy of the params file `source` whose switching is `switching` (its law the file's)."""
    path = folder / f"{source.stem}-{switching}.yaml"
    if not path.exists():
        document = yaml.safe_load(source.read_text())
        document["fxtsmc_controller"]["ros__parameters"]["switching"] = switching
        path.write_text(yaml.safe_dump(document))
    return path


def argument_values(given_names: set[str], preset: dict, folder: Path) -> dict[str, str]:
    """A value for each given argument, unlike both its omitted meaning and the params files':
    the params file says `implicit` (its robot's file, else its scenario's), `switching` and
    `law` when given say something else (a comparison law where the robot is arm3)."""
    scenario = "iiwa7" if "scenario" in given_names else preset.get("scenario", "paper68")
    robot_file = PANDA_GAINS if "urdf" in given_names else params_file_for(scenario)
    values = {"scenario": "iiwa7", "urdf": str(PANDA_URDF),
              "params_file": str(params_with_switching(robot_file, folder, "implicit")),
              "mode": "free", "control_rate_hz": "500.0", "physics_rate_hz": "5000.0",
              "law": "computed_torque" if scenario == "paper68" and "urdf" not in given_names else "fxtsmc",
              "switching": "boundary_layer", "real_time_factor": "0.25", "min_subscribers": "2", "view_port": "8099"}
    return {name: values[name] for name in given_names}


@functools.cache
def cli_parser():
    return build_parser()


def bringup_effective(given: dict[str, str]) -> dict[str, dict] | None:
    """{node: every parameter as it runs} under `fxtsmc bringup` with the options of the given
    arguments (paper68 where neither scenario nor urdf is given, as a launch file defaults),
    its params file read first; None where bring-up refuses them."""
    argv = ["--no-record"]  # the bringup command's own parser (fxtsmc_tools.commands.bringup)
    if "scenario" not in given and "urdf" not in given:
        argv += ["--scenario", "paper68"]
    for name, value in given.items():
        if BRINGUP_OPTION[name]:
            argv += [BRINGUP_OPTION[name], value]
    try:
        with contextlib.redirect_stderr(io.StringIO()):
            args = cli_parser().parse_args(argv)
            plan = bringup_plan(args, cli_parser())[0]
    except SystemExit:
        return None
    given_to = node_parameters(plan)
    return {node: effective(node, [str(plan.controller_params_file())] if node == "fxtsmc_controller" else [],
                            given_to[node])
            for node in TABLES}


def effective(node: str, files: list[str], values: dict) -> dict:
    """The node's table defaults, then each params file's section for it (`/**` first), then
    `values`; bring-up's own parameters left out."""
    parameters = {name: spec.default for name, spec in TABLES[node].items()}
    for path in files:
        document = params_document(str(path))
        for section in ("/**", node, "/" + node):
            parameters.update((document.get(section) or {}).get("ros__parameters") or {})
    parameters.update(values)
    return {name: value for name, value in parameters.items() if name not in BRINGUP_ONLY}


def launched_effective(actions: list[dict]) -> dict[str, dict]:
    return {action["name"]: effective(action["name"], [p for p in action["parameters"] if isinstance(p, str)],
                                      {k: v for p in action["parameters"] if isinstance(p, dict) for k, v in p.items()})
            for action in actions}


def problems(node: str, name: str, value) -> list[str]:
    spec = TABLES[node].get(name)
    if spec is None:
        return [f"{node}: no parameter {name}"]
    error = check_value(spec, value)
    if error is None and name in CHOICES and value not in CHOICES[name]:
        error = f"{name}: must be one of {', '.join(CHOICES[name])}, got {value!r}"
    return [f"{node}: {error}"] if error else []


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_each_launch_file_is_installed_and_built_by_launch_nodes(name):
    assert launch_path(name).is_file(), f"{name} not installed (fxtsmc_bringup/setup.py data_files)"
    call = launch_call(name)
    assert call["name"] == name
    assert set(call["arguments"]) <= set(ARGUMENTS) and set(call["preset"]) <= set(ARGUMENTS)
    assert all(isinstance(value, str) for value in call["preset"].values())  # as a launch argument's text


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_every_combination_of_arguments_gives_each_node_what_bringup_gives_it(name, tmp_path):
    """Each subset of the declared arguments given (the others omitted): the nodes' parameters,
    after the controller's params file, equal bring-up's with the same options, and every one is
    declared by its node with an accepted value; where bring-up refuses, the launch refuses.
    Given min_subscribers reaches the plant (bring-up drives that handshake itself)."""
    call = launch_call(name)
    compared = refused = 0
    for size in range(len(call["arguments"]) + 1):
        for subset in itertools.combinations(call["arguments"], size):
            values = argument_values(set(subset), call["preset"], tmp_path)
            given = given_arguments(name, call["arguments"], call["preset"],
                                    {n: values.get(n, "") for n in call["arguments"]})
            expected = bringup_effective(given)
            try:
                actions = node_actions(name, given)
            except RuntimeError as error:
                assert expected is None, f"{name} {subset}: refused ({error}), bring-up runs it"
                assert str(error).startswith(f"{name}: ")
                refused += 1
                continue
            assert expected is not None, f"{name} {subset}: bring-up refuses, the launch runs it"
            views = [a for a in actions if a["name"] == "fxtsmc_view"]  # the live view, on the port given
            assert [v["parameters"] for v in views] == ([[{"port": 8099}]] if "view_port" in subset else [])
            actions = [a for a in actions if a["name"] != "fxtsmc_view"]
            assert [a["name"] for a in actions] == ["fxtsmc_trajectory", "fxtsmc_controller", "fxtsmc_plant"]
            assert launched_effective(actions) == expected, f"{name} {subset}"
            found = [problem for action in actions for mapping in action["parameters"] if isinstance(mapping, dict)
                     for key, value in mapping.items() for problem in problems(action["name"], key, value)]
            assert not found, f"{name} {subset}: {found}"
            plant = {k: v for p in actions[-1]["parameters"] for k, v in p.items()}
            assert plant.get("min_subscribers") == (2 if "min_subscribers" in subset else None)
            compared += 1
    assert compared >= 2 ** len(call["arguments"]) // 4, (compared, refused)  # most combinations run


def test_a_params_file_s_switching_holds_unless_switching_is_given(tmp_path):
    """Issue 27: `robot.launch.py urdf:=PANDA params_file:=panda.yaml` runs the file's switching
    (here implicit), as `fxtsmc bringup --urdf PANDA --params panda.yaml` does; switching:= given
    overrides it; law likewise."""
    implicit = params_with_switching(PANDA_GAINS, tmp_path, "implicit")
    arguments = tuple(ARGUMENTS)

    def controller(**values):
        actions = node_actions("robot.launch.py", given_arguments("robot.launch.py", arguments, {}, values))
        files, *overrides = actions[1]["parameters"]
        return files, {k: v for mapping in overrides for k, v in mapping.items()}

    files, overrides = controller(urdf=str(PANDA_URDF), params_file=str(implicit))
    assert files == str(implicit) and "switching" not in overrides and "law" not in overrides
    assert launched_effective(node_actions("robot.launch.py", {"urdf": str(PANDA_URDF), "params_file": str(
        implicit)}))["fxtsmc_controller"]["switching"] == "implicit"
    _, overrides = controller(urdf=str(PANDA_URDF), params_file=str(implicit), switching="explicit", law="fxtsmc")
    assert (overrides["switching"], overrides["law"]) == ("explicit", "fxtsmc")


@pytest.mark.parametrize("values, refusal", [
    ({"urdf": "/x/panda.urdf"}, "urdf:=FILE needs params_file:=gains.yaml, the controller's gains for its joints "
                                "(fxtsmc design --urdf FILE --out gains.yaml writes one)"),
    ({"urdf": "/x/panda.urdf", "params_file": "g.yaml", "scenario": "iiwa7"}, "give scenario or urdf, not both"),
    ({"real_time_factor": "0.5"}, "real_time_factor paces a free-running plant; add mode:=free"),
    ({"switching": "sometimes"}, "switching:=sometimes is not one of explicit, "),
    ({"mode": "fast"}, "mode:=fast is not one of lockstep, free"),
    ({"control_rate_hz": "1kHz"}, "control_rate_hz:=1kHz is not a number"),
    ({"min_subscribers": "2.5"}, "min_subscribers:=2.5 is not an integer"),
])
def test_robot_launch_refuses_in_one_line_what_bringup_refuses(values, refusal):
    with pytest.raises(RuntimeError) as caught:
        node_actions("robot.launch.py", given_arguments("robot.launch.py", tuple(ARGUMENTS), {}, values))
    assert str(caught.value).startswith(f"robot.launch.py: {refusal}")
    assert "\n" not in str(caught.value)


def test_an_argument_a_launch_file_does_not_declare_is_refused():
    with pytest.raises(RuntimeError, match=r"paper68_lockstep.launch.py: takes no argument urdf \(it takes law, "):
        given_arguments("paper68_lockstep.launch.py", ("law", "switching", "min_subscribers"), {}, {"urdf": "x"})


def test_the_nodes_are_installed_executables_and_the_default_params_files_exist():
    for action in node_actions("robot.launch.py", {}):
        executable = Path(get_package_prefix(action["package"])) / "lib" / action["package"] / action["executable"]
        assert executable.is_file() and os.access(executable, os.X_OK), f"{executable}: not installed"
    for scenario in SCENARIOS:  # an omitted params_file is params_file_for(scenario), as in bring-up
        controller_section = yaml.safe_load(params_file_for(scenario).read_text())["fxtsmc_controller"]
        assert set(controller_section["ros__parameters"]) <= set(CONTROLLER_SPECS), scenario


def test_every_argument_has_a_bringup_option_or_is_the_launch_files_own():
    assert {name: argument.option for name, argument in ARGUMENTS.items()} == BRINGUP_OPTION


def test_every_launched_node_starts_with_the_pinned_arithmetic():
    # docs/portable_numbers.md: launch_ros adds additional_env to the node's environment at start
    from fxtsmc_arithmetic.pinning import is_pinned

    for name in LAUNCH_FILES:
        for action in node_actions(name, {}):
            assert is_pinned(dict(action["additional_env"])), (name, action["name"])


@pytest.mark.parametrize("name", LAUNCH_FILES)
def test_the_old_names_include_the_new_launch_files_for_one_release(name):
    # CHANGELOG.md, 0.2.0: `ros2 launch fxtsmc_tools NAME` still works, including fxtsmc_bringup's NAME
    old = Path(get_package_share_directory("fxtsmc_tools")) / "launch" / name
    tree = ast.parse(old.read_text())
    calls = [node for node in ast.walk(tree) if isinstance(node, ast.Call)]
    names = {getattr(c.func, "id", None) for c in calls}
    assert {"IncludeLaunchDescription", "PythonLaunchDescriptionSource", "FindPackageShare"} <= names
    strings = {node.value for node in ast.walk(tree) if isinstance(node, ast.Constant)}
    assert {"fxtsmc_bringup", "launch", name} <= strings
