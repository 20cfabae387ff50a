"""The law (eqs. 3-9, 15) against values derived by hand, and its behaviour at zero."""

import math
import warnings

import numpy as np
import pytest

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import (
    control_torque,
    error_shaping,
    readable_control_torque,
    sliding_surface,
    switching_term,
    time_varying_gain,
    torque_from_surface,
)

TANH_1 = math.tanh(1.0)
PAPER = Gains()
LAMBDA_E = PAPER.lambda_e  # λ_e = 3 (section 4)
LAMBDA_S = PAPER.lambda_s  # λ_s = 2 (section 4)


def tau_e_by_hand(e: float, lambda_e: float) -> float:
    """Eqs. (4)-(5) written exactly as printed, for one scalar e ≠ 0."""
    a = abs(e)
    return (
        math.copysign(1.0, e)
        * math.tanh(a**0.5) / TANH_1
        * a ** (0.5 * (1.0 - 2.0 * math.tanh(e * e) / TANH_1))
        * a ** (lambda_e * math.tanh(e * e))
    )


def test_tau_e_at_plus_minus_one_is_plus_minus_one():
    # (4): tanh(1)/tanh(1) · 1^p · 1^q = 1, for any λ_e.
    for lambda_e in (0.0, 1.0, 3.0, 7.5):
        out = error_shaping(np.array([1.0, -1.0]), np.full(2, lambda_e))
        np.testing.assert_allclose(out, [1.0, -1.0], rtol=0, atol=1e-15)


def test_tau_e_matches_printed_formula():
    e = np.array([-2.5, -0.7, -1e-3, 3e-6, 0.2, 0.9, 1.7])
    expected = [tau_e_by_hand(x, 3.0) for x in e]
    np.testing.assert_allclose(error_shaping(e, np.full(e.size, 3.0)), expected, rtol=1e-13)


def test_tau_e_over_e_tends_to_one_over_tanh_one():
    # Limit of (4)/e at 0: tanh(√|e|)/√|e| → 1 and |e|^{c·tanh(e²)} → 1, leaving 1/tanh(1).
    e = np.array([1e-8, -1e-10, 1e-14, -1e-200])
    ratio = error_shaping(e, np.full(e.size, 3.0)) / e
    np.testing.assert_allclose(ratio, 1.0 / TANH_1, rtol=1e-7)


def test_tau_e_is_odd_and_continuous_at_zero():
    e = np.linspace(-3.0, 3.0, 2001)
    lam = np.full(e.size, 3.0)
    np.testing.assert_array_equal(error_shaping(-e, lam), -error_shaping(e, lam))
    assert error_shaping(np.array([0.0]), np.array([3.0]))[0] == 0.0
    # Continuity: |τ_e(e)| ≤ |e|/tanh(1) · (1 + small) near zero, so it goes to 0 with e.
    tiny = np.array([1e-12, -1e-12])
    assert np.all(np.abs(error_shaping(tiny, np.full(2, 3.0))) < 2e-12)


def test_tau_s_at_plus_minus_one_and_near_zero():
    lam = np.full(4, 2.0)
    np.testing.assert_allclose(
        switching_term(np.array([1.0, -1.0, 1e-9, -1e-9]), lam), [1.0, -1.0, 1.0, -1.0], atol=1e-15
    )
    # sign(0) = 0: no torque from the switching term exactly on the surface.
    assert switching_term(np.array([0.0]), np.array([2.0]))[0] == 0.0


def test_tau_s_is_odd_and_matches_printed_formula():
    s = np.array([-3.0, -0.4, 0.05, 0.6, 2.2])
    expected = np.sign(s) * np.abs(s) ** (2.0 * np.tanh(s**2))  # (9) as printed
    out = switching_term(s, np.full(s.size, 2.0))
    np.testing.assert_allclose(out, expected, rtol=1e-14)
    np.testing.assert_array_equal(switching_term(-s, np.full(s.size, 2.0)), -out)


def _root_of_derivative_36() -> float:
    """Bisection on (36) times s: 2 s² ln(s)/cosh²(s²) + tanh(s²) = 0 on (0.3, 0.9)."""
    lo, hi = 0.3, 0.9  # the bracket: negative at 0.3, positive at 0.9
    g = lambda x: 2 * x * x * math.log(x) / math.cosh(x * x) ** 2 + math.tanh(x * x)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(mid) < 0 else (lo, mid)
    return 0.5 * (lo + hi)


def test_minimiser_of_abs_power_tanh_is_s_m():
    # (36): the minimum of |s|^{λ tanh(s²)} on (0, 1) is where its derivative vanishes, for
    # every λ > 0. The paper prints s_m ≈ 0.5829; the root of (36) is 0.58308.
    s_m = _root_of_derivative_36()
    assert s_m == pytest.approx(0.583, abs=5e-4)
    s = np.linspace(1e-4, 1.0, 1_000_001)  # grid step 1e-6
    for lambda_s in (1.0, 2.0):
        f = switching_term(s, np.full(s.size, lambda_s))
        assert s[np.argmin(f)] == pytest.approx(s_m, abs=2e-6)
    # μ_s (18) for λ_s = 2 is the value of τ_s there: s_m^{2 tanh(s_m²)} ≈ 0.7024.
    mu_s = switching_term(np.array([s_m]), np.array([2.0]))[0]
    assert mu_s == pytest.approx(s_m ** (2.0 * math.tanh(s_m**2)), rel=1e-14)
    assert mu_s == pytest.approx(0.70238, abs=1e-5)


def test_time_varying_gain_structure():
    c = np.arange(1.0, 9.0)  # c0..c7 = 1..8, so every monomial is identified
    e, ed = 0.3, 2.0
    expected = (
        1 + 2 * e + 3 * e**2 + 4 * ed + 5 * ed * e + 6 * ed * e**2 + 7 * ed * e**3 + 8 * ed * e**4
    )
    assert time_varying_gain(e, ed, c) == pytest.approx(expected, rel=1e-15)
    assert time_varying_gain(0.0, 0.0, np.ones(8)) == 1.0  # k → c0 as e, ė → 0 (Figure 8)


def test_torque_by_hand_for_paper_gains():
    q = np.array([0.1, -0.2, 0.3])
    q_dot = np.array([0.5, 0.0, -0.25])
    q_d = np.array([0.05, -0.15, 0.32])
    q_dot_d = np.array([0.4, 0.1, -0.2])
    out = control_torque(q, q_dot, q_d, q_dot_d, PAPER)
    e, ed = q - q_d, q_dot - q_dot_d
    tau_e = np.array([tau_e_by_hand(x, 3.0) for x in e])
    s = ed + 100.0 * e + 150.0 * tau_e
    ne, ned = np.linalg.norm(e), np.linalg.norm(ed)
    k = 1 + ne + ne**2 + ned + ned * ne + ned * ne**2 + ned * ne**3 + ned * ne**4
    tau_s = np.sign(s) * np.abs(s) ** (2.0 * np.tanh(s**2))
    tau = -(s @ s) * np.array([150.0, 30.0, 10.0]) * s - (k + np.array([200.0, 100.0, 35.0])) * tau_s
    np.testing.assert_allclose(out.s, s, rtol=1e-13)
    assert out.k == pytest.approx(k, rel=1e-14)
    np.testing.assert_allclose(out.tau, tau, rtol=1e-13)


def test_torque_opposes_surface_and_is_zero_on_it():
    rng = np.random.default_rng(1)
    for _ in range(100):
        s = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 2)
        tau = torque_from_surface(s, 1.0, PAPER)
        assert np.all(np.sign(tau) == -np.sign(s))
    np.testing.assert_array_equal(torque_from_surface(np.zeros(3), 1.0, PAPER), np.zeros(3))


def test_zero_state_gives_zero_torque_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = control_torque(np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), PAPER)
    np.testing.assert_array_equal(out.tau, 0.0)
    np.testing.assert_array_equal(out.s, 0.0)


def test_torque_limit_saturates_symmetrically():
    limit = np.array([300.0, 200.0, 100.0])
    big = control_torque(np.array([1.0, -1.0, 1.0]), np.zeros(3), np.zeros(3), np.zeros(3), PAPER, limit)
    np.testing.assert_array_equal(big.tau, [-300.0, 200.0, -100.0])


def test_extreme_inputs_give_no_nan_and_no_warning():
    # Astronomically large errors overflow the cubic term; products with a zero factor stay 0.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = control_torque(np.array([1e200, 0.0, -1e-300]), np.zeros(3), np.zeros(3), np.zeros(3), PAPER)
        zero_kv = PAPER.replace(k_v=[0.0, 0.0, 0.0], k_s=[0.0, 0.0, 0.0], k_poly=[0.0] * 8)
        out_zero = control_torque(np.array([1e200, 0.0, 0.0]), np.zeros(3), np.zeros(3), np.zeros(3), zero_kv)
        limited = control_torque(
            np.array([1e200, 0.0, 0.0]), np.zeros(3), np.zeros(3), np.zeros(3), PAPER, np.full(3, 50.0)
        )
    assert not np.any(np.isnan(out.tau)) and not np.any(np.isnan(out_zero.tau))
    assert out.tau[0] == -np.inf and out.tau[2] > 0.0
    np.testing.assert_array_equal(out_zero.tau, 0.0)
    np.testing.assert_array_equal(limited.tau, [-50.0, 0.0, 0.0])


@pytest.mark.parametrize("n", [1, 2, 7])
def test_vectorised_over_any_number_of_joints(n):
    gains = Gains.uniform(n)
    rng = np.random.default_rng(n)
    q, q_dot = rng.normal(size=n), rng.normal(size=n)
    out = control_torque(q, q_dot, np.zeros(n), np.zeros(n), gains)
    assert out.tau.shape == (n,)
    # Joint i alone gives the same s_i as in the vector (the surface is decoupled).
    single = Gains.uniform(1)
    for i in range(n):
        s_i = sliding_surface(q[i : i + 1], q_dot[i : i + 1], single)
        assert out.s[i] == pytest.approx(s_i[0], rel=1e-15)


@pytest.mark.parametrize(
    "bad, message",
    [
        (dict(q=np.array([0.0, np.nan, 0.0])), "q: every entry must be finite"),
        (dict(q_dot=np.array([0.0, np.inf, 0.0])), "q_dot: every entry must be finite"),
        (dict(q_d=np.zeros(2)), r"q_d: expected shape \(3,\)"),
        (dict(q_dot_d=np.zeros((3, 1))), r"q_dot_d: expected shape \(3,\)"),
        (dict(torque_limit=np.array([1.0, -1.0, 1.0])), "torque_limit: expected 3 values > 0"),
        (dict(torque_limit=np.array([1.0, np.nan, 1.0])), "torque_limit: expected 3 values > 0"),
        (dict(torque_limit=np.array([1.0, 1.0])), "torque_limit: expected 3 values > 0"),
    ],
)
def test_bad_input_raises_a_clear_error(bad, message):
    args = dict(q=np.zeros(3), q_dot=np.zeros(3), q_d=np.zeros(3), q_dot_d=np.zeros(3))
    args.update(bad)
    with pytest.raises(ValueError, match=message):
        control_torque(gains=PAPER, **args)


# --- the fast path (control_torque) against the readable functions, bit for bit --------------


def _bits(x) -> bytes:
    """The IEEE bits of a float or float array (so -0.0 ≠ 0.0 and NaN payloads count)."""
    return np.asarray(x, dtype=np.float64).tobytes()


def _samples(n: int, rng: np.random.Generator):
    """(q, q̇, q_d, q̇_d) over many scales: every entry with its own magnitude 10^u, u uniform
    in [−300, 300]; one scale for all (1e-300 … 1e300, and around the fast path's switch-overs:
    Σx² near overflow at 1e150, exp(p ln|e|) at |e| ≈ 1e141 and exp(λ_s ln|s|) at |s| ≈ 1e154,
    where the unsaturated torque becomes ±inf); exact zeros (e = 0, ė = 0, a zero on some
    joints, an all-zero state); mixed signs throughout (normal draws)."""
    for u in np.linspace(-300.0, 300.0, 61):
        yield tuple(rng.normal(size=(4, n)) * 10.0**u)
    for u in np.linspace(135.0, 160.0, 51):
        yield tuple(rng.normal(size=(4, n)) * 10.0**u)
    for _ in range(300):
        yield tuple(rng.normal(size=(4, n)) * 10.0 ** rng.uniform(-300.0, 300.0, size=(4, n)))
    for _ in range(200):
        x = rng.normal(size=(4, n)) * 10.0 ** rng.uniform(-3.0, 3.0)
        x[rng.random(size=(4, n)) < 0.3] = 0.0
        yield tuple(x)
    for _ in range(50):
        q, q_dot = rng.normal(size=(2, n)) * 10.0 ** rng.uniform(-8.0, 2.0)
        yield q, q_dot, q.copy(), rng.normal(size=n)  # e = 0
        yield q, q_dot, rng.normal(size=n), q_dot.copy()  # ė = 0
        yield q, q_dot, q.copy(), q_dot.copy()  # on the reference: s = 0
    yield tuple(np.zeros((4, n)))
    yield tuple(np.full((4, n), -0.0))


def _gain_sets(n: int):
    base = PAPER if n == 3 else Gains.uniform(n)
    zeros = [0.0] * n
    return (base, base.replace(k_v=zeros), base.replace(k_v=zeros, k_s=zeros, k_poly=[0.0] * 8),
            base.replace(lambda_s=[50.0] * n, k_e=zeros))


def _switching_cases(n: int, rng: np.random.Generator):
    """(label, sampler, smooth_saturated) for every switching variant, and a held mode as the
    continuous-time run's zero-crossing solver passes."""
    from fxtsmc_controller.sampled_law import SWITCHING_VARIANTS, Switching

    for variant in SWITCHING_VARIANTS:
        default = (Switching(variant) if n == 3  # arm3's m̂ and α have 3 entries
                   else Switching(variant, inertia_bound=(0.2,), integral_gain=(0.01,)))
        for switching in (default, Switching(variant, period_s=1e-5, boundary_width=1e-3,
                                                        inertia_bound=(1e-3,), integral_gain=(0.01,))):
            yield variant, switching.sampler(n), variant != "explicit"
    mode = np.where(rng.random(n) < 0.5, -1.0, 1.0)
    yield "held mode", lambda s, tau_c, magnitude: mode, False


@pytest.mark.parametrize("n", [3, 7])
def test_fast_path_equals_the_readable_functions_bit_for_bit(n):
    """control_torque's fast path (Python floats) against readable_control_torque (error_shaping,
    sliding_surface, time_varying_gain, torque_from_surface), identical float bits in every field
    of LawTerms, for every switching variant, saturated (three limits) and not, zero gains."""
    rng = np.random.default_rng(1000 + n)
    samples = list(_samples(n, rng))
    limits = (None, np.full(n, 500.0), np.full(n, 1e-3), np.full(n, 1e300))
    compared = 0
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither path may warn
        for gains in _gain_sets(n):
            for label, sampler, smooth_saturated in _switching_cases(n, rng):
                for limit in limits:
                    if smooth_saturated and limit is None:
                        continue
                    for q, q_dot, q_d, q_dot_d in samples:
                        args = (q, q_dot, q_d, q_dot_d, gains, limit, sampler, smooth_saturated)
                        fast, readable = control_torque(*args), readable_control_torque(*args)
                        for field in fast._fields:
                            assert _bits(getattr(fast, field)) == _bits(getattr(readable, field)), (
                                label, field, q, q_dot, q_d, q_dot_d, limit, fast, readable)
                        compared += 1
    assert compared > 50_000  # many samples: 4 gain sets × 7 samplers × 3-4 limits × ~1170 states
    # the overflow edges were reached: an unsaturated torque of ±inf, and saturation
    big = control_torque(np.full(n, 1e160), np.zeros(n), np.zeros(n), np.zeros(n), _gain_sets(n)[0])
    assert np.all(np.isinf(big.tau))
