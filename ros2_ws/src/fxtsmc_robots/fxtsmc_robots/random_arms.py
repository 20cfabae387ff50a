"""A seeded population of random fixed-base serial arms, as URDF files (docs/design.md, "A population").

Arm k of seed s is drawn from `numpy.random.default_rng([s, k])`, so any arm is rebuilt alone:
  - 2-7 revolute joints; joint 1 about z (vertical), the others about y or x (gravity loads them)
    or, one time in five, z; each ±(1.6-2.9) rad;
  - link i: length L_i uniform in [0.05, 0.8] m along its z axis, mass m_i log-uniform in
    [0.05, 20] kg, the centre of mass at L_i/2, and an inertia tensor of one of four kinds:
    "point" (a 1 cm ball of the mass), "rod" (a slender rod: m L²/12 across, m (L/50)²/2 along),
    "cylinder" (radius 5-30 % of L), or "rejected": m L²/12 about z, a tenth of it across, which
    breaks the triangle inequality Ixx + Iyy ≥ Izz and which PyBullet zeroes ("Bad inertia tensor
    properties", fxtsmc_robots.urdf_robot.inertia_problem) - one link in eight;
  - effort limit u_i = the largest gravity torque the joint can see (every distal mass at full
    reach, horizontal), times a factor uniform in [1.5, 4], within [5, 500] N·m; an arm where a
    joint but the first (whose vertical axis gravity does not load) would need more than 500
    N·m at the factor 1.5 is drawn again (from the same generator), so gravity can be held;
  - no damping, no geometry (no collisions).
Pure standard library and numpy.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

GRAVITY = 9.81
JOINTS = (2, 7)
MASS_KG = (0.05, 20.0)
LENGTH_M = (0.05, 0.8)
EFFORT_NM = (5.0, 500.0)
EFFORT_OVER_GRAVITY = (1.5, 4.0)  # u_i over joint i's largest possible gravity torque
REJECTED_FRACTION = 1 / 8  # of the links, a tensor PyBullet rejects
INERTIA_KINDS = ("point", "rod", "cylinder")


@dataclasses.dataclass(frozen=True)
class RandomArm:
    """One arm of the population, and its URDF text."""

    name: str
    axes: tuple[str, ...]  # per joint, "x", "y" or "z"
    lengths: tuple[float, ...]  # m, per link
    masses: tuple[float, ...]  # kg
    inertia_kinds: tuple[str, ...]  # per link, INERTIA_KINDS or "rejected"
    effort_limits: tuple[float, ...]  # N·m
    joint_range: tuple[float, ...]  # rad, each joint ±this
    urdf: str

    @property
    def n_joints(self) -> int:
        return len(self.axes)


def _inertia(kind: str, mass: float, length: float, rng) -> tuple[float, float, float]:
    """(Ixx, Iyy, Izz) about the centre of mass, z along the link."""
    across = mass * length**2 / 12.0
    if kind == "point":
        ball = 0.4 * mass * 0.01**2
        return ball, ball, ball
    if kind == "rod":
        return across, across, 0.5 * mass * (length / 50.0) ** 2
    if kind == "cylinder":
        radius = rng.uniform(0.05, 0.3) * length
        return (mass * (3 * radius**2 + length**2) / 12.0,) * 2 + (0.5 * mass * radius**2,)
    return 0.1 * across, 0.1 * across, across  # "rejected": Ixx + Iyy < Izz


def gravity_bounds(lengths, masses) -> np.ndarray:
    """Per joint i, g Σ_{k≥i} m_k r_ik with r_ik the distance from joint i to link k's centre of
    mass at full reach: the largest gravity torque joint i can see, N·m."""
    n = len(lengths)
    return np.array([GRAVITY * sum(masses[k] * (sum(lengths[i:k]) + 0.5 * lengths[k]) for k in range(i, n))
                     for i in range(n)])


def _urdf(name, axes, lengths, masses, tensors, efforts, ranges) -> str:
    vector = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
    lines = [f'<?xml version="1.0"?>', f'<robot name="{name}">',
             '  <link name="base"><inertial><mass value="1.0"/>'
             '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>']
    parent, offset = "base", 0.05
    for i, (axis, length, mass, (ixx, iyy, izz), effort, half) in enumerate(
            zip(axes, lengths, masses, tensors, efforts, ranges), start=1):
        lines += [f'  <link name="link{i}"><inertial><origin xyz="0 0 {0.5 * length!r}"/><mass value="{mass!r}"/>'
                  f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/></inertial></link>',
                  f'  <joint name="joint{i}" type="revolute"><parent link="{parent}"/><child link="link{i}"/>'
                  f'<origin xyz="0 0 {offset!r}"/><axis xyz="{vector[axis]}"/>'
                  f'<limit effort="{effort!r}" lower="{-half!r}" upper="{half!r}" velocity="10"/></joint>']
        parent, offset = f"link{i}", length
    return "\n".join(lines + ["</robot>", ""])


def random_arm(seed: int, index: int) -> RandomArm:
    """Arm `index` of the population of `seed` (module docstring)."""
    rng = np.random.default_rng([seed, index])
    while True:
        n = int(rng.integers(JOINTS[0], JOINTS[1] + 1))
        axes = ("z",) + tuple("z" if rng.random() < 0.2 else str(rng.choice(["x", "y"])) for _ in range(n - 1))
        lengths = tuple(float(round(v, 4)) for v in rng.uniform(*LENGTH_M, n))
        masses = tuple(float(f"{v:.4g}") for v in np.exp(rng.uniform(*np.log(MASS_KG), n)))
        kinds = tuple("rejected" if rng.random() < REJECTED_FRACTION else str(rng.choice(INERTIA_KINDS))
                      for _ in range(n))
        tensors = [tuple(float(f"{v:.4g}") for v in _inertia(k, m, L, rng)) for k, m, L in zip(kinds, masses, lengths)]
        factors = rng.uniform(*EFFORT_OVER_GRAVITY, n)
        efforts = np.clip(gravity_bounds(lengths, masses) * factors, *EFFORT_NM)
        ranges = tuple(float(round(v, 3)) for v in rng.uniform(1.6, 2.9, n))
        if np.all(gravity_bounds(lengths, masses)[1:] * EFFORT_OVER_GRAVITY[0] <= EFFORT_NM[1]):
            break  # joint 1 (vertical axis) carries no gravity: its limit is only capped
    efforts = tuple(float(f"{v:.4g}") for v in efforts)
    name = f"arm_s{seed}_{index:02d}"
    return RandomArm(name=name, axes=axes, lengths=lengths, masses=masses, inertia_kinds=kinds,
                     effort_limits=efforts, joint_range=ranges,
                     urdf=_urdf(name, axes, lengths, masses, tensors, efforts, ranges))


def write_population(folder, seed: int, count: int) -> list[tuple[RandomArm, Path]]:
    """Arms 0..count-1 of `seed`, each written as FOLDER/NAME.urdf."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for index in range(count):
        arm = random_arm(seed, index)
        path = folder / f"{arm.name}.urdf"
        path.write_text(arm.urdf)
        written.append((arm, path))
    return written


def describe(arm: RandomArm) -> str:
    """One line: joints, masses, lengths and effort limits."""
    return (f"{arm.name}: {arm.n_joints} joints ({''.join(arm.axes)}), m {min(arm.masses):.3g}-{max(arm.masses):.3g} kg, "
            f"L {min(arm.lengths):.2f}-{max(arm.lengths):.2f} m, u {min(arm.effort_limits):.3g}-"
            f"{max(arm.effort_limits):.3g} N·m, inertias {','.join(arm.inertia_kinds)}")
