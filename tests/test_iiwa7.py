"""The 7-DOF KUKA iiwa of pybullet_data: its spec against the URDF, its gains against Theorem 1,
a short in-process run, and a short lockstep bring-up through real processes that records the
same floats as the in-process loop."""

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
import pybullet as p
import pytest
import yaml
from helpers.domains import fresh_domain_id

from fxtsmc_controller import theory
from fxtsmc_controller.gains import Gains, theorem_violations
from fxtsmc_controller.parameters import SPECS, gains_from_parameters
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_robots import iiwa7
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_sim.reference import harmonic_clashes
from fxtsmc_robots.robots import IIWA7_ROBOT, ROBOTS
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_robots.urdf_model import sample_urdf_property_bounds, urdf_joint_facts
from helpers.cli import FXTSMC

CONFIG_DIR = Path(__file__).resolve().parents[1] / "config"
IIWA7 = get_scenario("iiwa7")


def test_the_spec_is_what_pybullet_parses_from_the_urdf():
    facts = urdf_joint_facts(IIWA7_ROBOT.urdf_path, IIWA7_ROBOT.joint_names)
    assert IIWA7_ROBOT.urdf_path.is_file() and IIWA7_ROBOT.n_joints == 7
    assert facts.joint_types == (p.JOINT_REVOLUTE,) * 7
    # PyBullet parses the URDF's decimal strings into doubles: exact.
    assert facts.effort_limits.tolist() == list(IIWA7_ROBOT.effort_limits) == [300.0] * 7
    assert facts.velocity_limits.tolist() == list(iiwa7.IIWA7_VELOCITY_LIMITS)
    assert facts.damping.tolist() == list(IIWA7_ROBOT.damping)  # <dynamics damping> is our D
    assert [tuple(x) for x in zip(facts.lower, facts.upper)] == list(IIWA7_ROBOT.position_limits)


def test_the_plant_loads_the_iiwa_with_the_urdf_limits():
    from fxtsmc_sim.plant import PyBulletPlant

    with PyBulletPlant(urdf_path=IIWA7_ROBOT.urdf_path, joint_names=IIWA7_ROBOT.joint_names,
                       physics_rate_hz=1000.0, damping=IIWA7_ROBOT.damping) as plant:
        assert plant.effort_limits.tolist() == list(IIWA7_ROBOT.effort_limits)
        plant.reset(IIWA7.q0, IIWA7.q_dot0)
        np.testing.assert_array_equal(plant.state().q, IIWA7.q0)


def test_sampled_bounds_of_h_are_seeded_and_bracket_h_at_the_start():
    a = sample_urdf_property_bounds(IIWA7_ROBOT, n_samples=300, seed=3)
    b = sample_urdf_property_bounds(IIWA7_ROBOT, n_samples=300, seed=3)
    assert a == b
    assert 0.0 < a.lambda_h < a.lambda_H and a.k_c > 0.0 and a.k_g > 0.0
    # H(q0) itself lies within the sampled eigenvalue range (up to what 300 samples miss): the
    # light wrist (H_77 ≈ 0.001 kg·m², the link-7 inertia) bounds λ_h from above.
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(IIWA7_ROBOT.urdf_path), useFixedBase=True,
                          flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        h_q0 = np.array(p.calculateMassMatrix(body, IIWA7.q0.tolist(), physicsClientId=cid))
        eig = np.linalg.eigvalsh(h_q0)
    finally:
        p.disconnect(cid)
    assert a.lambda_h <= 1.1 * eig[0] and eig[-1] <= 1.5 * a.lambda_H
    assert a.lambda_h < 0.0011  # link 7: izz = 0.001 kg·m², centre of mass on its axis


def test_the_scenario_has_the_papers_form_within_joint_limits():
    reference = IIWA7.reference
    assert reference.amplitude.shape == (7, 6) and harmonic_clashes(reference.frequency) == []
    np.testing.assert_allclose(np.degrees(IIWA7.initial_error), [-10, 10, 10, -10, 10, -10, 10],
                               atol=1e-12)
    lower, upper = np.array(IIWA7_ROBOT.position_limits).T
    t = np.linspace(0.0, IIWA7.duration_s, 2001)
    q_d = np.array([reference.sample(x).q_d for x in t])
    margin = np.radians(45.0)  # every q_d and q(0) well inside the joint limits (measured ≥ 47.6°)
    assert np.all(q_d > lower + margin) and np.all(q_d < upper - margin)
    assert np.all(IIWA7.q0 > lower + margin) and np.all(IIWA7.q0 < upper - margin)
    # Perturbation of the paper's form, small enough for (17): λ_min(K_s) μ_s > δ.
    gains = controller_config("iiwa7").gains
    assert IIWA7.perturbation.amplitude.size == 7
    assert gains.k_s.min() * theory.mu_s(gains.lambda_s) > IIWA7.perturbation.bound


def test_every_robot_has_a_controller_config_that_meets_theorem_1():
    for name, robot in ROBOTS.items():
        config = controller_config(name)
        assert config.joints == robot.joint_names and config.gains.n_joints == robot.n_joints
        assert theorem_violations(config.gains) == (), name
        # The controller never asks for more than the actuators give.
        assert np.all(np.array(config.torque_limit) <= np.array(robot.effort_limits)), name
    assert controller_config("arm3").gains == Gains()  # the paper's


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_the_params_file_is_one_the_controller_node_takes(robot):
    """config/<file> (the controller's --params-file, fxtsmc_robots' file that the in-process
    loop reads too) sets only parameters of the node's table, floats as floats, and its gains
    pass the node's own check to the configuration's."""
    config = controller_config(robot)
    assert (CONFIG_DIR / config.params_file.name).read_text() == config.params_file.read_text()  # installed copy
    parameters = yaml.safe_load(config.params_file.read_text())["fxtsmc_controller"]["ros__parameters"]
    assert set(parameters) <= set(SPECS)
    assert all(isinstance(v, float) for k, vs in parameters.items() if isinstance(vs, list) and k != "joints"
               for v in vs)
    assert gains_from_parameters(Gains.uniform(len(config.joints)), parameters) == config.gains


def test_a_short_run_converges_with_bounded_torques():
    tape = run_closed_loop(scenario=IIWA7, control_rate_hz=1000.0, physics_rate_hz=10000.0, duration_s=1.0)
    config = controller_config("iiwa7")
    assert np.all(np.isfinite(tape.q)) and np.all(np.isfinite(tape.tau))
    assert np.all(np.abs(tape.tau) <= np.array(config.torque_limit))  # the controller's saturation
    assert np.abs(tape.e[0]) == pytest.approx(np.full(7, math.radians(10.0)))
    lower, upper = np.array(IIWA7_ROBOT.position_limits).T
    assert np.all(tape.q > lower) and np.all(tape.q < upper)  # the transient stays inside the limits
    # From 10° (0.17 rad) on every joint to below 1e-3 rad over the last 0.1 s (measured 0.8 s
    # to settle), and the wrist no faster than 10 rad/s there, its URDF velocity limit.
    last = tape.t >= 0.9
    assert np.max(np.abs(tape.e[last])) < 1e-3
    assert np.max(np.abs(tape.q_dot[last])) < 10.0


def test_a_short_lockstep_bringup_records_the_in_process_floats(tmp_path):
    """fxtsmc bringup's graph (plant, trajectory, controller processes; params file
    config/iiwa7.yaml) for 0.3 s at 1 kHz control, 10 kHz physics: the recorded joint states
    and the controller's τ, s, k equal run_closed_loop's as floats."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_bag.storage import open_bag
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    duration, control, physics = 0.3, 1000.0, 10000.0
    bag = tmp_path / "iiwa7"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    plan = BringupPlan(scenario="iiwa7", mode="lockstep", duration_s=duration, control_rate_hz=control,
                       physics_rate_hz=physics, bag_dir=bag)
    run = run_bringup(plan, env=env)
    result = run.facts
    assert run.outcome is Outcome.DONE, result.get("error")
    assert result["steps"] == 300 and result["bad_joint_states"] == 0 and result["bad_references"] == 0
    tape = run_closed_loop(scenario=IIWA7, control_rate_hz=control, physics_rate_hz=physics,
                           duration_s=duration)
    recorded = open_bag(str(bag))
    states = [deserialize_message(m.data, JointState) for m in recorded.messages(["/joint_states"])]
    diagnostics = [fx.decode_blocks(deserialize_message(m.data, Float64MultiArray))
                   for m in recorded.messages(["/fxtsmc_controller/diagnostics"])]
    # States 0..300 and an answer to each; the answer to the horizon state (never applied) may
    # reach the recorder after the bring-up has stopped it, so it is not required.
    assert len(states) == 301 and len(diagnostics) in (300, 301)
    assert tuple(states[0].name) == IIWA7_ROBOT.joint_names
    np.testing.assert_array_equal([s.position for s in states[:300]], tape.q)
    np.testing.assert_array_equal([s.velocity for s in states[:300]], tape.q_dot)
    np.testing.assert_array_equal([d["tau"] for d in diagnostics[:300]], tape.tau)
    np.testing.assert_array_equal([d["s"] for d in diagnostics[:300]], tape.s)
    np.testing.assert_array_equal([d["k"][0] for d in diagnostics[:300]], tape.k)
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    k_s = parameters["fxtsmc_controller"]["ros__parameters"]["k_s"]
    assert k_s == controller_config("iiwa7").gains.k_s.tolist()


def test_the_pybullet_bounds_agree_with_arm3s_analytic_model():
    """The same sampling through PyBullet (H from calculateMassMatrix, C by polarisation of the
    inverse dynamics) on arm3, whose H, C, g are known in closed form: the same draws, the same
    bounds up to round-off (the analytic model agrees with PyBullet to ~1e-15, tests/test_robot.py)."""
    from fxtsmc_robots.arm3 import ARM3, Arm3Model, sample_property_bounds
    from fxtsmc_robots.robots import ARM3_ROBOT

    through_pybullet = sample_urdf_property_bounds(ARM3_ROBOT, n_samples=500, seed=1)
    analytic = sample_property_bounds(Arm3Model(ARM3), n_samples=500, seed=1)
    for name in ("lambda_h", "lambda_H", "k_c", "k_g"):
        assert getattr(through_pybullet, name) == pytest.approx(getattr(analytic, name), rel=1e-9), name


def test_fxtsmc_robot_prints_the_iiwa_and_its_bounds():
    import json
    import subprocess

    command = [*FXTSMC, "robot", "--robot", "iiwa7", "--samples", "50",
               "--json"]
    out = subprocess.run(command, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    assert result["parameters"]["joint_names"] == list(IIWA7_ROBOT.joint_names)
    assert result["bounds"] == dataclasses.asdict(sample_urdf_property_bounds(IIWA7_ROBOT, n_samples=50))
