"""q̇ from positions alone: filtered backward differences (issue 19's realistic sensing).

An encoder gives q quantised to Δ = 2π/N and no velocity. The law (7)-(8) needs ė, so the
controller estimates q̇ from the positions it receives:

    d_k = (q_k − q_{k−1}) / h_k,        h_k = t_k − t_{k−1} (from the stamps, s)
    v_k = a_k v_{k−1} + (1 − a_k) d_k,   a_k = exp(−2π f_c h_k)

which is the first-order low-pass ω_c/(s + ω_c), ω_c = 2π f_c (`velocity_filter_hz`),
discretised exactly for its input held over each period: d_k is the derivative of the straight
line through the two samples, so this is the exact response of the filter to the derivative of
q interpolated linearly. Its lag is about 1/ω_c + h/2. A difference turns a quantisation step
into a velocity step of Δ/h (6.0e-3 rad/s for 2^20 counts at 1 kHz); the filter passes
(1 − a)·√(2/(1 + a)) of the position noise's RMS (σ_q = Δ/√12 for uniform rounding) divided by h.

The estimate starts at the first sample: v_0 = 0 (the run starts from rest; no difference
exists yet, so no spike from an unknown q_{−1}), the first difference comes with the second
sample. The same stamp again (a republished state) returns the last estimate without updating;
an older stamp is refused (ValueError: the caller resets first, as on the plant's reset).
Pure numpy, no ROS.
"""

from __future__ import annotations

import math

import numpy as np

VELOCITY_SOURCES = ("measured", "filtered_difference")  # the controller's `velocity_source`
DEFAULT_VELOCITY_FILTER_HZ = 250.0  # f_c: half the Nyquist frequency at 1 kHz (docs/sensing.md: why)


def velocity_filter_problem(cutoff_hz, control_period_s: float) -> str | None:
    """Why `cutoff_hz` cannot be the filter's cutoff at this control period (it must be a finite
    number > 0 below the Nyquist frequency 1/(2h)), or None."""
    nyquist_hz = 0.5 / control_period_s
    if isinstance(cutoff_hz, bool) or not isinstance(cutoff_hz, (int, float)) or not (0 < cutoff_hz < nyquist_hz):
        return (f"velocity_filter_hz: must be a number > 0 and below the Nyquist frequency of the control rate, "
                f"1/(2 control_period_s) = {nyquist_hz:g} Hz, got {cutoff_hz!r}")
    return None


def velocity_choice(source, cutoff_hz, control_period_s: float) -> tuple[str, float]:
    """(velocity_source, velocity_filter_hz) checked: the source one of VELOCITY_SOURCES, and for
    filtered_difference the cutoff below Nyquist (velocity_filter_problem); ValueError otherwise."""
    if source not in VELOCITY_SOURCES:
        raise ValueError(f"velocity_source: must be one of {', '.join(VELOCITY_SOURCES)}, got {source!r}")
    if source == "filtered_difference":
        problem = velocity_filter_problem(cutoff_hz, control_period_s)
        if problem:
            raise ValueError(problem)
    return source, cutoff_hz


class FilteredDifference:
    """The estimator above for n joints, cutoff `cutoff_hz` (> 0). State: the last stamp, q and v."""

    def __init__(self, cutoff_hz: float, n_joints: int) -> None:
        if isinstance(cutoff_hz, bool) or not isinstance(cutoff_hz, (int, float)) or not 0 < cutoff_hz < math.inf:
            raise ValueError(f"velocity_filter_hz: must be a finite number > 0, got {cutoff_hz!r}")
        self.cutoff_hz = float(cutoff_hz)
        self.n_joints = n_joints
        self._omega = 2.0 * math.pi * self.cutoff_hz  # ω_c, rad/s
        self._pole = (None, 0.0)  # (h in ns, a = exp(−ω_c h)) of the last period, computed once per h
        self.reset()

    def reset(self) -> None:
        """Forget every sample: the next one is a first sample again."""
        self._t_ns: int | None = None
        self._q: np.ndarray | None = None
        self._v = np.zeros(self.n_joints)

    def update(self, t_ns: int, q) -> np.ndarray:
        """The estimate v_k (n,) rad/s at the sample (t_ns, q (n,) rad); see the module docstring."""
        if self._t_ns is not None and t_ns <= self._t_ns:
            if t_ns == self._t_ns:  # the same state republished: counted once
                return self._v.copy()
            raise ValueError(f"velocity estimate: stamp {t_ns} ns is older than the last sample's "
                             f"({self._t_ns} ns); reset first")
        q = np.array(q, dtype=float)
        if q.shape != (self.n_joints,):
            raise ValueError(f"velocity estimate: q needs {self.n_joints} values, got shape {q.shape}")
        if self._t_ns is not None:
            h_ns = t_ns - self._t_ns
            if self._pole[0] != h_ns:
                self._pole = (h_ns, math.exp(-self._omega * h_ns * 1e-9))
            a = self._pole[1]
            difference = (q - self._q) / (h_ns * 1e-9)  # d_k
            self._v = a * self._v + (1.0 - a) * difference
        self._t_ns, self._q = t_ns, q
        return self._v.copy()
