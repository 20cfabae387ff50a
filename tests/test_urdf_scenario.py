"""A scenario from any robot row (`fxtsmc_sim.scenarios.scenario_from_urdf`): on the Franka Panda
of pybullet_data every q_d stays inside its limits with the margin, e(0) is the paper's size and
δ is the stated fraction of the effort limits; a joint too narrow for it is refused by name."""

import math
import os

import numpy as np
import pybullet_data
import pytest

from fxtsmc_robots.urdf_robot import robot_from_urdf
from fxtsmc_sim.scenarios import (URDF_INITIAL_ERROR_RAD, URDF_LIMIT_MARGIN_RAD, URDF_PERTURBATION_FRACTION,
                                  scenario_from_urdf)

PANDA_URDF = os.path.join(pybullet_data.getDataPath(), "franka_panda/panda.urdf")


def tiny_urdf(limit: str, kind: str = "revolute") -> str:
    return ('<?xml version="1.0"?><robot name="tiny"><link name="base"/><link name="l1"><inertial>'
            '<mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
            f'<joint name="j1" type="{kind}"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
            f'{limit}</joint></robot>')


def test_the_panda_scenario_keeps_every_reference_inside_its_limits():
    panda = robot_from_urdf(PANDA_URDF)
    scenario = scenario_from_urdf(panda)
    lower, upper = np.array(panda.position_limits).T
    q_d = np.array([scenario.reference.sample(t).q_d for t in np.arange(0.0, 60.0, 0.01)])
    assert np.all(q_d.min(axis=0) >= lower + URDF_LIMIT_MARGIN_RAD)
    assert np.all(q_d.max(axis=0) <= upper - URDF_LIMIT_MARGIN_RAD)
    assert np.all((scenario.q0 >= lower + URDF_LIMIT_MARGIN_RAD) & (scenario.q0 <= upper - URDF_LIMIT_MARGIN_RAD))
    np.testing.assert_allclose(np.abs(scenario.initial_error), URDF_INITIAL_ERROR_RAD)
    np.testing.assert_allclose(scenario.reference.offset, (lower + upper) / 2)  # q_d(0) mid-range
    assert scenario.perturbation.bound == pytest.approx(
        URDF_PERTURBATION_FRACTION * np.linalg.norm(panda.effort_limits))
    assert scenario.robot is panda and scenario.name == "panda" and not scenario.q_dot0.any()
    assert scenario_from_urdf(panda).perturbation.torque(1.3).tolist() == scenario.perturbation.torque(1.3).tolist()


def test_a_joint_too_narrow_for_the_initial_error_is_refused_by_name():
    narrow = robot_from_urdf(tiny_urdf('<limit effort="5" lower="-0.4" upper="0.4" velocity="1"/>'))
    with pytest.raises(ValueError, match=r"tiny: joint 'j1' spans \[-0.4, 0.4\] rad, too narrow"):
        scenario_from_urdf(narrow)


def test_a_continuous_joint_is_centred_at_zero_with_the_full_amplitude():
    wheel = robot_from_urdf(tiny_urdf('<limit effort="5" velocity="1"/>', kind="continuous"))
    scenario = scenario_from_urdf(wheel)
    assert scenario.reference.offset.tolist() == [0.0]
    assert scenario.q0.tolist() == [-URDF_INITIAL_ERROR_RAD] and math.isfinite(scenario.perturbation.bound)
