"""The controller's configuration per robot: joints, gains, torque limit and the implicit
switching variant's inertia bound, turned into the controller's types from the robot's params
file in fxtsmc_robots (`fxtsmc_robots.robots.controller_parameters`), the one place they are
written. `controller_config(robot)` (a robot row, or its name) is what the in-process loop uses by
default and what the controller node loads with `--params-file`, so `fxtsmc simulate` and
`fxtsmc bringup` run the same controller; any URDF's row carries the params file it was given.

arm3: the paper's gains (section 4) and the arm's URDF effort limits (config/paper.yaml).
iiwa7: gains scaled to the KUKA iiwa's joints (config/iiwa7.yaml). Its wrist is very light
(effective inertia 1/(H⁻¹)_ii ≈ 0.3, 1.4, 0.08, 0.26, 0.011, 0.008, 0.001 kg·m² at q_d(0)), and
a torque held for one control period h moves ė_i by about τ_i h (H⁻¹)_ii, so K_s is scaled to
each joint: large enough to beat gravity (max |g_i| ≈ 0, 54, 15, 15, 0.5, 0.3, 0 N·m) and
small enough that the held switching term does not shake the wrist (K_s,7 h (H⁻¹)_77 ≈ 0.5
rad/s at 1 kHz). K_v multiplies ‖s‖² s with s of all joints (‖s‖ ≈ 130 rad/s at e(0)), so it
is kept tiny on the wrist. λ_s = 1.5 (> 1/tanh(1), condition (10)) rather than 2 tames the
growth |s|^{λ_s tanh(s²)} of τ_s for |s| > 1. The wrist gets a stiffer surface (Λ = 200,
K_e = 300) to filter its chattering. The controller saturates at 20, 20, 2 N·m on joints
5-7 (the URDF's 300 N·m elsewhere; the plant enforces 300 N·m on all): a saturated torque held
for 1 ms on joint 7 would otherwise move ė_7 by 300 rad/s and the sampled loop limit-cycles.
k(t) is one scalar added to every joint's K_s, so its coefficients are small (0.01).
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_robots.robots import RobotSpec, controller_parameters, get_robot

@dataclasses.dataclass(frozen=True, eq=False)
class ControllerConfig:
    joints: tuple[str, ...]  # in command order
    gains: Gains
    torque_limit: tuple[float, ...]  # N·m, symmetric saturation of τ
    params_file: Path  # the robot's params file (fxtsmc_robots/config, the repository's config/, or a user's)
    inertia_bound: tuple[float, ...]  # m̂ per joint of the implicit switching variant, kg·m²
    parameters: dict  # every controller node parameter the file sets, torque_limit filled in

    def ros_parameters(self) -> dict:
        """The controller node's parameters, as the params file's ros__parameters hold them."""
        return dict(self.parameters)

    def switching(self, period_s: float, **overrides) -> Switching:
        """The file's sampling of the switching term (its `switching`, `boundary_width`,
        `inertia_bound`, `integral_gain`, where set) at control period `period_s`; `overrides`
        (variant=..., or a field; None: the file's) win. ValueError as Switching's."""
        fields = {"variant": self.parameters.get("switching"),
                  **{name: self.parameters.get(name) for name in ("boundary_width", "inertia_bound", "integral_gain")}}
        fields.update({name: value for name, value in overrides.items() if value is not None})
        return Switching(period_s=period_s, **{name: value for name, value in fields.items() if value is not None})

CONFIG_KEYS = ("joints", "inertia_bound", *(field.name for field in dataclasses.fields(Gains)))  # a file must set


@functools.cache
def controller_config(robot: str | RobotSpec) -> ControllerConfig:
    """The controller configuration of `robot`: a row with a `params_file` (any URDF's, from
    fxtsmc_robots.urdf_robot.robot_from_urdf(..., params_file=...)), or the name of one of
    ROBOTS (KeyError listing the known ones). ValueError naming the file when it leaves out a
    gain, the joints or the inertia bound, names other joints than the robot's, or holds gains
    that `Gains` refuses."""
    spec = get_robot(robot) if isinstance(robot, str) else robot
    parameters = controller_parameters(spec)
    missing = [key for key in CONFIG_KEYS if key not in parameters]
    if missing:
        raise ValueError(f"{spec.params_file}: sets no {', '.join(missing)} (the controller's parameters of "
                         f"{spec.name}'s {spec.n_joints} joints)")
    if tuple(parameters["joints"]) != spec.joint_names:
        raise ValueError(f"{spec.params_file}: joints {list(parameters['joints'])} are not {spec.name}'s "
                         f"{list(spec.joint_names)}")
    gains = Gains(**{field.name: parameters[field.name] for field in dataclasses.fields(Gains)})
    return ControllerConfig(
        joints=tuple(parameters["joints"]), gains=gains, torque_limit=tuple(parameters["torque_limit"]),
        params_file=spec.params_file, inertia_bound=tuple(parameters["inertia_bound"]),
        parameters=parameters)
