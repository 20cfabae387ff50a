"""The robots of the suite, one row each: every fact a plant, a controller or an experiment needs.

Adding a robot means adding a row here (and its URDF and parameters file next to this module):
the plant loads `urdf_path` with `joint_names`, `damping` and `effort_limits` (and locks
`held_joints`); the controller reads its default parameters (gains, torque limit, law, switching
and the implicit variant's inertia bound) from `params_file` (`controller_parameters`); laws that
need an exact model use `analytic_model`, which only arm3 has. The row of any other URDF:
`urdf_robot.robot_from_urdf`.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path
from typing import Callable

import yaml

from fxtsmc_robots import iiwa7
from fxtsmc_robots.arm3 import ARM3, ARM3_JOINT_NAMES, ARM3_URDF_PATH, Arm3Model

CONFIG_DIR = Path(__file__).parent / "config"  # the controller's parameters files, one per robot


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """One robot: URDF, joints in command order, D, actuator limits, what the controller needs."""

    name: str
    urdf_path: Path
    joint_names: tuple[str, ...]
    damping: tuple[float, ...]  # diagonal of D, N·m·s/rad
    effort_limits: tuple[float, ...]  # N·m, as in the URDF (the plant enforces them)
    params_file: Path | None  # the controller node's parameters (gains, torque limit, law, ...); None: none yet
    position_limits: tuple[tuple[float, float], ...] | None = None  # (lower, upper) rad; None: none
    analytic_model: Callable[[], object] | None = None  # H, C, D, g in closed form, if known
    held_joints: tuple[str, ...] = ()  # movable joints the plant locks where they load (e.g. fingers)
    inertia_repairs: tuple[str, ...] = ()  # inertia tensors repaired on loading (urdf_robot, --repair-inertia)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)


ARM3_ROBOT = RobotSpec(
    name="arm3",
    urdf_path=ARM3_URDF_PATH,
    joint_names=ARM3_JOINT_NAMES,
    damping=ARM3.damping,
    effort_limits=ARM3.effort_limits,
    params_file=CONFIG_DIR / "paper.yaml",
    analytic_model=lambda: Arm3Model(ARM3),
)

IIWA7_ROBOT = RobotSpec(
    name="iiwa7",
    urdf_path=iiwa7.IIWA7_URDF_PATH,
    joint_names=iiwa7.IIWA7_JOINT_NAMES,
    damping=iiwa7.IIWA7_DAMPING,
    effort_limits=iiwa7.IIWA7_EFFORT_LIMITS,
    params_file=CONFIG_DIR / "iiwa7.yaml",
    position_limits=iiwa7.IIWA7_POSITION_LIMITS,
)

ROBOTS = {robot.name: robot for robot in (ARM3_ROBOT, IIWA7_ROBOT)}


def get_robot(name: str) -> RobotSpec:
    """The robot called `name`; KeyError listing the known ones."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise KeyError(f"unknown robot {name!r}; known: {', '.join(sorted(ROBOTS))}") from None


@functools.cache
def _parameters_file(path: Path) -> dict:
    """The controller's section of a params file; ValueError naming the file when it has none."""
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ValueError(f"{path}: does not parse as YAML ({' '.join(str(error).split())})") from None
    section = document.get("fxtsmc_controller") if isinstance(document, dict) else None
    parameters = section.get("ros__parameters") if isinstance(section, dict) else None
    if not isinstance(parameters, dict):
        raise ValueError(f"{path}: no fxtsmc_controller: ros__parameters: section (the controller node's params file)")
    return parameters


def controller_parameters(robot: str | RobotSpec) -> dict:
    """The controller node's default parameters for `robot` (a row, or the name of one of
    ROBOTS), as its params file holds them (a new dict each call). A file may leave out
    `torque_limit`: then it is the URDF's effort limits, filled in here. ValueError naming the
    robot or the file when there is no params file, or it has no controller section; OSError
    when it cannot be read."""
    spec = get_robot(robot) if isinstance(robot, str) else robot
    if spec.params_file is None:
        raise ValueError(f"{spec.name}: no params file (the controller's gains) for this robot")
    return {"torque_limit": list(spec.effort_limits), **_parameters_file(spec.params_file)}
