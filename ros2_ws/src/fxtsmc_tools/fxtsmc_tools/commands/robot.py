"""`fxtsmc robot`: a robot's parameters and its model bounds (Properties 1, 3, 4), sampled: arm3 from
its analytic model, iiwa7 or any URDF through PyBullet."""

from __future__ import annotations

import argparse
import dataclasses
import json

from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds
from fxtsmc_robots.robots import IIWA7_ROBOT
from fxtsmc_robots.urdf_model import sample_urdf_property_bounds
from fxtsmc_robots.urdf_robot import UnusableUrdf, robot_from_urdf
from fxtsmc_tools.arguments import COMMANDS, MAX_ROBOT_SAMPLES, whole_number

HELP = COMMANDS["robot"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc robot", description=HELP)
    parser.add_argument("--robot", choices=("arm3", "iiwa7"), default="arm3", help="which robot (default arm3)")
    parser.add_argument("--samples", type=whole_number(1, MAX_ROBOT_SAMPLES, "about 2.3 GB of memory for arm3"),
                        default=None, help=f"sampled states (default 200000 for arm3, 20000 for iiwa7; "
                                           f"at most {MAX_ROBOT_SAMPLES})")
    parser.add_argument("--urdf", metavar="FILE",
                        help="any fixed-base URDF instead: its revolute joints controlled, prismatic ones held "
                             "(fxtsmc_robots.urdf_robot); a URDF it cannot use is refused with the reason")
    parser.add_argument("--seed", type=whole_number(0), default=0)
    parser.add_argument("--json", action="store_true")
    return parser


def main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    samples = args.samples if args.samples is not None else (200_000 if args.robot == "arm3" else 20_000)
    if args.urdf is not None:
        try:
            row = robot_from_urdf(args.urdf)
        except UnusableUrdf as error:
            parser.error(str(error))
        return _robot_from_urdf(args, row, samples, f"{row.name}: {row.n_joints} controlled joints ({args.urdf})")
    if args.robot == "iiwa7":
        return _robot_from_urdf(args, IIWA7_ROBOT, samples,
                                "iiwa7: KUKA LBR iiwa, 7 revolute joints (pybullet_data kuka_iiwa/model.urdf)")
    bounds = sample_property_bounds(Arm3Model(ARM3), n_samples=samples, seed=args.seed)
    if args.json:
        print(json.dumps({"parameters": dataclasses.asdict(ARM3), "bounds": dataclasses.asdict(bounds)}))
        return 0
    print("arm3: base yaw, shoulder pitch, elbow pitch (fxtsmc_robots/urdf/arm3.urdf)")
    for field in dataclasses.fields(ARM3):
        print(f"  {field.name:16s} {getattr(ARM3, field.name)}")
    print(f"sampled bounds ({bounds.n_samples} states, seed {bounds.seed}; estimates, see Remark 1):")
    print(f"  lambda_h = {bounds.lambda_h:.6f} kg·m²   (Property 1; paper's robot 0.0873)")
    print(f"  lambda_H = {bounds.lambda_H:.6f} kg·m²   (Property 1; paper's robot 4.6129)")
    print(f"  k_c      = {bounds.k_c:.6f} kg·m²   (Property 3)")
    print(f"  k_g      = {bounds.k_g:.6f} N·m     (Property 4)")
    return 0


def _robot_from_urdf(args: argparse.Namespace, robot, samples: int, title: str) -> int:
    """The row of a robot the plant loads from its URDF, and its model bounds sampled through
    PyBullet (urdf_model.sample_urdf_property_bounds)."""
    bounds = sample_urdf_property_bounds(robot, n_samples=samples, seed=args.seed)
    spec = {"urdf_path": str(robot.urdf_path), "joint_names": list(robot.joint_names),
            "damping": list(robot.damping), "effort_limits": list(robot.effort_limits),
            "position_limits": [list(x) for x in robot.position_limits], "held_joints": list(robot.held_joints)}
    if args.json:
        print(json.dumps({"parameters": spec, "bounds": dataclasses.asdict(bounds)}))
        return 0
    print(title)
    for name, value in spec.items():
        print(f"  {name:16s} {value}")
    print(f"sampled bounds ({bounds.n_samples} states within the joint limits, seed {bounds.seed}; "
          "estimates, see Remark 1):")
    print(f"  lambda_h = {bounds.lambda_h:.6f} kg·m²   (Property 1)")
    print(f"  lambda_H = {bounds.lambda_H:.6f} kg·m²   (Property 1)")
    print(f"  k_c      = {bounds.k_c:.6f} kg·m²   (Property 3)")
    print(f"  k_g      = {bounds.k_g:.6f} N·m     (Property 4)")
    return 0
