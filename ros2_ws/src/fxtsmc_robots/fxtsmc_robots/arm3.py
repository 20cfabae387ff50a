"""Analytic dynamics of the suite's 3-DOF anthropomorphic arm (numpy only).

The arm is the rigid manipulator of the paper's model (1),

    H(q) q_ddot + C(q, q_dot) q_dot + D q_dot + g(q) = tau + tau_p,

with joint 1 a base yaw about world z, joints 2 and 3 shoulder and elbow pitch about -y
(positive angles raise the links; q = 0 is the arm stretched horizontally along x).
The numbers in :data:`ARM3` are the ones written in ``urdf/arm3.urdf`` (the URDF's comment
block explains them); ``tests/test_robot.py`` checks the two against each other and checks
H and the inverse dynamics against PyBullet.

All model functions accept a single state (shape ``(3,)``) or a batch (shape ``(..., 3)``).
SI units throughout: rad, rad/s, rad/s^2, N*m, kg, m, kg*m^2.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fxtsmc_arithmetic.small_linalg import matvec, solve_spd

ARM3_URDF_PATH = Path(__file__).parent / "urdf" / "arm3.urdf"
ARM3_JOINT_NAMES = ("joint1", "joint2", "joint3")

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ArmParameters:
    """Physical parameters of the 3-DOF arm (index i = link / joint i + 1).

    Attributes:
        base_height: height of joint 1 above ``base_link`` [m] (kinematic only).
        masses: link masses m1, m2, m3 [kg].
        lengths: l1 = joint 2 above joint 1 along z1, l2 = joint 3 from joint 2 along x2,
            l3 = length of link 3 (to its tip) along x3 [m]. l3 does not enter the dynamics.
        com_offsets: centre of mass of each link in its own frame, along the link:
            lc1 along z1, lc2 along x2, lc3 along x3 [m].
        inertias: principal inertias (Ixx, Iyy, Izz) of each link about its COM, axes
            aligned with the link frame [kg*m^2] (uniform cylinder / boxes, see the URDF).
        damping: diagonal of the viscous friction matrix D of (1) [N*m*s/rad].
        effort_limits: actuator torque limits, URDF ``<limit effort>`` [N*m].
        velocity_limits: joint speed limits, URDF ``<limit velocity>`` [rad/s].
        gravity: magnitude of gravity, acting along -z [m/s^2].
    """

    base_height: float
    masses: Vec3
    lengths: Vec3
    com_offsets: Vec3
    inertias: tuple[Vec3, Vec3, Vec3]
    damping: Vec3
    effort_limits: Vec3
    velocity_limits: Vec3
    gravity: float = 9.81


#: The arm of ``urdf/arm3.urdf``. Inertias of uniform solids: link 1 a cylinder r = 0.10 m,
#: length 0.40 m (Ixx = Iyy = m(3r^2 + L^2)/12, Izz = m r^2/2); links 2 and 3 boxes
#: 0.50 x 0.10 x 0.12 m and 0.50 x 0.08 x 0.10 m (Ixx = m(b^2 + c^2)/12, ...).
#: Effort limits leave margin over K_s = diag(200, 100, 35) plus max |g| = (0, 66.2, 14.7) N*m,
#: and let the elbow counter the shoulder's coupling through H23 (see the URDF's comment).
#: Velocity limits are reported, not enforced by the plant.
ARM3 = ArmParameters(
    base_height=0.1,
    masses=(12.0, 9.0, 6.0),
    lengths=(0.4, 0.5, 0.5),
    com_offsets=(0.2, 0.25, 0.25),
    inertias=((0.19, 0.19, 0.06), (0.0183, 0.1983, 0.195), (0.0082, 0.13, 0.1282)),
    damping=(0.5, 0.4, 0.2),
    effort_limits=(1000.0, 800.0, 500.0),
    velocity_limits=(150.0, 150.0, 150.0),
    gravity=9.81,
)


class Arm3Model:
    """Closed-form H(q), C(q, q_dot), D, g(q) of model (1) for an :class:`ArmParameters` arm.

    Because the COMs lie on the link axes and the inertia tensors are diagonal in the link
    frames, H is block diagonal: H12 = H13 = 0, and H depends only on q2 and q3.
    """

    def __init__(self, params: ArmParameters = ARM3):
        self.params = params
        _, m2, m3 = params.masses
        _, l2, _ = params.lengths
        _, lc2, lc3 = params.com_offsets
        (_, _, i1z), (i2x, i2y, i2z), (i3x, i3y, i3z) = params.inertias
        self._m3, self._l2, self._lc3 = m3, l2, lc3
        # H11 = h0 + d2 sin^2 q2 + e2 cos^2 q2 + d3 sin^2 q23 + m3 r^2, r = l2 c2 + lc3 c23
        self._h0 = i1z + i2z + i3z
        self._d2, self._e2, self._d3 = i2x - i2z, m2 * lc2**2, i3x - i3z
        self._b0 = i2y + m2 * lc2**2 + i3y + m3 * (l2**2 + lc3**2)  # H22 = b0 + 2 b2 cos q3
        self._b1 = i3y + m3 * lc3**2  # H23 = b1 + b2 cos q3, H33 = b1
        self._b2 = m3 * l2 * lc3
        g = params.gravity
        self._g2, self._g3 = g * (m2 * lc2 + m3 * l2), g * m3 * lc3
        self._D = np.diag(np.asarray(params.damping, dtype=float))

    @property
    def n_joints(self) -> int:
        """Number of joints n = 3."""
        return 3

    @property
    def effort_limits(self) -> np.ndarray:
        """Actuator torque limits, shape (3,) [N*m]."""
        return np.asarray(self.params.effort_limits, dtype=float)

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits, shape (3,) [rad/s]."""
        return np.asarray(self.params.velocity_limits, dtype=float)

    def mass_matrix(self, q) -> np.ndarray:
        """Inertia matrix H(q) of (1), symmetric positive definite, shape (..., 3, 3) [kg*m^2].

        H11 = I1z + I2z + I3z + (I2x - I2z) s2^2 + m2 lc2^2 c2^2 + (I3x - I3z) s23^2
              + m3 (l2 c2 + lc3 c23)^2,
        H22 = I2y + m2 lc2^2 + I3y + m3 (l2^2 + lc3^2 + 2 l2 lc3 c3),
        H23 = I3y + m3 (lc3^2 + l2 lc3 c3),  H33 = I3y + m3 lc3^2,  H12 = H13 = 0,
        with s2 = sin q2, c23 = cos(q2 + q3), etc.
        """
        q = np.asarray(q, dtype=float)
        q2, q3 = q[..., 1], q[..., 2]
        c2, s2, c23, s23 = np.cos(q2), np.sin(q2), np.cos(q2 + q3), np.sin(q2 + q3)
        r = self._l2 * c2 + self._lc3 * c23  # distance of COM 3 from the yaw axis
        H = np.zeros(q.shape[:-1] + (3, 3))
        H[..., 0, 0] = (self._h0 + self._d2 * s2**2 + self._e2 * c2**2 + self._d3 * s23**2
                        + self._m3 * r**2)
        H[..., 1, 1] = self._b0 + 2.0 * self._b2 * np.cos(q3)
        H[..., 1, 2] = H[..., 2, 1] = self._b1 + self._b2 * np.cos(q3)
        H[..., 2, 2] = self._b1
        return H

    def mass_matrix_partials(self, q) -> np.ndarray:
        """dH[..., i, :, :] = dH(q)/dq_i, shape (..., 3, 3, 3) [kg*m^2/rad] (dH/dq1 = 0)."""
        q = np.asarray(q, dtype=float)
        q2, q3 = q[..., 1], q[..., 2]
        c2, s2, c23, s23 = np.cos(q2), np.sin(q2), np.cos(q2 + q3), np.sin(q2 + q3)
        r = self._l2 * c2 + self._lc3 * c23
        dH = np.zeros(q.shape[:-1] + (3, 3, 3))
        dH[..., 1, 0, 0] = ((self._d2 - self._e2) * np.sin(2 * q2) + self._d3 * np.sin(2 * (q2 + q3))
                            - 2 * self._m3 * r * (self._l2 * s2 + self._lc3 * s23))
        dH[..., 2, 0, 0] = (self._d3 * np.sin(2 * (q2 + q3))
                            - 2 * self._m3 * r * self._lc3 * s23)
        dH[..., 2, 1, 1] = -2 * self._b2 * np.sin(q3)
        dH[..., 2, 1, 2] = dH[..., 2, 2, 1] = -self._b2 * np.sin(q3)
        return dH

    def mass_matrix_derivative(self, q, q_dot) -> np.ndarray:
        """H_dot = sum_i (dH/dq_i) q_dot_i, shape (..., 3, 3) [kg*m^2/s]."""
        return np.einsum("...i,...ijk->...jk", np.asarray(q_dot, float), self.mass_matrix_partials(q))

    def coriolis_matrix(self, q, q_dot) -> np.ndarray:
        """C(q, q_dot) of (1) from Christoffel symbols of the first kind, shape (..., 3, 3) [kg*m^2/s].

        C_kj = sum_i c_ijk q_dot_i,  c_ijk = 1/2 (dH_kj/dq_i + dH_ki/dq_j - dH_ij/dq_k),
        so that H_dot - 2C is skew-symmetric (Property 2) and C(q, x) is linear in x
        (Property 3).
        """
        qd = np.asarray(q_dot, dtype=float)
        dH = self.mass_matrix_partials(q)
        return 0.5 * (np.einsum("...i,...ikj->...kj", qd, dH)
                      + np.einsum("...i,...jki->...kj", qd, dH)
                      - np.einsum("...i,...kij->...kj", qd, dH))

    def gravity_torque(self, q) -> np.ndarray:
        """g(q) = dP/dq of (1), shape (..., 3) [N*m]: g1 = 0,
        g2 = g ((m2 lc2 + m3 l2) c2 + m3 lc3 c23), g3 = g m3 lc3 c23 (Property 4)."""
        q = np.asarray(q, dtype=float)
        c2, c23 = np.cos(q[..., 1]), np.cos(q[..., 1] + q[..., 2])
        return np.stack([np.zeros_like(c2), self._g2 * c2 + self._g3 * c23, self._g3 * c23], axis=-1)

    def damping_matrix(self) -> np.ndarray:
        """Viscous friction matrix D of (1) (diagonal, positive semidefinite), (3, 3) [N*m*s/rad]."""
        return self._D.copy()

    def inverse_dynamics(self, q, q_dot, q_ddot) -> np.ndarray:
        """tau = H(q) q_ddot + C(q, q_dot) q_dot + D q_dot + g(q) (eq. (1), tau_p = 0), (..., 3) [N*m]."""
        q_dot = np.asarray(q_dot, dtype=float)
        q_ddot = np.asarray(q_ddot, dtype=float)
        return (np.einsum("...jk,...k->...j", self.mass_matrix(q), q_ddot)
                + np.einsum("...jk,...k->...j", self.coriolis_matrix(q, q_dot), q_dot)
                + matvec(self._D, q_dot) + self.gravity_torque(q))

    def forward_dynamics(self, q, q_dot, tau) -> np.ndarray:
        """q_ddot = H(q)^-1 (tau - C(q, q_dot) q_dot - D q_dot - g(q)), shape (..., 3) [rad/s^2].

        ``tau`` is the total generalized force on the right of (1), i.e. pass tau + tau_p
        to include a perturbation.
        """
        q_dot = np.asarray(q_dot, dtype=float)
        rhs = (np.asarray(tau, dtype=float)
               - np.einsum("...jk,...k->...j", self.coriolis_matrix(q, q_dot), q_dot)
               - matvec(self._D, q_dot) - self.gravity_torque(q))
        return solve_spd(self.mass_matrix(q), rhs)  # H is positive definite (Property 1)


@dataclass(frozen=True)
class PropertyBounds:
    """Sampled model bounds of Properties 1, 3 and 4 of the paper.

    Attributes:
        lambda_h: min over samples of lambda_min(H(q)) [kg*m^2] (Property 1; gamma_1 in sec. 4).
        lambda_H: max over samples of lambda_max(H(q)) [kg*m^2] (Property 1; gamma_2).
        k_c: max over samples of ||C(q, x)||_2 / ||x|| [kg*m^2] (Property 3, spectral norm).
        k_g: max over samples of ||g(q)|| [N*m] (Property 4).
        n_samples: number of sampled (q, x).
        seed: seed of the numpy Generator used.
    """

    lambda_h: float
    lambda_H: float
    k_c: float
    k_g: float
    n_samples: int
    seed: int


def sample_property_bounds(model: Arm3Model, n_samples: int = 20000, seed: int = 0) -> PropertyBounds:
    """Estimate lambda_h, lambda_H (Property 1), k_c (Property 3) and k_g (Property 4) by sampling.

    q is drawn uniformly from [-pi, pi]^3, shape (n_samples, 3), as the first draw of
    ``numpy.random.default_rng(seed)`` (x is drawn after it); since
    H, C and g are 2*pi-periodic in q this covers all of R^3. For this arm H, C and g depend
    only on (q2, q3), so q1 is drawn but irrelevant and the search is effectively over a 2-D
    torus. x is drawn uniformly on the unit sphere (C is linear in x, so
    ||C(q, x)|| / ||x|| = ||C(q, x/||x||)||).

    These are sample estimates: lambda_h is an upper bound on the true infimum and lambda_H,
    k_c, k_g are lower bounds on the true suprema (Remark 1: add margin before using them
    as guaranteed bounds).
    """
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, size=(n_samples, model.n_joints))
    x = rng.standard_normal((n_samples, model.n_joints))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    eig = np.linalg.eigvalsh(model.mass_matrix(q))
    c_norm = np.linalg.norm(model.coriolis_matrix(q, x), ord=2, axis=(-2, -1))
    g_norm = np.linalg.norm(model.gravity_torque(q), axis=-1)
    return PropertyBounds(lambda_h=float(eig[:, 0].min()), lambda_H=float(eig[:, -1].max()),
                          k_c=float(c_norm.max()), k_g=float(g_norm.max()),
                          n_samples=int(n_samples), seed=int(seed))
