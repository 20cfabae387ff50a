"""The controller's reference points (fxtsmc_controller.reference_points), without ROS: a
point's own floats at its time, JointTrajectoryController's Hermite segments between points,
nothing outside them, and windows that replace the points from their start on."""

import numpy as np
import pytest

from fxtsmc_controller.reference_points import MAX_POINTS, ReferencePoints
from fxtsmc_sim.scenarios import get_scenario

MS = 1_000_000


def polynomial(coefficients):
    """(p, ṗ, p̈) of the polynomial with these coefficients (lowest first), as functions of t (s)."""
    p = np.polynomial.Polynomial(coefficients)
    return p, p.deriv(), p.deriv(2)


def window(functions, times_s, accelerations=True):
    p, dp, ddp = functions
    t = np.asarray(times_s)
    return ([round(x * 1e9) for x in times_s], p(t)[:, None], dp(t)[:, None],
            ddp(t)[:, None] if accelerations else None)


@pytest.mark.parametrize("degree, accelerations", [(5, True), (3, False)])
def test_between_points_the_segment_reproduces_a_polynomial_of_its_degree(degree, accelerations):
    """Quintic with accelerations, cubic without: exact (to rounding) on polynomials up to their
    degree, so the segments are the Hermite interpolants JointTrajectoryController uses."""
    functions = polynomial(np.random.default_rng(degree).normal(size=degree + 1))
    points = ReferencePoints()
    points.add(*window(functions, [0.2, 0.5, 0.9], accelerations))
    for t in (0.21, 0.33, 0.5 - 1e-6, 0.77):
        at = points.at(round(t * 1e9))
        expected = [f(round(t * 1e9) / 1e9) for f in functions]
        assert abs(at.q_d[0] - expected[0]) < 1e-12 and abs(at.q_dot_d[0] - expected[1]) < 1e-11
        assert at.q_ddot_d is None if not accelerations else abs(at.q_ddot_d[0] - expected[2]) < 1e-9


def test_at_a_points_time_its_own_floats_and_outside_the_points_none():
    reference = get_scenario("paper68").reference
    times = np.arange(5) * 1e-3
    q_d, q_dot_d, q_ddot_d = reference.sample_many(times)
    points = ReferencePoints()
    points.add([round(t * 1e9) for t in times], q_d, q_dot_d, q_ddot_d)
    for k, t in enumerate(times):
        at, sample = points.at(round(t * 1e9)), reference.sample(t)
        assert at.q_d.tobytes() == sample.q_d.tobytes() and at.q_dot_d.tobytes() == sample.q_dot_d.tobytes()
        assert at.q_ddot_d.tobytes() == sample.q_ddot_d.tobytes()
    assert points.at(-1) is None and points.at(4 * MS + 1) is None


def test_a_window_replaces_the_points_from_its_start_and_old_ones_can_be_dropped():
    points = ReferencePoints()
    points.add([0, MS, 2 * MS], np.zeros((3, 1)), np.zeros((3, 1)), np.zeros((3, 1)))
    points.add([MS + MS // 2, 3 * MS], np.ones((2, 1)), np.zeros((2, 1)))  # no accelerations
    assert (points.first_ns, points.last_ns, len(points)) == (0, 3 * MS, 4)
    assert points.at(2 * MS) is not None and points.at(2 * MS).q_ddot_d is None  # between 1.5 and 3 ms
    assert points.at(MS).q_d[0] == 0.0 and points.at(MS + MS // 2).q_d[0] == 1.0
    points.drop_before(2 * MS)  # the point at 1.5 ms stays: it starts the segment through 2 ms
    assert (points.first_ns, len(points)) == (MS + MS // 2, 2)
    with pytest.raises(ValueError, match="increase strictly"):
        points.add([5 * MS, 5 * MS], np.zeros((2, 1)), np.zeros((2, 1)))
    points.add(list(range(0, (MAX_POINTS + 10) * MS, MS)), np.zeros((MAX_POINTS + 10, 1)),
               np.zeros((MAX_POINTS + 10, 1)))
    assert len(points) == MAX_POINTS  # bounded: the oldest went
