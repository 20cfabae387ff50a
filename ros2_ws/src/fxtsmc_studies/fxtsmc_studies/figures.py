"""Figures in the manner of the paper's Figures 1-8, from a run streamed in bounded memory.

`PlotSeries` keeps every sample inside the zoom windows ([0, 0.1] s and [9.5, 9.6] s, as
the paper's right-hand columns) and a thinned copy of the rest: when it holds more than
`max_points` thinned samples it drops every other one, so memory stays flat however long
the run. `build_figures` draws them with matplotlib (Agg, no display), `write_figures` saves them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fxtsmc_sim.metrics import START_WINDOW_S, STEADY_WINDOW_S

SIGNALS = ("q", "q_d", "e", "e_dot", "tau", "tau_p", "s", "k")
ZOOM_WINDOWS_S = (START_WINDOW_S, STEADY_WINDOW_S)
PAPER_ZOOM_SCALE = 1e-3  # the right-hand columns of Figures 2, 3, 6: [−1e-3, 1e-3]


class PlotSeries:
    """Samples to plot: `add(t, **signals)` with t (m,) and each signal (m, n) (k: (m,)).
    Each signal keeps its own times, so signals from different topics need not line up."""

    def __init__(self, max_points: int = 4000) -> None:
        self.max_points = max_points
        self._signals = {name: _Thinned(max_points) for name in SIGNALS}

    def add(self, t, **signals) -> None:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        for name, values in signals.items():
            if values is not None:
                self._signals[name].add(t, np.asarray(values, dtype=float).reshape(t.size, -1))

    def arrays(self, which: str = "thin") -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """{signal: (t, values)} of the signals that have samples."""
        return {name: series.arrays(which) for name, series in self._signals.items() if series.count}


class _Thinned:
    """One signal: every sample inside the zoom windows, every stride-th one everywhere."""

    def __init__(self, max_points: int) -> None:
        self.max_points, self.stride, self.count = max_points, 1, 0
        self._parts = {"thin": ([], []), "zoom": ([], [])}
        self._thin_points = 0

    def add(self, t: np.ndarray, values: np.ndarray) -> None:
        index = self.count + np.arange(t.size)
        self.count += t.size
        in_zoom = np.zeros(t.size, dtype=bool)
        for lo, hi in ZOOM_WINDOWS_S:
            in_zoom |= (t >= lo - 1e-9) & (t <= hi + 1e-9)
        for which, keep in (("zoom", in_zoom), ("thin", index % self.stride == 0)):
            if keep.any():
                self._parts[which][0].append(t[keep])
                self._parts[which][1].append(values[keep])
                if which == "thin":
                    self._thin_points += int(keep.sum())
        if self._thin_points > 2 * self.max_points:
            times, rows = self._parts["thin"]
            self._parts["thin"] = ([np.concatenate(times)[::2]], [np.concatenate(rows)[::2]])
            self._thin_points = self._parts["thin"][0][0].size
            self.stride *= 2

    def arrays(self, which: str) -> tuple[np.ndarray, np.ndarray]:
        times, rows = self._parts[which]
        if not times:
            return np.empty(0), np.empty((0, 1))
        return np.concatenate(times), np.concatenate(rows)


def write_figures(series: PlotSeries, directory: Path, *, title: str = "") -> list[Path]:
    """Write fig1_tracking.png ... fig8_gain.png into `directory`; returns their paths."""
    import matplotlib.pyplot as plt

    figures = build_figures(series, title=title)  # before the directory: no samples, no folder
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for name, fig in figures.items():
        path = directory / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
    return written


def build_figures(series: PlotSeries, *, title: str = "") -> dict:
    """Figures 1-8 as matplotlib Figures (Agg), {file name: Figure}, in the order written; not
    saved, not closed (`write_figures` saves and closes them). ValueError if there are no samples."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    thin, zoom = series.arrays("thin"), series.arrays("zoom")
    if not thin:
        raise ValueError("no samples to plot")
    n = max(values.shape[1] for name, (_, values) in thin.items() if name != "k")
    figures = {}

    def save(fig, name: str) -> None:
        fig.suptitle(f"{title}  {fig.get_suptitle()}".strip())
        fig.tight_layout()
        figures[name] = fig

    def per_joint(signal: str, unit: str, name: str, figure_title: str, zoom_window, zoom_scale=None,
                  overlay: str | None = None) -> None:
        if signal not in thin:
            return
        columns = 2 if zoom_window is not None else 1
        fig, axes = plt.subplots(n, columns, figsize=(5.5 * columns, 1.9 * n + 0.6), squeeze=False)
        fig.suptitle(figure_title)
        t_thin, thin_values = thin[signal]
        for i in range(n):
            ax = axes[i, 0]
            ax.plot(t_thin, thin_values[:, i], lw=0.8, label=signal)
            if overlay and overlay in thin:
                ax.plot(thin[overlay][0], thin[overlay][1][:, i], lw=0.8, ls=":", label=overlay)
                ax.legend(loc="upper right", fontsize=7)
            ax.set_ylabel(f"joint {i + 1} [{unit}]")
            ax.grid(alpha=0.3)
            if zoom_window is not None and signal in zoom:
                t_zoom, zoom_values = zoom[signal]
                inside = (t_zoom >= zoom_window[0] - 1e-9) & (t_zoom <= zoom_window[1] + 1e-9)
                zx = axes[i, 1]
                zx.plot(t_zoom[inside], zoom_values[inside, i], lw=0.8)
                zx.set_xlim(*zoom_window)
                values = zoom_values[inside, i]
                if zoom_scale and values.size and np.max(np.abs(values)) <= zoom_scale:
                    zx.set_ylim(-zoom_scale, zoom_scale)  # the paper's scale, where the data fits
                zx.grid(alpha=0.3)
        axes[-1, 0].set_xlabel("t [s]")
        if columns == 2:
            axes[-1, 1].set_xlabel("t [s]")
        save(fig, name)

    per_joint("q", "rad", "fig1_tracking.png", "Fig. 1: joint positions q and references q_d", None, overlay="q_d")
    per_joint("e", "rad", "fig2_errors.png", "Fig. 2: tracking errors e", STEADY_WINDOW_S, PAPER_ZOOM_SCALE)
    per_joint("e_dot", "rad/s", "fig3_velocity_errors.png", "Fig. 3: velocity errors ė", STEADY_WINDOW_S,
              PAPER_ZOOM_SCALE)
    per_joint("tau_p", "N·m", "fig4_perturbation.png", "Fig. 4: perturbation τ_p", None)
    if "tau" in zoom:  # Figure 5 shows only the two windows
        fig, axes = plt.subplots(n, 2, figsize=(11, 1.9 * n + 0.6), squeeze=False)
        fig.suptitle("Fig. 5: input torques τ")
        t_zoom, tau = zoom["tau"]
        for i in range(n):
            for column, window in enumerate(ZOOM_WINDOWS_S):
                inside = (t_zoom >= window[0] - 1e-9) & (t_zoom <= window[1] + 1e-9)
                ax = axes[i, column]
                ax.plot(t_zoom[inside], tau[inside, i], lw=0.8)
                ax.set_xlim(*window)
                ax.grid(alpha=0.3)
            axes[i, 0].set_ylabel(f"joint {i + 1} [N·m]")
        axes[-1, 0].set_xlabel("t [s]")
        axes[-1, 1].set_xlabel("t [s]")
        save(fig, "fig5_torques.png")
    per_joint("s", "rad/s", "fig6_sliding_surface.png", "Fig. 6: sliding surface s (7)", STEADY_WINDOW_S,
              PAPER_ZOOM_SCALE)
    if "k" in thin:
        fig, ax = plt.subplots(figsize=(6, 3))
        fig.suptitle("Fig. 8: time-varying gain k(t)")
        ax.plot(thin["k"][0], thin["k"][1][:, 0], lw=0.8)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("k(t) [N·m]")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        save(fig, "fig8_gain.png")
    return figures
