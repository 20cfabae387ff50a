"""The plant node's and the trajectory node's ROS parameters: one table each, and their pure
cross-field checks (tested without ROS; fxtsmc_node.parameter_table does the rest).

Read-only is every parameter a running node could not honour: what builds the plant (scenario,
urdf or robot_description, rates, mode), what only the start handshake reads (min_subscribers,
autostart: `~/start` is the run-time route), the horizon a run ends at (a plant that has stopped
does not restart when it is raised), and the trajectory's scenario, robot and grids (the plant's
rates). The
others are validated and applied: the plant reads them at every physics step or handshake
tick, the trajectory node at every clock tick. A run-time parameter of the other stepping mode
(the watchdog and the pace are free mode's, the republish timeout lockstep's) would do
nothing, so it is refused too.
"""

from __future__ import annotations

import dataclasses
import math

from fxtsmc_node.parameter_table import ParameterError, ParameterSpec, check_values, declare_table
from fxtsmc_robots.urdf_robot import ROBOT_DESCRIPTION, ROBOT_DESCRIPTION_ROOT
from fxtsmc_sim.free_running import DEFAULT_WARN_LATE_COMMANDS, MAX_REAL_TIME_FACTOR
from fxtsmc_sim.plant import physics_steps_per_control_step
from fxtsmc_sim.robot_source import URDF, scenario_of, source_problem
from fxtsmc_sim.scenarios import SCENARIOS, Scenario

MODES = ("lockstep", "free")
POSITIVE = (0.0, math.inf)  # with exclusive_low: > 0
ROBOT_SOURCES = (URDF, ROBOT_DESCRIPTION)
ROBOT_SOURCE_ROWS = (*ROBOT_SOURCES, ROBOT_DESCRIPTION_ROOT)  # declared and checked before the scenario
WITH_A_URDF = (f"; with {URDF} or {ROBOT_DESCRIPTION} given it reads the robot's name (its scenario by "
               "scenario_from_urdf's rule) and takes no other value")
# The robot of any URDF instead of a built-in scenario's (fxtsmc_sim.robot_source), read-only.
ROBOT_SOURCE_PARAMETERS = (
    ParameterSpec(URDF, "string", "", "", None,
                  "a URDF file: the robot (its revolute joints, effort limits, D) instead of the scenario's; "
                  "empty: none", True),
    ParameterSpec(ROBOT_DESCRIPTION, "string", "", "", None,
                  f"the URDF's XML text, as ROS passes a robot (instead of urdf; package://PKG/ meshes from the "
                  f"ament index, relative ones from {ROBOT_DESCRIPTION_ROOT}); empty: none", True),
    ParameterSpec(ROBOT_DESCRIPTION_ROOT, "string", "", "", None,
                  f"the folder {ROBOT_DESCRIPTION}'s relative meshes (and package:// ones of a package the ament "
                  "index lacks, as PyBullet reads them) resolve from, e.g. the URDF file's folder; empty: the "
                  "working directory", True),
)

PLANT_PARAMETERS = (
    ParameterSpec("scenario", "string", "paper68", "", None,
                  "robot, initial state and perturbation (fxtsmc_sim.scenarios)" + WITH_A_URDF, True,
                  tuple(SCENARIOS)),
    *ROBOT_SOURCE_PARAMETERS,
    ParameterSpec("physics_rate_hz", "double", 1000.0, "Hz", POSITIVE,
                  "PyBullet steps per sim second; a whole multiple of control_rate_hz", True, exclusive_low=True),
    ParameterSpec("control_rate_hz", "double", 1000.0, "Hz", POSITIVE,
                  "states published (and commands awaited, in lockstep) per sim second", True, exclusive_low=True),
    ParameterSpec("mode", "string", "lockstep", "", None,
                  "lockstep: wait for the command answering each state; free: physics paced by the wall "
                  "clock at real_time_factor, the newest command held (zero-order hold)", True, MODES),
    ParameterSpec("perturbation", "bool", True, "", None,
                  "whether the scenario's τ_p acts (and is published on /perturbation); applied at the "
                  "next physics step"),
    ParameterSpec("duration_s", "double", 0.0, "s", (0.0, math.inf),
                  "sim time at which the plant publishes its last state and stops; 0: the scenario's "
                  "horizon in lockstep, none in free mode (it runs until stopped)", True),
    ParameterSpec("republish_timeout_s", "double", 0.5, "s", POSITIVE,
                  "lockstep: wall time without an answer after which the current state is republished; "
                  "applied at the next check", exclusive_low=True),
    ParameterSpec("watchdog_timeout_s", "double", 0.1, "s", POSITIVE,
                  "free mode: wall time without a valid command after which the torque is zeroed, and "
                  "the age of a state whose command is never applied; applied at the next tick",
                  exclusive_low=True),
    ParameterSpec("min_subscribers", "integer", 1, "", (0, math.inf),
                  "subscriptions of /joint_states matched before state 0 goes out", True),
    ParameterSpec("autostart", "bool", True, "", None,
                  "start once matched; false: also wait for ~/start (std_srvs/Trigger)", True),
    ParameterSpec("clock_rate_hz", "double", 100.0, "Hz", POSITIVE,
                  "/clock ticks per sim second, each with the /perturbation window up to the next: at the "
                  "first state at or after each tick time (so at most control_rate_hz), and also with a "
                  "republished state and the last one", True, exclusive_low=True),
    ParameterSpec("tf_rate_hz", "double", 100.0, "Hz", (0.0, math.inf),
                  "/tf (the movable joints' link transforms, for a viewer) per sim second: at the first state at "
                  "or after each tick time (so at most control_rate_hz), and with the last one; 0: no /tf "
                  "(/robot_description and /tf_static still go out once)", True),
    ParameterSpec("real_time_factor", "double", 1.0, "sim s per wall s", (0.0, MAX_REAL_TIME_FACTOR),
                  "free mode: sim seconds per wall second the physics keeps; applied at once (the steps due "
                  "at the old pace first)", exclusive_low=True),
    ParameterSpec("encoder_counts_per_rev", "integer", 0, "counts/rev", (0, math.inf),
                  "the published q is quantised as an encoder of this many counts per revolution would give "
                  "it, round(q/Δ)·Δ with Δ = 2π/N (the velocity stays the true one); 0: exact positions", True),
    ParameterSpec("warn_late_commands", "double", DEFAULT_WARN_LATE_COMMANDS, "", (0.0, 1.0),
                  "free mode: the status is WARN while more than this fraction of the control periods of the "
                  "last second of sim time had their command come after the next state; applied at the next "
                  "status"),
    ParameterSpec("command_delay_steps", "integer", 0, "physics steps", (0, math.inf),
                  "fault injection: a command takes effect no earlier than this many physics steps after the "
                  "state it answers (in lockstep exactly then, as the in-process loop's command_delay_steps); "
                  "the status WARNs while it is > 0; applied to the commands received from then on"),
    ParameterSpec("coulomb_friction", "double_array", (0.0,), "N·m", (0.0, math.inf),
                  "Coulomb friction F_c: one value (every joint) or one per joint, acting against q̇ at every "
                  "physics step (stick-slip, PyBullet's constraint solver); 0: none", True),
)

TRAJECTORY_PARAMETERS = (
    ParameterSpec("scenario", "string", "paper68", "", None,
                  "the reference (and its joints) of this scenario (fxtsmc_sim.scenarios)" + WITH_A_URDF, True,
                  tuple(SCENARIOS)),
    *ROBOT_SOURCE_PARAMETERS,
    ParameterSpec("time_grid_hz", "double", 0.0, "Hz", (0.0, math.inf),
                  "the plant's physics rate: stamps are snapped to its grid before sampling; 0: none", True),
    ParameterSpec("control_rate_hz", "double", 1000.0, "Hz", POSITIVE,
                  "the plant's control rate: the window's points lie on its grid", True, exclusive_low=True),
    ParameterSpec("window_s", "double", 0.1, "s", POSITIVE,
                  "sim time of reference per /reference message; at a clock tick t, windows go out until "
                  "they reach t + window_s (keep it at least the plant's clock period); applied at the next "
                  "tick", exclusive_low=True),
    ParameterSpec("horizon_s", "double", 0.0, "s", (0.0, math.inf),
                  "no point is sent past this sim time (the run's duration); 0: no horizon; applied at the "
                  "next tick"),
)

# The run-time parameters that act in one stepping mode only.
_MODE_OF = {"republish_timeout_s": "lockstep", "watchdog_timeout_s": "free", "real_time_factor": "free",
            "warn_late_commands": "free"}


def plant_rates_rule(control_rate_hz: float, physics_rate_hz: float) -> int:
    """Physics steps per control step (a whole number >= 1); ParameterError naming both rates otherwise."""
    try:
        return physics_steps_per_control_step(control_rate_hz, physics_rate_hz)
    except ValueError as error:
        raise ParameterError(f"physics_rate_hz, control_rate_hz: {error}") from None


def tf_steps_rule(tf_rate_hz: float, physics_rate_hz: float) -> int:
    """Physics steps between /tf ticks (0: no /tf); at least 1, so a rate above the physics rate
    gives /tf with every state."""
    return 0 if tf_rate_hz == 0.0 else max(1, round(physics_rate_hz / tf_rate_hz))


def mode_rule(name: str, mode: str) -> None:
    """ParameterError when setting `name` at run time would do nothing in `mode` (it acts in the other)."""
    wanted = _MODE_OF.get(name)
    if wanted is not None and wanted != mode:
        raise ParameterError(f"{name}: acts in {wanted} mode only, and this plant runs {mode} (mode is read-only)")


def scenario_conflict(scenario: str, robot_name: str, source: str) -> str | None:
    """Why `scenario` cannot be set beside a robot from `source` (urdf or robot_description)
    whose name is robot_name, or None when it is that name (what the parameter reads then)."""
    if scenario == robot_name:
        return None
    return (f"scenario: {scenario!r} conflicts with {source}, whose robot {robot_name!r} has its own scenario "
            f"(scenario_from_urdf); give one of them (with {source}, scenario reads {robot_name!r})")


def declare_scenario_table(node, table) -> tuple[dict, Scenario]:
    """Declare `table` (PLANT_PARAMETERS or TRAJECTORY_PARAMETERS) on `node` and check it:
    ({name: value}, the scenario). The robot's source first: with `urdf` or `robot_description`
    the scenario is the URDF robot's (robot_source.scenario_of) and the `scenario` row is declared
    with the robot's name as its default and only choice, so that it reads the truth. ParameterError
    for both sources, an unusable URDF (its one-line reason, naming the file), a scenario that
    conflicts with the URDF, or any value its row refuses."""
    sources_table = [spec for spec in table if spec.name in ROBOT_SOURCE_ROWS]
    sources = check_values(sources_table, declare_table(node, sources_table))
    problem = source_problem(sources[URDF], sources[ROBOT_DESCRIPTION], sources[ROBOT_DESCRIPTION_ROOT])
    if problem:
        raise ParameterError(problem)
    source = next((name for name in ROBOT_SOURCES if sources[name]), None)
    scenario = None
    if source is not None:
        try:
            scenario = scenario_of(**{source: sources[source]},
                                   robot_description_root=sources[ROBOT_DESCRIPTION_ROOT])
        except ValueError as error:  # its message names the file (or robot_description) and the reason
            reason = str(error)
            raise ParameterError(reason if reason.startswith(f"{source}:") else f"{source}: {reason}") from None
    rest = [dataclasses.replace(spec, default=scenario.name, choices=(scenario.name,))
            if scenario is not None and spec.name == "scenario" else spec
            for spec in table if spec.name not in ROBOT_SOURCE_ROWS]
    declared = declare_table(node, rest)
    problem = None if scenario is None else scenario_conflict(declared["scenario"], scenario.name, source)
    if problem:
        raise ParameterError(problem)
    values = check_values(rest, declared)
    return {**sources, **values}, scenario or scenario_of(values["scenario"])
