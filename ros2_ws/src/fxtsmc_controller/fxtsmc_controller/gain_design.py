"""Gains of the paper's law for any robot, by rule, from sampled bounds (docs/design.md).

Pure numpy. Inputs are numbers a URDF gives (effort limits, per-joint inertia and load sampled by
`fxtsmc_robots.urdf_model.sample_joint_loads`, Properties 1-4 by `sample_urdf_property_bounds`),
the scenario's perturbation bound δ and initial errors, and the control period h. The rule:

  surface   λ_e = 3 (6), λ_s = 2 (10), K_e,i = 1.5 Λ_i: the paper's. Its rate near e = 0 is
            r_i = Λ_i + K_e,i/tanh 1; on s = 0 it asks joint i to decelerate by r_i² |e_i(0)| at the
            initial error, so r_i = min(297 /s (the paper's Λ = 100), √(a_i / |e_i(0)|),
            SURFACE_RATE_STEP_MAX / h) with a_i = (u_i − ℓ_i) / max_q H_ii(q), the acceleration the
            joint has left after its load on its largest inertia.
  K_s,i     = min(u_i, LOAD_MARGIN · max(ℓ_i, δ) / μ_s): the switching term, at least μ_s K_s,i for
            |s_i| ≤ 1, holds joint i's load ℓ_i = max(max_q |g_i(q)|, max_t |τ_d,i(t)|) + a_i with
            margin (the per-joint reading of (16) at e = 0: anywhere in the workspace at rest, and
            along the reference, τ_d = H q̈_d + C q̇_d + D q̇_d + g) and meets (17) (λ_min(K_s) μ_s > δ);
            never above the effort limit u_i, so |s| ≤ 1 is not saturated.
  K_v,i     = min(u_i / ‖s_0‖³, w_i / (3 h ‖s_0‖²)): the cubic term reaches the effort limit at the
            initial surface s_0 and no further, and its linearisation 3 K_v ‖s‖² over one period on the
            joint's smallest effective inertia w_i = min 1/(H⁻¹)_ii stays at half the limit 2.
  k(t)      the structure of b(t) (15), k = κ b(t) with κ b_0 = K_GAIN_FRACTION · min_i K_s,i, so
            that near e = 0 it never outweighs a joint's own K_s: one scalar for all joints cannot
            meet (16) (k ≥ b/μ_s ≥ k_g/μ_s) within the smallest effort limit, so (16) is reported
            as not met and K_s carries the load joint by joint.
  m̂_i      = w_i / max(1, c), c = max λ(H⁻¹ diag w) over the samples: λ(H⁻¹ diag m̂) ≤ 1, half the
            implicit variant's stability limit 2.
  switching explicit (the law as printed) if its predicted chattering band e_i ≈ K_s,i h / (w_i r) is
            within half the suite's tolerance on every joint; else implicit, whose predicted offset is
            e_i ≈ h (max_t |τ_d,i| + a_i) / (m̂_i r) on the scenario, unless twice that is at least
            TOLERANCE_OF_INITIAL_ERROR |e(0)| and implicit_integral's residual, the offset times
            min(1, h ω / α_i) (ω = a_d / v_d of the reference), is not: then implicit_integral.
  tolerance the suite's settling tolerance (inputs.settling_tolerance_rad), or twice the prediction
            rounded up to two digits (what it prints is what it checks, `--settling-tolerance` of the
            runs); each joint that needs more than the suite's is named with the term bounding its r
            (`tolerance_reasons`).
  no gains  (`GainDesign.infeasible`) where a joint's load is above its effort limit, or where the
            tolerance would be TOLERANCE_OF_INITIAL_ERROR |e(0)| or more: the joint, bound, numbers.
  integral_gain  α_i = m̂_i min_q (H⁻¹)_ii / 4 (fxtsmc_controller.integral_analysis): what
            implicit_integral runs with, chosen as above or switched to by hand (`switching`).
  torque_limit  the URDF's effort limits.
Every designed gain is rounded to SIGNIFICANT_DIGITS significant digits (`significant`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fxtsmc_arithmetic.small_linalg import sum_of_squares
from fxtsmc_controller.gains import Gains, theorem_violations
from fxtsmc_controller.integral_analysis import integral_gain_from_floor
from fxtsmc_controller.law import sliding_surface
from fxtsmc_controller.sampled_law import INTEGRAL_VARIANT
from fxtsmc_controller.theory import (TAU_E_SLOPE_AT_ZERO, Lemma1Bound, ReferenceBounds, RobotBounds,
                                      lemma1_bound, mu_s)

SURFACE = {"lambda_diag": 100.0, "k_e": 150.0, "lambda_e": 3.0, "lambda_s": 2.0}  # the paper's section 4
SURFACE_RATE_STEP_MAX = 0.3  # r h: the surface's own rate per control period
LOAD_MARGIN = 1.5  # K_s,i μ_s over the load it must hold
K_GAIN_FRACTION = 0.01  # k(t) at e = ė = 0, as a fraction of the smallest K_s,i
RATE_FLOOR = 1e-6  # 1/s: r of a joint whose load leaves it no authority (the design says no gains can)
TOLERANCE_OF_INITIAL_ERROR = 0.5  # the stated tolerance must be below this times min_i |e_i(0)|
SIGNIFICANT_DIGITS = 4  # of every designed gain: what a person writes, and the same on every CPU


def significant(x) -> np.ndarray:
    """x (any shape, ≥ 0) rounded toward zero to SIGNIFICANT_DIGITS digits: every gain the rule bounds
    from above (K_s, K_v at the effort limit, m̂ and α at their stability limits) stays within its bound.
    The design's inputs come from LAPACK's inverses and eigenvalues, whose last bits depend on the
    kernels OpenBLAS picks by CPU; rounded, the gains (and every run made with them) are the same on
    every machine (docs/portable_numbers.md)."""
    def down(v: float) -> float:
        if not (math.isfinite(v) and v > 0.0):
            return v
        unit = 10.0 ** (math.floor(math.log10(v)) - SIGNIFICANT_DIGITS + 1)
        return float(f"{math.floor(v / unit * (1 + 1e-12)) * unit:.{SIGNIFICANT_DIGITS}g}")

    return np.array([down(float(v)) for v in np.ravel(x)]).reshape(np.shape(x))


@dataclasses.dataclass(frozen=True)
class DesignInputs:
    """What the rule reads, per joint (n,) unless said otherwise."""

    joints: tuple[str, ...]
    effort_limits: np.ndarray  # u_i, N·m
    effective_inertia: np.ndarray  # w_i = min 1/(H⁻¹)_ii, kg·m²
    inertia_coupling: float  # c = max λ(H⁻¹ diag w)
    inertia_peak: np.ndarray  # max_q H_ii(q), kg·m²
    inverse_inertia_floor: np.ndarray  # min_q (H(q)⁻¹)_ii, 1/(kg·m²)
    joint_load: np.ndarray  # ℓ_i, N·m: max(workspace gravity peak, reference torque peak) + perturbation peak
    scenario_load: np.ndarray  # N·m: reference torque peak + perturbation peak
    perturbation_bound: float  # δ = ‖a‖ of Assumption 1, N·m
    initial_error: np.ndarray  # e(0), rad
    initial_error_rate: np.ndarray  # ė(0), rad/s
    control_period_s: float  # h
    settling_tolerance_rad: float  # the suite's (fxtsmc_sim.metrics), unless the design predicts more
    robot_bounds: RobotBounds  # λ_h, λ_H, k_c, k_g, λ_D, for b(t) of (15)
    reference_bounds: ReferenceBounds  # v_d, a_d


@dataclasses.dataclass(frozen=True, eq=False)
class GainDesign:
    """The proposal and what it predicts; `parameters()` is the controller node's params."""

    inputs: DesignInputs
    gains: Gains
    torque_limit: np.ndarray
    inertia_bound: np.ndarray
    integral_gain: np.ndarray  # α of implicit_integral
    switching: str
    tolerance_rad: float
    predicted_error_rad: np.ndarray  # the chosen variant's steady band or offset per joint
    explicit_band_rad: np.ndarray
    implicit_offset_rad: np.ndarray
    load_margin: np.ndarray  # K_s,i μ_s / ℓ_i: < 1 where the effort limit cannot hold the load
    b: Lemma1Bound  # b(t) of (15) for these gains and bounds
    initial_surface: np.ndarray  # s_0
    surface_rate: np.ndarray = None  # r_i, 1/s
    tolerance_reasons: tuple[str, ...] = ()  # per joint whose prediction sets the tolerance above the suite's: why
    infeasible: tuple[str, ...] = ()  # per joint no gains of the law can hold: the joint, the bound, the numbers

    def parameters(self) -> dict:
        """The controller node's ros__parameters (joints, gains, torque_limit, law, switching,
        control_period_s, inertia_bound)."""
        return {"joints": list(self.inputs.joints), **self.gains.as_dict(),
                "torque_limit": self.torque_limit.tolist(), "law": "fxtsmc", "switching": self.switching,
                "control_period_s": self.inputs.control_period_s, "inertia_bound": self.inertia_bound.tolist(),
                "integral_gain": self.integral_gain.tolist()}

    def conditions(self) -> list[tuple[str, bool, str]]:
        """Theorem 1's conditions with these gains and bounds: (name, holds, detail)."""
        mu = mu_s(self.gains.lambda_s)
        on_gains = theorem_violations(self.gains)
        k_at_zero, needed = float(self.gains.k_poly[0]), float(self.b.b[0]) / mu
        beyond = (f", above the smallest effort limit {self.torque_limit.min():g} N·m that one k for all joints "
                  f"would act on; K_s carries the load joint by joint" if needed > self.torque_limit.min() else "")
        rows = [
            ("(6), (10), positive definiteness", not on_gains, "; ".join(on_gains) or
             f"λ_e = {self.gains.lambda_e[0]:g}, λ_s = {self.gains.lambda_s[0]:g}"),
            ("(16) k(t) ≥ b(t)/μ_s", bool(np.all(self.gains.k_poly * mu >= self.b.b)),
             f"at e = ė = 0: k = {k_at_zero:.3g} N·m against b_0/μ_s = {needed:.3g} N·m{beyond}"),
            ("(17) λ_min(K_s) μ_s > δ", bool(self.gains.k_s.min() * mu > self.inputs.perturbation_bound),
             f"{self.gains.k_s.min():.3g} · {mu:.4f} = {self.gains.k_s.min() * mu:.3g} N·m against "
             f"δ = {self.inputs.perturbation_bound:.3g} N·m"),
            ("load per joint: K_s,i μ_s ≥ ℓ_i", bool(np.all(self.load_margin >= 1.0)),
             "margins " + ", ".join(f"{m:.2f}" for m in self.load_margin)),
        ]
        return rows


PAPER_SURFACE_RATE = SURFACE["lambda_diag"] + SURFACE["k_e"] * TAU_E_SLOPE_AT_ZERO  # r of Λ = 100, K_e = 150: 297 /s


def surface_rate(inputs: DesignInputs) -> np.ndarray:
    """r_i of the rule (module docstring), 1/s."""
    headroom = np.maximum(np.asarray(inputs.effort_limits, float) - np.asarray(inputs.joint_load, float), 0.0)
    authority = headroom / np.asarray(inputs.inertia_peak, float)
    initial = np.maximum(np.abs(np.asarray(inputs.initial_error, float)), 1e-12)
    rate = np.minimum.reduce([np.full(len(inputs.joints), PAPER_SURFACE_RATE), np.sqrt(authority / initial),
                              np.full(len(inputs.joints), SURFACE_RATE_STEP_MAX / inputs.control_period_s)])
    return np.maximum(rate, RATE_FLOOR)  # a joint without authority (load ≥ u): infeasible, `gravity_infeasible`


def rate_reason(inputs: DesignInputs, rate: float, i: int) -> str:
    """Which term of r_i's minimum (module docstring) set joint i's surface rate, with its numbers."""
    u, load, peak = inputs.effort_limits[i], inputs.joint_load[i], inputs.inertia_peak[i]
    e0 = abs(float(inputs.initial_error[i]))
    authority = max(u - load, 0.0) / peak
    if rate >= PAPER_SURFACE_RATE * (1 - 1e-9):
        return f"r = {rate:.3g} /s, the paper's"
    if rate >= SURFACE_RATE_STEP_MAX / inputs.control_period_s * (1 - 1e-9):
        return f"r = {rate:.3g} /s = {SURFACE_RATE_STEP_MAX:g}/h"
    return (f"r = {rate:.3g} /s = √(a/|e(0)|), its effort authority at e(0): a = (u − ℓ)/H̄ = ({u:.3g} − {load:.3g}) "
            f"N·m / {peak:.3g} kg·m² = {authority:.3g} rad/s², |e(0)| = {e0:.3g} rad")


def tolerance_and_reasons(inputs: DesignInputs, rate, predicted) -> tuple[float, tuple[str, ...], tuple[str, ...]]:
    """(the stated settling tolerance, per joint why it is above the suite's, per joint why no
    tolerance below TOLERANCE_OF_INITIAL_ERROR |e(0)| can be stated). The tolerance is the suite's,
    or twice the largest predicted error rounded up to two digits: each joint whose prediction
    needs more says so, with the term that bounds its surface (`rate_reason`)."""
    base = inputs.settling_tolerance_rad
    tolerance = max(base, two_digits_up(2.0 * float(np.max(predicted))))
    reasons = tuple(f"{joint}: predicted steady error {p:.2g} rad > {base / 2:g} rad: {rate_reason(inputs, r, i)}"
                    for i, (joint, p, r) in enumerate(zip(inputs.joints, predicted, rate)) if 2.0 * p > base)
    ceiling = TOLERANCE_OF_INITIAL_ERROR * float(np.min(np.abs(inputs.initial_error)))
    beyond = tuple(f"{joint}: predicted steady error {p:.2g} rad, twice of which is above {ceiling:.3g} rad "
                   f"({TOLERANCE_OF_INITIAL_ERROR:g} |e(0)|): {rate_reason(inputs, r, i)}"
                   for i, (joint, p, r) in enumerate(zip(inputs.joints, predicted, rate)) if 2.0 * p >= ceiling)
    return tolerance, reasons, beyond


def gravity_infeasible(inputs: DesignInputs) -> tuple[str, ...]:
    """Per joint whose sampled load exceeds its effort limit: no torque within the limit holds it
    (gravity somewhere in the joint ranges, or the reference's H q̈_d + C q̇_d + g)."""
    return tuple(f"{joint}: load {load:.4g} N·m (gravity and the reference's torque, + perturbation) above its "
                 f"effort limit {u:.4g} N·m: no gains within the limit can hold it"
                 for joint, load, u in zip(inputs.joints, inputs.joint_load, inputs.effort_limits) if load > u)


def reference_rate(inputs: DesignInputs) -> float:
    """ω = a_d / v_d of the reference (1/s): how fast the load it asks for changes, about."""
    bounds = inputs.reference_bounds
    return bounds.a_d / bounds.v_d if bounds.v_d > 0 else 0.0


def two_digits_up(x: float) -> float:
    """x > 0 rounded up to two significant digits (4.563e-2 -> 4.6e-2); inf stays inf (a joint
    without inertia or authority predicts no bound: the design then gives no gains)."""
    if not math.isfinite(x):
        return math.inf
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    return float(f"{math.ceil(x / unit * (1 - 1e-12)) * unit:.1e}")


def design_gains(inputs: DesignInputs, paper_surface: bool = False) -> GainDesign:
    """The gains of the rule (module docstring) for `inputs`; `paper_surface`: r_i = 297 /s on
    every joint instead (Λ = 100, K_e = 150, whatever the actuators; for comparison)."""
    n, h = len(inputs.joints), inputs.control_period_s
    u, w = np.asarray(inputs.effort_limits, float), np.asarray(inputs.effective_inertia, float)
    load = np.asarray(inputs.joint_load, float)
    rate = np.full(n, PAPER_SURFACE_RATE) if paper_surface else surface_rate(inputs)
    lambda_diag = significant(rate * SURFACE["lambda_diag"] / PAPER_SURFACE_RATE)  # K_e/Λ as the paper's
    surface = Gains.uniform(n, lambda_e=SURFACE["lambda_e"], lambda_s=SURFACE["lambda_s"]).replace(
        lambda_diag=lambda_diag, k_e=lambda_diag * SURFACE["k_e"] / SURFACE["lambda_diag"])
    mu = mu_s(surface.lambda_s)
    k_s = significant(np.minimum(u, LOAD_MARGIN * np.maximum(load, inputs.perturbation_bound) / mu))
    s0 = sliding_surface(np.asarray(inputs.initial_error, float), np.asarray(inputs.initial_error_rate, float),
                         surface)
    s0_norm = math.sqrt(sum_of_squares(s0.tolist()))
    k_v = significant(np.minimum(u / s0_norm**3, w / (3.0 * h * s0_norm**2)))
    shape = surface.replace(k_s=k_s, k_v=k_v, k_poly=np.ones(8))
    b = lemma1_bound(shape, inputs.robot_bounds, inputs.reference_bounds, error_radius=math.pi)
    k_poly = significant(K_GAIN_FRACTION * k_s.min() * b.b / b.b[0])
    gains = shape.replace(k_poly=k_poly)
    inertia_bound = significant(w / max(1.0, inputs.inertia_coupling))
    explicit_band = k_s * h / (w * rate)
    implicit_offset = h * np.asarray(inputs.scenario_load, float) / (inertia_bound * rate)
    integral_gain = significant(integral_gain_from_floor(inertia_bound * np.asarray(inputs.inverse_inertia_floor, float)))
    integral_residual = implicit_offset * np.minimum(1.0, h * reference_rate(inputs) / np.maximum(integral_gain, 1e-300))
    ceiling = TOLERANCE_OF_INITIAL_ERROR * float(np.min(np.abs(inputs.initial_error)))
    if np.all(explicit_band <= inputs.settling_tolerance_rad / 2):
        switching, predicted = "explicit", explicit_band
    elif 2.0 * implicit_offset.max() < ceiling or 2.0 * integral_residual.max() >= ceiling:
        switching, predicted = "implicit", implicit_offset
    else:  # the offset is beyond any tolerance worth stating, and the integral removes enough of it
        switching, predicted = INTEGRAL_VARIANT, integral_residual
    tolerance, reasons, beyond = tolerance_and_reasons(inputs, rate, predicted)
    return GainDesign(
        inputs=inputs, gains=gains, torque_limit=u.copy(), inertia_bound=inertia_bound,
        integral_gain=integral_gain, switching=switching,
        tolerance_rad=tolerance, tolerance_reasons=reasons, infeasible=gravity_infeasible(inputs) + beyond,
        surface_rate=rate,
        predicted_error_rad=predicted, explicit_band_rad=explicit_band, implicit_offset_rad=implicit_offset,
        load_margin=k_s * mu / load, b=b, initial_surface=s0)
