"""Gains of the fixed-time sliding-mode law (Arteaga, Moulay & Defoort 2024, eqs. 3-9, 15).

`Gains` is frozen and validated on construction: a gain that makes no sense (NaN, inf,
negative, wrong length) raises `GainError` naming the gain and the rule. Gains that make
sense but lie outside Theorem 1 (conditions (6), (10), positive definiteness; Remark 7
tunes from zero) are accepted; `theorem_violations` reports them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fxtsmc_msgs_py.vectors import joint_vector

TANH_1 = math.tanh(1.0)

# Paper, section 4: Λ = 100 I, K_e = 150 I, λ_e = 3, λ_s = 2, K_s = diag(200, 100, 35),
# K_v = diag(150, 30, 10), and every coefficient of k(t) equal to 1.
PAPER_GAINS = {
    "lambda_diag": (100.0, 100.0, 100.0),
    "k_e": (150.0, 150.0, 150.0),
    "lambda_e": (3.0, 3.0, 3.0),
    "lambda_s": (2.0, 2.0, 2.0),
    "k_s": (200.0, 100.0, 35.0),
    "k_v": (150.0, 30.0, 10.0),
    "k_poly": (1.0,) * 8,
}

K_POLY_LENGTH = 8  # c0..c7 of k(t), the structure of b(t) in (15)

# Condition (6) with θ_e > 1 is λ_e > (1/2 + 1)/tanh(1); condition (10) with θ_s > 1 is
# λ_s > 1/tanh(1).
LAMBDA_E_THEOREM_MIN = 1.5 / TANH_1
LAMBDA_S_THEOREM_MIN = 1.0 / TANH_1


class GainError(ValueError):
    """A gain that makes no sense; the message names the gain and the rule it breaks."""


def _per_joint_fields() -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(Gains) if f.name != "k_poly")


@dataclasses.dataclass(frozen=True, eq=False)
class Gains:
    """Diagonal gains, one entry per joint (n = len(lambda_diag)), and the 8 coefficients of k(t).

    lambda_diag  Λ in (3), (7), 1/s
    k_e          K_e in (3), (7), 1/s
    lambda_e     λ_e in (5), dimensionless
    lambda_s     λ_s in (9), dimensionless
    k_s          K_s in (8), N·m
    k_v          K_v in (8), N·m·s³/rad³ (multiplies ‖s‖² s)
    k_poly       c0..c7 of k(t) = c0 + c1‖e‖ + c2‖e‖² + c3‖ė‖ + c4‖ė‖‖e‖ + c5‖ė‖‖e‖²
                 + c6‖ė‖‖e‖³ + c7‖ė‖‖e‖⁴ (structure of b(t), eq. 15), N·m per unit of its monomial
    """

    lambda_diag: np.ndarray = PAPER_GAINS["lambda_diag"]
    k_e: np.ndarray = PAPER_GAINS["k_e"]
    lambda_e: np.ndarray = PAPER_GAINS["lambda_e"]
    lambda_s: np.ndarray = PAPER_GAINS["lambda_s"]
    k_s: np.ndarray = PAPER_GAINS["k_s"]
    k_v: np.ndarray = PAPER_GAINS["k_v"]
    k_poly: np.ndarray = PAPER_GAINS["k_poly"]

    def __post_init__(self) -> None:
        n = None
        for field in dataclasses.fields(self):
            value = _as_gain_vector(field.name, getattr(self, field.name))
            if field.name == "k_poly":
                if value.size != K_POLY_LENGTH:
                    raise GainError(
                        f"k_poly: needs exactly {K_POLY_LENGTH} coefficients c0..c7 of k(t) "
                        f"(eq. 15), got {value.size}"
                    )
            elif n is None:
                n = value.size
                if n == 0:
                    raise GainError(f"{field.name}: needs one entry per joint, got none")
            elif value.size != n:
                raise GainError(
                    f"{field.name}: needs one entry per joint ({n}, as lambda_diag), "
                    f"got {value.size}"
                )
            object.__setattr__(self, field.name, value)

    @property
    def n_joints(self) -> int:
        return self.lambda_diag.size

    def replace(self, **changes) -> "Gains":
        """A new validated Gains with some fields changed (the old one is untouched)."""
        return dataclasses.replace(self, **changes)

    @classmethod
    def uniform(cls, n_joints: int, **per_joint: float) -> "Gains":
        """Gains for n joints from one scalar per gain (the paper's first joint by default)."""
        values = {name: (float(PAPER_GAINS[name][0]),) * n_joints for name in _per_joint_fields()}
        values.update({name: (float(v),) * n_joints for name, v in per_joint.items()})
        return cls(**values)

    def as_dict(self) -> dict[str, list[float]]:
        return {f.name: getattr(self, f.name).tolist() for f in dataclasses.fields(self)}

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Gains):
            return NotImplemented
        return all(
            np.array_equal(getattr(self, f.name), getattr(other, f.name))
            for f in dataclasses.fields(self)
        )

    __hash__ = None


def _as_gain_vector(name: str, value) -> np.ndarray:
    """Validate one gain: a finite, non-negative 1-D vector of real numbers (read-only copy);
    GainError with joint_vector's message otherwise."""
    try:
        return joint_vector(name, value, at_least=0.0, read_only=True)
    except ValueError as error:
        raise GainError(str(error)) from None


def theorem_violations(gains: Gains) -> tuple[str, ...]:
    """The conditions of Theorem 1 that `gains` alone do not meet; empty when all hold.

    Checked here: Λ, K_e, K_s, K_v positive definite (section 3), (6) λ_e,i > 1.5/tanh(1)
    (θ_e > 1), (10) λ_s,i > 1/tanh(1) (θ_s > 1), k(t) ≥ 0. Conditions (16)-(17) need the
    robot's bounds b(t) and δ and are not decided from the gains alone.
    """
    violations = []
    for name, symbol in (("lambda_diag", "Λ"), ("k_e", "K_e"), ("k_s", "K_s"), ("k_v", "K_v")):
        values = getattr(gains, name)
        if np.any(values <= 0.0):
            violations.append(
                f"{name}: {symbol} must be positive definite (every entry > 0), got {values.tolist()}"
            )
    if np.any(gains.lambda_e <= LAMBDA_E_THEOREM_MIN):
        violations.append(
            f"lambda_e: condition (6) needs every entry > 1.5/tanh(1) = {LAMBDA_E_THEOREM_MIN:.4f}, "
            f"got {gains.lambda_e.tolist()}"
        )
    if np.any(gains.lambda_s <= LAMBDA_S_THEOREM_MIN):
        violations.append(
            f"lambda_s: condition (10) needs every entry > 1/tanh(1) = {LAMBDA_S_THEOREM_MIN:.4f}, "
            f"got {gains.lambda_s.tolist()}"
        )
    if gains.k_poly[0] <= 0.0:
        # With c0 = 0, k(t) vanishes at e = ė = 0 and cannot dominate b(t) ≥ b0 > 0 (16).
        violations.append("k_poly: condition (16) needs c0 > 0 (k(t) ≥ b(t)/μ_s with b0 > 0)")
    return tuple(violations)
