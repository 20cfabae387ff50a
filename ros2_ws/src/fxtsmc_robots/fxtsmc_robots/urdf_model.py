"""Model facts of any fixed-base URDF robot, read through PyBullet (no analytic model needed).

`urdf_joint_facts` gives what the URDF says of the controlled joints; `sample_urdf_property_bounds`
estimates the bounds of Properties 1, 3 and 4 as `robot.sample_property_bounds` does for arm3,
from PyBullet's `calculateMassMatrix` and `calculateInverseDynamics`.
"""

from __future__ import annotations

import contextlib
from typing import Callable, NamedTuple

import numpy as np

from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_robots.arm3 import PropertyBounds


class JointFacts(NamedTuple):
    """Per controlled joint, as PyBullet parsed the URDF: limits and damping, shape (n,) each."""

    effort_limits: np.ndarray  # N·m
    velocity_limits: np.ndarray  # rad/s
    lower: np.ndarray  # rad
    upper: np.ndarray  # rad
    damping: np.ndarray  # N·m·s/rad, <dynamics damping>
    joint_types: tuple[int, ...]  # pybullet.JOINT_REVOLUTE, ...


@contextlib.contextmanager
def _loaded(urdf_path, gravity: float, zero_damping: bool = True):
    """A DIRECT client with the robot loaded as the plant loads it (fixed base, inertia from file,
    PyBullet's damping zeroed unless `zero_damping` is false: D is not part of H, C or g)."""
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        pybullet.setGravity(0.0, 0.0, -gravity, physicsClientId=cid)
        body = pybullet.loadURDF(str(urdf_path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=cid)
        for link in range(-1, pybullet.getNumJoints(body, physicsClientId=cid) if zero_damping else -1):
            pybullet.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                                    physicsClientId=cid)
        yield cid, body
    finally:
        pybullet.disconnect(physicsClientId=cid)


def _joint_indices(cid: int, body: int, joint_names) -> list[int]:
    by_name = {pybullet.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j
               for j in range(pybullet.getNumJoints(body, physicsClientId=cid))}
    missing = [name for name in joint_names if name not in by_name]
    if missing:
        raise ValueError(f"joints {missing} are not in the URDF (it has {sorted(by_name)})")
    return [by_name[name] for name in joint_names]


def urdf_joint_facts(urdf_path, joint_names) -> JointFacts:
    """Limits, damping and types of the named joints, in that order."""
    with _loaded(urdf_path, 9.81, zero_damping=False) as (cid, body):
        joints = _joint_indices(cid, body, joint_names)
        infos = [pybullet.getJointInfo(body, j, physicsClientId=cid) for j in joints]
    column = {name: np.array([info[i] for info in infos], dtype=float)
              for name, i in (("damping", 6), ("lower", 8), ("upper", 9), ("effort_limits", 10),
                              ("velocity_limits", 11))}
    return JointFacts(joint_types=tuple(int(info[2]) for info in infos), **column)


def _movable_positions(cid: int, body: int, robot) -> tuple[list[int], dict[int, float]]:
    """Where each controlled joint and each held joint sits in PyBullet's vector of movable joints
    (the joints that are not fixed, in index order): (the controlled joints' places, in the
    robot's order; {a held joint's place: its position as loaded}). ValueError for a movable
    joint that is neither."""
    movable = [j for j in range(pybullet.getNumJoints(body, physicsClientId=cid))
               if pybullet.getJointInfo(body, j, physicsClientId=cid)[2] != pybullet.JOINT_FIXED]
    place = {j: i for i, j in enumerate(movable)}
    controlled = [place[j] for j in _joint_indices(cid, body, robot.joint_names)]
    held = {place[j]: pybullet.getJointState(body, j, physicsClientId=cid)[0]
            for j in _joint_indices(cid, body, robot.held_joints)}
    if len(controlled) + len(held) != len(movable):
        raise ValueError("sample_urdf_property_bounds needs every movable joint of the URDF controlled or held")
    return controlled, held


class _ControlledBlock(NamedTuple):
    """PyBullet's model of a RobotSpec's controlled joints, the held joints at rest where the
    URDF loads them: H, C and g are the controlled joints' block, rows and entries."""

    mass_matrix: Callable  # q (n,) -> H(q), (n, n)
    inverse_dynamics: Callable  # q, q̇, q̈ (n,) each -> H(q) q̈ + C(q, q̇) q̇ + g(q), (n,); D excluded


@contextlib.contextmanager
def _controlled_block(robot, gravity: float):
    """A `_ControlledBlock` for the time of the `with` (every movable joint controlled or held)."""
    with _loaded(robot.urdf_path, gravity) as (cid, body):
        controlled, held = _movable_positions(cid, body, robot)
        size = len(controlled) + len(held)
        block = np.ix_(controlled, controlled)

        def full(values, held_value):  # the controlled joints' values, each held joint's held_value(rest)
            vector = [0.0] * size
            for i, value in zip(controlled, values):
                vector[i] = value
            for i, rest in held.items():
                vector[i] = held_value(rest)
            return vector

        def mass_matrix(q):
            return np.array(pybullet.calculateMassMatrix(body, full(q, float), physicsClientId=cid))[block]

        def inverse_dynamics(q, v, a):
            torques = pybullet.calculateInverseDynamics(
                body, full(q, float), full(v, lambda _: 0.0), full(a, lambda _: 0.0), physicsClientId=cid)
            return np.array(torques)[controlled]

        yield _ControlledBlock(mass_matrix, inverse_dynamics)


def _workspace_samples(robot, n_samples: int, seed: int) -> tuple[np.ndarray, np.random.Generator]:
    """q uniform within `robot.position_limits` ([−π, π] for a joint without finite limits),
    shape (n_samples, n): the first draw of `numpy.random.default_rng(seed)`, and the generator."""
    n = robot.n_joints
    limits = np.array(robot.position_limits or ((-np.pi, np.pi),) * n, dtype=float)
    unbounded = ~np.all(np.isfinite(limits), axis=1)
    limits[unbounded] = (-np.pi, np.pi)
    lower, upper = limits.T
    rng = np.random.default_rng(seed)
    return rng.uniform(lower, upper, size=(n_samples, n)), rng


def sample_urdf_property_bounds(robot, n_samples: int = 20000, seed: int = 0,
                                gravity: float = 9.81) -> PropertyBounds:
    """λ_h, λ_H (Property 1), k_c (Property 3) and k_g (Property 4) of a RobotSpec, by sampling.

    q as `_workspace_samples` draws it; x uniformly on the unit sphere after it. The robot's
    `held_joints` stay where the URDF loads them, at rest (`_controlled_block`). H(q) is
    PyBullet's calculateMassMatrix; g(q) is the inverse dynamics at q̇ = q̈ = 0; C(q, x)
    (Christoffel form, c_ijk symmetric in i, j) is recovered column by column by polarisation of
    the quadratic form Q(v) = C(q, v) v = ID(q, v, 0) − g(q): C(q, x) e_j = (Q(x + e_j) −
    Q(x − e_j)) / 4. Same caveats as `robot.sample_property_bounds`: sample estimates (λ_h an
    upper bound on the infimum, the others lower bounds on the suprema).
    """
    n = robot.n_joints
    q, rng = _workspace_samples(robot, n_samples, seed)
    x = rng.standard_normal((n_samples, n))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    eye, zero = np.eye(n), [0.0] * n
    lambda_h, lambda_H, k_c, k_g = np.inf, 0.0, 0.0, 0.0
    with _controlled_block(robot, gravity) as model:
        for q_row, x_row in zip(q.tolist(), x):
            eig = np.linalg.eigvalsh(model.mass_matrix(q_row))
            lambda_h, lambda_H = min(lambda_h, eig[0]), max(lambda_H, eig[-1])
            g = model.inverse_dynamics(q_row, zero, zero)
            k_g = max(k_g, float(np.linalg.norm(g)))
            c = np.column_stack([model.inverse_dynamics(q_row, x_row + e, zero)
                                 - model.inverse_dynamics(q_row, x_row - e, zero) for e in eye]) / 4.0
            k_c = max(k_c, float(np.linalg.norm(c, ord=2)))
    return PropertyBounds(lambda_h=float(lambda_h), lambda_H=float(lambda_H), k_c=k_c, k_g=k_g,
                          n_samples=int(n_samples), seed=int(seed))


class JointLoadSamples(NamedTuple):
    """What the gain designer reads of a robot's model, per controlled joint (shape (n,) each)."""

    effective_inertia: np.ndarray  # w_i = min over the samples of 1/(H(q)⁻¹)_ii, kg·m²
    inertia_coupling: float  # max over the samples of λ_max(H(q)⁻¹ diag w) (≥ 1)
    inertia_peak: np.ndarray  # max over the samples of H_ii(q), kg·m²
    inverse_inertia_floor: np.ndarray  # min over the samples of (H(q)⁻¹)_ii, 1/(kg·m²)
    gravity_peak: np.ndarray  # max over the samples of |g_i(q)|, N·m
    reference_peak: np.ndarray  # max along the given trajectory of |(H q̈_d + C q̇_d + D q̇_d + g)_i|, N·m
    n_samples: int
    seed: int


def sample_joint_loads(robot, q_d, q_dot_d, q_ddot_d, n_samples: int = 2000, seed: int = 0,
                       gravity: float = 9.81) -> JointLoadSamples:
    """Per-joint inertia and load of a RobotSpec: over `n_samples` workspace samples
    (`_workspace_samples`) the smallest effective inertia 1/(H⁻¹)_ii, the largest λ(H⁻¹ diag w),
    the largest H_ii, the smallest (H⁻¹)_ii (`sample_mass_matrices`) and the largest |g_i|; along
    the trajectory q_d, q̇_d, q̈_d (shape (m, n) each) the largest |(H q̈_d + C q̇_d + D q̇_d + g)_i|,
    the torque that tracks it (D the row's damping)."""
    q, _ = _workspace_samples(robot, n_samples, seed)
    mass = sample_mass_matrices(robot, n_samples, seed)  # at the same q
    inverse_mass = np.linalg.inv(mass)
    zero, damping = [0.0] * robot.n_joints, np.asarray(robot.damping, dtype=float)
    with _controlled_block(robot, gravity) as model:
        gravity_peak = np.max([np.abs(model.inverse_dynamics(row, zero, zero)) for row in q.tolist()], axis=0)
        along = [np.abs(model.inverse_dynamics(p, v, a) + damping * v)
                 for p, v, a in zip(np.asarray(q_d).tolist(), np.asarray(q_dot_d).tolist(),
                                    np.asarray(q_ddot_d).tolist())]
    effective_inertia = 1.0 / np.max(np.diagonal(inverse_mass, axis1=1, axis2=2), axis=0)
    coupling = float(np.max(np.linalg.eigvals(inverse_mass * effective_inertia[None, None, :]).real))
    return JointLoadSamples(effective_inertia=effective_inertia, inertia_coupling=coupling,
                            inertia_peak=np.max(np.diagonal(mass, axis1=1, axis2=2), axis=0),
                            inverse_inertia_floor=np.min(np.diagonal(inverse_mass, axis1=1, axis2=2), axis=0),
                            gravity_peak=gravity_peak, reference_peak=np.max(along, axis=0),
                            n_samples=int(n_samples), seed=int(seed))


def sample_mass_matrices(robot, n_samples: int = 2000, seed: int = 0) -> np.ndarray:
    """H(q) of a RobotSpec's controlled joints at `_workspace_samples(robot, n_samples, seed)`,
    shape (n_samples, n, n), kg·m² (the held joints at rest where they load)."""
    q, _ = _workspace_samples(robot, n_samples, seed)
    with _controlled_block(robot, 9.81) as model:
        return np.array([model.mass_matrix(row) for row in q.tolist()])
