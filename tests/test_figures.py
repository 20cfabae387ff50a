"""Figures from a streamed run: bounded memory, full resolution in the zoom windows, PNGs written."""

import numpy as np

from fxtsmc_tools.figures import PlotSeries, write_figures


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
