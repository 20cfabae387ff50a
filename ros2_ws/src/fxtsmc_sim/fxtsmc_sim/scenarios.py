"""The paper's simulation scenarios (section 4), on our 3-DOF arm.

paper68: q(0) = [0, 0, 90°] ⇒ e(0) = [−10°, 10°, 10°]   (eq. 68; the third entry follows from
         q_d(0) = [10°, −10°, 80°], as scenario (69) confirms)
paper69: q(0) = [−90°, 90°, −20°] ⇒ e(0) = [−100°, 100°, −100°]   (eq. 69, Remark 8)
Both start at rest, track PAPER_REFERENCE for 10 s under PAPER_PERTURBATION.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from fxtsmc_sim.perturbation import PAPER_PERTURBATION, SmoothPerturbation
from fxtsmc_sim.reference import PAPER_REFERENCE, SinusoidSum
from fxtsmc_sim.robot import ARM3, ARM3_JOINT_NAMES, ARM3_URDF_PATH


@dataclasses.dataclass(frozen=True)
class RobotSpec:
    """What the plant needs to load a robot: URDF, joints in command order, D, actuator limits."""

    name: str
    urdf_path: Path
    joint_names: tuple[str, ...]
    damping: tuple[float, ...]  # diagonal of D, N·m·s/rad
    effort_limits: tuple[float, ...]  # N·m, as in the URDF

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)


ARM3_ROBOT = RobotSpec(
    name="arm3",
    urdf_path=ARM3_URDF_PATH,
    joint_names=ARM3_JOINT_NAMES,
    damping=ARM3.damping,
    effort_limits=ARM3.effort_limits,
)


@dataclasses.dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    description: str
    robot: RobotSpec
    q0: np.ndarray  # rad
    q_dot0: np.ndarray  # rad/s
    reference: SinusoidSum
    perturbation: SmoothPerturbation
    duration_s: float = 10.0

    @property
    def initial_error(self) -> np.ndarray:
        return self.q0 - self.reference.sample(0.0).q_d


SCENARIOS = {
    "paper68": Scenario(
        name="paper68",
        description="eq. (68): q(0) = [0, 0, 90] deg, e(0) = [-10, 10, 10] deg",
        robot=ARM3_ROBOT,
        q0=np.radians([0.0, 0.0, 90.0]),
        q_dot0=np.zeros(3),
        reference=PAPER_REFERENCE,
        perturbation=PAPER_PERTURBATION,
    ),
    "paper69": Scenario(
        name="paper69",
        description="eq. (69): q(0) = [-90, 90, -20] deg, e(0) = [-100, 100, -100] deg",
        robot=ARM3_ROBOT,
        q0=np.radians([-90.0, 90.0, -20.0]),
        q_dot0=np.zeros(3),
        reference=PAPER_REFERENCE,
        perturbation=PAPER_PERTURBATION,
    ),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called `name`; KeyError listing the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(sorted(SCENARIOS))}") from None
