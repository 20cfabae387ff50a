"""The integral gain α of the implicit_integral variant, from a discrete-time analysis of the
sampled loop near s = 0 (docs/integral.md). Pure numpy, model-free in what it returns: it reads
only the range of H(q)⁻¹ diag(m̂) over the workspace, never H, C or g themselves.

Inside the implicit layer the torque is τ_k = −(m̂/h)(s_k + α x_k), x_{k+1} = x_k + s_k. With the
surface linearised at e = 0 (ė = −r e + s, r = Λ + K_e/tanh 1, the slope of τ_e there) and
H q̈_r ≈ H q̈_d − H r ė in τ_a (13), one period of (12) held is, per mode ρ of P = H⁻¹ diag m̂:

    s_{k+1} = (1 + r h − ρ) s_k − r² h e_k − ρ α x_k + (what τ_eq adds)
    e_{k+1} = h s_k + (1 − r h) e_k
    x_{k+1} = s_k + x_k

With α = 0 this is the implicit variant: s settles at h τ_eq/m̂ (the offset). With α > 0 the fixed
point has s = e = 0 and x = −τ_eq h/(m̂ α). For r h → 0 the (s, x) pair has z² − (2 − ρ) z +
1 − ρ + ρα = 0: critically damped at α = ρ/4, oscillatory above. The slowest joint mode is the
smallest ρ, so α_i = ρ_min,i / 4 (ρ_min,i = min_q m̂_i (H⁻¹)_ii): as fast an integral as the
least-damped mode allows without ringing. `coupled_spectral_radius` checks the whole 3n-state
loop with every joint's α at sampled H(q).
"""

from __future__ import annotations

import numpy as np

from fxtsmc_controller.theory import TAU_E_SLOPE_AT_ZERO

CRITICAL_DAMPING_DIVISOR = 4.0  # α = ρ/4: the double root of z² − (2 − ρ) z + 1 − ρ + ρα


def surface_rate(lambda_diag, k_e) -> np.ndarray:
    """r_i = Λ_i + K_e,i / tanh 1 (1/s): the surface's rate at e = 0 (theory.md, item 4)."""
    return np.asarray(lambda_diag, float) + np.asarray(k_e, float) * TAU_E_SLOPE_AT_ZERO


def inertia_ratios(mass_matrices, inertia_bound) -> np.ndarray:
    """P_ii = m̂_i (H⁻¹)_ii at each sample, shape (m, n): each joint's own ρ."""
    inverse = np.linalg.inv(np.asarray(mass_matrices, float))
    return np.diagonal(inverse, axis1=1, axis2=2) * np.asarray(inertia_bound, float)


def integral_gain_rule(mass_matrices, inertia_bound) -> np.ndarray:
    """α_i = min over the samples of m̂_i (H⁻¹)_ii, divided by CRITICAL_DAMPING_DIVISOR."""
    return integral_gain_from_floor(inertia_ratios(mass_matrices, inertia_bound).min(axis=0))


def integral_gain_from_floor(ratio_floor) -> np.ndarray:
    """α_i from ρ_min,i = min_q m̂_i (H⁻¹)_ii (the rule, for callers that sampled it themselves)."""
    return np.asarray(ratio_floor, float) / CRITICAL_DAMPING_DIVISOR


def loop_matrix(inverse_mass, inertia_bound, integral_gain, rate, period_s) -> np.ndarray:
    """The 3n × 3n map of (s, e, x) over one period, at one H(q)⁻¹ (module docstring)."""
    n, h = len(rate), period_s
    p = np.asarray(inverse_mass, float) * np.asarray(inertia_bound, float)[None, :]  # H⁻¹ diag m̂
    r, eye = np.diag(rate), np.eye(n)
    return np.block([
        [eye + h * r - p, -h * r @ r, -p * np.asarray(integral_gain, float)[None, :]],
        [h * eye, eye - h * r, np.zeros((n, n))],
        [eye, np.zeros((n, n)), eye],
    ])


def coupled_spectral_radius(mass_matrices, inertia_bound, integral_gain, rate, period_s) -> np.ndarray:
    """The spectral radius of `loop_matrix` at each sampled H(q), shape (m,): below 1 is stable."""
    inverse = np.linalg.inv(np.asarray(mass_matrices, float))
    return np.array([np.max(np.abs(np.linalg.eigvals(loop_matrix(h_inv, inertia_bound, integral_gain, rate,
                                                                 period_s)))) for h_inv in inverse])
