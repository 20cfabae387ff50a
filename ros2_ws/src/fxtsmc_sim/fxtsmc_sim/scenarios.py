"""The paper's simulation scenarios (section 4), on our 3-DOF arm, and one on a 7-DOF arm.

paper68: q(0) = [0, 0, 90°] ⇒ e(0) = [−10°, 10°, 10°]   (eq. 68; the third entry follows from
         q_d(0) = [10°, −10°, 80°], as scenario (69) confirms)
paper69: q(0) = [−90°, 90°, −20°] ⇒ e(0) = [−100°, 100°, −100°]   (eq. 69, Remark 8)
Both start at rest, track PAPER_REFERENCE for 10 s under PAPER_PERTURBATION.
iiwa7:   the KUKA iiwa of pybullet_data (fxtsmc_robots.iiwa7), the same form: six sinusoids per
         joint (IIWA7_REFERENCE), a three-sinusoid perturbation per joint (IIWA7_PERTURBATION),
         e(0) = ±10° per joint as in (68), from rest, 10 s.
"""

from __future__ import annotations

import dataclasses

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
