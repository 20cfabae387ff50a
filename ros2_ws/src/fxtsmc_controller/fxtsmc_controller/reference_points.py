"""The reference as the controller holds it: timed points (q_d, q̇_d and maybe q̈_d) from the
windows it received, evaluated at any state's time as ros2_control's JointTrajectoryController
evaluates a trajectory.

At a point's own time the point itself is returned, its floats untouched (so a lockstep graph
whose states fall on the points equals the in-process loop bit for bit). Between two points the
reference is the quintic Hermite segment through both points' positions, velocities and
accelerations (the cubic one when a point has no accelerations, and then no q̈_d), as
JointTrajectoryController interpolates. Outside the points there is no reference: the
controller does not extrapolate.

A window that starts at or before the last point held replaces the points from its start on
(a new trajectory takes over from its start time, as JointTrajectoryController's does). Pure
numpy, no ROS.
"""

from __future__ import annotations

import bisect
from typing import NamedTuple

import numpy as np

MAX_POINTS = 100_000  # held at most; the oldest go first (a publisher far ahead of the states)


class ReferenceAt(NamedTuple):
    q_d: np.ndarray  # (n,) rad
    q_dot_d: np.ndarray  # (n,) rad/s
    q_ddot_d: np.ndarray | None  # (n,) rad/s², None when the points have no accelerations


class ReferencePoints:
    """Timed reference points of n joints, in increasing time (integer ns)."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self._t: list[int] = []  # ns, increasing
        self._q = self._q_dot = np.empty((0, 0))
        self._q_ddot = None  # (points, n), or None when any point held lacks accelerations

    def __len__(self) -> int:
        return len(self._t)

    @property
    def first_ns(self) -> int | None:
        return self._t[0] if self._t else None

    @property
    def last_ns(self) -> int | None:
        return self._t[-1] if self._t else None

    def add(self, t_ns, q_d, q_dot_d, q_ddot_d=None) -> None:
        """A window: t_ns (m,) strictly increasing ints, q_d and q̇_d (m, n), q̈_d (m, n) or None.
        It replaces the points held from its first time on. ValueError for times that do not
        increase or a joint count unlike the points held."""
        t_ns = [int(t) for t in t_ns]
        if not t_ns or any(b <= a for a, b in zip(t_ns, t_ns[1:])):
            raise ValueError("reference: the points' times must increase strictly")
        q_d, q_dot_d = np.asarray(q_d, dtype=float), np.asarray(q_dot_d, dtype=float)
        if self._t and q_d.shape[1] != self._q.shape[1]:
            self.clear()  # another robot's reference: start afresh rather than mix joint counts
        keep = bisect.bisect_left(self._t, t_ns[0])  # the points before the window stay
        self._t = self._t[:keep] + t_ns
        self._q, self._q_dot = _joined(self._q, keep, q_d), _joined(self._q_dot, keep, q_dot_d)
        with_accelerations = q_ddot_d is not None and (keep == 0 or self._q_ddot is not None)
        self._q_ddot = _joined(self._q_ddot, keep, np.asarray(q_ddot_d, dtype=float)) if with_accelerations else None
        if len(self._t) > MAX_POINTS:
            self.drop_before(self._t[-MAX_POINTS])

    def drop_before(self, t_ns: int) -> None:
        """Forget the points not needed for any time >= t_ns (the last one at or before it stays)."""
        first = max(bisect.bisect_right(self._t, t_ns) - 1, 0)
        if first:
            self._t = self._t[first:]
            self._q, self._q_dot = self._q[first:], self._q_dot[first:]
            if self._q_ddot is not None:
                self._q_ddot = self._q_ddot[first:]

    def at(self, t_ns: int) -> ReferenceAt | None:
        """The reference at t_ns: a point's own values at its time, the Hermite segment between
        two points, None outside the points held."""
        i = bisect.bisect_left(self._t, t_ns)
        if i < len(self._t) and self._t[i] == t_ns:
            return ReferenceAt(self._q[i], self._q_dot[i], None if self._q_ddot is None else self._q_ddot[i])
        if i == 0 or i == len(self._t):
            return None
        t0, t1 = self._t[i - 1], self._t[i]
        return hermite(
            (t_ns - t0) / (t1 - t0), (t1 - t0) * 1e-9, self._q[i - 1:i + 1], self._q_dot[i - 1:i + 1],
            None if self._q_ddot is None else self._q_ddot[i - 1:i + 1])


def _joined(held: np.ndarray | None, keep: int, window: np.ndarray) -> np.ndarray:
    """The first `keep` rows held, then the window's."""
    return np.concatenate((held[:keep], window)) if keep else window


def hermite(u: float, duration_s: float, q, q_dot, q_ddot=None) -> ReferenceAt:
    """The Hermite segment through two points (rows 0 and 1 of q, q̇ and q̈) over duration_s,
    at u ∈ [0, 1]: quintic with accelerations, cubic (and no q̈_d) without."""
    T = duration_s
    p0, p1, v0, v1 = q[0], q[1], q_dot[0] * T, q_dot[1] * T  # in the segment's own time u
    if q_ddot is None:
        d0, d1 = p1 - p0 - v0, v1 - v0  # p(u) = p0 + v0 u + c2 u² + c3 u³
        c2, c3 = 3.0 * d0 - d1, d1 - 2.0 * d0
        return ReferenceAt(p0 + u * (v0 + u * (c2 + u * c3)), (v0 + u * (2.0 * c2 + 3.0 * u * c3)) / T, None)
    a0, a1 = q_ddot[0] * T * T, q_ddot[1] * T * T
    c2 = 0.5 * a0
    d0, d1, d2 = p1 - p0 - v0 - c2, v1 - v0 - a0, a1 - a0  # what c3..c5 must add at u = 1
    c3, c4, c5 = 10.0 * d0 - 4.0 * d1 + 0.5 * d2, -15.0 * d0 + 7.0 * d1 - d2, 6.0 * d0 - 3.0 * d1 + 0.5 * d2
    position = p0 + u * (v0 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
    velocity = v0 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))
    acceleration = 2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))
    return ReferenceAt(position, velocity / T, acceleration / (T * T))
