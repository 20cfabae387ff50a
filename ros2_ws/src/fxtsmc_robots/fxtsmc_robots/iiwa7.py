"""The KUKA LBR iiwa 7-DOF arm that ships with PyBullet (`pybullet_data/kuka_iiwa/model.urdf`).

Fixed base, inertias from the file (link masses 4, 4, 3, 2.7, 1.7, 1.8, 0.3 kg; no tool), seven
revolute joints about local z. The numbers below are the URDF's; `tests/test_iiwa7.py` checks
them against what PyBullet parses. Its `<dynamics damping="0.5"/>` on every joint is our D of
model (1): the plant zeroes PyBullet's own joint damping and applies −Dq̇ explicitly, as for
arm3. Effort limits 300 N·m per joint (the URDF's; the real LBR iiwa 7 R800 has 176, 176, 110,
110, 110, 40, 40 N·m). Velocity limits 10 rad/s are reported, not enforced.

The wrist is very light: H_77 ≈ 0.001 kg·m² and the effective inertia 1/(H⁻¹)_66 ≈ 0.008
kg·m², against about 1.4 kg·m² at the shoulder, so the gains (config/iiwa7.yaml) scale
with each joint's inertia. Numbers only here (no PyBullet import); the sampled bounds of
H(q) are `fxtsmc_robots.urdf_model.sample_urdf_property_bounds`.
"""

from __future__ import annotations

from pathlib import Path

import pybullet_data

IIWA7_URDF_PATH = Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf"
IIWA7_JOINT_NAMES = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
IIWA7_EFFORT_LIMITS = (300.0,) * 7  # N·m, <limit effort>
IIWA7_VELOCITY_LIMITS = (10.0,) * 7  # rad/s, <limit velocity> (reported, not enforced)
IIWA7_DAMPING = (0.5,) * 7  # N·m·s/rad, <dynamics damping>: the D of model (1)
_A, _B, _C = 2.96705972839, 2.09439510239, 3.05432619099  # ±170°, ±120°, ±175°
IIWA7_POSITION_LIMITS = ((-_A, _A), (-_B, _B), (-_A, _A), (-_B, _B), (-_A, _A), (-_B, _B), (-_C, _C))  # rad
