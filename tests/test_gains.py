"""Gains: paper defaults, rejection of nonsense with a reason, and theorem reporting."""

import numpy as np
import pytest

from fxtsmc_controller.gains import (
    LAMBDA_E_THEOREM_MIN,
    LAMBDA_S_THEOREM_MIN,
    GainError,
    Gains,
    theorem_violations,
)


def test_defaults_are_the_papers_simulation_gains():
    g = Gains()  # section 4
    np.testing.assert_array_equal(g.lambda_diag, [100, 100, 100])
    np.testing.assert_array_equal(g.k_e, [150, 150, 150])
    np.testing.assert_array_equal(g.lambda_e, [3, 3, 3])
    np.testing.assert_array_equal(g.lambda_s, [2, 2, 2])
    np.testing.assert_array_equal(g.k_s, [200, 100, 35])
    np.testing.assert_array_equal(g.k_v, [150, 30, 10])
    np.testing.assert_array_equal(g.k_poly, np.ones(8))
    assert g.n_joints == 3


def test_paper_gains_meet_the_gain_only_conditions():
    assert theorem_violations(Gains()) == ()


def test_thresholds_of_conditions_6_and_10():
    # (6) with θ_e > 1: λ_e > 1.5/tanh(1) ≈ 1.96955; (10) with θ_s > 1: λ_s > 1/tanh(1) ≈ 1.31304.
    assert LAMBDA_E_THEOREM_MIN == pytest.approx(1.969553, abs=1e-6)
    assert LAMBDA_S_THEOREM_MIN == pytest.approx(1.313035, abs=1e-6)


def test_gains_are_frozen_and_replace_makes_a_new_validated_copy():
    g = Gains()
    with pytest.raises(AttributeError):
        g.k_s = np.zeros(3)
    with pytest.raises(ValueError):
        g.k_s[0] = 1.0  # the arrays are read-only too
    h = g.replace(k_s=[300.0, 100.0, 35.0])
    assert h.k_s[0] == 300.0 and g.k_s[0] == 200.0
    assert h != g and h == Gains(k_s=[300.0, 100.0, 35.0])


@pytest.mark.parametrize(
    "change, message",
    [
        (dict(k_s=[200.0, float("nan"), 35.0]), "k_s: every entry must be finite"),
        (dict(k_v=[150.0, float("inf"), 10.0]), "k_v: every entry must be finite"),
        (dict(k_e=[150.0, -1.0, 150.0]), "k_e: every entry must be >= 0"),
        (dict(lambda_s=[2.0, 2.0]), r"lambda_s: needs one entry per joint \(3, as lambda_diag\), got 2"),
        (dict(k_poly=[1.0] * 7), "k_poly: needs exactly 8 coefficients"),
        (dict(lambda_e="3,3,3"), "lambda_e: must be a list of real numbers"),
        (dict(lambda_e=[[3.0], [3.0], [3.0]]), "lambda_e: must be a flat list"),
        (dict(k_s=["a", "b", "c"]), "k_s: must be a list of real numbers"),
        (dict(k_s=[1j, 2.0, 3.0]), "k_s: must be a list of real numbers"),
        (dict(lambda_diag=[], k_e=[], lambda_e=[], lambda_s=[], k_s=[], k_v=[]), "needs one entry per joint, got none"),
    ],
)
def test_nonsense_is_rejected_naming_the_gain_and_rule(change, message):
    with pytest.raises(GainError, match=message):
        Gains(**change)


def test_gains_outside_the_theorem_are_accepted_and_reported():
    # Remark 7 tunes from K_e = 0, K_s = 0, k(t) = 0: legal, but outside Theorem 1.
    g = Gains(k_e=[0.0] * 3, k_s=[0.0] * 3, k_poly=[0.0] * 8, lambda_e=[1.0] * 3, lambda_s=[1.3] * 3)
    violations = theorem_violations(g)
    text = "\n".join(violations)
    for fragment in ("k_e: K_e must be positive definite", "k_s: K_s must be positive definite",
                     "lambda_e: condition (6)", "lambda_s: condition (10)", "k_poly: condition (16)"):
        assert fragment in text
    assert len(violations) == 5


def test_uniform_gains_for_n_joints():
    g = Gains.uniform(7, k_s=50.0)
    assert g.n_joints == 7
    np.testing.assert_array_equal(g.k_s, np.full(7, 50.0))
    np.testing.assert_array_equal(g.lambda_diag, np.full(7, 100.0))
