"""Any URDF through the ROS graph (issue 18, item 1), on pybullet_data's Franka Panda, through
real processes and real DDS (localhost, a domain of their own):

- the lockstep graph of a URDF robot (the plant and trajectory nodes given `urdf`, the
  controller only its params file) records the in-process loop's floats, bit for bit;
- the plant started with the URDF's text as `robot_description` (as ROS passes a robot) is the
  plant started with the file: the same joints, the same state 0, `scenario` reading the
  robot's name;
- refusals at start-up, one line and exit 2: both sources, a scenario beside a URDF, an
  unusable URDF (naming the file), a comparison law on joints without an analytic model.
"""

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
import yaml
from rcl_interfaces.srv import GetParameters
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from helpers.domains import fresh_domain_id
from helpers.waiting import spin_until
from fxtsmc_msgs_py import interface as fx
from fxtsmc_sim.robot_source import scenario_of
from fxtsmc_studies.closed_loop import run_closed_loop

PANDA_URDF = Path(pybullet_data.getDataPath()) / "franka_panda" / "panda.urdf"
PANDA_GAINS = Path(__file__).with_name("panda_test_gains.yaml")  # equality needs no good gains
PANDA = scenario_of(urdf=PANDA_URDF, params_file=PANDA_GAINS)
PANDA_JOINTS = tuple(f"panda_joint{i}" for i in range(1, 8))  # the arm's revolute joints, in URDF order
DEADLINE_S = 120.0  # wall, bounds one wait for a failure only; a healthy one takes seconds


def test_the_lockstep_graph_of_a_urdf_robot_records_the_in_process_floats(tmp_path):
    """`fxtsmc bringup`'s graph, a process per node, for 0.3 s at 1 kHz control and physics:
    the recorded joint states and the controller's τ, s, k equal run_closed_loop's as floats
    (the same operations in the same order, as for arm3 and iiwa7), the joint names are the
    URDF's, and the bag's parameters say which robot ran and from which file."""
    from rclpy.serialization import deserialize_message

    from fxtsmc_bag.storage import open_bag
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    duration, rate = 0.3, 1000.0
    bag = tmp_path / "panda"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    plan = BringupPlan(scenario=PANDA.name, mode="lockstep", duration_s=duration, control_rate_hz=rate,
                       physics_rate_hz=rate, bag_dir=bag, composed=False, urdf=PANDA_URDF, params_file=PANDA_GAINS)
    run = run_bringup(plan, env=env)
    result = run.facts
    assert run.outcome is Outcome.DONE, result.get("error")
    assert result["steps"] == 300 and result["bad_joint_states"] == 0 and result["bad_references"] == 0
    assert (result["robot"], result["urdf"], result["params_file"]) == ("panda", str(PANDA_URDF), str(PANDA_GAINS))
    tape = run_closed_loop(scenario=PANDA, control_rate_hz=rate, physics_rate_hz=rate, duration_s=duration)
    recorded = open_bag(str(bag))
    states = [deserialize_message(m.data, JointState) for m in recorded.messages(["/joint_states"])]
    diagnostics = [fx.decode_blocks(deserialize_message(m.data, Float64MultiArray))
                   for m in recorded.messages(["/fxtsmc_controller/diagnostics"])]
    # States 0..300 and an answer to each (the answer to the horizon state may come too late).
    assert len(states) == 301 and len(diagnostics) in (300, 301)
    assert all(tuple(s.name) == PANDA_JOINTS for s in states)  # the fingers are held, not controlled
    np.testing.assert_array_equal([s.position for s in states[:300]], tape.q)
    np.testing.assert_array_equal([s.velocity for s in states[:300]], tape.q_dot)
    np.testing.assert_array_equal([d["tau"] for d in diagnostics[:300]], tape.tau)
    np.testing.assert_array_equal([d["s"] for d in diagnostics[:300]], tape.s)
    np.testing.assert_array_equal([d["k"][0] for d in diagnostics[:300]], tape.k)
    assert np.abs(tape.e).max() > 0.1  # the run starts 10° off (scenario_from_urdf): the floats are not all at rest
    parameters = yaml.safe_load((bag / "parameters.yaml").read_text())
    for node in ("fxtsmc_plant", "fxtsmc_trajectory"):
        values = parameters[node]["ros__parameters"]
        assert (values["scenario"], values["urdf"]) == ("panda", str(PANDA_URDF)), node
    controller = parameters["fxtsmc_controller"]["ros__parameters"]
    gains_file = yaml.safe_load(PANDA_GAINS.read_text())["fxtsmc_controller"]["ros__parameters"]
    assert controller["joints"] == list(PANDA_JOINTS) and controller["k_s"] == gains_file["k_s"]


def _plant_state_0(node, executor, env: dict, cwd: Path, log: Path, *ros_args: str):
    """Start the plant node with `ros_args` in `cwd` (its output into `log`); (joint names and
    positions of its state 0, its `scenario` parameter); the plant stopped."""
    states = []
    subscription = node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, states.append, fx.STREAM_QOS)
    commands = node.create_publisher(Float64MultiArray, fx.TOPIC_COMMANDS, fx.STREAM_QOS)  # the plant waits for one
    client = node.create_client(GetParameters, "/fxtsmc_plant/get_parameters")
    with open(log, "wb") as output:  # the child keeps its own descriptor
        plant = subprocess.Popen([*PLANT, "--ros-args", *ros_args], env=env, cwd=cwd, stdout=output,
                                 stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert spin_until(executor, lambda: states or plant.poll() is not None, DEADLINE_S), "no state 0"
        assert plant.poll() is None, f"the plant exited with {plant.returncode}"
        assert client.wait_for_service(timeout_sec=DEADLINE_S)
        future = client.call_async(GetParameters.Request(names=["scenario"]))
        assert spin_until(executor, future.done, DEADLINE_S)
        scenario = future.result().values[0].string_value
    finally:
        os.killpg(plant.pid, signal.SIGINT)
        plant.wait(timeout=30)
        node.destroy_subscription(subscription)
        node.destroy_publisher(commands)
        node.destroy_client(client)
    return tuple(states[0].name), list(states[0].position), scenario


PLANT = ["ros2", "run", "fxtsmc_sim", "plant"]


def test_the_plant_takes_the_urdf_text_as_robot_description_as_it_takes_the_file(probe, ros_env, tmp_path):
    """robot_description is the URDF's XML text, as a launch file passes `robot_description` (a
    params file written for it); its relative meshes resolve from the working directory, here
    the Panda's folder. The plant comes up as with `urdf`: the URDF's joints, scenario_from_urdf's
    q(0), and `scenario` reading the robot's name."""
    node, executor = probe
    params = tmp_path / "robot_description.yaml"
    params.write_text(yaml.safe_dump({"fxtsmc_plant": {"ros__parameters": {
        "robot_description": PANDA_URDF.read_text(), "min_subscribers": 1}}}))
    from_text = _plant_state_0(node, executor, ros_env, PANDA_URDF.parent, tmp_path / "from_text.log",
                               "--params-file", str(params))
    # On the command line (`-p robot_description:="$(cat FILE)"`) rcl reads the text as YAML, which
    # folds it into one line; robot_from_urdf's copy puts an element on each line again for PyBullet.
    # Here from another folder (the README's command, from the repository root), the meshes' folder
    # given as robot_description_root.
    from_argument = _plant_state_0(node, executor, ros_env, tmp_path, tmp_path / "from_argument.log",
                                   "-p", f"robot_description:={PANDA_URDF.read_text()}",
                                   "-p", f"robot_description_root:={PANDA_URDF.parent}", "-p", "min_subscribers:=1")
    from_file = _plant_state_0(node, executor, ros_env, tmp_path, tmp_path / "from_file.log",
                               "-p", f"urdf:={PANDA_URDF}", "-p", "min_subscribers:=1")
    assert from_text == from_file and from_argument == from_file
    names, position, scenario = from_file
    assert names == PANDA_JOINTS and scenario == "panda"
    assert position == PANDA.q0.tolist()  # PyBullet's reset to q(0), read back


def _bad_urdf(tmp_path: Path) -> Path:
    path = tmp_path / "broken.urdf"
    path.write_text("<robot name='broken'><joint")  # does not parse
    return path


@pytest.mark.parametrize("executable, parameters, line", [
    ("plant", [f"urdf:={PANDA_URDF}", "robot_description:=<robot/>"],
     "fxtsmc_plant: parameter refused: urdf, robot_description: give the robot one way, a file or its XML text, "
     "not both"),
    ("plant", [f"urdf:={PANDA_URDF}", "scenario:=paper68"],
     "fxtsmc_plant: parameter refused: scenario: 'paper68' conflicts with urdf, whose robot 'panda' has its own "
     "scenario"),
    ("trajectory", [f"urdf:={PANDA_URDF}", "scenario:=iiwa7"],
     "fxtsmc_trajectory: parameter refused: scenario: 'iiwa7' conflicts with urdf"),
    ("plant", ["urdf:=/no/such/panda.urdf"],
     "fxtsmc_plant: parameter refused: urdf: /no/such/panda.urdf: no such file"),
    ("plant", ["urdf:=BROKEN"], "fxtsmc_plant: parameter refused: urdf: BROKEN: does not parse as XML"),
    ("trajectory", ["urdf:=BROKEN"], "fxtsmc_trajectory: parameter refused: urdf: BROKEN: does not parse as XML"),
    ("plant", ["robot_description:=<robot name='empty'/>"],
     "fxtsmc_plant: parameter refused: robot_description: no movable joint to control"),
    ("plant", ["robot_description:=PANDA_TEXT"],  # run in tmp_path: no meshes/ there
     "fxtsmc_plant: parameter refused: robot_description: mesh 'package://meshes/collision/link0.obj' does not "
     "resolve (looked for TMP/meshes/collision/link0.obj; no package 'meshes' in the ament index); give "
     "robot_description_root, the folder its meshes are relative to"),
    ("trajectory", ["robot_description:=PANDA_TEXT", "robot_description_root:=/no/such/folder"],
     "fxtsmc_trajectory: parameter refused: robot_description_root: /no/such/folder: no such folder"),
])
def test_a_urdf_the_nodes_cannot_use_is_one_line_and_exit_2(ros_env, tmp_path, executable, parameters, line):
    broken = str(_bad_urdf(tmp_path))
    argv = ["ros2", "run", "fxtsmc_sim", executable, "--ros-args"]
    for parameter in parameters:
        argv += ["-p", parameter.replace("BROKEN", broken).replace("PANDA_TEXT", PANDA_URDF.read_text())]
    run = subprocess.run(argv, env=ros_env, cwd=tmp_path, capture_output=True, text=True, timeout=DEADLINE_S)
    assert run.returncode == 2, run.stderr
    line = line.replace("BROKEN", broken).replace("TMP", str(tmp_path))
    assert len(run.stderr.splitlines()) == 1 and run.stderr.startswith(line), run.stderr


def test_the_controller_refuses_a_comparison_law_on_joints_without_a_model(ros_env):
    """The controller is model-free: the Panda's params file loads (the graph test runs it with
    the paper's law), but a comparison law needs an analytic model these joints lack."""
    run = subprocess.run(["ros2", "run", "fxtsmc_controller", "controller", "--ros-args", "--params-file",
                          str(PANDA_GAINS), "-p", "law:=computed_torque"],
                         env=ros_env, capture_output=True, text=True, timeout=DEADLINE_S)
    assert run.returncode == 2, run.stderr
    assert len(run.stderr.splitlines()) == 1, run.stderr
    assert run.stderr.startswith("fxtsmc_controller: parameter refused: law: computed_torque needs the robot's "
                                 "exact model"), run.stderr
    assert "robot with joints ['panda_joint1'" in run.stderr and "it runs on arm3" in run.stderr
