"""The nonsingular fixed-time sliding-mode law of Arteaga, Moulay & Defoort (2024), eqs. 3-9.

Pure numpy, vectorised over n joints. Inside this module the paper's symbols are used:
e = q − q_d, ė = q̇ − q̇_d, s the sliding surface (7), τ_e (4)-(5), τ_s (9), k(t) with
the structure of b(t) in (15), τ the joint torque (8), in N·m.

Every function is exact at zero: the exponentials are evaluated as exp(p·ln|x|) only where
x ≠ 0 and replaced by their limits at x = 0, so no log(0), 0·inf or NaN is formed.
"""

from __future__ import annotations

import math
from typing import Callable, NamedTuple

import numpy as np

from fxtsmc_arithmetic.small_linalg import sum_of_squares
from fxtsmc_controller.gains import TANH_1, Gains
from fxtsmc_msgs_py.vectors import joint_vector


class LawTerms(NamedTuple):
    """The torque (8) and the signals it was computed from, all for one sample."""

    tau: np.ndarray  # (n,) N·m, after the optional symmetric torque limit
    e: np.ndarray  # (n,) rad, eq. (2)
    e_dot: np.ndarray  # (n,) rad/s
    s: np.ndarray  # (n,) rad/s, eq. (7)
    k: float  # N·m, k(t)


def _abs_power(a: np.ndarray, exponent: np.ndarray) -> np.ndarray:
    """|x|^p for a = |x| ≥ 0, with the value 1 at a = 0 (every exponent used here → 0 there
    at least as fast as a², so |x|^p → 1)."""
    positive = a > 0.0
    log_a = np.log(np.where(positive, a, 1.0))
    return np.where(positive, np.exp(exponent * log_a), 1.0)


def error_shaping(e: np.ndarray, lambda_e: np.ndarray) -> np.ndarray:
    """τ_e of eqs. (4)-(5), elementwise, shape (n,).

    τ_e,i = sign(e_i) · tanh(|e_i|^½)/tanh(1) · |e_i|^{½(1 − 2 tanh(e_i²)/tanh(1))}
            · |e_i|^{λ_e,i tanh(e_i²)}.
    The two powers are merged into |e_i|^p with p = ½ + tanh(e_i²)(λ_e,i − 1/tanh(1)).
    Odd, continuous, τ_e(±1) = ±1 and τ_e,i/e_i → 1/tanh(1) as e_i → 0.
    """
    a = np.abs(e)
    with np.errstate(over="ignore"):
        p = 0.5 + np.tanh(a * a) * (lambda_e - 1.0 / TANH_1)
        return np.sign(e) * (np.tanh(np.sqrt(a)) / TANH_1) * _abs_power(a, p)


def sliding_surface(e: np.ndarray, e_dot: np.ndarray, gains: Gains) -> np.ndarray:
    """s = ė + Λe + K_e τ_e, eq. (7), shape (n,), rad/s."""
    return e_dot + gains.lambda_diag * e + gains.k_e * error_shaping(e, gains.lambda_e)


def switching_term(s: np.ndarray, lambda_s: np.ndarray) -> np.ndarray:
    """τ_s of eq. (9): τ_s,i = sign(s_i) |s_i|^{λ_s,i tanh(s_i²)}, shape (n,).

    τ_s(±1) = ±1 and τ_s → ±1 as s → 0±; τ_s(0) = 0 (sign(0) = 0). The minimum of
    |s|^{λ tanh(s²)} on (0, 1) is at s_m ≈ 0.5829, eq. (36).
    """
    a = np.abs(s)
    with np.errstate(over="ignore"):
        return np.sign(s) * _abs_power(a, lambda_s * np.tanh(a * a))


def time_varying_gain(e_norm: float, e_dot_norm: float, k_poly: np.ndarray) -> float:
    """k(t) = c0 + c1‖e‖ + c2‖e‖² + c3‖ė‖ + c4‖ė‖‖e‖ + c5‖ė‖‖e‖² + c6‖ė‖‖e‖³ + c7‖ė‖‖e‖⁴.

    The structure of b(t) in (15) (the printed k(t) of section 4 repeats a term), in
    Horner form. Non-negative for non-negative coefficients.
    """
    c0, c1, c2, c3, c4, c5, c6, c7 = k_poly.tolist()
    x, y = e_norm, e_dot_norm
    k = c0 + x * (c1 + c2 * x) + y * (c3 + x * (c4 + x * (c5 + x * (c6 + c7 * x))))  # floats: no warnings
    if k == k:
        return k
    with np.errstate(over="ignore", invalid="ignore"):
        # NaN only from 0·inf after an overflow: sum the monomials with 0·anything = 0.
        monomials = np.array([1.0, x, x * x, y, y * x, y * (x * x), y * (x * x * x), y * (x * x * x * x)])  # no ** (it raises on overflow)
        zero = (k_poly == 0.0) | (monomials == 0.0) | np.isnan(monomials)
        return float(np.sum(np.where(zero, 0.0, k_poly * monomials)))


def switching_magnitude(s: np.ndarray, k: float, gains: Gains) -> np.ndarray:
    """G_i = (k(t) + K_s,i)|s_i|^{λ_s,i tanh(s_i²)}, shape (n,), N·m: the switching term of (8)
    is −G_i ζ_i with ζ_i = sign(s_i) as printed (so that G ζ = (k I + K_s) τ_s, τ_s of (9)).
    G_i → k + K_s,i as s_i → 0; 0 where a factor is 0, even if the other overflowed."""
    a = np.abs(s)
    with np.errstate(over="ignore", invalid="ignore"):
        gain = k + gains.k_s
        power = _abs_power(a, gains.lambda_s * np.tanh(a * a))
        return np.where((gain == 0.0) | (power == 0.0), 0.0, gain * power)


# A switching sampler: (s, τ_c, G) -> ζ, the sampled sign(s) of (8), each (n,) (sampled_law).
SignSampler = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def torque_from_surface(s: np.ndarray, k: float, gains: Gains, torque_limit: np.ndarray | None = None,
                        sampler: SignSampler | None = None, smooth_saturated: bool = False) -> np.ndarray:
    """τ = −‖s‖² K_v s − (k(t) I + K_s) τ_s, eq. (8), shape (n,), N·m — the one place it is
    written (control_torque's fast path repeats these operations, tested bit for bit).

    As τ = τ_c − G ζ: τ_c = −‖s‖² K_v s the smooth part, G = switching_magnitude, and
    ζ = sampler(s, τ_c, G), the switching sampler (None: sign(s), the law as printed; the
    sampled-data variants and the held modes of a zero-crossing solver pass their own).
    `smooth_saturated`: τ_c is first saturated to `torque_limit` (what the actuator can apply;
    the sampled variants predict with it). With `torque_limit` ((n,), N·m) the result is
    saturated to [−limit, +limit].

    Where a factor is zero its product is zero, even if the other factor overflowed to inf,
    so the result is never NaN for a finite s (it may be ±inf for astronomically large s and
    no limit).
    """
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        tau_c = -np.where((s == 0.0) | (gains.k_v == 0.0), 0.0, sum_of_squares(s.tolist()) * gains.k_v * s)
        if smooth_saturated:
            tau_c = np.clip(tau_c, -torque_limit, torque_limit)
        magnitude = switching_magnitude(s, k, gains)
        zeta = np.sign(s) if sampler is None else sampler(s, tau_c, magnitude)
        tau = tau_c - np.where((zeta == 0.0) | (magnitude == 0.0), 0.0, magnitude * zeta)
    return tau if torque_limit is None else np.clip(tau, -torque_limit, torque_limit)


def joint_vectors(n: int, **vectors) -> list[np.ndarray]:
    """Each keyword as a float array of shape (n,), in order; ValueError naming the first one
    with the wrong shape or a non-finite entry (fxtsmc_msgs_py.vectors.joint_vector)."""
    return [joint_vector(name, value, n) for name, value in vectors.items()]


def readable_control_torque(q, q_dot, q_d, q_dot_d, gains: Gains, torque_limit=None,
                            sampler: SignSampler | None = None, smooth_saturated: bool = False) -> LawTerms:
    """control_torque composed of the readable functions above (the reference its fast path
    is tested against, bit for bit); same arguments, checks and LawTerms."""
    q, q_dot, q_d, q_dot_d = joint_vectors(gains.n_joints, q=q, q_dot=q_dot, q_d=q_d, q_dot_d=q_dot_d)
    limit = _checked_limit(torque_limit, gains.n_joints)
    if smooth_saturated and limit is None:
        raise ValueError("torque_limit: smooth_saturated needs a torque limit")
    limit = None if limit is None else np.array(limit)
    with np.errstate(over="ignore", invalid="ignore"):
        e, e_dot = q - q_d, q_dot - q_dot_d
        s = sliding_surface(e, e_dot, gains)
        k = time_varying_gain(math.sqrt(sum_of_squares(e.tolist())), math.sqrt(sum_of_squares(e_dot.tolist())),
                              gains.k_poly)
    tau = torque_from_surface(s, k, gains, limit, sampler, smooth_saturated)
    return LawTerms(tau=tau, e=e, e_dot=e_dot, s=s, k=k)


def _checked_limit(torque_limit, n: int) -> list | None:
    """The torque limit as n Python floats > 0 N·m (None: no limit); ValueError otherwise."""
    if torque_limit is None:
        return None
    if type(torque_limit) is not np.ndarray or torque_limit.dtype != np.float64:
        torque_limit = np.asarray(torque_limit, dtype=float)
    limit = torque_limit.tolist() if torque_limit.shape == (n,) else None
    if limit is None or not all(x > 0 for x in limit):  # NaN fails "> 0" too
        raise ValueError(f"torque_limit: expected {n} values > 0 N·m, got {torque_limit.tolist()}")
    return limit


def control_torque(
    q: np.ndarray,
    q_dot: np.ndarray,
    q_d: np.ndarray,
    q_dot_d: np.ndarray,
    gains: Gains,
    torque_limit: np.ndarray | None = None,
    sampler: SignSampler | None = None,
    smooth_saturated: bool = False,
) -> LawTerms:
    """The control law (8) for one sample: joint positions q (rad) and velocities q̇ (rad/s),
    references q_d, q̇_d, all shape (n,). With `torque_limit` (shape (n,), N·m, > 0) the
    torque is saturated symmetrically to [−limit, +limit]. `sampler` and `smooth_saturated`:
    the switching sampler of torque_from_surface (None: sign(s), as printed).

    Raises ValueError when an input has the wrong shape or is not finite.

    The same operations as error_shaping, sliding_surface, time_varying_gain and
    torque_from_surface, in the same order, so the result is bit for bit theirs; but for small
    n a numpy call costs far more than its arithmetic, so the elementwise +, −, × run on Python
    floats (the same IEEE operations) and numpy is called only where its own results are
    needed: tanh, log, exp. The three sums of squares run on Python floats in joint order
    (fxtsmc_arithmetic.small_linalg: off BLAS, the same floats on every CPU).
    """
    try:  # most samples: no numpy call can overflow, so no errstate (a context costs µs)
        return _law(q, q_dot, q_d, q_dot_d, gains, torque_limit, sampler, smooth_saturated, guarded=True)
    except _MayOverflow:
        with np.errstate(over="ignore", invalid="ignore"):  # as in the functions above
            return _law(q, q_dot, q_d, q_dot_d, gains, torque_limit, sampler, smooth_saturated, guarded=False)


class _MayOverflow(Exception):
    """A numpy call ahead might overflow: redo the sample under errstate."""


_DOT_SAFE = 1e150  # |x_i| below this: Σ x_i² cannot overflow (n < 10^8)
_EXP_SAFE = 709.0  # exp(x) is finite for x below this


def _law(q, q_dot, q_d, q_dot_d, gains: Gains, torque_limit, sampler, smooth_saturated: bool, *,
         guarded: bool) -> LawTerms:
    n = gains.n_joints
    if not all(type(x) is np.ndarray and x.dtype == np.float64 and x.shape == (n,)
               for x in (q, q_dot, q_d, q_dot_d)):  # the general check and conversion
        q, q_dot, q_d, q_dot_d = joint_vectors(n, q=q, q_dot=q_dot, q_d=q_d, q_dot_d=q_dot_d)
    ql, qdl, rl, rdl = q.tolist(), q_dot.tolist(), q_d.tolist(), q_dot_d.tolist()
    total = sum(ql) + sum(qdl) + sum(rl) + sum(rdl)
    if total - total != 0.0:  # an inf or NaN somewhere, or only an overflowing sum: check exactly
        joint_vectors(n, q=q, q_dot=q_dot, q_d=q_d, q_dot_d=q_dot_d)
    limit = _checked_limit(torque_limit, n)
    if smooth_saturated and limit is None:
        raise ValueError("torque_limit: smooth_saturated needs a torque limit")
    el = [ql[i] - rl[i] for i in range(n)]  # e (2), ė: Python floats never warn
    edl = [qdl[i] - rdl[i] for i in range(n)]
    a = [abs(x) for x in el]
    if guarded and not (max(a) < _DOT_SAFE and max(abs(x) for x in edl) < _DOT_SAFE):
        raise _MayOverflow
    e, e_dot = np.array(el), np.array(edl)
    lam, k_e, lam_e_shift, lam_s, k_s, k_v, k_poly = _gain_lists(gains)
    # τ_e (4)-(5): |e|^p with p = ½ + tanh(e²)(λ_e − 1/tanh 1), exp(p ln|e|) where e ≠ 0.
    tanh_1 = np.tanh([x * x for x in a] + [math.sqrt(x) for x in a]).tolist()
    log_a = np.log([x if x > 0.0 else 1.0 for x in a]).tolist()
    p_log_a = [(0.5 + tanh_1[i] * lam_e_shift[i]) * log_a[i] for i in range(n)]
    if guarded and not all(x < _EXP_SAFE for x in p_log_a):
        raise _MayOverflow
    power = np.exp(p_log_a).tolist()
    # s (7) = ė + Λe + K_e τ_e
    s = [
        (edl[i] + lam[i] * el[i])
        + k_e[i] * ((_sign(el[i]) * (tanh_1[n + i] / TANH_1)) * (power[i] if a[i] > 0.0 else 1.0))
        for i in range(n)
    ]
    a_s = [abs(x) for x in s]
    if guarded and not max(a_s) < _DOT_SAFE:
        raise _MayOverflow
    s_array = np.array(s)
    k = time_varying_gain(math.sqrt(sum_of_squares(el)), math.sqrt(sum_of_squares(edl)), k_poly)
    # τ (8) = τ_c − G ζ as in torque_from_surface: τ_c = −‖s‖² K_v s (saturated first when
    # smooth_saturated), G = (k + K_s)|s|^{λ_s tanh(s²)}, ζ = sign(s) or the sampler's; a zero
    # factor gives a zero product even against an overflowed inf.
    s_norm2 = sum_of_squares(s)
    tanh_s = np.tanh([x * x for x in a_s]).tolist()
    log_s = np.log([x if x > 0.0 else 1.0 for x in a_s]).tolist()
    exponent_log_s = [(lam_s[i] * tanh_s[i]) * log_s[i] for i in range(n)]
    if guarded and not all(x < _EXP_SAFE for x in exponent_log_s):
        raise _MayOverflow
    power_s = np.exp(exponent_log_s).tolist()
    tau, tau_c, magnitude = [], [], []
    for i in range(n):  # one pass for ζ = sign(s); the sampler needs every τ_c and G first
        smooth = -(0.0 if s[i] == 0.0 or k_v[i] == 0.0 else s_norm2 * k_v[i] * s[i])
        if smooth_saturated:  # np.clip on floats (the same comparisons)
            smooth = -limit[i] if smooth < -limit[i] else (limit[i] if smooth > limit[i] else smooth)
        gain, power = k + k_s[i], (power_s[i] if a_s[i] > 0.0 else 1.0)
        g = 0.0 if gain == 0.0 or power == 0.0 else gain * power
        if sampler is None:  # _minus_switching with ζ = sign(s_i), inlined (the per-sample path)
            zeta = 1.0 if s[i] > 0.0 else (-1.0 if s[i] < 0.0 else (0.0 if s[i] == 0.0 else s[i]))
            value = smooth - (0.0 if zeta == 0.0 or g == 0.0 else g * zeta)
            if limit is not None:
                value = -limit[i] if value < -limit[i] else (limit[i] if value > limit[i] else value)
            tau.append(value)
        else:
            tau_c.append(smooth)
            magnitude.append(g)
    if sampler is not None:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            zeta = sampler(s_array, np.array(tau_c), np.array(magnitude)).tolist()
        tau = [_minus_switching(tau_c[i], magnitude[i], zeta[i], None if limit is None else limit[i])
               for i in range(n)]
    return LawTerms(tau=np.array(tau), e=e, e_dot=e_dot, s=s_array, k=k)


def _minus_switching(tau_c: float, magnitude: float, zeta: float, limit: float | None) -> float:
    """τ_c − G ζ (0 when a factor is 0), saturated to ±limit as np.clip does (NaN stays NaN)."""
    value = tau_c - (0.0 if zeta == 0.0 or magnitude == 0.0 else magnitude * zeta)
    if limit is None:
        return value
    return -limit if value < -limit else (limit if value > limit else value)


def _sign(x: float) -> float:
    """np.sign for a finite float or NaN."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


_GAIN_LISTS: tuple = (None, None)


def _gain_lists(gains: Gains) -> tuple:
    """The gains as Python floats (their arrays are read-only), kept for the last Gains seen."""
    global _GAIN_LISTS
    if _GAIN_LISTS[0] is not gains:
        lists = (gains.lambda_diag.tolist(), gains.k_e.tolist(), (gains.lambda_e - 1.0 / TANH_1).tolist(),
                 gains.lambda_s.tolist(), gains.k_s.tolist(), gains.k_v.tolist(), gains.k_poly)
        _GAIN_LISTS = (gains, lists)
    return _GAIN_LISTS[1]
