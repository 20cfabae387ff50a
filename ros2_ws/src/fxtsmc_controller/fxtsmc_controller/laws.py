"""Every law the suite can run, by name, behind one call signature.

    law(q, q_dot, ref) -> LawTerms,   ref = (q_d, q̇_d, q̈_d)

"fxtsmc" is the paper's law (8) with its switching term sampled as `Switching` says (no model);
the others are `comparison_laws.COMPARISON_LAWS`, which need the robot's exact model. The
controller node, `fxtsmc simulate`, `fxtsmc compare` and the in-process loop all build their
law with `law_for_robot`. Adding a law is one place: a row of COMPARISON_LAWS (LAW_NAMES, the
CLI's choices, the node's `law` parameter and `fxtsmc compare` all come from it).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from fxtsmc_controller.comparison_laws import COMPARISON_LAWS
from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import LawTerms
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_controller.sampled_law import INTEGRAL_VARIANT, SurfaceIntegral, Switching, sampled_control_torque
from fxtsmc_robots.robots import ROBOTS, RobotSpec

PAPER_LAW = "fxtsmc"
LAW_NAMES = (PAPER_LAW, *COMPARISON_LAWS)

Law = Callable[[np.ndarray, np.ndarray, tuple], LawTerms]


def make_law(name: str, *, gains: Gains, torque_limit, switching: Switching = Switching(),
             model=None) -> Law:
    """The law called `name`. `gains` and `switching` configure the paper's law; a comparison
    law uses its documented gains and needs `model` (mass_matrix, coriolis_matrix,
    gravity_torque, damping_matrix). ValueError naming the law otherwise."""
    limit = np.asarray(torque_limit, dtype=float)
    if name == PAPER_LAW:
        if switching.variant == INTEGRAL_VARIANT:
            return IntegralLaw(gains, limit, switching)

        def paper_law(q, q_dot, ref) -> LawTerms:
            return sampled_control_torque(q, q_dot, ref[0], ref[1], gains, limit, switching)
        return paper_law
    if name not in COMPARISON_LAWS:
        raise ValueError(f"law: unknown law {name!r}; known: {', '.join(LAW_NAMES)}")
    if model is None:
        raise ValueError(f"law: {name} needs the robot's exact model, and this robot has none here")
    return COMPARISON_LAWS[name](model, limit)


class IntegralLaw:
    """The paper's law with the implicit_integral sampling: a Law that keeps its SurfaceIntegral.

    `law(q, q_dot, ref, key=None)`: one sample; a `key` equal to the last one (the same state
    again) is not integrated twice. `reset()`: a new run. `take_integral_from(old)`: carry the
    integral torque of the law it replaces (new gains or m̂ at run time), bumpless.
    """

    def __init__(self, gains: Gains, torque_limit: np.ndarray, switching: Switching) -> None:
        switching.sampler(gains.n_joints)  # its checks against the joints, before any sample
        self.gains, self.torque_limit, self.switching = gains, torque_limit, switching
        self.integral = SurfaceIntegral(gains.n_joints)

    def __call__(self, q, q_dot, ref, key=None) -> LawTerms:
        self.integral.begin(key)
        return sampled_control_torque(q, q_dot, ref[0], ref[1], self.gains, self.torque_limit, self.switching,
                                      self.integral)

    def reset(self) -> None:
        self.integral.reset()

    def take_integral_from(self, old) -> None:
        """Start from `old`'s integral torque (an IntegralLaw of the same joints); from zero otherwise."""
        if isinstance(old, IntegralLaw) and old.integral.x.size == self.integral.x.size:
            self.integral.x = old.integral.x.copy()
            n = self.gains.n_joints
            self.integral.rescaled(old.switching.integral_weight(n), self.switching.integral_weight(n))


def robot_for_joints(joints) -> RobotSpec | None:
    """The robot of fxtsmc_robots.robots whose joints are `joints` (in order), or None."""
    joints = tuple(joints)
    return next((robot for robot in ROBOTS.values() if robot.joint_names == joints), None)


def law_for_robot(robot: RobotSpec | tuple, name: str = PAPER_LAW, *, gains: Gains | None = None,
                  torque_limit=None, switching: Switching = Switching()) -> Law:
    """Law `name` for `robot` (a RobotSpec, or its joint names in command order): the exact
    model of a comparison law is the robot's `analytic_model` (fxtsmc_robots.robots); `gains`
    and `torque_limit` default to the robot's controller configuration (robot_gains: its
    params_file, so any URDF's row given one).
    ValueError naming the law and the robot when the law is unknown, when a comparison law
    needs a model the robot lacks, or when defaults are asked of joints no robot has."""
    spec = robot if isinstance(robot, RobotSpec) else robot_for_joints(robot)
    label = spec.name if spec is not None else f"with joints {list(robot)}"
    if name != PAPER_LAW and name in COMPARISON_LAWS and (spec is None or spec.analytic_model is None):
        with_model = [r.name for r in ROBOTS.values() if r.analytic_model is not None]
        raise ValueError(f"law: {name} needs the robot's exact model (analytic_model in fxtsmc_robots.robots), "
                         f"and robot {label} has none; it runs on {', '.join(with_model)}, "
                         f"the robot's law here is {PAPER_LAW}")
    if gains is None or torque_limit is None:
        if spec is None:
            raise ValueError(f"law: no robot {label} in fxtsmc_robots.robots, so no default gains or torque limit")
        config = controller_config(spec)
        gains = config.gains if gains is None else gains
        torque_limit = config.torque_limit if torque_limit is None else torque_limit
    model = None if spec is None or spec.analytic_model is None or name == PAPER_LAW else spec.analytic_model()
    return make_law(name, gains=gains, torque_limit=torque_limit, switching=switching, model=model)
