"""URDF quirks where the plant meets them (`fxtsmc_robots.urdf_robot`): an inertia tensor PyBullet
rejects is refused naming the link and the inequality, or repaired by --repair-inertia into the
copy that the designer and the plant both load; mimic joints, prismatic joints inside the chain
and joints that move no mass are refused with the reason. PyBullet's own verdict on each tensor
is read back from the loaded body (it zeroes a tensor it rejects)."""

import re
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_robots.random_arms import random_arm
from fxtsmc_robots.urdf_model import sample_mass_matrices
from fxtsmc_robots.urdf_robot import UnusableUrdf, inertia_problem, repaired_inertia, robot_from_urdf


def chain(tensors, extra_joints=""):
    """base - link1 - link2 ..., revolute joints about y, one link per tensor (Ixx, Iyy, Izz)."""
    links = "".join(f'<link name="link{i}"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>'
                    f'<inertia ixx="{a}" ixy="0" ixz="0" iyy="{b}" iyz="0" izz="{c}"/></inertial></link>'
                    for i, (a, b, c) in enumerate(tensors, start=1))
    joints = "".join(f'<joint name="joint{i}" type="revolute"><parent link="{"base" if i == 1 else f"link{i - 1}"}"/>'
                     f'<child link="link{i}"/><origin xyz="0 0 0.2"/><axis xyz="0 1 0"/>'
                     f'<limit effort="50" lower="-2" upper="2" velocity="1"/></joint>'
                     for i in range(1, len(tensors) + 1))
    return (f'<?xml version="1.0"?><robot name="quirky"><link name="base"><inertial><mass value="1"/>'
            f'<inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>{links}{joints}'
            f'{extra_joints}</robot>')


def pybullet_inertia(urdf_path, link: int) -> tuple:
    cid = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(urdf_path), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=cid)
        return pybullet.getDynamicsInfo(body, link, physicsClientId=cid)[2]
    finally:
        pybullet.disconnect(physicsClientId=cid)


@pytest.mark.parametrize("tensor, accepted", [
    (np.diag([1.0, 1.0, 2.0]), True), (np.diag([0.0, 1.0, 1.0]), True), (np.diag([1.0, 1.0, 2.0001]), False),
    (np.diag([-1e-9, 1.0, 1.0]), False), (np.array([[1.0, 0.9, 0], [0.9, 1.0, 0], [0, 0, 1.0]]), False),
    (np.diag([1e-12, 1e-12, 1e-12]), True)])
def test_the_inertia_rule_is_pybullets(tmp_path, tensor, accepted):
    """inertia_problem says what PyBullet does with the tensor: zero it (rejected) or keep it."""
    text = chain([(1.0, 1.0, 1.0)]).replace('ixx="1.0" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"',
                                            f'ixx="{float(tensor[0, 0])!r}" ixy="{float(tensor[0, 1])!r}" ixz="0" '
                                            f'iyy="{float(tensor[1, 1])!r}" iyz="0" izz="{float(tensor[2, 2])!r}"')
    path = tmp_path / "one.urdf"
    path.write_text(text)
    kept = any(v != 0.0 for v in pybullet_inertia(path, 0))
    assert (inertia_problem(tensor) is None) == accepted == (kept or not np.any(tensor))


def test_a_rejected_tensor_is_refused_naming_the_link_and_the_inequality(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(chain([(0.01, 0.01, 0.01), (0.001, 0.001, 0.01)]))
    with pytest.raises(UnusableUrdf) as refused:
        robot_from_urdf(path)
    message = str(refused.value)
    assert message.startswith(f"{path}: link 'link2': inertia tensor PyBullet rejects and zeroes")
    assert "triangle inequality I1 + I2 ≥ I3: 0.002 < 0.01" in message and "--repair-inertia" in message


def test_repair_inertia_gives_the_designer_and_the_plant_the_same_repaired_model(tmp_path):
    path = tmp_path / "bad.urdf"
    path.write_text(chain([(0.01, 0.01, 0.01), (0.001, 0.001, 0.01)]))
    robot = robot_from_urdf(path, repair_inertia=True)
    assert robot.urdf_path != path and len(robot.inertia_repairs) == 1 and "link 'link2'" in robot.inertia_repairs[0]
    moments = pybullet_inertia(robot.urdf_path, 1)  # what the plant loads: kept, not zeroed
    assert sorted(moments) == pytest.approx([0.001, 1.001 * (0.01 - 0.001), 0.01], rel=1e-9)
    assert inertia_problem(np.diag(moments)) is None
    assert pybullet_inertia(path, 1) == (0.0, 0.0, 0.0)  # the original, as PyBullet zeroes it
    # the designer's model (urdf_model) reads the same copy: joint 2 (about y) sees link 2's repaired
    # Iyy plus m d² (1 kg at 0.1 m), at every q
    iyy = float(ElementTree.parse(robot.urdf_path).find("link[@name='link2']/inertial/inertia").get("iyy"))
    assert robot.urdf_path.read_text().count("inertia ") == 3
    assert sample_mass_matrices(robot, 5)[:, 1, 1] == pytest.approx(iyy + 0.1**2, rel=1e-9)


def test_repaired_inertia_keeps_the_principal_axes():
    tensor = np.array([[1.0, 0.95, 0.0], [0.95, 1.0, 0.0], [0.0, 0.0, 1.0]])  # principal 0.05, 1, 1.95
    fixed = repaired_inertia(tensor)
    moments, axes = np.linalg.eigh(fixed)
    assert inertia_problem(fixed) is None
    assert moments.tolist() == pytest.approx([1.001 * 0.95, 1.0, 1.95])
    original_axes = np.linalg.eigh(tensor)[1]
    assert abs(abs(float(original_axes[:, 2] @ axes[:, 2])) - 1.0) < 1e-9  # the largest moment's axis kept


def test_mimic_prismatic_inside_the_chain_and_massless_joints_are_refused(tmp_path):
    base = chain([(0.01, 0.01, 0.01), (0.01, 0.01, 0.01)])
    mimic = base.replace('<limit effort="50" lower="-2" upper="2" velocity="1"/></joint></robot>',
                         '<limit effort="50" lower="-2" upper="2" velocity="1"/><mimic joint="joint1"/></joint></robot>')
    slider = base.replace('<joint name="joint2" type="revolute">', '<joint name="joint2" type="prismatic">').replace(
        "</robot>", '<link name="link3"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" '
                    'iyz="0" izz="0.01"/></inertial></link><joint name="joint3" type="revolute"><parent link="link2"/>'
                    '<child link="link3"/><axis xyz="0 1 0"/><limit effort="5" lower="-1" upper="1" velocity="1"/>'
                    '</joint></robot>')
    massless = base.replace('<mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/>'
                            '</inertial></link><joint name="joint1"',
                            '<mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
                            '</inertial></link><joint name="joint1"')
    assert massless.count('<mass value="0"/>') == 1
    for text, expected in ((mimic, "joint 'joint2' mimics 'joint1'; PyBullet's loader ignores <mimic>"),
                           (slider, "prismatic joint 'joint2' lies between controlled joints (joint 'joint3'"),
                           (massless, "joint 'joint2' moves no mass")):
        path = tmp_path / "quirk.urdf"
        path.write_text(text)
        with pytest.raises(UnusableUrdf, match=re.escape(expected)):
            robot_from_urdf(path)


def test_the_population_has_rejected_tensors_and_repairs_them(tmp_path):
    """Some arms of the seeded population carry tensors PyBullet rejects; repaired, PyBullet keeps them."""
    arms = [random_arm(0, k) for k in range(10)]
    assert [arm.n_joints for arm in arms] == [random_arm(0, k).n_joints for k in range(10)]  # seeded
    bad = [arm for arm in arms if "rejected" in arm.inertia_kinds]
    assert bad and len(bad) < len(arms)
    arm = bad[0]
    path = tmp_path / f"{arm.name}.urdf"
    path.write_text(arm.urdf)
    with pytest.raises(UnusableUrdf, match="triangle inequality"):
        robot_from_urdf(path)
    robot = robot_from_urdf(path, repair_inertia=True)
    link = arm.inertia_kinds.index("rejected")
    assert any(v > 0 for v in pybullet_inertia(robot.urdf_path, link))
    assert pybullet_inertia(path, link) == (0.0, 0.0, 0.0)
    assert all(5.0 <= u <= 500.0 for a in arms for u in a.effort_limits)


def test_simulate_with_repair_inertia_runs_the_model_the_design_checked(tmp_path):
    """`fxtsmc design --repair-inertia --out` then `fxtsmc simulate --repair-inertia --params`: the
    same repaired model, so the same floats; without the flag, simulate refuses the URDF."""
    import json
    import subprocess
    import sys

    arm = random_arm(0, 11)  # 2 joints, link 2's tensor rejected
    urdf, out = tmp_path / f"{arm.name}.urdf", tmp_path / "gains.yaml"
    urdf.write_text(arm.urdf)

    def fxtsmc(*argv):
        return subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", *argv], capture_output=True, text=True,
                              timeout=300)

    designed = fxtsmc("design", "--urdf", str(urdf), "--repair-inertia", "--runs", "0", "--json", "--out", str(out))
    assert designed.returncode == 0, designed.stderr
    design = json.loads(designed.stdout)
    assert len(design["inertia_repairs"]) == 1 and design["verdict"] == "checked"
    refused = fxtsmc("simulate", "--urdf", str(urdf), "--params", str(out))
    assert refused.returncode == 2 and "link 'link2': inertia tensor PyBullet rejects" in refused.stderr
    simulated = fxtsmc("simulate", "--urdf", str(urdf), "--params", str(out), "--repair-inertia", "--json",
                       "--settling-tolerance", f"{design['tolerance_rad']:.1e}")
    assert simulated.returncode == 0, simulated.stderr
    result = json.loads(simulated.stdout)
    assert result["rmse_position_rad"] == design["check"]["scenario"]["rmse_position_rad"]
    assert result["settling_time_s"] == design["check"]["scenario"]["settling_time_s"]
