"""The plant: a fixed-base arm in PyBullet, torque-controlled, stepped deterministically.

Model (1): H(q)q̈ + C(q,q̇)q̇ + Dq̇ + g(q) = τ + τ_p. PyBullet integrates the rigid-body part
(semi-implicit Euler at the physics rate); the plant adds the rest explicitly each step:
the actuator torque τ (held between commands, saturated to the URDF effort limits), the
external perturbation τ_p and the viscous friction −Dq̇. PyBullet's own link and joint
damping are set to zero and its default velocity motors are disabled, so nothing else acts.
Held joints (e.g. a gripper's fingers) are locked where they load by a stiff position motor.

Realistic sensing and friction (issue 19), both off by default:

- Encoder: with `encoder_counts_per_rev` N > 0 the measured position is q quantised to the
  encoder's resolution Δ = 2π/N, q_meas = round(q/Δ)·Δ (|q_meas − q| ≤ Δ/2; 2^20 counts give
  Δ = 5.99e-6 rad). `measured_state()` is what a sensor reports (what the plant node publishes
  and what the in-process loop's controller gets); `state()` stays the true state. The velocity
  reported stays the true q̇, as a tachometer (or the drive's own estimate) would give: a
  controller that should see only the encoder estimates q̇ itself from q_meas
  (fxtsmc_controller.velocity_estimate, the controller's `velocity_source`), as the sensing study
  does.
- Coulomb friction: τ_f,i = −F_c,i·sign(q̇_i), F_c = `coulomb_friction` (N·m per joint), applied
  by PyBullet's constraint solver at every physics step as a joint velocity motor with target 0
  and maximum force F_c: the impulse that would stop the joint within the step, bounded by
  F_c·h. That is stick-slip without regularisation: sliding, the torque is exactly F_c against
  the velocity the step would otherwise reach; at rest the joint sticks while the other torques
  on it stay below F_c (static = kinetic friction). Being implicit, it is stable at any physics
  step, where an explicit F_c·tanh(q̇/ε) needs ε ≥ h·F_c/λ_min(H) (1.2e-2 rad/s for arm3 at
  10 kHz and 10 N·m) and is viscous below ε. F_c = 0 is the velocity motors disabled, as without it.
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_msgs_py.vectors import float_list, joint_vector
from fxtsmc_sim.link_poses import LinkTransforms, LinkTree, link_transforms, link_tree

# PyBullet clamps joint speed to 100 rad/s by default; ours must never bind.
MAX_JOINT_VELOCITY = 1.0e4  # rad/s
# The lock of a held joint: a position motor of unit gains whose force never binds; PyBullet's
# default velocity motor lets a Panda finger drift 2.3e-6 m in 1 s (tests/test_plant.py), this one 1.9e-9 m.
HELD_JOINT_FORCE = 1.0e6  # N or N·m


class PlantState(NamedTuple):
    q: np.ndarray  # (n,) rad
    q_dot: np.ndarray  # (n,) rad/s


def encoder_resolution(counts_per_rev: int) -> float:
    """Δ = 2π/N rad of an encoder of N counts per revolution; 0.0 for N = 0 (no quantisation).
    ValueError unless N is a whole number >= 0 (a bool, a float or a negative one is refused)."""
    if isinstance(counts_per_rev, bool) or not isinstance(counts_per_rev, (int, np.integer)) or counts_per_rev < 0:
        raise ValueError(f"encoder_counts_per_rev: must be a whole number >= 0 (0: no quantisation), "
                         f"got {counts_per_rev!r}")
    return 2.0 * np.pi / int(counts_per_rev) if counts_per_rev else 0.0


def quantised(q: np.ndarray, resolution: float) -> np.ndarray:
    """q_meas = round(q/Δ)·Δ, the position an encoder of resolution Δ (rad) reports; q itself for Δ = 0."""
    return q if resolution == 0.0 else np.round(q / resolution) * resolution


def coulomb_friction_per_joint(values, n_joints: int) -> np.ndarray:
    """F_c per joint (n,) N·m from None or () (none), one value (every joint) or n values, each
    finite and >= 0; ValueError in one line otherwise."""
    if values is None:
        return np.zeros(n_joints)
    try:
        array = np.array(values, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"coulomb_friction: must be real numbers in N·m, got {values!r}") from None
    if array.size not in (0, 1, n_joints):
        raise ValueError(f"coulomb_friction: needs one value (every joint) or one per joint ({n_joints}), "
                         f"got {array.size}")
    if not np.all(np.isfinite(array)) or np.any(array < 0):  # NaN fails isfinite
        raise ValueError(f"coulomb_friction: every entry must be finite and >= 0 N·m, got {array.tolist()}")
    return np.zeros(n_joints) if array.size == 0 else np.broadcast_to(array, (n_joints,)).copy()


def read_urdf_effort_limits(client: int, body: int, joint_indices: list[int]) -> np.ndarray:
    """The `<limit effort>` of each joint as PyBullet parsed it, N·m."""
    return np.array([pybullet.getJointInfo(body, j, physicsClientId=client)[10] for j in joint_indices])


def physics_steps_per_control_step(control_rate_hz: float, physics_rate_hz: float) -> int:
    """The integer ratio physics/control; ValueError unless both are positive and it is whole."""
    for name, rate in (("control rate", control_rate_hz), ("physics rate", physics_rate_hz)):
        if not (isinstance(rate, (int, float)) and np.isfinite(rate) and rate > 0):
            raise ValueError(f"{name} must be a positive number of Hz, got {rate!r}")
    ratio = physics_rate_hz / control_rate_hz
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ValueError(
            f"physics rate ({physics_rate_hz:g} Hz) must be a whole multiple of the control "
            f"rate ({control_rate_hz:g} Hz)"
        )
    return int(round(ratio))


class PyBulletPlant:
    """One arm in its own PyBullet DIRECT client.

    urdf_path: fixed-base URDF with inertias from file; joint_names: the controlled joints,
    in command order; physics_rate_hz: steps per second; damping: diagonal of D (n,),
    N·m·s/rad; effort_limits: symmetric actuator limits (n,), N·m, defaulting to the URDF's;
    held_joints: movable joints that are not controlled, locked where the URDF loads them;
    encoder_counts_per_rev: N of the position encoder (0: exact positions); coulomb_friction: F_c
    per joint, N·m (None: none). See the module docstring for both.
    """

    def __init__(
        self,
        *,
        urdf_path: Path,
        joint_names: tuple[str, ...],
        physics_rate_hz: float,
        damping,
        effort_limits=None,
        gravity: float = 9.81,
        held_joints: tuple[str, ...] = (),
        encoder_counts_per_rev: int = 0,
        coulomb_friction=None,
    ) -> None:
        self.encoder_resolution = encoder_resolution(encoder_counts_per_rev)  # both refused before PyBullet starts
        self.coulomb_friction = coulomb_friction_per_joint(coulomb_friction, len(joint_names))
        if not (np.isfinite(physics_rate_hz) and physics_rate_hz > 0):
            raise ValueError(f"physics_rate_hz must be a positive number, got {physics_rate_hz!r}")
        self._client = pybullet.connect(pybullet.DIRECT)
        self._link_tree: LinkTree | None = None  # link_transforms' tree, read on first use
        cid = self._client
        self.time_step = 1.0 / physics_rate_hz
        pybullet.setGravity(0.0, 0.0, -gravity, physicsClientId=cid)
        pybullet.setTimeStep(self.time_step, physicsClientId=cid)
        try:
            self._body = pybullet.loadURDF(
                str(urdf_path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                physicsClientId=cid,
            )
        except pybullet.error as error:  # what urdf_robot's checks could not foresee
            pybullet.disconnect(physicsClientId=cid)
            raise ValueError(f"PyBullet cannot load {urdf_path} ({error}; its own messages above say why)") from None
        by_name = {
            pybullet.getJointInfo(self._body, j, physicsClientId=cid)[1].decode(): j
            for j in range(pybullet.getNumJoints(self._body, physicsClientId=cid))
        }
        missing = [name for name in (*joint_names, *held_joints) if name not in by_name]
        if missing:
            raise ValueError(f"joints {missing} are not in {urdf_path} (it has {sorted(by_name)})")
        both = sorted(set(joint_names) & set(held_joints))
        if both:
            raise ValueError(f"joints {both} cannot be both controlled and held")
        self.joint_names = tuple(joint_names)
        self._joints = [by_name[name] for name in joint_names]
        self.held_joints = tuple(held_joints)
        self._held = [by_name[name] for name in held_joints]
        self._held_positions = [pybullet.getJointState(self._body, j, physicsClientId=cid)[0] for j in self._held]
        n = len(self._joints)
        for link in range(-1, pybullet.getNumJoints(self._body, physicsClientId=cid)):
            pybullet.changeDynamics(
                self._body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                maxJointVelocity=MAX_JOINT_VELOCITY, physicsClientId=cid,
            )
        # Torque control does nothing until the default velocity motors are switched off; a motor
        # of target velocity 0 and force F_c left on is the Coulomb friction (module docstring).
        pybullet.setJointMotorControlArray(
            self._body, self._joints, pybullet.VELOCITY_CONTROL, targetVelocities=[0.0] * n,
            forces=self.coulomb_friction.tolist(), physicsClientId=cid
        )
        if self._held:
            m = len(self._held)
            pybullet.setJointMotorControlArray(
                self._body, self._held, pybullet.POSITION_CONTROL, targetPositions=self._held_positions,
                targetVelocities=[0.0] * m, forces=[HELD_JOINT_FORCE] * m, positionGains=[1.0] * m,
                velocityGains=[1.0] * m, physicsClientId=cid,
            )
        self.damping = joint_vector("damping", damping, n)
        urdf_limits = read_urdf_effort_limits(cid, self._body, self._joints)
        self.effort_limits = urdf_limits if effort_limits is None else joint_vector("effort_limits", effort_limits, n)
        if np.any(self.effort_limits <= 0):
            raise ValueError(f"effort limits must be > 0 N·m, got {self.effort_limits.tolist()}")
        self._limits = self.effort_limits.tolist()
        self._damping = self.damping.tolist()
        self.n_joints = n
        self.reset(np.zeros(n), np.zeros(n))

    @classmethod
    def of_robot(cls, robot, physics_rate_hz: float, *, encoder_counts_per_rev: int = 0,
                 coulomb_friction=None) -> "PyBulletPlant":
        """The plant of a robot row (fxtsmc_robots.robots.RobotSpec): its URDF, joints, D, effort
        limits and held joints; the encoder and friction as the constructor takes them."""
        return cls(urdf_path=robot.urdf_path, joint_names=robot.joint_names, physics_rate_hz=physics_rate_hz,
                   damping=robot.damping, effort_limits=robot.effort_limits, held_joints=robot.held_joints,
                   encoder_counts_per_rev=encoder_counts_per_rev, coulomb_friction=coulomb_friction)

    def reset(self, q, q_dot) -> None:
        """Put the arm at (q, q̇), the held joints where they are locked, time 0, zero torque."""
        q = joint_vector("q", q, self.n_joints)
        q_dot = joint_vector("q_dot", q_dot, self.n_joints)
        for joint, position, velocity in zip(self._joints, q, q_dot):
            pybullet.resetJointState(
                self._body, joint, float(position), float(velocity), physicsClientId=self._client
            )
        for joint, position in zip(self._held, self._held_positions):
            pybullet.resetJointState(self._body, joint, position, 0.0, physicsClientId=self._client)
        self.time = 0.0
        self.step_count = 0
        self._torque = np.zeros(self.n_joints)
        self._torque_list = self._torque.tolist()
        self._joint_states = None  # getJointStates now, read once per physics step
        self._state: PlantState | None = None

    def set_torque(self, tau) -> np.ndarray:
        """Hold τ (N·m, shape (n,)) from now on, saturated to the effort limits; returns what
        will be applied. Raises ValueError for a wrong shape or a non-finite entry (the held
        torque is then unchanged)."""
        values = float_list("tau", tau, self.n_joints)
        # np.clip(τ, −limit, limit) on floats (the same comparisons)
        self._torque_list = [-hi if x < -hi else (hi if x > hi else x) for x, hi in zip(values, self._limits)]
        self._torque = np.array(self._torque_list)
        return self._torque.copy()

    def held_positions(self) -> np.ndarray:
        """The positions of the held joints now (m or rad, shape (len(held_joints),))."""
        return np.array([js[0] for js in pybullet.getJointStates(self._body, self._held, physicsClientId=self._client)]
                        if self._held else [])

    @property
    def applied_torque(self) -> np.ndarray:
        """The actuator torque held now (after saturation), N·m."""
        return self._torque.copy()

    def _read(self):
        if self._joint_states is None:
            self._joint_states = pybullet.getJointStates(self._body, self._joints,
                                                         physicsClientId=self._client)
        return self._joint_states

    def state(self) -> PlantState:
        """(q, q̇) now."""
        if self._state is None:
            joint_states = self._read()
            self._state = PlantState(
                q=np.array([js[0] for js in joint_states]),
                q_dot=np.array([js[1] for js in joint_states]),
            )
        return self._state

    def measured_state(self) -> PlantState:
        """(q_meas, q̇) now, as the sensors report them: q quantised by the encoder (exact
        without one; then the same arrays as `state()`), the true q̇."""
        state = self.state()
        if self.encoder_resolution == 0.0:
            return state
        return PlantState(q=quantised(state.q, self.encoder_resolution), q_dot=state.q_dot)

    def step(self, perturbation_torque=None) -> None:
        """Advance one physics step with τ + τ_p − Dq̇ (q̇ at the start of the step).

        The sum is formed on Python floats, the same IEEE operations in the same order as
        numpy's (τ − D q̇) + τ_p, so the result is bit for bit the array version's.
        """
        tau, damping = self._torque_list, self._damping
        q_dot = [js[1] for js in self._read()]
        if perturbation_torque is None:
            forces = [tau[i] - damping[i] * q_dot[i] for i in range(self.n_joints)]
        else:
            tau_p = perturbation_torque if type(perturbation_torque) is list else \
                np.asarray(perturbation_torque, dtype=float).tolist()
            if len(tau_p) != self.n_joints:
                raise ValueError(f"perturbation_torque: expected {self.n_joints} values, got {len(tau_p)}")
            forces = [(tau[i] - damping[i] * q_dot[i]) + tau_p[i] for i in range(self.n_joints)]
        pybullet.setJointMotorControlArray(
            self._body, self._joints, pybullet.TORQUE_CONTROL, forces=forces, physicsClientId=self._client,
        )
        pybullet.stepSimulation(physicsClientId=self._client)
        self._joint_states = None
        self._state = None
        self.step_count += 1
        self.time = self.step_count * self.time_step

    def link_transforms(self) -> LinkTransforms:
        """Every joint's link transform (parent → child, URDF link names) at the true q now, for
        /tf and /tf_static (fxtsmc_sim.link_poses; the body's tree read once). Reading them
        changes nothing the next step computes (PyBullet's forward kinematics from q)."""
        if self._link_tree is None:
            self._link_tree = link_tree(self._client, self._body)
        return link_transforms(self._client, self._body, self._link_tree)

    def close(self) -> None:
        if self._client is not None and pybullet.isConnected(physicsClientId=self._client):
            pybullet.disconnect(physicsClientId=self._client)
        self._client = None

    def __enter__(self) -> "PyBulletPlant":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
