"""Desired trajectories: a sum of six sinusoids per joint with unrelated frequencies.

The paper's exact trajectories are in its ref. 32, not public. Ours keep its shape (six
sinusoids per joint, frequencies with irrational ratios) and its starting point
q_d(0) = [10°, −10°, 80°] (section 4 and scenario (69)).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np


class ReferenceSample(NamedTuple):
    q_d: np.ndarray  # (n,) rad
    q_dot_d: np.ndarray  # (n,) rad/s
    q_ddot_d: np.ndarray  # (n,) rad/s²


@dataclasses.dataclass(frozen=True, eq=False)
class SinusoidSum:
    """q_d,i(t) = offset_i + Σ_j A_ij sin(ω_ij t + φ_ij), with exact first and second derivatives.

    offset (n,) rad; amplitude, frequency (rad/s) and phase (rad) of shape (n, m).
    """

    offset: np.ndarray
    amplitude: np.ndarray
    frequency: np.ndarray
    phase: np.ndarray

    def __post_init__(self) -> None:
        offset = np.array(self.offset, dtype=float)
        shape = (offset.size, np.shape(self.amplitude)[-1])
        for name in ("offset", "amplitude", "frequency", "phase"):
            array = np.array(getattr(self, name), dtype=float)
            expected = offset.shape if name == "offset" else shape
            if array.shape != expected or not np.all(np.isfinite(array)):
                raise ValueError(f"SinusoidSum.{name}: expected finite values of shape {expected}")
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def n_joints(self) -> int:
        return self.offset.size

    def sample(self, t: float) -> ReferenceSample:
        """q_d, q̇_d, q̈_d at time t (s)."""
        angle = self.frequency * t + self.phase
        sin, cos = np.sin(angle), np.cos(angle)
        a_w = self.amplitude * self.frequency
        return ReferenceSample(
            q_d=self.offset + np.sum(self.amplitude * sin, axis=1),
            q_dot_d=np.sum(a_w * cos, axis=1),
            q_ddot_d=-np.sum(a_w * self.frequency * sin, axis=1),
        )


def _paper_like_reference() -> SinusoidSum:
    # Frequencies 2π · 0.1 · √p Hz, 0.14 Hz to 0.82 Hz, with the primes p of each joint picked
    # so that no two of a joint's six lie within 1 % of a harmonic ratio m/q, q ≤ 3 (and all
    # ratios are irrational). Amplitudes fall as 1/j from 0.20 rad (joint 1), 0.15 rad (joint 2)
    # and 0.12 rad (joint 3). Phases are zero, so q_d(0) is the offset exactly.
    primes = np.array([[2, 7, 17, 29, 31, 53], [3, 11, 23, 43, 47, 67], [5, 13, 19, 37, 41, 59]])
    frequency = 2.0 * math.pi * 0.1 * np.sqrt(primes)
    amplitude = np.array([0.20, 0.15, 0.12])[:, None] / np.arange(1, 7)[None, :]
    return SinusoidSum(
        offset=np.radians([10.0, -10.0, 80.0]),
        amplitude=amplitude,
        frequency=frequency,
        phase=np.zeros((3, 6)),
    )


PAPER_REFERENCE = _paper_like_reference()
