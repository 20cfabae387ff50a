"""ErrorWindow (fxtsmc_controller.error_window): the RMS of e per joint over the last second of sim
time, in constant memory, against numpy over the states the window is documented to hold."""

import numpy as np
import pytest

from fxtsmc_controller.error_window import MAX_BINS, WINDOW_S, ErrorWindow

MS = 1_000_000  # ns
PERIOD_S = 1e-3  # a control period of 1 ms: bins of 1 ms, 1000 of them over WINDOW_S


def numpy_rms(e: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(e ** 2, axis=0))


def in_window(t_ns: np.ndarray, bin_ns: int, bins: int) -> np.ndarray:
    """The module's rule: state k is in the window when its bin round(t_k / h) (halves up) is one
    of the `bins` bins up to the newest state's."""
    bin_of = (t_ns + bin_ns // 2) // bin_ns
    return bin_of > bin_of[-1] - bins


def test_on_the_control_grid_the_window_is_the_last_second_exactly():
    """1 kHz states for 2.5 s whose e are multiples of 2^-12 (every e² and every sum exact in
    float64): at every state the RMS is numpy's over the states of (t - 1 s, t], bit for bit."""
    rng = np.random.default_rng(0)
    e = rng.integers(-2048, 2048, size=(2500, 3)) * 2.0 ** -12
    t_ns = np.arange(2500) * MS
    window = ErrorWindow(3, PERIOD_S)
    assert window.bins == 1000 and window.window_s == WINDOW_S
    for k in range(2500):
        window.add(int(t_ns[k]), e[k])
        last_second = (t_ns > t_ns[k] - 1_000 * MS) & (t_ns <= t_ns[k])
        assert np.array_equal(window.rms(), numpy_rms(e[last_second])), k


def test_states_at_any_spacing_agree_with_numpy_over_the_bins_of_the_window():
    """Gaps from 0.05 ms (several states in a bin) to 30 ms (bins skipped), and one of 1.7 s (every
    bin left behind): at every state, numpy's RMS over the states of the window's bins, to
    1e-12 relative (the sums run in another order than numpy's)."""
    rng = np.random.default_rng(1)
    gaps = rng.choice([50_000, 370_000, 1_000_000, 1_630_000, 30 * MS], size=3000)
    gaps[1500] = 1_700 * MS
    t_ns = np.cumsum(gaps)
    e = rng.normal(size=(3000, 2)) * np.logspace(-1, -9, 3000)[:, None]  # 1e-1 rad converging to 1e-9
    window = ErrorWindow(2, PERIOD_S)
    for k in range(3000):
        window.add(int(t_ns[k]), e[k])
        held = in_window(t_ns[:k + 1], window.bin_ns, window.bins)
        np.testing.assert_allclose(window.rms(), numpy_rms(e[:k + 1][held]), rtol=1e-12, atol=0.0, err_msg=str(k))
        # The bins' rule in time: all of (t - 1 s + h, t] is in, nothing at or before t - 1 s.
        age_ns = t_ns[k] - t_ns[:k + 1]
        assert np.all(held[age_ns < 1_000 * MS - MS]) and not np.any(held[age_ns >= 1_000 * MS])


def test_a_converged_second_shows_its_own_small_error():
    """A second of e = 0.1 rad, then a second of e = 1e-9 rad: the RMS is 1e-9 (no trace of the
    large squares left, as a running total that subtracts them would leave)."""
    window = ErrorWindow(1, PERIOD_S)
    for k in range(2000):
        window.add(k * MS, np.array([0.1 if k < 1000 else 1e-9]))
    np.testing.assert_allclose(window.rms(), [1e-9], rtol=1e-12, atol=0.0)


def test_clear_starts_a_new_run():
    window = ErrorWindow(3, PERIOD_S)
    assert window.rms() is None
    for k in range(10):
        window.add(5_000 * MS + k * MS, np.full(3, 2.0))
    window.clear()
    assert window.rms() is None
    window.add(0, np.array([3.0, -4.0, 0.0]))  # t = 0 again: the new run's first state
    assert window.rms().tolist() == [3.0, 4.0, 0.0]
    window.add(5 * MS, np.zeros(3))
    with pytest.raises(ValueError, match="older than the newest bin"):  # time back without clear()
        window.add(MS, np.zeros(3))


def test_memory_is_constant_and_bounded():
    """The bins come from the control period (one per period over WINDOW_S), at most MAX_BINS:
    at 1 MHz a bin holds 100 periods and the window still spans WINDOW_S."""
    assert ErrorWindow(3, 1e-4).bins == 10_000
    fast = ErrorWindow(3, 1e-6)
    assert fast.bins == MAX_BINS and fast.window_s == WINDOW_S
    window = ErrorWindow(3, PERIOD_S)
    sizes = (window.bins, window.bin_ns)
    for k in range(20_000):
        window.add(k * 250_000, np.ones(3))
    assert (window.bins, window.bin_ns) == sizes and window.rms().tolist() == [1.0, 1.0, 1.0]
