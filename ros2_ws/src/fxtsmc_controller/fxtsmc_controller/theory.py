"""The guarantees of Theorem 1 (Arteaga, Moulay & Defoort 2024) computed for given gains and
robot bounds, and the checks of the paper's own constants (numpy and the standard library).

Equation numbers are the paper's. Every function is pure; results are frozen dataclasses.
The robot enters only through numbers (:class:`RobotBounds`, :class:`ReferenceBounds`, δ),
so this module does not depend on any particular simulator.

What the audit found (docs/theory.md has the evidence):

* s_m, the root of (36), is 0.58308 (the paper prints 0.5829); μ_s (18) = 0.70238 for λ_s = 2.
* The series g∞ of (A7)-(A8) diverges: g(i) → ln 2, so Σ g(i) ≈ n ln 2 − 0.3.
  The paper's 35.2180 is what float64 gives: 2^(1/2^(i+1)) rounds to 1.0 from i = 52 on,
  so those terms are computed as exactly 0 and the partial sum stops growing.
  Hence T_e2 (67) and T_e,max (22) are infinite; only a tolerance bound T_e(ε) is finite.
* τ_e,i/e_i → 1/tanh(1) ≈ 1.3130 as e_i → 0, not 1 as (A37) states ((A36) is a lower bound).
* Once s ≡ 0, (54) is ė_i = −(λ_i + k_e,i/tanh(1)) e_i + O(e_i²): a C¹ right-hand side, so
  e_i → 0 exponentially (rate λ_i + k_e,i/tanh(1)), never in finite time.
* Lemma 1 assumes (14), λ_e = 3/2 + 1/tanh(1) ≈ 2.8130. For larger λ_e (the paper's
  simulations use 3) τ_e grows like |e|^(1/2 + λ_e − 1/tanh(1)) > |e|², and no b(t) of the
  form (15) bounds τ_a globally; coefficients can then only be given on a ball ‖e‖ ≤ R.
"""

from __future__ import annotations

import dataclasses
import decimal
import math
from collections.abc import Mapping

import numpy as np

from fxtsmc_controller.gains import TANH_1, Gains
from fxtsmc_controller.law import error_shaping

LN2 = math.log(2.0)
#: λ_e of (14), the value Lemma 1 is proved for: 3/2 + 1/tanh(1) ≈ 2.8130.
LAMBDA_E_LEMMA1 = 1.5 + 1.0 / TANH_1
#: The value the paper prints for g∞ (Remark 9).
PAPER_G_INFINITY = 35.2180
#: The value the paper prints for T_e,max on its robot (Remark 8), s.
PAPER_T_E_MAX = 207.9035
#: λ_h and λ_H of the paper's robot (section 4, γ1 and γ2), kg·m².
PAPER_LAMBDA_H_MIN = 0.0873
PAPER_LAMBDA_H_MAX = 4.6129


# ---------------------------------------------------------------------------------------------
# s_m (36), μ (18), (62), (67), θ (6), (10)


def _f36(s: float) -> float:
    """s · (the bracket of (36)) · cosh²(s²) = 2 s² ln s + sinh(s²) cosh(s²), zero at s_m."""
    return 2.0 * s * s * math.log(s) + math.sinh(s * s) * math.cosh(s * s)


def sliding_minimiser() -> float:
    """s_m of (36): the unique s in (0, 1) where d/ds [tanh(s²) ln s] = 0, i.e.
    2 s ln s / cosh²(s²) + tanh(s²)/s = 0, found by bisection to machine precision.

    It does not depend on λ (λ multiplies the whole derivative). s_m = 0.583080...; the paper
    prints 0.5829. On (0, 1), |s|^{λ tanh(s²)} has its minimum there (37).
    """
    low, high = 0.1, 0.99  # _f36(0.1) < 0 < _f36(0.99)
    for _ in range(200):
        mid = 0.5 * (low + high)
        if _f36(mid) < 0.0:
            low = mid
        else:
            high = mid
        if high - low <= 4 * math.ulp(mid):
            break
    return 0.5 * (low + high)


S_M = sliding_minimiser()


def mu(lambda_value, s_m: float = S_M) -> np.ndarray | float:
    """s_m^{λ tanh(s_m²)}, the minimum of |x|^{λ tanh(x²)} on [−1, 1] ((37), (62)); elementwise."""
    return np.exp(np.asarray(lambda_value, dtype=float) * math.tanh(s_m * s_m) * math.log(s_m))


def mu_s(lambda_s) -> float:
    """μ_s of (18): s_m^{max_i λ_s,i · tanh(s_m²)} (0.70238 for λ_s = 2)."""
    return float(mu(np.max(np.asarray(lambda_s, dtype=float))))


def mu_e(lambda_e) -> tuple[np.ndarray, float]:
    """μ_e,i of (62) per joint and μ_e = min_i μ_e,i of (67)."""
    per_joint = np.atleast_1d(mu(lambda_e))
    return per_joint, float(per_joint.min())


def theta_e_max(lambda_e) -> tuple[np.ndarray, float]:
    """The largest θ_e,i that (6) allows, θ_e,i = 2 (λ_e,i tanh(1) − 1), and θ_e = min_i (59).

    (6) is λ_e,i ≥ (θ_e,i/2 + 1)/tanh(1); the theorem also needs θ_e > 1 (λ_e > 1.5/tanh(1)).
    Taking θ_e as large as allowed gives the smallest T_e1 (59).
    """
    per_joint = 2.0 * (np.atleast_1d(np.asarray(lambda_e, dtype=float)) * TANH_1 - 1.0)
    return per_joint, float(per_joint.min())


def theta_s_sup(lambda_s) -> tuple[np.ndarray, float]:
    """The supremum of θ_s,i that (10) allows, λ_s,i tanh(1) (the inequality is strict), and
    its minimum over joints; (10) also needs θ_s > 1, i.e. λ_s,i > 1/tanh(1)."""
    per_joint = np.atleast_1d(np.asarray(lambda_s, dtype=float)) * TANH_1
    return per_joint, float(per_joint.min())


# ---------------------------------------------------------------------------------------------
# g∞ of (A7)-(A8)


def g_term(i: int) -> float:
    """g(i) of (A8), (2^{1/2^{i+1}} − 1) 2^{i+1} / 2^{i/2^{i+1}}, without cancellation:
    with x = ln2 / 2^{i+1}, g(i) = expm1(x)/x · ln 2 · exp(−i x). Tends to ln 2 as i → ∞."""
    i = int(i)
    x = math.ldexp(LN2, -(i + 1))
    return math.expm1(x) / x * LN2 * math.exp(-i * x)


def g_term_naive(i: int) -> float:
    """g(i) of (A8) as printed, in float64: 2^{1/2^{i+1}} rounds to exactly 1.0 once
    1/2^{i+1} · ln 2 < 2^{-53}, i.e. from i = 52 on, and the term becomes 0."""
    i = int(i)
    return (2.0 ** (1.0 / 2.0 ** (i + 1)) - 1.0) * 2.0 ** (i + 1) / 2.0 ** (i / 2.0 ** (i + 1))


def g_partial_sums(n: int, naive: bool = False) -> np.ndarray:
    """G_k = Σ_{i=1}^{k} g(i) for k = 1..n (shape (n,)), exact terms or the naive float64 ones."""
    term = g_term_naive if naive else g_term
    return np.cumsum([term(i) for i in range(1, n + 1)])


def g_partial_sums_decimal(ns, digits: int | None = None) -> dict[int, decimal.Decimal]:
    """G_n for each n in `ns`, in decimal arithmetic with enough digits that 2^{1/2^{i+1}} − 1
    keeps ~25 significant digits for every i ≤ max(ns): an evaluation independent of float64
    and of expm1 (about 0.05 s for n = 200, 2 s for n = 1000)."""
    top = max(ns)
    digits = digits or (int((top + 2) * math.log10(2)) + 30)
    out = {}
    with decimal.localcontext() as context:
        context.prec = digits
        two, total = decimal.Decimal(2), decimal.Decimal(0)
        for i in range(1, top + 1):
            power = two ** (i + 1)
            total += (two ** (1 / power) - 1) * power / two ** (i / power)
            if i in ns:
                out[i] = +total
    return out


def g_offset(n: int = 200) -> float:
    """C = lim_{n→∞} (n ln 2 − G_n): g(i) = ln 2 + O(i 2^{-i}), so G_n = n ln 2 − C + o(1).
    Summed with exact terms until they equal ln 2 to the last bit (n = 200 is plenty)."""
    return float(math.fsum(LN2 - g_term(i) for i in range(1, n + 1)))


def lemma4_comparison_time(v_end: float, points: int = 20001) -> float:
    """κ3 · (time for the comparison system V̇ = −κ3 V^{1 − V/2} of (A10) to go from V = 1 to
    V = v_end), computed directly by quadrature: with V = e^{−u}, dt·κ3 = exp(−(u/2)e^{−u}) du.

    It grows like ln(1/v_end): the comparison system itself never reaches 0, so Lemma 4 cannot
    hold with a finite T3 (independent of the series (A7)).
    """
    if not (0.0 < v_end <= 1.0):
        raise ValueError(f"v_end must be in (0, 1], got {v_end!r}")
    u = np.linspace(0.0, -math.log(v_end), points)
    integrand = np.exp(-0.5 * u * np.exp(-u))
    return float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(u)))


@dataclasses.dataclass(frozen=True)
class GSeriesCheck:
    """The series (A7)-(A8) evaluated three ways."""

    exact: dict[int, float]  # G_n with cancellation-free terms (expm1), by n
    decimal: dict[int, float]  # G_n in decimal arithmetic, by n (independent check)
    naive_float64: dict[int, float]  # G_n as printed, in float64 (the paper's 35.2180)
    term_limit: float  # lim g(i) = ln 2
    offset: float  # C in G_n ≈ n ln 2 − C
    first_zero_naive_term: int  # first i whose naive float64 term is exactly 0
    converges: bool  # False: g(i) → ln 2 ≠ 0
    paper_value: float = PAPER_G_INFINITY


def g_series_check(ns=(10, 20, 50, 60, 100, 200, 1000), decimal_ns=(10, 20, 50, 60, 100, 200)) -> GSeriesCheck:
    """Evaluate G_n for the n in `ns` with exact and naive float64 terms, and in decimal
    arithmetic for the n in `decimal_ns`."""
    top = max(ns)
    exact, naive = g_partial_sums(top), g_partial_sums(top, naive=True)
    first_zero = next(i for i in range(1, 200) if g_term_naive(i) == 0.0)
    return GSeriesCheck(
        exact={n: float(exact[n - 1]) for n in ns},
        decimal={n: float(v) for n, v in g_partial_sums_decimal(decimal_ns).items()},
        naive_float64={n: float(naive[n - 1]) for n in ns},
        term_limit=LN2,
        offset=g_offset(),
        first_zero_naive_term=first_zero,
        converges=False,
    )


def halvings_for_tolerance(tolerance: float) -> int:
    """N = ⌈log2(1/ε²)⌉: after N halvings of V_e,i = e_i² (the steps of Lemma 4's proof),
    |e_i| ≤ ε."""
    if not (0.0 < tolerance < 1.0):
        raise ValueError(f"tolerance must be in (0, 1) rad, got {tolerance!r}")
    return math.ceil(-2.0 * math.log2(tolerance) - 1e-12)


# ---------------------------------------------------------------------------------------------
# τ_e near zero (A37), the sliding-phase dynamics (54)


TAU_E_SLOPE_AT_ZERO = 1.0 / TANH_1  # lim τ_e,i/e_i, e_i → 0 (the paper's (A37) says 1)


def error_shaping_derivative(e, lambda_e) -> np.ndarray:
    """dτ_e,i/de_i of (4)-(5), elementwise; τ̇_e = (dτ_e/de) ė as in (A28).

    With a = |e|, T = tanh(√a), p = ½ + c tanh(a²), c = λ_e − 1/tanh(1) (τ_e = sign(e) T a^p/tanh 1):
    dτ_e/de = [sech²(√a)/2 · a^{p−½} + (T/√a) a^{p−½} p + T a^p · 2 a c sech²(a²) ln a] / tanh(1),
    which → 1/tanh(1) at e = 0 (the value used there).
    """
    a = np.abs(np.asarray(e, dtype=float))
    lam = np.broadcast_to(np.asarray(lambda_e, dtype=float), a.shape)
    c = lam - 1.0 / TANH_1
    positive = a > 0.0
    a_safe = np.where(positive, a, 1.0)
    root = np.sqrt(a_safe)
    with np.errstate(over="ignore", invalid="ignore"):
        p = 0.5 + c * np.tanh(a_safe**2)
        log_a = np.log(a_safe)
        a_p_half = np.exp((p - 0.5) * log_a)
        value = (0.5 / np.cosh(root) ** 2 * a_p_half
                 + np.tanh(root) / root * a_p_half * p
                 + np.tanh(root) * a_p_half * root * 2.0 * a_safe * c / np.cosh(a_safe**2) ** 2 * log_a)
    return np.where(positive, value / TANH_1, 1.0 / TANH_1)


def sliding_phase_rate(lambda_diag, k_e) -> np.ndarray:
    """Exponential rate of (54) at e = 0, per joint, 1/s: λ_i + k_e,i/tanh(1).

    Once s ≡ 0, ė_i = −λ_i e_i − k_e,i τ_e,i = −(λ_i + k_e,i/tanh 1) e_i + O(e_i²), with a C¹
    right-hand side; so |e_i| ~ exp(−rate · t) and never reaches 0 in finite time.
    """
    return np.asarray(lambda_diag, dtype=float) + np.asarray(k_e, dtype=float) / TANH_1


def sliding_phase_rate_if_a37(lambda_diag, k_e) -> np.ndarray:
    """The rate that (A37), lim τ_e/e = 1, would imply: λ_i + k_e,i (1/s)."""
    return np.asarray(lambda_diag, dtype=float) + np.asarray(k_e, dtype=float)


def sliding_phase_time(lambda_i: float, k_e_i: float, lambda_e_i: float, e_start: float, e_end: float,
                       points: int = 4001) -> float:
    """Exact time for (54), ė = −λ e − k_e τ_e(e) (s ≡ 0), to take |e| from e_start to e_end:
    ∫ de / (λ e + k_e τ_e(e)) by quadrature on a logarithmic grid, s. Finite for e_end > 0 and
    ≈ ln(e_start/e_end)/rate for small e: it diverges as e_end → 0."""
    if not (0.0 < e_end < e_start):
        raise ValueError("need 0 < e_end < e_start")
    u = np.linspace(math.log(e_end), math.log(e_start), points)  # e = exp(u), de = e du
    e = np.exp(u)
    integrand = e / (lambda_i * e + k_e_i * error_shaping(e, np.full_like(e, lambda_e_i)))
    return float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(u)))


# ---------------------------------------------------------------------------------------------
# Bounds of the robot, the reference and the perturbation


@dataclasses.dataclass(frozen=True)
class RobotBounds:
    """The model constants of Properties 1, 3, 4 and D, as used by Lemma 1 and Theorem 1.

    lambda_h, lambda_H  kg·m² (Property 1); k_c kg·m² (Property 3); k_g N·m (Property 4);
    lambda_D            λ_max(D), N·m·s/rad (A59); n_joints n.
    """

    lambda_h: float
    lambda_H: float
    k_c: float
    k_g: float
    lambda_D: float
    n_joints: int

    def __post_init__(self) -> None:
        for field in ("lambda_h", "lambda_H", "k_c", "k_g", "lambda_D"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise ValueError(f"RobotBounds.{field}: must be a finite number >= 0, got {value!r}")
        if not (0 < self.lambda_h <= self.lambda_H):
            raise ValueError(f"RobotBounds: need 0 < lambda_h <= lambda_H, got {self.lambda_h}, {self.lambda_H}")

    def with_margin(self, margin: float) -> "RobotBounds":
        """Sampled estimates made conservative by a relative margin (Remark 1): λ_h·(1 − margin),
        λ_H, k_c, k_g, λ_D·(1 + margin)."""
        return dataclasses.replace(
            self, lambda_h=self.lambda_h * (1 - margin), lambda_H=self.lambda_H * (1 + margin),
            k_c=self.k_c * (1 + margin), k_g=self.k_g * (1 + margin), lambda_D=self.lambda_D * (1 + margin),
        )


@dataclasses.dataclass(frozen=True)
class ReferenceBounds:
    """Bounds of the desired trajectory for all t: ‖q̇_d‖ ≤ v_d (rad/s), ‖q̈_d‖ ≤ a_d (rad/s²)."""

    v_d: float
    a_d: float


def sinusoid_sum_bounds(amplitude, frequency) -> ReferenceBounds:
    """Guaranteed bounds for q_d,i = offset + Σ_j A_ij sin(ω_ij t + φ_ij) (shape (n, m)):
    |q̇_d,i| ≤ Σ_j |A_ij ω_ij|, |q̈_d,i| ≤ Σ_j |A_ij| ω_ij², and the norms of those vectors."""
    a, w = np.abs(np.asarray(amplitude, float)), np.abs(np.asarray(frequency, float))
    return ReferenceBounds(v_d=float(np.linalg.norm(np.sum(a * w, axis=1))),
                           a_d=float(np.linalg.norm(np.sum(a * w * w, axis=1))))


def perturbation_bound(per_joint_peak) -> float:
    """δ of Assumption 1 from per-joint peaks |τ_p,i(t)| ≤ a_i: ‖τ_p‖ ≤ ‖a‖ (N·m)."""
    return float(np.linalg.norm(np.asarray(per_joint_peak, dtype=float)))


# ---------------------------------------------------------------------------------------------
# Lemma 1: the coefficients b0..b7 of (15)

#: (y-degree, x-degree) of the monomials of (15), y = ‖ė‖, x = ‖e‖, in the order b0..b7.
B_MONOMIALS = ((0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2), (1, 3), (1, 4))
_TOP_DEGREE = {0: 2, 1: 4}  # highest power of ‖e‖ that (15) has without and with ‖ė‖
#: max over [−1, 1] of |τ_e,i/e_i| (A46): (1/tanh 1) s_m^{−tanh(s_m²)/tanh 1} = 1.6558.
TAU_E_RATIO_MAX_UNIT = math.exp(-math.tanh(S_M**2) / TANH_1 * math.log(S_M)) / TANH_1


def _reduce(terms: Mapping[tuple[int, float], float], radius: float | None) -> tuple[np.ndarray, bool]:
    """Map Σ c x^r y^d (real r ≥ 0) onto the monomials of (15): x^{k+θ} ≤ (1−θ) x^k + θ x^{k+1}
    (Young, valid for all x ≥ 0); a power above the top degree K is bounded on ‖e‖ ≤ R by
    R^{r−K} x^K (R ≥ 1). Returns b0..b7 and whether the bound is global (no radius used)."""
    b = dict.fromkeys(B_MONOMIALS, 0.0)
    is_global = True
    for (d, r), coefficient in terms.items():
        top = _TOP_DEGREE[d]
        if r > top + 1e-12:
            if radius is None:
                raise ValueError(
                    f"‖ė‖^{d}‖e‖^{r:.4g} exceeds the top power ‖e‖^{top} of (15): no global b(t); "
                    "pass error_radius")
            b[(d, top)] += coefficient * radius ** (r - top)
            is_global = False
            continue
        k = math.floor(r + 1e-12)
        theta = r - k
        if theta < 1e-12:
            b[(d, k)] += coefficient
        else:
            b[(d, k)] += coefficient * (1 - theta)
            b[(d, k + 1)] += coefficient * theta
    return np.array([b[m] for m in B_MONOMIALS]), is_global


def _mul(p: dict, q: dict) -> dict:
    out: dict = {}
    for (d1, r1), c1 in p.items():
        for (d2, r2), c2 in q.items():
            key = (d1 + d2, r1 + r2)
            out[key] = out.get(key, 0.0) + c1 * c2
    return out


def _add(*polys: dict) -> dict:
    out: dict = {}
    for p in polys:
        for key, c in p.items():
            out[key] = out.get(key, 0.0) + c
    return out


def _scale(p: dict, factor: float) -> dict:
    return {key: c * factor for key, c in p.items()}


@dataclasses.dataclass(frozen=True)
class Lemma1Bound:
    """b(t) of (15) for given gains and bounds, following the appendix (A26)-(A59).

    b: b0..b7 (N·m per unit of their monomial); is_global: True if valid for all e (else only for
    ‖e‖ ≤ error_radius); tau_e_growth: p in |τ_e,i| ≤ 1 + |e_i|^p/tanh(1) (A42)-(A43);
    lambda_e: the λ_e used (max over joints); lemma1_lambda_e: the λ_e of (14).
    """

    b: np.ndarray
    is_global: bool
    error_radius: float | None
    tau_e_growth: float
    lambda_e: float
    lemma1_lambda_e: float = LAMBDA_E_LEMMA1

    def evaluate(self, e_norm, e_dot_norm) -> np.ndarray:
        """b(t) for ‖e‖, ‖ė‖ (broadcast), N·m."""
        x, y = np.asarray(e_norm, float), np.asarray(e_dot_norm, float)
        return sum(c * y**d * x**k for c, (d, k) in zip(self.b, B_MONOMIALS))


def lemma1_bound(gains: Gains, robot: RobotBounds, reference: ReferenceBounds,
                 error_radius: float | None = None) -> Lemma1Bound:
    """b0..b7 of (15) by the steps of the appendix, with λ_e kept general.

    Per joint, x = |e_i|, t = tanh 1, λ = max λ_e, c = λ − 1/t, p = ½ + c:
      (A43) |τ_e,i| ≤ 1 + x^p/t               (the paper: p = 2, from (14))
      (A48) |τ_e,i/e_i| ≤ 1.6558 + x^λ/t      (the paper: x³, using λ ≤ 3)
      (A52) |e_i ln|e_i|| ≤ 1/e + x²
      (A53) |e_i|^{c tanh e_i²}/(2t) ≤ 0.8279 + x^c/(2t)   (the paper: x³)
      (A54) |τ̇_e,i| ≤ |ė_i| P(x),  P = 2λ(1/e + x²)(1 + x^p/t) + (λ + ½)(1.6558 + x^λ/t) + 0.8279 + x^c/(2t)
      (A55)-(A56) ‖τ̇_e‖ ≤ n ‖ė‖ P(‖e‖),  ‖τ_e‖ ≤ n (1 + ‖e‖^p/t)
      (A57) ‖H q̈_r‖ ≤ λ_H (a_d + λ̄_Λ ‖ė‖ + λ̄_e ‖τ̇_e‖)
      (A58) ‖C q̇_r‖ ≤ k_c (‖ė‖ + v_d)(v_d + λ̄_Λ ‖e‖ + λ̄_e ‖τ_e‖)
      (A59) ‖D q̇_r‖ ≤ λ_D (v_d + λ̄_Λ ‖e‖ + λ̄_e ‖τ_e‖),  ‖g‖ ≤ k_g.
    Real powers are mapped onto the monomials of (15) by Young's inequality. When λ > 3/2 + 1/t
    (p > 2) the terms v_d k_c λ̄_e ‖τ_e‖ and λ_D λ̄_e ‖τ_e‖ grow faster than ‖e‖², so (15)
    cannot hold for all e; then `error_radius` R ≥ 1 is required and b is valid for ‖e‖ ≤ R.
    """
    if error_radius is not None and not (math.isfinite(error_radius) and error_radius >= 1.0):
        raise ValueError(f"error_radius must be a finite number >= 1 rad, got {error_radius!r}")
    t, n = TANH_1, robot.n_joints
    lam = float(np.max(gains.lambda_e))
    c = lam - 1.0 / t
    if c <= 0:
        raise ValueError(f"lambda_e: Lemma 1 needs λ_e > 1/tanh(1) (condition (6)), got {lam}")
    p = 0.5 + c
    lam_bar, ke_bar = float(np.max(gains.lambda_diag)), float(np.max(gains.k_e))
    one = {(0, 0.0): 1.0}
    x = lambda r, coefficient=1.0: {(0, float(r)): coefficient}  # noqa: E731
    y = {(1, 0.0): 1.0}
    tau_e_bound = _scale(_add(one, x(p, 1.0 / t)), n)  # (A56)
    p_poly = _add(
        _scale(_mul(_add(x(0, 1 / math.e), x(2)), _add(one, x(p, 1.0 / t))), 2.0 * lam),  # (A52)·(A43)
        _scale(_add(x(0, TAU_E_RATIO_MAX_UNIT), x(lam, 1.0 / t)), lam + 0.5),  # (A48)
        x(0, TAU_E_RATIO_MAX_UNIT / 2.0), x(c, 1.0 / (2.0 * t)),  # (A53)
    )
    tau_e_dot_bound = _scale(_mul(y, p_poly), n)  # (A55)
    h_term = _scale(_add(x(0, reference.a_d), _scale(y, lam_bar), _scale(tau_e_dot_bound, ke_bar)),
                    robot.lambda_H)  # (A57)
    q_dot_r_bound = _add(x(0, reference.v_d), x(1, lam_bar), _scale(tau_e_bound, ke_bar))
    c_term = _scale(_mul(_add(y, x(0, reference.v_d)), q_dot_r_bound), robot.k_c)  # (A58)
    d_term = _scale(q_dot_r_bound, robot.lambda_D)  # (A59)
    total = _add(h_term, c_term, d_term, x(0, robot.k_g))
    b, is_global = _reduce(total, error_radius)
    return Lemma1Bound(b=b, is_global=is_global, error_radius=None if is_global else error_radius,
                       tau_e_growth=p, lambda_e=lam)


# ---------------------------------------------------------------------------------------------
# τ_a of (13) from the model, for sampled checks of (15)-(16)


def reference_velocity(e, e_dot, q_dot_d, q_ddot_d, gains: Gains) -> tuple[np.ndarray, np.ndarray]:
    """q̇_r (3) and q̈_r (A26), shape (..., n): q̇_r = q̇_d − Λ e − K_e τ_e,
    q̈_r = q̈_d − Λ ė − K_e (dτ_e/de) ė."""
    e, e_dot = np.asarray(e, float), np.asarray(e_dot, float)
    q_dot_r = q_dot_d - gains.lambda_diag * e - gains.k_e * error_shaping(e, gains.lambda_e)
    q_ddot_r = q_ddot_d - gains.lambda_diag * e_dot - gains.k_e * error_shaping_derivative(e, gains.lambda_e) * e_dot
    return q_dot_r, q_ddot_r


def lumped_torque(H, C, D, g, q_dot_r, q_ddot_r) -> np.ndarray:
    """τ_a = H q̈_r + C q̇_r + D q̇_r + g of (13), shape (..., n), N·m (H, C (..., n, n), D (n, n))."""
    return (np.einsum("...jk,...k->...j", H, q_ddot_r) + np.einsum("...jk,...k->...j", C, q_dot_r)
            + q_dot_r @ np.asarray(D).T + g)


# ---------------------------------------------------------------------------------------------
# Theorem 1: conditions (16)-(18) and the settling-time bounds (19)-(22)


@dataclasses.dataclass(frozen=True)
class Conditions:
    """The conditions of Theorem 1 for given gains, δ and b(t)."""

    condition_6: bool  # θ_e > 1 ⇔ λ_e,i > 1.5/tanh(1) for every i
    condition_10: bool  # θ_s > 1 ⇔ λ_s,i > 1/tanh(1) for every i
    condition_16_coefficientwise: bool  # c_j ≥ b_j/μ_s for all j (sufficient for (16))
    condition_16_at_origin: bool  # c0 ≥ b0/μ_s (necessary: (16) at e = ė = 0)
    k_poly_scale_needed: float  # smallest factor κ with κ c_j ≥ b_j/μ_s ∀j (Remark 7, item 4)
    condition_17: bool  # λ_min(K_s) > δ/μ_s
    condition_18: bool  # μ_s < 1
    k_s_min_needed: float  # δ/μ_s, N·m


def check_conditions(gains: Gains, delta: float, b: Lemma1Bound) -> Conditions:
    """(6), (10), (16)-(18). (16) is checked coefficient by coefficient (sufficient, since every
    monomial of (15) is ≥ 0) and at the origin (necessary)."""
    mus = mu_s(gains.lambda_s)
    needed = b.b / mus
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(needed > 0, needed / gains.k_poly, 0.0)
    return Conditions(
        condition_6=theta_e_max(gains.lambda_e)[1] > 1.0,
        condition_10=theta_s_sup(gains.lambda_s)[1] > 1.0,
        condition_16_coefficientwise=bool(np.all(gains.k_poly >= needed)),
        condition_16_at_origin=bool(gains.k_poly[0] >= needed[0]),
        k_poly_scale_needed=math.nan if np.any(np.isnan(needed)) else float(np.max(ratio)),
        condition_17=bool(float(np.min(gains.k_s)) > delta / mus),
        condition_18=mus < 1.0,
        k_s_min_needed=delta / mus,
    )


@dataclasses.dataclass(frozen=True)
class SettlingBounds:
    """The time bounds of Theorem 1, s (and the constants they are made of).

    zeta (20) 1/(kg·m²)·N·m·s³; psi (21) N·m/(kg·m²); T_s1 (45), T_s2 (53), T_s_max (19);
    T_e1 (59), T_e2 (67) with the true g∞ (= inf); T_e2_paper_g with g∞ = 35.2180 as the paper;
    T_e_max (22) (= inf) and T_e_max_paper_g; T_e_tolerance: the bound the proof does give
    for |e_i| ≤ tolerance (Lemma 4's steps stopped after N halvings of V_e = e²).
    """

    zeta: float
    psi: float
    T_s1: float
    T_s2: float
    T_s_max: float
    theta_e: float
    mu_e: float
    T_e1: float
    T_e2: float
    T_e_max: float
    T_e2_paper_g: float
    T_e_max_paper_g: float
    tolerance: float
    halvings: int
    T_e_tolerance: float


def settling_bounds(gains: Gains, lambda_h: float, lambda_H: float, delta: float,
                    tolerance: float = 1e-3) -> SettlingBounds:
    """(19)-(22) with (45), (53), (59), (67) for the gains, the bounds of Property 1 and δ.

    T_s1 = λ_H²/(ζ λ_h²) (Lemma 2 with q = 2), T_s2 = 2/ψ √(λ_H/λ_h) (Lemma 3 with p = ½),
    ζ = 2 λ_min(K_v)/λ_h, ψ = 2 (λ_min(K_s) μ_s − δ)/λ_h (inf when ψ ≤ 0: (17) fails),
    T_e1 = 2/(λ_min(K_e)(θ_e − 1)) (inf when θ_e ≤ 1), T_e2 = g∞/(2 λ_min(K_e) μ_e).
    """
    mus = mu_s(gains.lambda_s)
    zeta = 2.0 * float(np.min(gains.k_v)) / lambda_h
    psi = 2.0 * (float(np.min(gains.k_s)) * mus - delta) / lambda_h
    t_s1 = lambda_H**2 / (zeta * lambda_h**2) if zeta > 0 else math.inf
    t_s2 = 2.0 / psi * math.sqrt(lambda_H / lambda_h) if psi > 0 else math.inf
    theta_e = theta_e_max(gains.lambda_e)[1]
    mue = mu_e(gains.lambda_e)[1]
    ke_min = float(np.min(gains.k_e))
    t_e1 = 2.0 / (ke_min * (theta_e - 1.0)) if theta_e > 1.0 and ke_min > 0 else math.inf
    kappa3 = 2.0 * ke_min * mue  # (65)-(66)
    t_e2_paper = PAPER_G_INFINITY / kappa3 if kappa3 > 0 else math.inf
    halvings = halvings_for_tolerance(tolerance)
    t_e_tol_tail = float(g_partial_sums(halvings)[-1]) / kappa3 if kappa3 > 0 else math.inf
    t_s_max = t_s1 + t_s2
    return SettlingBounds(
        zeta=zeta, psi=psi, T_s1=t_s1, T_s2=t_s2, T_s_max=t_s_max, theta_e=theta_e, mu_e=mue,
        T_e1=t_e1, T_e2=math.inf, T_e_max=math.inf, T_e2_paper_g=t_e2_paper,
        T_e_max_paper_g=t_s_max + t_e1 + t_e2_paper, tolerance=tolerance, halvings=halvings,
        T_e_tolerance=t_s_max + t_e1 + t_e_tol_tail,
    )


@dataclasses.dataclass(frozen=True)
class TheoryReport:
    """Everything computed for one set of gains and bounds; `quantities` lists each with its
    symbol, value, unit and equation number."""

    gains: Gains
    robot: RobotBounds
    reference: ReferenceBounds
    delta: float
    s_m: float
    mu_s: float
    mu_e_per_joint: np.ndarray
    theta_e_per_joint: np.ndarray
    theta_s_sup_per_joint: np.ndarray
    bounds: SettlingBounds
    lemma1: Lemma1Bound
    conditions: Conditions
    sliding_rate_per_joint: np.ndarray
    g_series: GSeriesCheck

    def quantities(self) -> list[tuple[str, str, object, str, str]]:
        """(name, symbol, value, unit, equation) rows, in the order the paper introduces them."""
        r, bd, b = self.robot, self.bounds, self.lemma1
        rows = [
            ("lambda_h", "λ_h", r.lambda_h, "kg·m²", "Property 1"),
            ("lambda_H", "λ_H", r.lambda_H, "kg·m²", "Property 1"),
            ("k_c", "k_c", r.k_c, "kg·m²", "Property 3"),
            ("k_g", "k_g", r.k_g, "N·m", "Property 4"),
            ("lambda_D", "λ_max(D)", r.lambda_D, "N·m·s/rad", "(A59)"),
            ("v_d", "sup‖q̇_d‖", self.reference.v_d, "rad/s", "(A58)"),
            ("a_d", "sup‖q̈_d‖", self.reference.a_d, "rad/s²", "(A57)"),
            ("delta", "δ", self.delta, "N·m", "Assumption 1"),
            ("s_m", "s_m", self.s_m, "", "(36)"),
            ("mu_s", "μ_s", self.mu_s, "", "(18)"),
            ("mu_e_per_joint", "μ_e,i", self.mu_e_per_joint.tolist(), "", "(62)"),
            ("mu_e", "μ_e", bd.mu_e, "", "(67)"),
            ("theta_e_per_joint", "θ_e,i (largest allowed)", self.theta_e_per_joint.tolist(), "", "(6)"),
            ("theta_e", "θ_e", bd.theta_e, "", "(59)"),
            ("theta_s_sup_per_joint", "sup θ_s,i", self.theta_s_sup_per_joint.tolist(), "", "(10)"),
            ("b", "b0..b7", b.b.tolist(), "N·m per monomial", "(15), Lemma 1, (A26)-(A59)"),
            ("b_is_global", "(15) holds for all e", b.is_global, "", "(14), (A43)"),
            ("b_error_radius", "‖e‖ ≤ R for b", b.error_radius, "rad", "(A43)"),
            ("tau_e_growth", "p in |τ_e| ≤ 1 + |e|^p/tanh 1", b.tau_e_growth, "", "(A42)"),
            ("zeta", "ζ", bd.zeta, "N·m·s³/(rad³·kg·m²)", "(20)"),
            ("psi", "ψ", bd.psi, "N·m/(kg·m²)", "(21)"),
            ("T_s1", "T_s1", bd.T_s1, "s", "(45)"),
            ("T_s2", "T_s2", bd.T_s2, "s", "(53)"),
            ("T_s_max", "T_s,max", bd.T_s_max, "s", "(19)"),
            ("T_e1", "T_e1", bd.T_e1, "s", "(59)"),
            ("g_infinity", "g∞", math.inf, "", "(A7)-(A8)"),
            ("g_infinity_float64", "g∞ as summed in float64", self.g_series.naive_float64[1000], "", "Remark 9"),
            ("T_e2", "T_e2", bd.T_e2, "s", "(67)"),
            ("T_e2_paper_g", "T_e2 with g∞ = 35.2180", bd.T_e2_paper_g, "s", "(67), Remark 9"),
            ("T_e_max", "T_e,max", bd.T_e_max, "s", "(22)"),
            ("T_e_max_paper_g", "T_e,max with g∞ = 35.2180", bd.T_e_max_paper_g, "s", "(22), Remark 9"),
            ("tolerance", "ε", bd.tolerance, "rad", "—"),
            ("T_e_tolerance", "time bound for |e_i| ≤ ε", bd.T_e_tolerance, "s",
             f"(19), (59), (A23) with n = {bd.halvings}"),
            ("sliding_rate_per_joint", "λ_i + k_e,i/tanh(1)", self.sliding_rate_per_joint.tolist(), "1/s",
             "(54) at e = 0"),
        ]
        c = self.conditions
        rows += [
            ("condition_6", "θ_e > 1", c.condition_6, "", "(6)"),
            ("condition_10", "θ_s > 1", c.condition_10, "", "(10)"),
            ("condition_16_coefficientwise", "c_j ≥ b_j/μ_s ∀j", c.condition_16_coefficientwise, "", "(16)"),
            ("condition_16_at_origin", "c0 ≥ b0/μ_s", c.condition_16_at_origin, "", "(16)"),
            ("k_poly_scale_needed", "factor on k(t) for (16)", c.k_poly_scale_needed, "", "(16), Remark 7"),
            ("condition_17", "λ_min(K_s) > δ/μ_s", c.condition_17, "", "(17)"),
            ("k_s_min_needed", "δ/μ_s", c.k_s_min_needed, "N·m", "(17)"),
            ("condition_18", "μ_s < 1", c.condition_18, "", "(18)"),
        ]
        return rows

    def as_dict(self) -> dict:
        """{name: value} for every quantity, plus `equations` {name: equation} and the gains."""
        rows = self.quantities()
        values = {name: value for name, _, value, _, _ in rows}
        values["equations"] = {name: equation for name, _, _, _, equation in rows}
        values["units"] = {name: unit for name, _, _, unit, _ in rows if unit}
        values["gains"] = self.gains.as_dict()
        g = self.g_series
        values["g_series"] = {
            "exact": {str(k): v for k, v in g.exact.items()},
            "decimal": {str(k): v for k, v in g.decimal.items()},
            "naive_float64": {str(k): v for k, v in g.naive_float64.items()},
            "term_limit": g.term_limit, "offset": g.offset,
            "first_zero_naive_term": g.first_zero_naive_term, "converges": g.converges,
            "paper_value": g.paper_value,
        }
        return values


def theory_report(gains: Gains, robot: RobotBounds, reference: ReferenceBounds, delta: float,
                  error_radius: float | None = None, tolerance: float = 1e-3) -> TheoryReport:
    """All of the above for one configuration. `error_radius` is used only if (15) cannot hold
    globally (λ_e > 3/2 + 1/tanh(1)); then it defaults to π√n (every |e_i| ≤ π). Gains outside
    the theorem are reported, not refused: bounds that do not exist come out as inf or NaN."""
    if gains.n_joints != robot.n_joints:
        raise ValueError(f"gains are for {gains.n_joints} joints, the robot has {robot.n_joints}")
    if error_radius is None and float(np.max(gains.lambda_e)) > LAMBDA_E_LEMMA1 + 1e-12:
        error_radius = math.pi * math.sqrt(robot.n_joints)
    try:
        b = lemma1_bound(gains, robot, reference, error_radius)
    except ValueError:  # λ_e ≤ 1/tanh(1): outside Lemma 1 and (6); no b(t), (16) undecided
        lam = float(np.max(gains.lambda_e))
        b = Lemma1Bound(b=np.full(len(B_MONOMIALS), math.nan), is_global=False, error_radius=None,
                        tau_e_growth=0.5 + lam - 1.0 / TANH_1, lambda_e=lam)
    return TheoryReport(
        gains=gains, robot=robot, reference=reference, delta=float(delta), s_m=S_M,
        mu_s=mu_s(gains.lambda_s), mu_e_per_joint=mu_e(gains.lambda_e)[0],
        theta_e_per_joint=theta_e_max(gains.lambda_e)[0], theta_s_sup_per_joint=theta_s_sup(gains.lambda_s)[0],
        bounds=settling_bounds(gains, robot.lambda_h, robot.lambda_H, delta, tolerance),
        lemma1=b, conditions=check_conditions(gains, delta, b),
        sliding_rate_per_joint=sliding_phase_rate(gains.lambda_diag, gains.k_e),
        g_series=g_series_check(),
    )
