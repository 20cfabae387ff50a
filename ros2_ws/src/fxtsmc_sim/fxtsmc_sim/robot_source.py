"""Where a run's robot and scenario come from: a built-in scenario by name, or any robot from its
URDF, a file (`urdf`) or the URDF's XML text (`robot_description`, as ROS passes it), whose
scenario is `scenarios.scenario_from_urdf`'s (named after the robot). The plant and trajectory
nodes, `fxtsmc simulate`, `bringup` and `sweep` all take their scenario from `scenario_of`.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from fxtsmc_robots.urdf_robot import ROBOT_DESCRIPTION, ROBOT_DESCRIPTION_ROOT, robot_from_urdf
from fxtsmc_sim.scenarios import Scenario, get_scenario, scenario_from_urdf

URDF = "urdf"  # the file's parameter (and, as --urdf, the option)


def source_problem(urdf: str | None, robot_description: str | None,
                   robot_description_root: str | None = None) -> str | None:
    """Why `urdf`, `robot_description` and `robot_description_root` cannot be used as given
    (both sources, a file given as XML text or XML text as a file, a root without the text or
    that is no folder), or None. Empty or None: not given."""
    if urdf and robot_description:
        return f"{URDF}, {ROBOT_DESCRIPTION}: give the robot one way, a file or its XML text, not both"
    if urdf and str(urdf).lstrip().startswith("<"):
        return f"{URDF}: expected a URDF file's path; the URDF's XML text goes in {ROBOT_DESCRIPTION}"
    if robot_description and not robot_description.lstrip().startswith("<"):
        return (f"{ROBOT_DESCRIPTION}: expected the URDF's XML text (starting with '<'), got "
                f"{robot_description[:60]!r}; a file's path goes in {URDF}")
    if robot_description_root and not robot_description:
        return (f"{ROBOT_DESCRIPTION_ROOT}: the folder {ROBOT_DESCRIPTION}'s meshes resolve from, given without "
                f"{ROBOT_DESCRIPTION} (a {URDF} file's meshes resolve from its own folder)")
    if robot_description_root and not Path(robot_description_root).is_dir():
        return f"{ROBOT_DESCRIPTION_ROOT}: {robot_description_root}: no such folder"
    return None


def scenario_of(scenario: str | None = None, *, urdf=None, robot_description: str | None = None,
                robot_description_root: str | None = None, params_file=None,
                repair_inertia: bool = False) -> Scenario:
    """The scenario of a run: built-in `scenario` by name (KeyError listing the known ones), or,
    when `urdf` (a path) or `robot_description` (XML text) is given, scenario_from_urdf of the
    robot's row. `params_file` (the controller's parameters) goes into the robot's row; for a
    built-in scenario it replaces the robot's default file. ValueError naming the file (or
    robot_description) and the reason for an unusable URDF (urdf_robot.UnusableUrdf), naming the
    joint for one too narrow for the scenario's rule, and for sources given wrongly
    (source_problem). `robot_description_root`: the folder robot_description's relative meshes
    resolve from (empty: the working directory). `repair_inertia`: robot_from_urdf's (the inertia
    tensors PyBullet rejects repaired instead of refused)."""
    problem = source_problem(urdf, robot_description, robot_description_root)
    if problem:
        raise ValueError(problem)
    source = urdf or robot_description
    params = None if params_file is None else Path(params_file)
    if source:
        return scenario_from_urdf(robot_from_urdf(str(source), params_file=params,
                                                  mesh_dir=robot_description_root or None,
                                                  repair_inertia=repair_inertia))
    chosen = get_scenario(scenario)
    if params is None:
        return chosen
    return dataclasses.replace(chosen, robot=dataclasses.replace(chosen.robot, params_file=params))
