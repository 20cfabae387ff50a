"""The nonsingular fixed-time sliding-mode law of Arteaga, Moulay & Defoort (2024), eqs. 3-9.

Pure numpy, vectorised over n joints. Inside this module the paper's symbols are used:
e = q − q_d, ė = q̇ − q̇_d, s the sliding surface (7), τ_e (4)-(5), τ_s (9), k(t) with
the structure of b(t) in (15), τ the joint torque (8), in N·m.

Every function is exact at zero: the exponentials are evaluated as exp(p·ln|x|) only where
x ≠ 0 and replaced by their limits at x = 0, so no log(0), 0·inf or NaN is formed.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from fxtsmc_controller.gains import TANH_1, Gains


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
    with np.errstate(over="ignore", invalid="ignore"):
        k = c0 + x * (c1 + c2 * x) + y * (c3 + x * (c4 + x * (c5 + x * (c6 + c7 * x))))
        if k == k:
            return k
        # NaN only from 0·inf after an overflow: sum the monomials with 0·anything = 0.
        monomials = np.array([1.0, x, x * x, y, y * x, y * x**2, y * x**3, y * x**4])
        zero = (k_poly == 0.0) | (monomials == 0.0) | np.isnan(monomials)
        return float(np.sum(np.where(zero, 0.0, k_poly * monomials)))


def torque_from_surface(s: np.ndarray, k: float, gains: Gains) -> np.ndarray:
    """τ = −‖s‖² K_v s − (k(t) I + K_s) τ_s, eq. (8), shape (n,), N·m.

    Where a factor is zero its product is zero, even if the other factor overflowed to inf,
    so the result is never NaN (it may be ±inf for astronomically large s and no limit).
    """
    with np.errstate(over="ignore", invalid="ignore"):
        cubic = np.where((s == 0.0) | (gains.k_v == 0.0), 0.0, float(s @ s) * gains.k_v * s)
        tau_s = switching_term(s, gains.lambda_s)
        switching_gain = k + gains.k_s
        switching = np.where((tau_s == 0.0) | (switching_gain == 0.0), 0.0, switching_gain * tau_s)
    return -cubic - switching


def joint_vectors(n: int, **vectors) -> list[np.ndarray]:
    """Each keyword as a float array of shape (n,), in order; ValueError naming the first one
    with the wrong shape or a non-finite entry."""
    arrays = []
    for name, value in vectors.items():
        array = np.asarray(value, dtype=float)
        if array.shape != (n,):
            raise ValueError(f"{name}: expected shape ({n},) for {n} joints, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{name}: every entry must be finite, got {array.tolist()}")
        arrays.append(array)
    return arrays


def control_torque(
    q: np.ndarray,
    q_dot: np.ndarray,
    q_d: np.ndarray,
    q_dot_d: np.ndarray,
    gains: Gains,
    torque_limit: np.ndarray | None = None,
) -> LawTerms:
    """The control law (8) for one sample: joint positions q (rad) and velocities q̇ (rad/s),
    references q_d, q̇_d, all shape (n,). With `torque_limit` (shape (n,), N·m, > 0) the
    torque is saturated symmetrically to [−limit, +limit].

    Raises ValueError when an input has the wrong shape or is not finite.
    """
    n = gains.n_joints
    q, q_dot, q_d, q_dot_d = joint_vectors(n, q=q, q_dot=q_dot, q_d=q_d, q_dot_d=q_dot_d)
    if torque_limit is not None:
        torque_limit = np.asarray(torque_limit, dtype=float)
        if torque_limit.shape != (n,) or not np.all(torque_limit > 0):  # NaN fails "> 0" too
            raise ValueError(f"torque_limit: expected {n} values > 0 N·m, got {torque_limit.tolist()}")
    with np.errstate(over="ignore", invalid="ignore"):
        e = q - q_d
        e_dot = q_dot - q_dot_d
        s = sliding_surface(e, e_dot, gains)
        k = time_varying_gain(float(np.sqrt(e @ e)), float(np.sqrt(e_dot @ e_dot)), gains.k_poly)
        tau = torque_from_surface(s, k, gains)
    if torque_limit is not None:
        tau = np.clip(tau, -torque_limit, torque_limit)
    return LawTerms(tau=tau, e=e, e_dot=e_dot, s=s, k=k)
