"""`ErrorWindow`: the RMS of the tracking error e per joint over the last second of sim time,
in constant memory (the controller node's status, pure numpy).

    rms_i = sqrt( Σ_k e_i(t_k)² / N ),   t_k the N states' stamps in the window

Sim time is cut into bins of one control period h (wider where a window would need more than
MAX_BINS of them): bin j holds the states stamped in [(j − ½) h, (j + ½) h), as the sum of their
e² per joint and their count. The window is the `bins` bins (bins · h = WINDOW_S) up to the
newest state's. On the control grid each bin holds one state and the window exactly the states
of (t_last − 1 s, t_last]; off the grid (states at any spacing) it holds those of
[t_last − 1 s + δ, t_last] with 0 < δ ≤ h. The sums are added up only when `rms()` is asked
(never a running total, which would lose the small e² of a converged run against the large ones
it subtracts), so adding a state costs a few numpy operations. Each bin also holds the largest
|e_i| of its states, so `peak()` is the largest |e| per joint over the same window.

Below it, the status's judgement of the window (`tracking_warnings`, `approach_warning`,
`RmsHistory`: the RMS of a window ago).
"""

from __future__ import annotations

import numpy as np

WINDOW_S = 1.0  # sim time the RMS is taken over
MAX_BINS = 10_000  # at control rates above 10 kHz a bin holds several periods


class ErrorWindow:
    """RMS of e per joint over the last WINDOW_S of sim time (see module): `add` each state's
    e at its stamp, `rms()` when asked, `clear()` for a new run."""

    def __init__(self, n_joints: int, period_s: float, window_s: float = WINDOW_S) -> None:
        window_ns = round(window_s * 1e9)
        self.bin_ns = max(round(period_s * 1e9), -(-window_ns // MAX_BINS), 1)
        self.bins = max(round(window_ns / self.bin_ns), 1)
        self.period_s = period_s  # as given: the node compares it with its control period
        self._square_sums = np.zeros((self.bins, n_joints))
        self._peaks = np.zeros((self.bins, n_joints))  # the largest |e_i| of each bin's states
        self._counts = np.zeros(self.bins, dtype=np.int64)
        self._newest = None  # index of the newest state's bin (None: no state yet)

    @property
    def window_s(self) -> float:
        """The sim time the window spans: bins · h (WINDOW_S, to the rounding of h in ns)."""
        return self.bins * self.bin_ns / 1e9

    def clear(self) -> None:
        """No state held (a new run)."""
        self._newest = None

    def add(self, t_ns: int, e: np.ndarray) -> None:
        """The error e (n,) rad of the state stamped t_ns (no earlier than the newest added)."""
        j = (t_ns + self.bin_ns // 2) // self.bin_ns
        row = j % self.bins
        newest = self._newest
        if j == newest:  # states closer than h: one bin
            self._square_sums[row] += e * e
            np.maximum(self._peaks[row], np.abs(e), out=self._peaks[row])
            self._counts[row] += 1
            return
        if newest is None or j - newest >= self.bins:  # every bin held is out of the window
            self._counts[:] = 0
        elif j < newest:
            raise ValueError(f"ErrorWindow: a state at {t_ns} ns is older than the newest bin held; clear() first")
        elif j - newest > 1:  # the bins skipped over hold states of a window ago
            self._counts[np.arange(newest + 1, j) % self.bins] = 0
        np.multiply(e, e, out=self._square_sums[row])
        np.abs(e, out=self._peaks[row])
        self._counts[row] = 1
        self._newest = j

    def rms(self) -> np.ndarray | None:
        """RMS of e per joint (n,) rad over the window, or None when it holds no state."""
        if self._newest is None:
            return None
        held = self._counts > 0  # a bin whose count is 0 holds a stale sum
        return np.sqrt(self._square_sums[held].sum(axis=0) / self._counts[held].sum())

    def peak(self) -> np.ndarray | None:
        """The largest |e| per joint (n,) rad over the window, or None when it holds no state."""
        if self._newest is None:
            return None
        return self._peaks[self._counts > 0].max(axis=0)


# ---------------------------------------------------------------- the status's judgement of it

RISE_FLOOR_RAD = 1e-3  # an RMS below this is tracking, whatever its rise


class RmsHistory:
    """The largest joint's RMS at each status, by the sim time of its last state, for the RMS
    of a window ago: `earlier(t_ns)` is the one recorded at the latest t <= t_ns − WINDOW_S (the
    window before the one ending at t_ns), None when there is none; entries older than that are
    dropped, so it holds about a window's worth."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self._window_ns = round(window_s * 1e9)
        self._entries: list[tuple[int, float]] = []  # (t_ns, rms), t ascending

    def clear(self) -> None:
        self._entries.clear()

    def earlier(self, t_ns: int) -> float | None:
        cutoff = t_ns - self._window_ns
        older = [i for i, (t, _) in enumerate(self._entries) if t <= cutoff]
        if not older:
            return None
        del self._entries[:older[-1]]  # the latest of them stays: it may be the answer next time too
        return self._entries[0][1]

    def add(self, t_ns: int, rms: float) -> None:
        if self._entries and t_ns <= self._entries[-1][0]:  # no new state since the last status
            return
        self._entries.append((t_ns, rms))


def approach_warning(peak: np.ndarray, bound: np.ndarray, fraction: float, joints) -> str | None:
    """The warning when some joint's largest |e| over the window came past `fraction` of its
    protective-stop bound (the joint furthest along), else None."""
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.isnan(peak), np.inf, peak / bound)
    j = int(np.argmax(share))
    if not share[j] > fraction:
        return None
    return (f"|e| of {joints[j]} reached {peak[j]:.2g} rad in {WINDOW_S:g} s, {share[j]:.0%} of the stop's "
            f"{bound[j]:.2g} rad (> warn_error_fraction {fraction:g})")


def tracking_warnings(rms: float, earlier: float | None, warn_rms_e_rad: float, warn_rms_rise: float) -> list[str]:
    """The status's warnings about the tracking, from the largest joint's RMS over the last window
    and the one a window before (None: none yet): above warn_rms_e_rad, or risen by more than
    warn_rms_rise from at least RISE_FLOOR_RAD."""
    warnings = []
    if not rms <= warn_rms_e_rad:  # NaN warns too
        warnings.append(f"rms e {rms:.2g} rad > warn_rms_e_rad {warn_rms_e_rad:g}")
    if earlier is not None and rms >= RISE_FLOOR_RAD and rms > warn_rms_rise * earlier:
        rise = rms / earlier if earlier > 0 else float("inf")
        warnings.append(f"rms e rose {rise:.3g}x in {WINDOW_S:g} s (> warn_rms_rise {warn_rms_rise:g})")
    return warnings
