"""What the launch files of fxtsmc_bringup (`ros2 launch fxtsmc_bringup NAME`) start: the three nodes,
a process each, with the parameters `fxtsmc bringup` gives them (plan.node_parameters), less
those bring-up sets for its own ends (BRINGUP_ONLY). Pure: tested without launch_ros, which has
no wheel; only `launch_description` imports launch and launch_ros, when a launch file calls it.

A launch argument is given or omitted (its value empty, the default): a given one is the
`fxtsmc bringup` option of the same meaning (ARGUMENTS), an omitted one is what bring-up does
without that option. So `law` and `switching` override the params file only when given;
omitted, the controller reads them from its params file (else its table's default), as
bring-up's --law and --switching default to the file's. A launch file may fix some of them
(its preset); the arguments it declares override those too.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from fxtsmc_arithmetic.pinning import pinned_variables
from fxtsmc_bringup.plan import BringupPlan, node_parameters, params_file_for
from fxtsmc_controller.laws import LAW_NAMES
from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS
from fxtsmc_sim.scenarios import DEFAULT_CONTROL_RATE_HZ, DEFAULT_PHYSICS_RATE_HZ, SCENARIOS

# What bring-up sets for its own ends: the start handshake it drives (autostart; min_subscribers,
# a launch argument of its own here) and its --duration (the plant's duration_s, the trajectory's
# horizon_s: a launched plant stops at the scenario's horizon in lockstep, never in free mode).
BRINGUP_ONLY = ("autostart", "min_subscribers", "duration_s", "horizon_s")
NODES = (  # (package, executable, node name), in bring-up's start order: the plant last, as it starts the clock
    ("fxtsmc_sim", "trajectory", "fxtsmc_trajectory"),
    ("fxtsmc_controller", "controller", "fxtsmc_controller"),
    ("fxtsmc_sim", "plant", "fxtsmc_plant"),
)
CONTROLLER = "fxtsmc_controller"


@dataclasses.dataclass(frozen=True)
class LaunchArgument:
    name: str
    option: str | None  # the `fxtsmc bringup` option of the same meaning; None: a launch file's own
    omitted: str  # what an omitted one means (in its description)


ARGUMENTS = {argument.name: argument for argument in (
    LaunchArgument("scenario", "--scenario", "paper68 (fxtsmc_sim.scenarios), unless urdf is given"),
    LaunchArgument("urdf", "--urdf", "the scenario's robot; a URDF file instead needs params_file"),
    LaunchArgument("params_file", "--params", "the scenario robot's gains file; the controller's parameters "
                                              "(gains, torque_limit, inertia_bound, law, switching, ...)"),
    LaunchArgument("mode", "--mode", "lockstep; or free"),
    LaunchArgument("control_rate_hz", "--control-rate", "1000"),
    LaunchArgument("physics_rate_hz", "--physics-rate", "10000 (a whole multiple of control_rate_hz)"),
    LaunchArgument("law", "--law", "the params file's law, else fxtsmc"),
    LaunchArgument("switching", "--switching", "the params file's switching, else explicit"),
    LaunchArgument("real_time_factor", "--real-time-factor", "1 (free mode only)"),
    LaunchArgument("view_port", None, "no view; a port: the live view beside the graph (as fxtsmc bringup --view; "
                                          "docs/view.md) on 127.0.0.1:PORT"),
    LaunchArgument("min_subscribers", None, "1; 2 with a recorder of /joint_states running, so that the plant "
                                            "waits for it and the bag holds state 0 on"),
)}


def given_arguments(launch_file: str, arguments: tuple[str, ...], preset: dict[str, str],
                    values: dict[str, str]) -> dict[str, str]:
    """What a launch file is given: its `preset` (the arguments it fixes), overridden by those of
    its declared `arguments` whose value is given (non-empty)."""
    unknown = set(values) - set(arguments)
    if unknown:
        raise RuntimeError(f"{launch_file}: takes no argument {', '.join(sorted(unknown))} "
                           f"(it takes {', '.join(arguments)})")
    return {**preset, **{name: value for name, value in values.items() if value != ""}}


def bringup_options(given: dict[str, str]) -> list[str]:
    """The `fxtsmc bringup` options of the same meaning as the given launch arguments."""
    return [part for name, value in given.items() if ARGUMENTS[name].option
            for part in (ARGUMENTS[name].option, value)]


def _number(launch_file: str, name: str, text: str, kind=float):
    try:
        return kind(text)
    except ValueError:
        raise RuntimeError(f"{launch_file}: {name}:={text} is not a{'n integer' if kind is int else ' number'}") \
            from None


def node_actions(launch_file: str, given: dict[str, str]) -> list[dict]:
    """The nodes of `launch_file` for the arguments it is `given` (given_arguments: name: text):
    [{package, executable, name, parameters, additional_env}] in start order, `parameters` as
    launch_ros takes them (the controller's params file first, then a dict that overrides it), and
    the pinned arithmetic's variables in each node's environment (fxtsmc_arithmetic.pinning).
    RuntimeError, naming the launch file, for what bring-up refuses before any node starts: both
    or neither robot source usable (urdf without params_file), real_time_factor outside free
    mode, a value that is not one of the choices or not a number."""
    choices = {"scenario": sorted(SCENARIOS), "mode": ["lockstep", "free"], "law": list(LAW_NAMES),
               "switching": list(SWITCHING_VARIANTS)}
    for name, allowed in choices.items():
        if name in given and given[name] not in allowed:
            raise RuntimeError(f"{launch_file}: {name}:={given[name]} is not one of {', '.join(allowed)}")
    urdf, params_file = given.get("urdf"), given.get("params_file")
    if urdf and "scenario" in given:
        raise RuntimeError(f"{launch_file}: give scenario or urdf, not both (a URDF robot's scenario is its own)")
    if urdf and not params_file:
        raise RuntimeError(f"{launch_file}: urdf:=FILE needs params_file:=gains.yaml, the controller's gains for "
                           "its joints (fxtsmc design --urdf FILE --out gains.yaml writes one)")
    mode = given.get("mode", "lockstep")
    if "real_time_factor" in given and mode != "free":
        raise RuntimeError(f"{launch_file}: real_time_factor paces a free-running plant; add mode:=free")
    scenario = given.get("scenario", "paper68")
    plan = BringupPlan(
        scenario=scenario, mode=mode, duration_s=0.0, bag_dir=None,
        control_rate_hz=_number(launch_file, "control_rate_hz", given.get("control_rate_hz", DEFAULT_CONTROL_RATE_HZ)),
        physics_rate_hz=_number(launch_file, "physics_rate_hz", given.get("physics_rate_hz", DEFAULT_PHYSICS_RATE_HZ)),
        law=given.get("law", ""), switching=given.get("switching", ""),
        real_time_factor=_number(launch_file, "real_time_factor", given.get("real_time_factor", 1.0)),
        urdf=Path(urdf) if urdf else None)
    parameters = node_parameters(plan)
    parameters[CONTROLLER] = {name: value for name, value in parameters[CONTROLLER].items()
                              if name in given or name not in ("law", "switching")}  # omitted: the file's
    own = {"min_subscribers": _number(launch_file, "min_subscribers", given["min_subscribers"], int)} \
        if "min_subscribers" in given else {}
    actions = []
    for package, executable, name in NODES:
        values_of_node = {key: value for key, value in parameters[name].items() if key not in BRINGUP_ONLY}
        if name == "fxtsmc_plant":
            values_of_node.update(own)
        files = [str(params_file or params_file_for(scenario))] if name == CONTROLLER else []
        actions.append({"package": package, "executable": executable, "name": name,
                        "parameters": [*files, values_of_node],
                        "additional_env": pinned_variables()})  # the same numbers (docs/portable_numbers.md)
    if "view_port" in given:  # the live view beside the graph, as `fxtsmc bringup --view PORT`
        actions.append({"package": "fxtsmc_bringup", "executable": "view", "name": "fxtsmc_view",
                        "parameters": [{"port": _number(launch_file, "view_port", given["view_port"], int)}],
                        "additional_env": pinned_variables()})
    return actions


def launch_description(launch_file: str, arguments: tuple[str, ...], preset: dict[str, str] | None = None):
    """The LaunchDescription of `launch_file`: its `arguments` (names of ARGUMENTS) declared,
    empty by default (omitted), and its nodes made when launched from the `preset` (the
    arguments it fixes) and the arguments given."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument, OpaqueFunction
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node

    preset = preset or {}

    def nodes(context):
        values = {name: LaunchConfiguration(name).perform(context) for name in arguments}
        given = given_arguments(launch_file, arguments, preset, values)
        return [Node(output="screen", **action) for action in node_actions(launch_file, given)]

    def description(name: str) -> str:
        option = ARGUMENTS[name].option
        return (f"omitted: {preset[name] if name in preset else ARGUMENTS[name].omitted}"
                + (f" (as fxtsmc bringup {option})" if option else ""))

    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value="", description=description(name)) for name in arguments),
        OpaqueFunction(function=nodes),
    ])
