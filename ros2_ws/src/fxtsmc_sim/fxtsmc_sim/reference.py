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
        return ReferenceSample(*(rows[0] for rows in self.sample_many([t])))

    def sample_many(self, times) -> ReferenceSample:
        """q_d, q̇_d, q̈_d at each of `times` (s), (m, n) each: the elementwise products and the
        reductions over the six sinusoids (the contiguous last axis, summed in order) are the
        same for any m, so every time gets the same floats (the in-process loop samples its
        whole horizon at once, the trajectory node a window, `sample` one time)."""
        angle = self.frequency * np.asarray(times, dtype=float)[:, None, None] + self.phase
        sin, cos = np.sin(angle), np.cos(angle)
        a_w = self.amplitude * self.frequency
        return ReferenceSample(
            q_d=self.offset + np.sum(self.amplitude * sin, axis=2),
            q_dot_d=np.sum(a_w * cos, axis=2),
            q_ddot_d=-np.sum(a_w * self.frequency * sin, axis=2),
        )


def harmonic_clashes(frequency, tolerance: float = 0.01,
                     max_denominator: int = 3) -> list[tuple[int, int, int]]:
    """(joint, j, l) for each pair of a joint's frequencies whose ratio lies within `tolerance`
    (relative) of a harmonic ratio m/q with q ≤ max_denominator; empty when all are unrelated.
    frequency: (n, m) of any positive unit."""
    clashes = []
    for joint, w in enumerate(np.asarray(frequency, dtype=float)):
        for j in range(w.size):
            for l in range(j + 1, w.size):
                ratio = max(w[j], w[l]) / min(w[j], w[l])
                if any(abs(ratio * q - round(ratio * q)) <= tolerance * ratio * q
                       for q in range(1, max_denominator + 1)):
                    clashes.append((joint, j, l))
    return clashes


def six_sinusoid_reference(offset_rad, first_amplitude_rad, primes) -> SinusoidSum:
    """The paper's form for n joints: q_d,i(t) = offset_i + Σ_j (A_i / j) sin(2π · 0.1 √p_ij · t).

    offset_rad (n,) = q_d(0) (zero phases); first_amplitude_rad (n,) = A_i, the amplitude of the
    first of six sinusoids, the j-th having A_i / j; primes (n, 6): p_ij, the frequency of
    sinusoid j of joint i being 0.1 √p_ij Hz. ValueError naming the argument on bad shapes.
    """
    primes = np.asarray(primes, dtype=float)
    first_amplitude = np.asarray(first_amplitude_rad, dtype=float)
    if primes.ndim != 2 or primes.shape[1] != 6 or np.any(primes <= 0):
        raise ValueError(f"primes: expected positive values of shape (n, 6), got shape {primes.shape}")
    if first_amplitude.shape != (primes.shape[0],):
        raise ValueError(f"first_amplitude_rad: expected shape ({primes.shape[0]},), "
                         f"got {first_amplitude.shape}")
    return SinusoidSum(
        offset=offset_rad,
        amplitude=first_amplitude[:, None] / np.arange(1, 7)[None, :],
        frequency=2.0 * math.pi * 0.1 * np.sqrt(primes),
        phase=np.zeros(primes.shape),
    )


# Frequencies 2π · 0.1 · √p Hz, 0.14 Hz to 0.82 Hz, with the primes p of each joint picked so
# that no two of a joint's six lie within 1 % of a harmonic ratio m/q, q ≤ 3 (and all ratios
# are irrational). Amplitudes fall as 1/j from 0.20 rad (joint 1), 0.15 rad (joint 2) and
# 0.12 rad (joint 3). Phases are zero, so q_d(0) is the offset exactly.
PAPER_PRIMES = ((2, 7, 17, 29, 31, 53), (3, 11, 23, 43, 47, 67), (5, 13, 19, 37, 41, 59))
PAPER_REFERENCE = six_sinusoid_reference(np.radians([10.0, -10.0, 80.0]), [0.20, 0.15, 0.12],
                                         PAPER_PRIMES)
