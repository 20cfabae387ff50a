"""External perturbation τ_p of eq. (1), bounded as Assumption 1 requires: ‖τ_p‖ ≤ δ.

The paper's Figure 4 is not public. Ours is smooth and non-trivial: per joint, three
sinusoids with weights 0.5, 0.3, 0.2 (summing to 1), so |τ_p,i(t)| ≤ a_i and
‖τ_p(t)‖ ≤ ‖a‖ = δ for all t.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fxtsmc_arithmetic.small_linalg import sum_of_squares, weighted_sum

WEIGHTS = (0.5, 0.3, 0.2)  # Σ = 1, so |τ_p,i| ≤ a_i


@dataclasses.dataclass(frozen=True, eq=False)
class SmoothPerturbation:
    """τ_p,i(t) = a_i Σ_j w_j sin(ω_ij t + φ_ij), N·m.

    amplitude a (n,) N·m ≥ 0; frequency ω (n, 3) rad/s; phase φ (n, 3) rad.
    """

    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        amplitude = np.array(self.amplitude, dtype=float)
        if amplitude.ndim != 1 or np.any(~np.isfinite(amplitude)) or np.any(amplitude < 0):
            raise ValueError("SmoothPerturbation.amplitude: expected finite values >= 0, shape (n,)")
        for name in ("frequency", "phase"):
            array = np.array(getattr(self, name), dtype=float)
            if array.shape != (amplitude.size, len(WEIGHTS)) or not np.all(np.isfinite(array)):
                raise ValueError(f"SmoothPerturbation.{name}: expected finite values of shape "
                                 f"({amplitude.size}, {len(WEIGHTS)})")
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        amplitude.setflags(write=False)
        object.__setattr__(self, "amplitude", amplitude)

    @property
    def bound(self) -> float:
        """δ of Assumption 1: sup_t ‖τ_p(t)‖ ≤ ‖a‖."""
        return math.sqrt(sum_of_squares(self.amplitude.tolist()))

    def torque(self, t: float) -> np.ndarray:
        """τ_p(t), shape (n,), N·m."""
        return self.amplitude * weighted_sum(np.sin(self.frequency * t + self.phase), WEIGHTS)

    @classmethod
    def seeded(cls, amplitude, seed: int) -> "SmoothPerturbation":
        """Frequencies uniform in [0.5, 5] rad/s and phases uniform in [0, 2π), from a seed."""
        amplitude = np.asarray(amplitude, dtype=float)
        rng = np.random.default_rng(seed)
        shape = (amplitude.size, len(WEIGHTS))
        return cls(amplitude, rng.uniform(0.5, 5.0, shape), rng.uniform(0.0, 2.0 * math.pi, shape))

    @classmethod
    def zero(cls, n_joints: int) -> "SmoothPerturbation":
        shape = (n_joints, len(WEIGHTS))
        return cls(np.zeros(n_joints), np.zeros(shape), np.zeros(shape))


# δ = ‖[3, 2, 1]‖ ≈ 3.74 N·m, well below λ_min(K_s) μ_s = 35 · 0.70 ≈ 24.6 N·m, so (17) holds
# with the paper's gains. Frequencies 1.1 to 4.7 rad/s, fixed phases.
PAPER_PERTURBATION = SmoothPerturbation(
    amplitude=[3.0, 2.0, 1.0],
    frequency=[[1.3, 2.9, 4.1], [1.1, 3.7, 4.7], [1.7, 2.3, 3.1]],
    phase=[[0.0, 1.0, 2.0], [0.5, 1.5, 2.5], [0.3, 1.9, 0.7]],
)


def perturbation_table(perturbation, n_steps: int, time_step: float, first_step: int = 0) -> np.ndarray:
    """τ_p at the plant times k · time_step, k = first_step .. first_step + n_steps − 1, shape
    (n_steps, n), N·m.

    One vectorised call of `perturbation.torque` on the column of times where it broadcasts
    (SmoothPerturbation does); the same floats as calling it at each plant.time (the times are
    the same products k · time_step, and the weighted sum is elementwise: checked bit for bit over
    10 s at 1 kHz and 10 kHz, tests/test_closed_loop.py, tests/test_reference_perturbation.py). Any other
    perturbation is called step by step.
    """
    times = np.arange(first_step, first_step + n_steps) * time_step  # the products k · time_step
    try:
        table = np.asarray(perturbation.torque(times[:, None, None]), dtype=float)
    except (TypeError, ValueError):
        table = None
    if table is None or table.ndim != 2 or table.shape[0] != n_steps:
        table = np.array([perturbation.torque(k * time_step) for k in range(first_step, first_step + n_steps)])
    return table
