"""Comparison laws for section 4 of Arteaga, Moulay & Defoort (2024), each with the exact model.

The paper compares its law (8) with Zhang et al. (2019) and Yang & Su (2022); those two are
not in the paper and not obtainable here, so they are not reproduced. In their place, three
textbook or published laws, each given the exact model (as the paper gives its comparison
laws the exact model):

  computed_torque      computed-torque PD (Spong, Hutchinson & Vidyasagar 2006, §8.3)
  boundary_layer_smc   Slotine & Li's sliding controller with a boundary layer
                       (Applied Nonlinear Control 1991, §7.3 and §9.2)
  ntsm                 nonsingular terminal sliding mode (Feng, Yu & Man 2002, Automatica 38(12))

Pure numpy, vectorised over n joints, no dependency on the simulator: the model is any
object with mass_matrix(q) -> H (n, n), coriolis_matrix(q, q̇) -> C (n, n),
gravity_torque(q) -> g (n,) and damping_matrix() -> D (n, n), in SI units, for the plant

    H(q) q̈ + C(q, q̇) q̇ + D q̇ + g(q) = τ + τ_p        (paper, eq. 1).

Each law is a frozen dataclass of its parameters (one entry per joint where it has one);
calling it, law(q, q_dot, ref) with ref = (q_d, q̇_d, q̈_d), returns the paper's `LawTerms`
with e = q − q_d, ė = q̇ − q̇_d, the law's own sliding variable s and k = 0. Every law
saturates τ symmetrically to its `torque_limit` and never returns NaN: where a model product
overflows to inf − inf (only for states of order 1e150 and beyond), the torque is taken
as the limit in the direction that opposes s. Non-finite or misshapen inputs raise ValueError.

Gains are chosen for a bandwidth comparable with the paper's Λ = 100 /s, and documented on
each class; `COMPARISON_LAWS` maps each name to its constructor `(model, torque_limit)`.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from fxtsmc_arithmetic.small_linalg import matvec
from fxtsmc_controller.law import LawTerms, joint_vectors
from fxtsmc_msgs_py.vectors import joint_vector


def _torque_limit(value) -> np.ndarray:
    """The torque limit: at least one entry, each > 0 N·m (+inf: no limit), read-only."""
    return joint_vector("torque_limit", value, finite=False, above=0.0, nonempty=True, read_only=True)


def _gain(name: str, value, n: int, *, positive: bool = False) -> np.ndarray:
    """A gain: n finite entries >= 0 (> 0 when `positive`), a scalar for all joints, read-only."""
    return joint_vector(name, value, n, broadcast=True, read_only=True,
                        above=0.0 if positive else None, at_least=None if positive else 0.0)


def _validated_state(q, q_dot, ref, n: int):
    """(q, q̇, q_d, q̇_d, q̈_d) as float arrays of shape (n,), all finite; ValueError otherwise."""
    q_d, q_dot_d, q_ddot_d = ref
    return joint_vectors(n, q=q, q_dot=q_dot, q_d=q_d, q_dot_d=q_dot_d, q_ddot_d=q_ddot_d)


def _model_torque(model, q, q_dot, acceleration, velocity) -> np.ndarray:
    """H(q) a + C(q, q̇) v + D v + g(q), shape (n,), N·m (may hold inf or NaN after an overflow)."""
    H = np.asarray(model.mass_matrix(q), dtype=float)
    C = np.asarray(model.coriolis_matrix(q, q_dot), dtype=float)
    D = np.asarray(model.damping_matrix(), dtype=float)
    return matvec(H, acceleration) + matvec(C + D, velocity) + np.asarray(model.gravity_torque(q), dtype=float)


def _saturate(tau: np.ndarray, s: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """clip(τ, −limit, limit); a NaN entry (inf − inf) becomes −limit·sign(s_i) (0 if s_i = 0)."""
    s = np.nan_to_num(s, nan=0.0)
    with np.errstate(invalid="ignore"):
        fallback = np.where(s == 0.0, 0.0, -np.sign(s) * limit)
    return np.clip(np.where(np.isnan(tau), fallback, tau), -limit, limit)


def signed_power(x: np.ndarray, exponent: float) -> np.ndarray:
    """sign(x)|x|^a, elementwise: the real value of x^a for a = p/q with p and q odd. 0 at x = 0
    for a > 0 (no log(0) is formed: np.power(0, a) = 0 for a > 0)."""
    with np.errstate(over="ignore"):
        return np.sign(x) * np.power(np.abs(x), exponent)


@dataclasses.dataclass(frozen=True, eq=False)
class ComputedTorquePD:
    """Computed-torque PD with the exact model (Spong, Hutchinson & Vidyasagar, Robot Modeling
    and Control, 2006, §8.3 "inverse dynamics"):

        a = q̈_d − K_D ė − K_P e,     τ = H(q) a + C(q, q̇) q̇ + D q̇ + g(q),

    so that without τ_p the error obeys ë + K_D ė + K_P e = 0, and with it
    ë + K_D ė + K_P e = H(q)⁻¹ τ_p (a steady error of order H⁻¹τ_p / K_P remains).

    Gains (default): K_P = ω_n² = 1e4 /s², K_D = 2ω_n = 200 /s per joint, critically damped
    with ω_n = 100 rad/s = the paper's Λ. Then (d/dt + ω_n)² e = 0, so s = ė + ω_n e obeys
    ṡ = −ω_n s: the reported s is ė + ω_n e (rad/s), ω_n = √K_P.
    """

    model: object
    torque_limit: np.ndarray  # (n,) N·m, > 0 (inf: no limit)
    k_p: np.ndarray = (1.0e4,)  # K_P, 1/s², one per joint (a scalar is broadcast)
    k_d: np.ndarray = (200.0,)  # K_D, 1/s

    def __post_init__(self) -> None:
        limit = _torque_limit(self.torque_limit)
        object.__setattr__(self, "torque_limit", limit)
        for name in ("k_p", "k_d"):
            object.__setattr__(self, name, _gain(name, getattr(self, name), limit.size))

    def __call__(self, q, q_dot, ref) -> LawTerms:
        q, q_dot, q_d, q_dot_d, q_ddot_d = _validated_state(q, q_dot, ref, self.torque_limit.size)
        with np.errstate(over="ignore", invalid="ignore"):
            e, e_dot = q - q_d, q_dot - q_dot_d
            s = e_dot + np.sqrt(self.k_p) * e
            acceleration = q_ddot_d - self.k_d * e_dot - self.k_p * e
            tau = _model_torque(self.model, q, q_dot, acceleration, q_dot)
        return LawTerms(tau=_saturate(tau, s, self.torque_limit), e=e, e_dot=e_dot, s=s, k=0.0)


@dataclasses.dataclass(frozen=True, eq=False)
class BoundaryLayerSMC:
    """Sliding control with a boundary layer (Slotine & Li, Applied Nonlinear Control, 1991,
    §9.2 eq. 9.21 with the exact model, and the boundary layer of §7.3):

        s = ė + Λ e,    q̇_r = q̇_d − Λ e,    q̈_r = q̈_d − Λ ė,
        τ = H(q) q̈_r + C(q, q̇) q̇_r + D q̇_r + g(q) − K_D s − K sat(s / Φ),

    sat(x) = clip(x, −1, 1) per joint. With the exact model the closed loop is
    H ṡ + (C + D + K_D) s + K sat(s/Φ) = τ_p; V = ½ sᵀHs gives V̇ = −sᵀ(D + K_D)s
    − Σ K_i s_i sat(s_i/Φ_i) + sᵀτ_p (Property 2), so s reaches the layer |s_i| ≤ Φ_i when
    K_i > |τ_p,i| and stays there; e, the output of ė + Λe = s, then ends with |e_i| ≤ Φ_i/Λ_i.

    Gains (default): Λ = 100 /s (the paper's); K_D = diag(300, 300, 50) N·m·s/rad, about
    100 /s times the diagonal of H on the reference (3.1, 3.3, 0.51 kg·m² at most);
    K = diag(4, 3, 2) N·m, above the perturbation amplitudes (3, 2, 1) N·m by η = 1 N·m
    (sup |τ_p,i| ≤ a_i, the suite's perturbation); Φ = 0.02 rad/s, so that inside the layer
    the switching term adds the slope K/Φ = (200, 150, 100) N·m·s/rad to K_D. The reported
    s is ė + Λe (rad/s).
    """

    model: object
    torque_limit: np.ndarray  # (n,) N·m, > 0 (inf: no limit)
    lambda_diag: np.ndarray = (100.0,)  # Λ, 1/s
    k_d: np.ndarray = (300.0, 300.0, 50.0)  # K_D, N·m·s/rad
    k_switch: np.ndarray = (4.0, 3.0, 2.0)  # K, N·m
    boundary_layer: np.ndarray = (0.02,)  # Φ, rad/s, > 0

    def __post_init__(self) -> None:
        limit = _torque_limit(self.torque_limit)
        object.__setattr__(self, "torque_limit", limit)
        for name in ("lambda_diag", "k_d", "k_switch", "boundary_layer"):
            object.__setattr__(self, name, _gain(name, getattr(self, name), limit.size,
                                                 positive=name == "boundary_layer"))

    def __call__(self, q, q_dot, ref) -> LawTerms:
        q, q_dot, q_d, q_dot_d, q_ddot_d = _validated_state(q, q_dot, ref, self.torque_limit.size)
        with np.errstate(over="ignore", invalid="ignore"):
            e, e_dot = q - q_d, q_dot - q_dot_d
            s = e_dot + self.lambda_diag * e
            q_dot_r = q_dot_d - self.lambda_diag * e
            q_ddot_r = q_ddot_d - self.lambda_diag * e_dot
            tau = (_model_torque(self.model, q, q_dot, q_ddot_r, q_dot_r) - self.k_d * s
                   - self.k_switch * np.clip(s / self.boundary_layer, -1.0, 1.0))
        return LawTerms(tau=_saturate(tau, s, self.torque_limit), e=e, e_dot=e_dot, s=s, k=0.0)


@dataclasses.dataclass(frozen=True, eq=False)
class NonsingularTerminalSMC:
    """Nonsingular terminal sliding mode (Feng, Yu & Man, "Non-singular terminal sliding mode
    control of rigid manipulators", Automatica 38(12):2159-2167, 2002), with the exact model,
    per joint i (p, q odd positive integers, 1 < p/q < 2, β > 0):

        s_i = e_i + β⁻¹ ė_i^{p/q}                                   (NTSM surface)
        a_i = q̈_d,i − β (q/p) ė_i^{2−p/q} − K_i sign(s_i)
        τ   = H(q) a + C(q, q̇) q̇ + D q̇ + g(q).

    Real powers of a negative ė: with p and q odd, ė^{p/q} = sign(ė)|ė|^{p/q} and, 2q − p being
    odd, ė^{2−p/q} = sign(ė)|ė|^{2−p/q}; both are continuous and vanish at ė = 0.

    Closed loop: ë_i = −β(q/p) ė_i^{2−p/q} − K_i sign(s_i) + (H⁻¹τ_p)_i, hence
    ṡ_i = ė_i + β⁻¹(p/q)|ė_i|^{p/q−1} ë_i = β⁻¹(p/q)|ė_i|^{p/q−1}(−K_i sign(s_i) + (H⁻¹τ_p)_i)
    (p − q is even, so ė^{p/q−1} = |ė|^{p/q−1} ≥ 0), and
    s_i ṡ_i ≤ −β⁻¹(p/q)|ė_i|^{p/q−1}(K_i − |H⁻¹τ_p|_i)|s_i| < 0 for ė_i ≠ 0 when
    K_i > sup|H⁻¹τ_p|_i. At ė_i = 0, s_i ≠ 0, ë_i = −K_i sign(s_i) + (H⁻¹τ_p)_i ≠ 0, so ė_i = 0 is
    crossed, not an attractor (Feng et al., Lemma 1). On s = 0, ė_i = −(β e_i)^{q/p}: e_i
    reaches 0 in t = p/(p − q) · |e_i|^{1−q/p} / β^{q/p}.

    No singularity: the law contains only ė^{2−p/q} with 0 < 2 − p/q < 1, continuous and
    bounded on bounded sets; the term ė^{p/q−1}ë that makes the terminal sliding mode (TSM)
    singular at ė = 0 (exponent q/p − 1 < 0 of e) never appears in τ: it multiplies ë only in
    ṡ. So τ is finite for every finite state, ė = 0 included.

    Gains (default): p/q = 5/3; β = 20 rad^{2/3}·s^{−5/3} (so that β⁻¹ė^{5/3} is in rad):
    on s = 0, 0.21 s to e = 0 from 10° (paper68) and 0.52 s from 100° (paper69), inside
    the paper's 2 s, and the local rate |ė/e| = β^{3/5}|e|^{−2/5} is 150 /s at |e| = 1e-4 rad
    (the paper's Λ = 100 /s); K = 30 rad/s², above sup|H⁻¹τ_p|_i ≤ 2.7 rad/s² on the suite's
    reference. K also bounds the reaching speed: off the surface ė settles where
    β(q/p)|ė|^{2−p/q} = K, |ė| = (K p/(q β))^{p/(2q−p)} = 15.6 rad/s, which must exceed
    the speed (β|e|)^{q/p} needed on the surface (8.4 rad/s at 100°); with β = 100 and
    K = 30 it is 0.125 rad/s and paper68 takes 1.4 s to settle.
    sign(0) = 0. The reported s is the NTSM surface, in rad (not rad/s).
    """

    model: object
    torque_limit: np.ndarray  # (n,) N·m, > 0 (inf: no limit)
    p: int = 5
    q: int = 3
    beta: float = 20.0  # β, rad^{(p−q)/q}·s^{−p/q} (so that β⁻¹ ė^{p/q} is in rad)
    k_switch: np.ndarray = (30.0,)  # K, rad/s²

    def __post_init__(self) -> None:
        limit = _torque_limit(self.torque_limit)
        object.__setattr__(self, "torque_limit", limit)
        for name in ("p", "q"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or value <= 0 or value % 2 == 0:
                raise ValueError(f"{name}: must be an odd positive integer, got {value!r}")
        if not 1.0 < self.p / self.q < 2.0:
            raise ValueError(f"p/q must lie in (1, 2) (Feng et al. 2002), got {self.p}/{self.q}")
        if not (np.isfinite(self.beta) and self.beta > 0):
            raise ValueError(f"beta: must be a finite number > 0, got {self.beta!r}")
        object.__setattr__(self, "k_switch", _gain("k_switch", self.k_switch, limit.size))

    def sliding_surface(self, e: np.ndarray, e_dot: np.ndarray) -> np.ndarray:
        """s = e + β⁻¹ ė^{p/q}, shape (n,), rad."""
        return e + signed_power(e_dot, self.p / self.q) / self.beta

    def __call__(self, q, q_dot, ref) -> LawTerms:
        q, q_dot, q_d, q_dot_d, q_ddot_d = _validated_state(q, q_dot, ref, self.torque_limit.size)
        ratio = self.p / self.q
        with np.errstate(over="ignore", invalid="ignore"):
            e, e_dot = q - q_d, q_dot - q_dot_d
            s = self.sliding_surface(e, e_dot)
            acceleration = (q_ddot_d - self.beta * (self.q / self.p) * signed_power(e_dot, 2.0 - ratio)
                            - self.k_switch * np.sign(s))
            tau = _model_torque(self.model, q, q_dot, acceleration, q_dot)
        return LawTerms(tau=_saturate(tau, s, self.torque_limit), e=e, e_dot=e_dot, s=s, k=0.0)


# name -> constructor(model, torque_limit), each with the documented default gains
COMPARISON_LAWS: dict[str, Callable[[object, np.ndarray], Callable]] = {
    "computed_torque": ComputedTorquePD,
    "boundary_layer_smc": BoundaryLayerSMC,
    "ntsm": NonsingularTerminalSMC,
}
