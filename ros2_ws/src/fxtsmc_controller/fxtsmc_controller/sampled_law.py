"""Sampled-data implementations of the discontinuous part of the law (8).

A digital controller evaluates (8) every h seconds and holds the torque. The smooth part
τ_c = −‖s‖²K_v s is held as is. The switching part −(k(t) I + K_s) τ_s(s), τ_s of (9), is
G_i sign(s_i) with G_i = (k + K_s,i)|s_i|^{λ_s,i tanh s_i²} (→ k + K_s,i as s_i → 0), and the
sign can be sampled three ways (`SWITCHING_VARIANTS`):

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

Pure numpy, stateless: each call is one sample.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import LawTerms, SignSampler, control_torque
from fxtsmc_robots.robots import controller_parameters

SWITCHING_VARIANTS = ("explicit", "boundary_layer", "implicit")
DEFAULT_BOUNDARY_WIDTH = 0.05  # φ, rad/s
# m̂ of our arm3, kg·m²: its params file says why (fxtsmc_robots/config/paper.yaml).
ARM3_INERTIA_BOUND = tuple(controller_parameters("arm3")["inertia_bound"])


@dataclasses.dataclass(frozen=True, eq=False)
class Switching:
    """How the switching term of (8) is sampled at the control period `period_s` (s).

    variant: one of SWITCHING_VARIANTS; boundary_width: φ > 0, rad/s (boundary_layer);
    inertia_bound: m̂ > 0 per joint, kg·m² (implicit; a scalar is used for every joint).
    ValueError on construction for anything else.
    """

    variant: str = "explicit"
    period_s: float = 1e-3
    boundary_width: float = DEFAULT_BOUNDARY_WIDTH
    inertia_bound: tuple = ARM3_INERTIA_BOUND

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
        bound, h = self.inertia_bound, self.period_s
        if bound.size not in (1, n_joints):
            raise ValueError(f"inertia_bound: has {bound.size} entries, the law has {n_joints} joints")

        def implicit(s, tau_c, magnitude):  # ζ = sat((m̂ s + h τ_c) / (h G)); sign(s) where G is 0 or inf
            ratio = (bound * s + h * tau_c) / (h * magnitude)
            return np.where(np.isfinite(ratio), np.clip(np.nan_to_num(ratio), -1.0, 1.0), np.sign(s))
        return implicit


def sampled_control_torque(q, q_dot, q_d, q_dot_d, gains: Gains, torque_limit, switching: Switching) -> LawTerms:
    """The law (8) for one sample with the switching term sampled as `switching` says, the
    torque saturated to `torque_limit` ((n,), > 0). Same inputs, checks and LawTerms as
    law.control_torque, which it is for the explicit variant; the others hold the smooth part
    saturated (τ_c within the limit, as applied) and sample sign(s) with `Switching.sampler`."""
    if switching.variant == "explicit":
        return control_torque(q, q_dot, q_d, q_dot_d, gains, torque_limit)
    if torque_limit is None:
        raise ValueError(f"torque_limit: the {switching.variant} variant needs {gains.n_joints} values > 0 N·m")
    return control_torque(q, q_dot, q_d, q_dot_d, gains, torque_limit,
                          sampler=switching.sampler(gains.n_joints), smooth_saturated=True)
