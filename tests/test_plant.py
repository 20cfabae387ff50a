"""The PyBullet plant core: torque control, limits, damping, determinism, bad input."""

import os

import numpy as np
import pybullet_data
import pytest

from fxtsmc_robots.urdf_robot import robot_from_urdf
from fxtsmc_sim.plant import PyBulletPlant
from fxtsmc_robots.arm3 import ARM3, Arm3Model
from fxtsmc_robots.robots import ARM3_ROBOT

RATE_HZ = 10_000.0


@pytest.fixture
def plant():
    with PyBulletPlant(
        urdf_path=ARM3_ROBOT.urdf_path, joint_names=ARM3_ROBOT.joint_names, physics_rate_hz=RATE_HZ,
        damping=ARM3_ROBOT.damping,
    ) as p:
        yield p


def test_effort_limits_come_from_the_urdf(plant):
    np.testing.assert_array_equal(plant.effort_limits, ARM3.effort_limits)


def test_torque_is_saturated_and_held(plant):
    applied = plant.set_torque([1e4, -1e4, 10.0])
    np.testing.assert_array_equal(applied, [1000.0, -800.0, 10.0])  # URDF limits
    plant.step()
    plant.step()
    np.testing.assert_array_equal(plant.applied_torque, applied)  # zero-order hold


def test_one_step_follows_the_analytic_forward_dynamics(plant):
    # Semi-implicit Euler: q̇⁺ = q̇ + h q̈(q, q̇, τ + τ_p − Dq̇), q⁺ = q + h q̇⁺.
    model = Arm3Model()
    q0, qd0 = np.array([0.3, -0.4, 1.1]), np.array([0.5, -1.0, 2.0])
    tau, tau_p = np.array([20.0, -30.0, 5.0]), np.array([1.0, 0.5, -0.2])
    plant.reset(q0, qd0)
    plant.set_torque(tau)
    plant.step(tau_p)
    h = 1.0 / RATE_HZ
    q_ddot = model.forward_dynamics(q0, qd0, tau + tau_p)  # forward_dynamics includes D
    expected_qd = qd0 + h * q_ddot
    state = plant.state()
    np.testing.assert_allclose(state.q_dot, expected_qd, rtol=0, atol=1e-10)  # analytic vs PyBullet ≈ 1e-15 relative
    np.testing.assert_allclose(state.q, q0 + h * expected_qd, rtol=0, atol=1e-12)


def test_damping_slows_a_free_joint(plant):
    # README "Our robot": D = diag(0.5, 0.4, 0.2) N·m·s/rad; "Reference, perturbation,
    # scenarios": the plant adds −Dq̇ explicitly at each step (semi-implicit Euler). Arm pointing
    # up, only joint 1 spinning: g(q) = 0 and ∂H11/∂q2 = ∂H11/∂q3 = 0 there, so nothing else
    # moves and each step is q̇1⁺ = q̇1 − h D11 q̇1 / H11(q), H11 from the analytic model.
    model = Arm3Model()
    plant.reset([0.0, np.pi / 2, 0.0], [2.0, 0.0, 0.0])
    h, d11 = plant.time_step, ARM3.damping[0]
    measured, predicted = [], []
    for _ in range(1000):  # 0.1 s
        before = plant.state()
        plant.step()
        after = plant.state()
        measured.append((after.q_dot[0] - before.q_dot[0]) / h)
        predicted.append(-d11 * before.q_dot[0] / model.mass_matrix(before.q)[0, 0])
    # The deceleration is −D11 q̇1/H11 at every step, to 1e-6 (a D off by 1 % fails by 10⁴ times).
    np.testing.assert_allclose(measured, predicted, rtol=1e-6)
    h11 = model.mass_matrix([0.0, np.pi / 2, 0.0])[0, 0]
    assert plant.state().q_dot[0] == pytest.approx(2.0 * (1 - h * d11 / h11) ** 1000, rel=1e-6)
    assert np.max(np.abs(plant.state().q_dot[1:])) < 1e-9  # joints 2 and 3 stay still


def test_same_inputs_give_bitwise_same_states():
    def run():
        with PyBulletPlant(urdf_path=ARM3_ROBOT.urdf_path, joint_names=ARM3_ROBOT.joint_names,
                           physics_rate_hz=RATE_HZ, damping=ARM3_ROBOT.damping) as p:
            p.reset([0.1, 0.2, 0.3], [0.0, 0.0, 0.0])
            for k in range(500):
                p.set_torque([np.sin(k), 10 * np.cos(k), 1.0])
                p.step([0.1, 0.0, -0.1])
            return p.state()
    a, b = run(), run()
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.q_dot, b.q_dot)


@pytest.mark.parametrize("bad", [[np.nan, 0.0, 0.0], [0.0, 0.0], [[1.0, 2.0, 3.0]], [np.inf, 0, 0]])
def test_bad_torque_is_refused_and_the_held_one_kept(plant, bad):
    plant.set_torque([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="tau"):
        plant.set_torque(bad)
    np.testing.assert_array_equal(plant.applied_torque, [1.0, 2.0, 3.0])


def test_bad_construction_is_refused():
    with pytest.raises(ValueError, match="not in"):
        PyBulletPlant(urdf_path=ARM3_ROBOT.urdf_path, joint_names=("joint1", "elbow"),
                      physics_rate_hz=RATE_HZ, damping=[0.0, 0.0])
    with pytest.raises(ValueError, match="physics_rate_hz"):
        PyBulletPlant(urdf_path=ARM3_ROBOT.urdf_path, joint_names=ARM3_ROBOT.joint_names,
                      physics_rate_hz=0.0, damping=ARM3_ROBOT.damping)


def test_the_panda_steps_with_its_fingers_held():
    # pybullet_data's Franka Panda as robot_from_urdf reads it: panda_joint1..7 controlled, the two
    # prismatic fingers held. Zero torque for 1 s at 10 kHz from a pose that tilts the hand (joint 2
    # at 1.2 rad, joint 6 at 1.5 rad), so gravity pulls the fingers along their axes: PyBullet's
    # default velocity motor lets finger 1 drift 2.3e-6 m in that second, the plant's lock 1.9e-9 m.
    panda = robot_from_urdf(os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf"))
    with PyBulletPlant(urdf_path=panda.urdf_path, joint_names=panda.joint_names, physics_rate_hz=RATE_HZ,
                       damping=panda.damping, held_joints=panda.held_joints) as p:
        np.testing.assert_array_equal(p.effort_limits, panda.effort_limits)
        q0 = np.array([0.0, 1.2, 0.0, -1.0, 0.0, 1.5, 0.0])
        for _ in range(2):  # a reset puts the fingers back too
            p.reset(q0, np.zeros(7))
            p.set_torque(np.zeros(7))
            for _ in range(10_000):
                p.step()
                assert np.max(np.abs(p.held_positions())) < 1e-8
            assert np.max(np.abs(p.state().q - q0)) > 0.1  # the arm itself falls under gravity


def test_a_joint_cannot_be_both_controlled_and_held():
    with pytest.raises(ValueError, match=r"\['joint3'\] cannot be both controlled and held"):
        PyBulletPlant(urdf_path=ARM3_ROBOT.urdf_path, joint_names=ARM3_ROBOT.joint_names,
                      physics_rate_hz=RATE_HZ, damping=ARM3_ROBOT.damping, held_joints=("joint3",))
