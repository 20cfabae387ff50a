"""Sampled-data implementations of the discontinuous part of the law (8).

A digital controller evaluates (8) every h seconds and holds the torque. The smooth part
τ_c = −‖s‖²K_v s is held as is. The switching part −(k(t) I + K_s) τ_s(s), τ_s of (9), is
G_i sign(s_i) with G_i = (k + K_s,i)|s_i|^{λ_s,i tanh s_i²} (→ k + K_s,i as s_i → 0), and the
sign can be sampled three ways, and the third with integral action added (`SWITCHING_VARIANTS`):

explicit        sign(s_k) as printed (law.control_torque). The torque jumps between ±G and s
                chatters in a band of width O(h G / m), m the joint's inertia.
boundary_layer  sign(s_i) replaced by sat(s_i / φ), φ = `boundary_width` (rad/s), as Slotine &
                Li (Applied Nonlinear Control, 1991, §7.3) do: continuous inside |s_i| < φ,
                where s settles at φ τ_eq,i / G_i instead of 0 (τ_eq the torque needed).
implicit        the set-valued sign solved at the end of the period (Acary & Brogliato, Syst.
                Control Lett. 59(5), 2010; Huber, Acary & Brogliato, IEEE TAC 61(10), 2016).
                With only a per-joint inertia bound m̂_i (`inertia_bound`, kg·m²) the predicted
                surface is s_{k+1} = s_k + (h/m̂)(τ_c − G ζ), and ζ ∈ Sgn(s_{k+1}) has the unique
                solution ζ = sat((m̂ s_k + h τ_c) / (h G)). Far from s = 0 this is the explicit
                law; near it τ = −(m̂/h) s_k (τ_c cancels): continuous in s, nothing switches.
                Stable while every eigenvalue of H(q)⁻¹ diag(m̂) is below 2 (a step of gain m̂/h
                on inertia H); the price is a steady s ≈ h τ_eq,i / m̂_i, τ_eq the torque the
                switching term must supply (gravity, τ_p, the reference's dynamics).
implicit_integral  the implicit step plus integral action on s inside its layer, which removes
                that steady s: τ = sat(τ_c − G ζ − (m̂/h) α x_k), x_{k+1} = x_k + s_k while |ζ| < 1
                and τ is not saturated (conditional integration, in the manner of Seshagiri &
                Khalil, Automatica 41(1), 2005), and wherever s_k x_k < 0 (x unwinds, so that an
                integral that holds s outside the layer cannot stay stuck there); the integral
                torque held within min(k + K_s,i, the torque limit): no more than the switching term
                is sized to supply. α per joint (`integral_gain`, dimensionless: the weight of one
                period's s; the integral time is h/α) from the discrete analysis of
                fxtsmc_controller.integral_analysis (docs/integral.md). x is controller state
                (`SurfaceIntegral`), kept by the law object of laws.make_law.

Pure numpy; the first three are stateless (each call is one sample).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import LawTerms, SignSampler, control_torque
from fxtsmc_robots.robots import controller_parameters

SWITCHING_VARIANTS = ("explicit", "boundary_layer", "implicit", "implicit_integral")
INTEGRAL_VARIANT = "implicit_integral"  # the one that keeps state
DEFAULT_BOUNDARY_WIDTH = 0.05  # φ, rad/s
# m̂ of our arm3, kg·m²: its params file says why (fxtsmc_robots/config/paper.yaml).
ARM3_INERTIA_BOUND = tuple(controller_parameters("arm3")["inertia_bound"])
ARM3_INTEGRAL_GAIN = tuple(controller_parameters("arm3")["integral_gain"])  # α of arm3, the same file


@dataclasses.dataclass(frozen=True, eq=False)
class Switching:
    """How the switching term of (8) is sampled at the control period `period_s` (s).

    variant: one of SWITCHING_VARIANTS; boundary_width: φ > 0, rad/s (boundary_layer);
    inertia_bound: m̂ > 0 per joint, kg·m² (implicit; a scalar is used for every joint).
    integral_gain: α in [0, 1) per joint (implicit_integral; a scalar is used for every joint).
    ValueError on construction for anything else.
    """

    variant: str = "explicit"
    period_s: float = 1e-3
    boundary_width: float = DEFAULT_BOUNDARY_WIDTH
    inertia_bound: tuple = ARM3_INERTIA_BOUND
    integral_gain: tuple = ARM3_INTEGRAL_GAIN

    def __post_init__(self) -> None:
        if self.variant not in SWITCHING_VARIANTS:
            raise ValueError(f"variant: must be one of {', '.join(SWITCHING_VARIANTS)}, got {self.variant!r}")
        for name in ("period_s", "boundary_width"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (0 < value < np.inf):
                raise ValueError(f"{name}: must be a finite number > 0, got {value!r}")
        bound = np.array(self.inertia_bound, dtype=float).reshape(-1)
        if bound.size == 0 or not np.all(np.isfinite(bound)) or not np.all(bound > 0):
            raise ValueError(f"inertia_bound: every entry must be finite and > 0 kg·m², got {self.inertia_bound!r}")
        bound.setflags(write=False)
        object.__setattr__(self, "inertia_bound", bound)
        alpha = np.array(self.integral_gain, dtype=float).reshape(-1)
        if alpha.size == 0 or not np.all((alpha >= 0) & (alpha < 1)):  # NaN fails too
            raise ValueError(f"integral_gain: every entry must be in [0, 1) (α, the weight of one period's s), "
                             f"got {self.integral_gain!r}")
        alpha.setflags(write=False)
        object.__setattr__(self, "integral_gain", alpha)

    def per_joint(self, name: str, n_joints: int) -> np.ndarray:
        """inertia_bound or integral_gain as n entries (a scalar for every joint); ValueError
        when it has neither 1 nor n."""
        values = getattr(self, name)
        if values.size not in (1, n_joints):
            raise ValueError(f"{name}: has {values.size} entries, the law has {n_joints} joints")
        return np.broadcast_to(values, (n_joints,))

    def integral_weight(self, n_joints: int) -> np.ndarray:
        """m̂ α / h per joint: implicit_integral's integral torque is −(m̂ α / h) x."""
        return self.per_joint("inertia_bound", n_joints) * self.per_joint("integral_gain", n_joints) / self.period_s

    def sampler(self, n_joints: int) -> SignSampler | None:
        """The switching sampler (s, τ_c, G) -> ζ of law.torque_from_surface for n joints (None
        for explicit: sign(s)); ValueError when inertia_bound has neither 1 nor n entries."""
        if self.variant == "explicit":
            return None
        if self.variant == "boundary_layer":
            width = self.boundary_width

            def boundary_layer(s, tau_c, magnitude):  # ζ = sat(s / φ)
                return np.clip(s / width, -1.0, 1.0)
            return boundary_layer
        bound, h = self.per_joint("inertia_bound", n_joints), self.period_s
        if self.variant == INTEGRAL_VARIANT:
            self.per_joint("integral_gain", n_joints)  # its check, before any sample

        def implicit(s, tau_c, magnitude):  # ζ = sat((m̂ s + h τ_c) / (h G)); sign(s) where G is 0 or inf
            ratio = (bound * s + h * tau_c) / (h * magnitude)
            return np.where(np.isfinite(ratio), np.clip(np.nan_to_num(ratio), -1.0, 1.0), np.sign(s))
        return implicit


class SurfaceIntegral:
    """The state x of implicit_integral, per joint: Σ s_k over the samples inside the layer.

    `begin(key)` starts a sample: a key equal to the last one (the same state again, e.g. a
    republished stamp) restarts from the state before it, so nothing is integrated twice; None
    (the in-process loop) is always a new sample. `reset()` forgets everything (a new run).
    """

    def __init__(self, n_joints: int) -> None:
        self.x = np.zeros(n_joints)
        self._before, self._key = self.x.copy(), None

    def begin(self, key=None) -> None:
        if key is not None and key == self._key:
            self.x = self._before.copy()
        else:
            self._before, self._key = self.x.copy(), key

    def reset(self) -> None:
        self.__init__(self.x.size)

    def rescaled(self, old_weight: np.ndarray, new_weight: np.ndarray) -> None:
        """Keep the integral torque −(m̂/h) α x when m̂ α (`weight`) changes (bumpless); where the
        new weight is 0 the integral is dropped."""
        self.x = np.where(new_weight > 0, self.x * old_weight / np.where(new_weight > 0, new_weight, 1.0), 0.0)
        self._before = self.x.copy()


def sampled_control_torque(q, q_dot, q_d, q_dot_d, gains: Gains, torque_limit, switching: Switching,
                           integral: SurfaceIntegral | None = None) -> LawTerms:
    """The law (8) for one sample with the switching term sampled as `switching` says, the
    torque saturated to `torque_limit` ((n,), > 0). Same inputs, checks and LawTerms as
    law.control_torque, which it is for the explicit variant; the others hold the smooth part
    saturated (τ_c within the limit, as applied) and sample sign(s) with `Switching.sampler`.
    implicit_integral needs `integral`, whose x it reads and advances (one call, one sample;
    `SurfaceIntegral.begin` first)."""
    if switching.variant == "explicit":
        return control_torque(q, q_dot, q_d, q_dot_d, gains, torque_limit)
    if torque_limit is None:
        raise ValueError(f"torque_limit: the {switching.variant} variant needs {gains.n_joints} values > 0 N·m")
    sampler = switching.sampler(gains.n_joints)
    if switching.variant != INTEGRAL_VARIANT:
        return control_torque(q, q_dot, q_d, q_dot_d, gains, torque_limit, sampler=sampler, smooth_saturated=True)
    if integral is None or integral.x.size != gains.n_joints:
        raise ValueError(f"{INTEGRAL_VARIANT} keeps the integral of s: it needs a SurfaceIntegral of "
                         f"{gains.n_joints} joints")
    seen = {}

    def implicit_seen(s, tau_c, magnitude):  # the implicit ζ, with what it was solved from
        seen.update(tau_c=tau_c, magnitude=magnitude, zeta=sampler(s, tau_c, magnitude))
        return seen["zeta"]

    terms = control_torque(q, q_dot, q_d, q_dot_d, gains, torque_limit, sampler=implicit_seen, smooth_saturated=True)
    weight = switching.integral_weight(gains.n_joints)  # m̂ α / h
    limit = np.asarray(torque_limit, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):  # astronomically large s: inf/NaN, handled below
        implicit = seen["tau_c"] - np.where((seen["zeta"] == 0.0) | (seen["magnitude"] == 0.0), 0.0,
                                            seen["magnitude"] * seen["zeta"])  # τ_c − G ζ, before saturation
        unsaturated = implicit - np.where(weight > 0.0, weight * integral.x, 0.0)
    finite = np.isfinite(unsaturated)
    tau = np.where(finite, np.clip(unsaturated, -limit, limit), terms.tau)  # else the implicit's, saturated
    # x_{k+1} = x_k + s_k inside the layer with the torque unsaturated, or where it unwinds x (s_k x_k < 0);
    # its torque within k + K_s,i (anti-windup)
    inside = finite & (np.abs(seen["zeta"]) < 1.0) & (np.abs(unsaturated) < limit)
    unwinds = finite & (np.sign(terms.s) * np.sign(integral.x) < 0.0)
    with np.errstate(over="ignore", invalid="ignore"):
        x = np.where(inside | unwinds, integral.x + terms.s, integral.x)
        bound = np.minimum(terms.k + gains.k_s, limit) / np.where(weight > 0.0, weight, np.inf)
    integral.x = np.clip(x, -bound, bound)
    return terms._replace(tau=tau)
