"""The six-sinusoid reference against finite differences, and the bounded perturbation."""

import math

import numpy as np
import pytest

from fxtsmc_sim.perturbation import PAPER_PERTURBATION, SmoothPerturbation
from fxtsmc_sim.reference import PAPER_REFERENCE, SinusoidSum


def test_reference_starts_at_the_papers_q_d0():
    # Section 4 / (69): q_d(0) = [10°, −10°, 80°].
    np.testing.assert_allclose(PAPER_REFERENCE.sample(0.0).q_d, np.radians([10, -10, 80]), atol=1e-15)


def test_six_sinusoids_per_joint_with_distinct_frequencies():
    assert PAPER_REFERENCE.amplitude.shape == (3, 6)
    w_all = PAPER_REFERENCE.frequency
    assert len(set(np.round(w_all.ravel(), 12))) == 18
    # Within each joint no pair is within 1 % of a harmonic ratio m/q with q ≤ 3: the six
    # frequencies are "unrelated" (and their ratios, of square roots of primes, irrational).
    for w in w_all:
        for i in range(w.size):
            for j in range(i + 1, w.size):
                ratio = max(w[i], w[j]) / min(w[i], w[j])
                for q in range(1, 4):
                    assert abs(ratio * q - round(ratio * q)) > 0.01 * ratio * q


@pytest.mark.parametrize("t", [0.0, 0.37, 2.5, 9.99])
def test_derivatives_match_central_differences(t):
    h = 1e-5  # central difference: error O(h² · max|q⁽³⁾|) ≈ 1e-10, roundoff ≈ 1e-16/h ≈ 1e-11
    now, before, after = (PAPER_REFERENCE.sample(x) for x in (t, t - h, t + h))
    np.testing.assert_allclose(now.q_dot_d, (after.q_d - before.q_d) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(now.q_ddot_d, (after.q_dot_d - before.q_dot_d) / (2 * h), atol=1e-8)


def test_reference_rejects_bad_shapes():
    with pytest.raises(ValueError, match="amplitude"):
        SinusoidSum(offset=[0.0, 0.0], amplitude=np.zeros((3, 6)), frequency=np.zeros((2, 6)),
                    phase=np.zeros((2, 6)))
    with pytest.raises(ValueError, match="frequency"):
        SinusoidSum(offset=[0.0], amplitude=[[1.0]], frequency=[[math.nan]], phase=[[0.0]])


def test_perturbation_is_bounded_by_delta():
    t = np.linspace(0.0, 200.0, 200_001)
    tau_p = np.array([PAPER_PERTURBATION.torque(x) for x in t[::50]])
    assert PAPER_PERTURBATION.bound == pytest.approx(math.sqrt(14.0))  # ‖[3, 2, 1]‖
    assert np.max(np.linalg.norm(tau_p, axis=1)) <= PAPER_PERTURBATION.bound
    assert np.all(np.max(np.abs(tau_p), axis=0) <= PAPER_PERTURBATION.amplitude)
    # Non-trivial: each joint uses most of its bound over 200 s.
    assert np.all(np.max(np.abs(tau_p), axis=0) > 0.7 * PAPER_PERTURBATION.amplitude)


def test_seeded_perturbation_is_repeatable_and_bounded():
    a = SmoothPerturbation.seeded([1.0, 2.0], seed=7)
    b = SmoothPerturbation.seeded([1.0, 2.0], seed=7)
    np.testing.assert_array_equal(a.frequency, b.frequency)
    assert np.all(np.abs(a.torque(3.3)) <= [1.0, 2.0])
    assert not np.array_equal(a.phase, SmoothPerturbation.seeded([1.0, 2.0], seed=8).phase)
    np.testing.assert_array_equal(SmoothPerturbation.zero(3).torque(1.0), np.zeros(3))


def test_perturbation_rejects_negative_amplitude():
    with pytest.raises(ValueError, match="amplitude"):
        SmoothPerturbation.seeded([-1.0], seed=0)


def test_a_perturbation_table_from_any_step_holds_the_per_step_floats():
    """The plant node takes τ_p in chunks: a table from step k0 is torque(k · h) for each k, bit
    for bit, and the matching slice of a table from step 0."""
    from fxtsmc_sim.perturbation import perturbation_table

    h, k0, n = 1e-4, 98_765, 1000
    chunk = perturbation_table(PAPER_PERTURBATION, n, h, first_step=k0)
    assert chunk.shape == (n, 3)
    for k in (k0, k0 + 1, k0 + 517, k0 + n - 1):
        assert chunk[k - k0].tolist() == PAPER_PERTURBATION.torque(k * h).tolist()
    assert np.array_equal(chunk, perturbation_table(PAPER_PERTURBATION, k0 + n, h)[k0:])
