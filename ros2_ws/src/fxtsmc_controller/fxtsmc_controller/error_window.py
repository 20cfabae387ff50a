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
it subtracts), so adding a state costs a few numpy operations.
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
            self._counts[row] += 1
            return
        if newest is None or j - newest >= self.bins:  # every bin held is out of the window
            self._counts[:] = 0
        elif j < newest:
            raise ValueError(f"ErrorWindow: a state at {t_ns} ns is older than the newest bin held; clear() first")
        elif j - newest > 1:  # the bins skipped over hold states of a window ago
            self._counts[np.arange(newest + 1, j) % self.bins] = 0
        np.multiply(e, e, out=self._square_sums[row])
        self._counts[row] = 1
        self._newest = j

    def rms(self) -> np.ndarray | None:
        """RMS of e per joint (n,) rad over the window, or None when it holds no state."""
        if self._newest is None:
            return None
        held = self._counts > 0  # a bin whose count is 0 holds a stale sum
        return np.sqrt(self._square_sums[held].sum(axis=0) / self._counts[held].sum())
