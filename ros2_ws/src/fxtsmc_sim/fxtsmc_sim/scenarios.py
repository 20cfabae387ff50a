"""The paper's simulation scenarios (section 4), on our 3-DOF arm, and one on a 7-DOF arm.

paper68: q(0) = [0, 0, 90°] ⇒ e(0) = [−10°, 10°, 10°]   (eq. 68; the third entry follows from
         q_d(0) = [10°, −10°, 80°], as scenario (69) confirms)
paper69: q(0) = [−90°, 90°, −20°] ⇒ e(0) = [−100°, 100°, −100°]   (eq. 69, Remark 8)
Both start at rest, track PAPER_REFERENCE for 10 s under PAPER_PERTURBATION.
iiwa7:   the KUKA iiwa of pybullet_data (fxtsmc_robots.iiwa7), the same form: six sinusoids per
         joint (IIWA7_REFERENCE), a three-sinusoid perturbation per joint (IIWA7_PERTURBATION),
         e(0) = ±10° per joint as in (68), from rest, 10 s.
Any URDF (`scenario_from_urdf`): the same form, built from the robot's row alone (its joint
limits and effort limits), so that a robot nobody tuned has a scenario too.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fxtsmc_robots.robots import ARM3_ROBOT, IIWA7_ROBOT, RobotSpec
from fxtsmc_sim.perturbation import PAPER_PERTURBATION, SmoothPerturbation
from fxtsmc_sim.reference import PAPER_PRIMES, PAPER_REFERENCE, SinusoidSum, six_sinusoid_reference


# q_d(0) = [10, 30, -10, -60, 10, 45, 10] deg: a bent arm away from the stretched-up singularity.
# Joints 1-3 keep the paper's primes; joints 4-7 use primes <= 71 chosen the same way (no two of a
# joint's frequencies within 1 % of a harmonic ratio m/q, q <= 3), 0.14 Hz to 0.84 Hz. First
# amplitudes 0.20 ... 0.10 rad: every q_d stays at least 45 deg inside the joint limits.
IIWA7_PRIMES = (*PAPER_PRIMES, (7, 17, 19, 23, 61, 71), (2, 3, 5, 29, 47, 59), (5, 11, 37, 43, 53, 71),
                (7, 13, 31, 41, 61, 67))
IIWA7_REFERENCE = six_sinusoid_reference(
    np.radians([10.0, 30.0, -10.0, -60.0, 10.0, 45.0, 10.0]), [0.20, 0.15, 0.12, 0.15, 0.12, 0.12, 0.10],
    IIWA7_PRIMES)
# The paper's form (weights 0.5, 0.3, 0.2; joints 1-3 with PAPER_PERTURBATION's frequencies and
# phases), amplitudes small enough for (17) with the gains of config/iiwa7.yaml:
# lambda_min(K_s) mu_s = 0.5 * 0.76 = 0.38 N·m > delta = ||a|| = 0.163 N·m (K_s,7 = 0.5 is the least).
IIWA7_PERTURBATION = SmoothPerturbation(
    amplitude=[0.1, 0.1, 0.05, 0.05, 0.025, 0.025, 0.01],  # δ = ‖a‖ ≈ 0.163 N·m
    frequency=[*PAPER_PERTURBATION.frequency.tolist(), [1.5, 2.7, 3.9], [1.2, 3.3, 4.3], [1.9, 2.5, 4.9],
               [1.4, 3.1, 4.4]],
    phase=[*PAPER_PERTURBATION.phase.tolist(), [0.2, 1.2, 2.2], [0.9, 1.7, 0.1], [0.4, 2.6, 1.4],
           [1.1, 0.6, 2.9]],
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
    "iiwa7": Scenario(
        name="iiwa7",
        description="KUKA iiwa 7-DOF: e(0) = [-10, 10, 10, -10, 10, -10, 10] deg, as in eq. (68)",
        robot=IIWA7_ROBOT,
        q0=IIWA7_REFERENCE.offset + np.radians([-10.0, 10.0, 10.0, -10.0, 10.0, -10.0, 10.0]),
        q_dot0=np.zeros(7),
        reference=IIWA7_REFERENCE,
        perturbation=IIWA7_PERTURBATION,
    ),
}


def get_scenario(name: str) -> Scenario:
    """The scenario called `name`; KeyError listing the known ones otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(sorted(SCENARIOS))}") from None


# A scenario from any robot row (scenario_from_urdf): the rule, from the URDF's numbers alone.
DEFAULT_CONTROL_RATE_HZ = 1000.0  # a run's control rate unless told (simulate, bringup, launch): `make demo`'s
DEFAULT_PHYSICS_RATE_HZ = 10_000.0  # a run's physics rate unless told: 1e-4 s, the paper's Simulink MaxStep

URDF_INITIAL_ERROR_RAD = math.radians(10.0)  # |e_i(0)|, the size of (68); signs −, +, −, +, ...
URDF_FIRST_AMPLITUDE_RAD = 0.15  # A_i where the range allows (arm3's are 0.20, 0.15, 0.12)
URDF_LIMIT_MARGIN_RAD = math.radians(15.0)  # every q_d and q(0) at least this far inside the limits
URDF_PERTURBATION_FRACTION = 0.005  # a_i = 0.5 % of joint i's effort limit (arm3's: 0.2-0.3 %)
URDF_PERTURBATION_SEED = 0  # SmoothPerturbation.seeded: frequencies and phases
SINUSOID_SPAN = sum(1.0 / j for j in range(1, 7))  # |q_d − offset| ≤ A_i Σ 1/j = 2.45 A_i


def scenario_from_urdf(robot: RobotSpec, duration_s: float = 10.0) -> Scenario:
    """The scenario of any robot row (e.g. `fxtsmc_robots.urdf_robot.robot_from_urdf`), by rule:

    - q_d,i(0) the middle of joint i's limits (0 for a joint without finite limits);
    - six sinusoids per joint (IIWA7_PRIMES, cyclically beyond 7 joints), A_i =
      URDF_FIRST_AMPLITUDE_RAD or less, so that q_d stays URDF_LIMIT_MARGIN_RAD inside the limits;
    - e(0) = ±10° per joint (signs alternating from −), from rest;
    - τ_p with a_i = URDF_PERTURBATION_FRACTION of the effort limit, δ = ‖a‖ (the bound the gain
      designer meets (17) with), seeded frequencies and phases.
    ValueError naming the joint when its range is too narrow for e(0) and the margin.
    """
    n = robot.n_joints
    limits = robot.position_limits or ((-math.inf, math.inf),) * n
    offset, first_amplitude = np.zeros(n), np.zeros(n)
    for i, (lower, upper) in enumerate(limits):
        if math.isfinite(lower) and math.isfinite(upper):
            offset[i] = 0.5 * (lower + upper)
            room = 0.5 * (upper - lower) - URDF_LIMIT_MARGIN_RAD  # what q_d and q(0) may use either side
            if room <= URDF_INITIAL_ERROR_RAD:
                raise ValueError(
                    f"{robot.name}: joint {robot.joint_names[i]!r} spans [{lower:g}, {upper:g}] rad, too narrow "
                    f"for e(0) = {math.degrees(URDF_INITIAL_ERROR_RAD):g}° and a margin of "
                    f"{math.degrees(URDF_LIMIT_MARGIN_RAD):g}° to its limits")
            first_amplitude[i] = min(URDF_FIRST_AMPLITUDE_RAD, room / SINUSOID_SPAN)
        else:
            first_amplitude[i] = URDF_FIRST_AMPLITUDE_RAD
    primes = [IIWA7_PRIMES[i % len(IIWA7_PRIMES)] for i in range(n)]
    reference = six_sinusoid_reference(offset, first_amplitude, primes)
    signs = np.where(np.arange(n) % 2 == 0, -1.0, 1.0)
    perturbation = SmoothPerturbation.seeded(
        URDF_PERTURBATION_FRACTION * np.asarray(robot.effort_limits), URDF_PERTURBATION_SEED)
    return Scenario(
        name=robot.name,
        description=(f"{robot.name} from its URDF: q_d(0) mid-range, e(0) = ±10° per joint, "
                     f"δ = {perturbation.bound:.3g} N·m"),
        robot=robot,
        q0=offset + signs * URDF_INITIAL_ERROR_RAD,
        q_dot0=np.zeros(n),
        reference=reference,
        perturbation=perturbation,
        duration_s=duration_s,
    )
