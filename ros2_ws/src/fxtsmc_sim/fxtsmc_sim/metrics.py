"""Metrics of a tape, as the paper reports them (section 4, Tables 1-2, Figure 5)."""

from __future__ import annotations

import dataclasses

import numpy as np

RMSE_WINDOW_S = (2.0, 10.0)  # Tables 1-2
START_WINDOW_S = (0.0, 0.1)  # Figure 5, left
STEADY_WINDOW_S = (9.5, 9.6)  # Figure 5, right
SETTLING_TOLERANCE_RAD = 1e-3  # the [−1e-3, 1e-3] rad scale of Figure 2's zoom
_WINDOW_SLACK_S = 1e-9  # sample times are k/f; keep k/f == 2.0 inside [2, 10]


@dataclasses.dataclass(frozen=True)
class TrackingMetrics:
    rmse_position_rad: list[float]  # per joint, RMSE(e) over RMSE_WINDOW_S
    rmse_velocity_rad_s: list[float]  # per joint, RMSE(ė) over RMSE_WINDOW_S
    peak_torque_start_nm: list[float]  # per joint, max |τ| over START_WINDOW_S
    peak_torque_steady_nm: list[float]  # per joint, max |τ| over STEADY_WINDOW_S
    settling_time_s: float | None  # every |e_i| < tolerance from then on; None if never

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def in_window(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    """The samples of `t` inside `window` (s), its ends included to the sample slack."""
    return (t >= window[0] - _WINDOW_SLACK_S) & (t <= window[1] + _WINDOW_SLACK_S)


def rmse(x: np.ndarray) -> np.ndarray:
    """sqrt(1/m Σ x(k)²) per column, as in section 4."""
    return np.sqrt(np.mean(np.square(x), axis=0))


def settling_time(t: np.ndarray, e: np.ndarray, tolerance: float = SETTLING_TOLERANCE_RAD) -> float | None:
    """The first sample time after which every |e_i| stays below `tolerance`; None if the last
    sample is still outside."""
    outside = np.flatnonzero(np.any(np.abs(e) >= tolerance, axis=1))
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1] + 1])


def tracking_metrics(t: np.ndarray, e: np.ndarray, e_dot: np.ndarray, tau: np.ndarray,
                     tolerance: float = SETTLING_TOLERANCE_RAD) -> TrackingMetrics:
    """Metrics from sampled errors e (m, n) rad, ė (m, n) rad/s and torques τ (m, n) N·m; the
    settling time with `tolerance` (rad)."""
    accumulator = MetricsAccumulator(np.shape(e)[1], tolerance)
    accumulator.add(t, e, e_dot, tau)
    return accumulator.result()


def tape_metrics(tape, tolerance: float = SETTLING_TOLERANCE_RAD) -> TrackingMetrics:
    return tracking_metrics(tape.t, tape.e, tape.e_dot, tape.tau, tolerance)


class MetricsAccumulator:
    """The same metrics as `tracking_metrics`, accumulated sample by sample in constant memory,
    for live runs and for reports that stream a bag. Samples must come in time order."""

    def __init__(self, n_joints: int, tolerance: float = SETTLING_TOLERANCE_RAD) -> None:
        self.tolerance = tolerance
        self._square_sums = {"e": np.zeros(n_joints), "e_dot": np.zeros(n_joints)}
        self._rmse_count = 0
        self._peaks = {START_WINDOW_S: np.zeros(n_joints), STEADY_WINDOW_S: np.zeros(n_joints)}
        self._peak_counts = dict.fromkeys(self._peaks, 0)
        self._settled_from: float | None = None  # None: the latest sample is outside
        self.sample_count = 0

    def add(self, t, e, e_dot, tau) -> None:
        """Add samples: t (m,) s, e (m, n) rad, ė (m, n) rad/s, τ (m, n) N·m (or one sample)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        e, e_dot, tau = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (e, e_dot, tau))
        if t.size == 0:
            return
        in_rmse = in_window(t, RMSE_WINDOW_S)
        self._square_sums["e"] += np.sum(np.square(e[in_rmse]), axis=0)
        self._square_sums["e_dot"] += np.sum(np.square(e_dot[in_rmse]), axis=0)
        self._rmse_count += int(in_rmse.sum())
        for window, peak in self._peaks.items():
            inside = in_window(t, window)
            if inside.any():
                np.maximum(peak, np.max(np.abs(tau[inside]), axis=0), out=peak)
                self._peak_counts[window] += int(inside.sum())
        # Settling: the first sample after the last one with some |e_i| ≥ tolerance.
        outside = np.flatnonzero(np.any(np.abs(e) >= self.tolerance, axis=1))
        if outside.size:
            last = outside[-1]
            self._settled_from = float(t[last + 1]) if last + 1 < t.size else None
        elif self._settled_from is None:
            self._settled_from = float(t[0])
        self.sample_count += t.size

    def add_sample(self, t: float, e, e_dot, tau) -> None:
        """One sample: t s, e, ė, τ (n,). The same floats as add() with one row (a one-row sum
        is the square itself, a one-row max the |τ| itself), without add()'s per-call numpy work
        on masks and stacks: the per-message path of a live run."""
        t = float(t)
        if RMSE_WINDOW_S[0] - _WINDOW_SLACK_S <= t <= RMSE_WINDOW_S[1] + _WINDOW_SLACK_S:
            e_row, e_dot_row = np.asarray(e, dtype=float), np.asarray(e_dot, dtype=float)
            self._square_sums["e"] += e_row * e_row
            self._square_sums["e_dot"] += e_dot_row * e_dot_row
            self._rmse_count += 1
        for window, peak in self._peaks.items():
            if window[0] - _WINDOW_SLACK_S <= t <= window[1] + _WINDOW_SLACK_S:
                np.maximum(peak, np.abs(np.asarray(tau, dtype=float)), out=peak)
                self._peak_counts[window] += 1
        if any(abs(x) >= self.tolerance for x in np.asarray(e, dtype=float).tolist()):
            self._settled_from = None  # this sample is outside: not settled (yet)
        elif self._settled_from is None:
            self._settled_from = t
        self.sample_count += 1

    def result(self) -> TrackingMetrics:
        for window, count in ((RMSE_WINDOW_S, self._rmse_count), *self._peak_counts.items()):
            if count == 0:
                raise ValueError(f"no sample in the window {window} s: the run is too short")
        return TrackingMetrics(
            rmse_position_rad=np.sqrt(self._square_sums["e"] / self._rmse_count).tolist(),
            rmse_velocity_rad_s=np.sqrt(self._square_sums["e_dot"] / self._rmse_count).tolist(),
            peak_torque_start_nm=self._peaks[START_WINDOW_S].tolist(),
            peak_torque_steady_nm=self._peaks[STEADY_WINDOW_S].tolist(),
            settling_time_s=self._settled_from,
        )
