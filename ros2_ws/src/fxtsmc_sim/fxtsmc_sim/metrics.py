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


def _window(t: np.ndarray, window: tuple[float, float]) -> np.ndarray:
    mask = (t >= window[0] - _WINDOW_SLACK_S) & (t <= window[1] + _WINDOW_SLACK_S)
    if not mask.any():
        raise ValueError(f"the tape ({t[0]:g} to {t[-1]:g} s) has no sample in {window} s")
    return mask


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


def tracking_metrics(t: np.ndarray, e: np.ndarray, e_dot: np.ndarray, tau: np.ndarray) -> TrackingMetrics:
    """Metrics from sampled errors e (m, n) rad, ė (m, n) rad/s and torques τ (m, n) N·m."""
    in_rmse = _window(t, RMSE_WINDOW_S)
    return TrackingMetrics(
        rmse_position_rad=rmse(e[in_rmse]).tolist(),
        rmse_velocity_rad_s=rmse(e_dot[in_rmse]).tolist(),
        peak_torque_start_nm=np.max(np.abs(tau[_window(t, START_WINDOW_S)]), axis=0).tolist(),
        peak_torque_steady_nm=np.max(np.abs(tau[_window(t, STEADY_WINDOW_S)]), axis=0).tolist(),
        settling_time_s=settling_time(t, e),
    )


def tape_metrics(tape) -> TrackingMetrics:
    return tracking_metrics(tape.t, tape.e, tape.e_dot, tape.tau)
