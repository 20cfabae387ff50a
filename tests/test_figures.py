"""Figures from a streamed run: bounded memory, full resolution in the zoom windows, PNGs written."""

import numpy as np

from fxtsmc_studies.figures import PlotSeries, write_figures


def _stream(series: PlotSeries, duration_s: float, rate_hz: float, batch: int = 997) -> int:
    t = np.arange(int(duration_s * rate_hz)) / rate_hz
    for start in range(0, t.size, batch):
        chunk = t[start : start + batch]
        wave = np.sin(np.outer(chunk, [1.0, 2.0, 3.0]))
        series.add(chunk, q=wave, q_d=wave, e=1e-4 * wave, e_dot=wave, tau=10 * wave, tau_p=wave, s=wave,
                   k=1.0 + chunk)
    return t.size


def test_thinned_points_stay_bounded_and_zoom_windows_stay_complete():
    series = PlotSeries(max_points=1000)
    _stream(series, duration_s=60.0, rate_hz=1000.0)  # 60 000 samples
    thin, zoom = series.arrays("thin"), series.arrays("zoom")
    t_thin, q_thin = thin["q"]
    assert t_thin.size <= 2 * 1000 and q_thin.shape == (t_thin.size, 3)
    assert t_thin[0] == 0.0 and t_thin[-1] > 59.0  # still spans the whole run
    assert np.all(np.diff(t_thin) > 0)
    # Every sample in [0, 0.1] and [9.5, 9.6] s is kept: 101 + 101 at 1 kHz.
    assert zoom["q"][0].size == 202 and zoom["q"][1].shape == (202, 3)
    assert thin["k"][1].shape[1] == 1


def test_signals_from_different_topics_keep_their_own_times():
    series = PlotSeries()
    series.add([0.0, 0.001, 0.002], e=np.zeros((3, 2)))
    series.add([0.001], q=np.ones((1, 2)))  # another topic, one sample missing
    thin = series.arrays()
    assert thin["e"][0].size == 3 and thin["q"][0].tolist() == [0.001]
    assert "s" not in thin


def test_figures_are_written(tmp_path):
    series = PlotSeries()
    _stream(series, duration_s=10.0, rate_hz=1000.0)
    paths = write_figures(series, tmp_path, title="synthetic")
    names = sorted(p.name for p in paths)
    assert names == ["fig1_tracking.png", "fig2_errors.png", "fig3_velocity_errors.png", "fig4_perturbation.png",
                     "fig5_torques.png", "fig6_sliding_surface.png", "fig8_gain.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000


# --------------------------------------------------------------------------------------------
# What the figures hold. README "Using it": `fxtsmc report BAG --plots DIR` draws Figures 1-8
# from a run's signals (report.analyse_bag feeds PlotSeries: e, ė, s, τ, k from the
# diagnostics, q from /joint_states, q_d from /reference, τ_p from /perturbation). Here the same
# signals come from an in-process tape of paper68 (the lockstep graph's are equal to it bit for
# bit, README "The ROS graph"), and every plotted line is read back and found in the tape.

import pytest  # noqa: E402

from fxtsmc_sim.metrics import START_WINDOW_S, STEADY_WINDOW_S  # noqa: E402

FIGURE_TITLES = {  # file: (suptitle after the run's title, signal, unit, zoom window of the right column)
    "fig1_tracking.png": ("Fig. 1: joint positions q and references q_d", "q", "rad", None),
    "fig2_errors.png": ("Fig. 2: tracking errors e", "e", "rad", STEADY_WINDOW_S),
    "fig3_velocity_errors.png": ("Fig. 3: velocity errors ė", "e_dot", "rad/s", STEADY_WINDOW_S),
    "fig4_perturbation.png": ("Fig. 4: perturbation τ_p", "tau_p", "N·m", None),
    "fig5_torques.png": ("Fig. 5: input torques τ", "tau", "N·m", None),
    "fig6_sliding_surface.png": ("Fig. 6: sliding surface s (7)", "s", "rad/s", STEADY_WINDOW_S),
    "fig8_gain.png": ("Fig. 8: time-varying gain k(t)", "k", "N·m", None),
}


@pytest.fixture(scope="module")
def paper68_figures(session_tapes):
    """Figures 1-8 of a 10 s paper68 run (control 1 kHz, physics 10 kHz: `make demo`'s rates),
    with the tape they were drawn from."""
    import matplotlib.pyplot as plt

    from fxtsmc_studies.figures import build_figures

    tape = session_tapes.get("paper68", 1000)
    series = PlotSeries(max_points=1000)
    for start in range(0, tape.t.size, 997):  # streamed in batches, as the report reads a bag
        part = slice(start, start + 997)
        series.add(tape.t[part], q=tape.q[part], q_d=tape.q_d[part], e=tape.e[part], e_dot=tape.e_dot[part],
                   tau=tape.tau[part], tau_p=tape.tau_p[part], s=tape.s[part], k=tape.k[part])
    figures = build_figures(series, title="paper68-test")
    yield tape, figures
    for fig in figures.values():
        plt.close(fig)


def _tape_signal(tape, name):
    values = getattr(tape, name)
    return values[:, None] if values.ndim == 1 else values


def _assert_line_is_tape(line, tape, signal: str, joint: int) -> np.ndarray:
    """The line's points are samples of the tape: each x a tape time, each y the signal there,
    exactly. Returns the tape indices."""
    x, y = np.asarray(line.get_xdata(), float), np.asarray(line.get_ydata(), float)
    assert x.size == y.size and x.size > 0
    index = np.searchsorted(tape.t, x)
    assert np.all(index < tape.t.size)
    np.testing.assert_array_equal(tape.t[index], x)
    np.testing.assert_array_equal(_tape_signal(tape, signal)[index, joint], y)
    return index


def _window_indices(tape, window) -> np.ndarray:
    return np.flatnonzero((tape.t >= window[0] - 1e-9) & (tape.t <= window[1] + 1e-9))


def test_each_figure_plots_the_tape_it_was_made_from(paper68_figures):
    tape, figures = paper68_figures
    assert list(figures) == list(FIGURE_TITLES)
    for name, (title, signal, unit, zoom_window) in FIGURE_TITLES.items():
        fig = figures[name]
        assert fig.get_suptitle() == f"paper68-test  {title}", name
        if signal == "k":
            (ax,) = fig.axes
            assert ax.get_yscale() == "log" and ax.get_ylabel() == "k(t) [N·m]"
            index = _assert_line_is_tape(ax.get_lines()[0], tape, "k", 0)
            assert index[0] == 0 and tape.t[index[-1]] > 9.9  # the whole run, thinned
            continue
        columns = 1 if zoom_window is None and signal != "tau" else 2
        axes = np.array(fig.axes).reshape(3, columns)
        for joint in range(3):
            left = axes[joint, 0]
            if signal == "tau":  # Figure 5: only the two windows, every sample in each
                for column, window in enumerate((START_WINDOW_S, STEADY_WINDOW_S)):
                    ax = axes[joint, column]
                    index = _assert_line_is_tape(ax.get_lines()[0], tape, "tau", joint)
                    np.testing.assert_array_equal(index, _window_indices(tape, window))
                    assert ax.get_xlim() == window
                assert left.get_ylabel() == f"joint {joint + 1} [N·m]"
                continue
            assert left.get_ylabel() == f"joint {joint + 1} [{unit}]", name
            index = _assert_line_is_tape(left.get_lines()[0], tape, signal, joint)
            # Thinned, but the whole run: from t = 0 to the last second, at most 2·max_points points.
            assert index[0] == 0 and tape.t[index[-1]] > 9.9 and 500 <= index.size <= 2000
            if signal == "q":  # Figure 1 overlays the reference
                reference = left.get_lines()[1]
                assert reference.get_label() == "q_d" and reference.get_linestyle() == ":"
                _assert_line_is_tape(reference, tape, "q_d", joint)
            if zoom_window is not None:  # the right column: every sample of [9.5, 9.6] s
                zoom = axes[joint, 1]
                index = _assert_line_is_tape(zoom.get_lines()[0], tape, signal, joint)
                np.testing.assert_array_equal(index, _window_indices(tape, zoom_window))
                assert zoom.get_xlim() == zoom_window


def test_zoom_panels_use_the_papers_scale_only_where_the_data_fits(paper68_figures):
    # README "Results": every |e_i| < 1e-3 rad on [2, 10] s, so Figure 2's right column is on
    # the paper's [−1e-3, 1e-3]; ė (RMSE ≈ 3e-2 rad/s at 1 kHz) does not fit it in Figure 3.
    tape, figures = paper68_figures
    steady = _window_indices(tape, STEADY_WINDOW_S)
    for joint in range(3):
        assert np.max(np.abs(tape.e[steady, joint])) < 1e-3
        assert figures["fig2_errors.png"].axes[2 * joint + 1].get_ylim() == (-1e-3, 1e-3)
        assert np.max(np.abs(tape.e_dot[steady, joint])) > 1e-3
        assert figures["fig3_velocity_errors.png"].axes[2 * joint + 1].get_ylim() != (-1e-3, 1e-3)
    # Figure 5's left column reaches the effort limits (README: peak |τ| in [0, 0.1] s is the limit).
    from fxtsmc_robots.arm3 import ARM3

    for joint, limit in enumerate(ARM3.effort_limits):  # 1000, 800, 500 N·m
        peak = np.max(np.abs(figures["fig5_torques.png"].axes[2 * joint].get_lines()[0].get_ydata()))
        assert peak == limit
