"""What a viewer gets from the graph (issue 31): the plant's /robot_description, /tf_static and
/tf in a bring-up's bag, read with Foxglove's own libraries (tests/js); the transforms against
PyBullet's link poses of the recorded states; the Foxglove layout against the bag's schemas and
the diagnostics' block layout; our `ros2 bag play` offering the latched topics to a late viewer;
and the plant node alone for the iiwa7 and a URDF given as text.

The bag comes from a lockstep run of paper68 for DURATION_S at 1 kHz control and physics,
through run_bringup (as tests/test_bag_readers.py).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
import yaml
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from tf2_msgs.msg import TFMessage

from conftest import fresh_domain_id, spin_until, terminate
from helpers.foxglove import PANDA_URDF_PATH, decode_with_foxglove
from fxtsmc_bag.storage import open_bag
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import transforms as tf
from fxtsmc_msgs_py.foxglove_layout import foxglove_layout, layout_text
from fxtsmc_robots.arm3 import ARM3_URDF_PATH
from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH
from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_robots.urdf_robot import viewer_description
from fxtsmc_sim.link_poses import link_transforms, link_tree

REPOSITORY = Path(__file__).resolve().parents[1]
ARM3_LAYOUT = REPOSITORY / "config" / "foxglove" / "arm3.json"
DURATION_S = 0.5
CONTROL_RATE_HZ = 1000.0
TF_RATE_HZ = 100.0  # the plant's default tf_rate_hz
DEADLINE_S = 60.0
PLANT = [sys.executable, "-m", "fxtsmc_sim.plant_node"]
PLAY = [sys.executable, "-m", "fxtsmc_bag", "play"]
VIEWER_TOPICS = (tf.TOPIC_ROBOT_DESCRIPTION, tf.TOPIC_TF_STATIC, tf.TOPIC_TF)


@pytest.fixture(scope="module")
def bringup_bag(tmp_path_factory) -> Path:
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    bag = tmp_path_factory.mktemp("viewer") / "paper68"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=DURATION_S,
                       control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=CONTROL_RATE_HZ, bag_dir=bag)
    run = run_bringup(plan, env=env)
    assert run.outcome is Outcome.DONE, run.facts.get("error")
    return bag


@pytest.fixture(scope="module")
def decoded(bringup_bag) -> dict[str, list]:
    """topic -> [message as Foxglove decodes it] of the viewer topics."""
    (path,) = bringup_bag.glob("*.mcap")
    result = decode_with_foxglove(path, *VIEWER_TOPICS)
    sizes = {message.topic: len(message.data) for message in open_bag(str(bringup_bag)).messages(VIEWER_TOPICS)}
    by_topic = defaultdict(list)
    for message in result["messages"]:
        if message["topic"] == tf.TOPIC_ROBOT_DESCRIPTION:
            # Fast DDS sends a payload in whole 4-byte words: a string's message ends with up to 3
            # zero bytes past its last field (as robot_state_publisher's does), which Foxglove flags
            # and skips; the text is checked whole below
            text_end = 4 + 4 + len(message["message"]["data"].encode()) + 1
            assert message["trailingBytes"] is (sizes[tf.TOPIC_ROBOT_DESCRIPTION] != text_end)
            assert 0 <= sizes[tf.TOPIC_ROBOT_DESCRIPTION] - text_end <= 3
        else:
            assert message["trailingBytes"] is False, message["topic"]
        by_topic[message["topic"]].append(message["message"])
    return dict(by_topic)


def _pose(transform: dict) -> tuple[str, str, np.ndarray, np.ndarray, int]:
    t = transform["transform"]
    stamp = transform["header"]["stamp"]
    return (transform["header"]["frame_id"], transform["child_frame_id"],
            np.array([t["translation"][a] for a in "xyz"]), np.array([t["rotation"][a] for a in "xyzw"]),
            int(stamp["sec"]) * 1_000_000_000 + int(stamp["nanosec"]))


def test_foxglove_decodes_the_robot_and_its_transforms(decoded):
    assert decoded[tf.TOPIC_ROBOT_DESCRIPTION] == [{"data": viewer_description(ARM3_URDF_PATH)}]
    assert len(decoded[tf.TOPIC_TF_STATIC]) == 1  # arm3 has no fixed joint: an empty one, as robot_state_publisher's
    assert decoded[tf.TOPIC_TF_STATIC][0] == {"transforms": []}
    # /tf at 100 Hz of sim time: states 0, 10, ..., 500 of the 1 kHz run (the last one is on a tick)
    assert len(decoded[tf.TOPIC_TF]) == round(DURATION_S * TF_RATE_HZ) + 1


def test_the_transforms_are_pybullets_link_poses_of_the_recorded_states(bringup_bag, decoded):
    """Each /tf, as Foxglove decodes it, equals link_poses' transforms with arm3 put at the
    recorded /joint_states of the same stamp (to 1e-9), and the stamps are 10 ms apart."""
    bag = open_bag(str(bringup_bag))
    q_at = {}
    for message in bag.messages([fx.TOPIC_JOINT_STATES]):
        state = deserialize_message(message.data, JointState)
        q_at[fx.ns_from_stamp(state.header.stamp)] = np.array(state.position)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(ARM3_URDF_PATH), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=client)
        tree = link_tree(client, body)
        stamps = []
        for message in decoded[tf.TOPIC_TF]:
            poses = [_pose(t) for t in message["transforms"]]
            t_ns = poses[0][4]
            assert all(pose[4] == t_ns for pose in poses)
            stamps.append(t_ns)
            for j, position in enumerate(q_at[t_ns]):
                pybullet.resetJointState(body, j, float(position), physicsClientId=client)
            expected = link_transforms(client, body, tree).movable
            assert [(p[0], p[1]) for p in poses] == [(e.parent, e.child) for e in expected]
            for pose, want in zip(poses, expected):
                np.testing.assert_allclose(pose[2], want.translation, rtol=0, atol=1e-9)
                np.testing.assert_allclose(pose[3], want.rotation, rtol=0, atol=1e-9)
    finally:
        pybullet.disconnect(physicsClientId=client)
    assert stamps == [k * 10_000_000 for k in range(len(stamps))]
    assert np.ptp([q_at[t][0] for t in stamps]) > 0.01  # the arm moved: the poses are not all one


def test_the_bag_keeps_the_latched_topics_offered_qos(bringup_bag):
    """metadata.yaml (rosbag2's offered_qos_profiles): transient local as the plant offers them."""
    information = yaml.safe_load((bringup_bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    profiles = {entry["topic_metadata"]["name"]: entry["topic_metadata"]["offered_qos_profiles"]
                for entry in information["topics_with_message_count"]}
    for topic in VIEWER_TOPICS:
        (profile,) = profiles[topic]
        durability = "volatile" if topic == tf.TOPIC_TF else "transient_local"
        assert (profile["durability"], profile["reliability"]) == (durability, "reliable"), (topic, profile)


def _schemas(bag_folder: Path) -> dict[str, dict[str, dict[str, str]]]:
    """topic -> {message name: {field: type}} from the bag's own ros2msg schema text (the
    top-level definition under the name "", each dependency under its MSG: name)."""
    schemas = {}
    for topic in open_bag(str(bag_folder)).topics:
        definitions, name = {"": {}}, ""
        for line in topic.definition.splitlines():
            line = line.split("#", 1)[0].strip()
            if line.startswith("MSG: "):
                name = line[5:].strip()
            elif line and not line.startswith("=") and "=" not in line and len(line.split()) >= 2:
                kind, field = line.split()[:2]
                definitions.setdefault(name, {})[field] = kind
        schemas[topic.name] = definitions
    return schemas


def _fields(definitions: dict, kind: str) -> dict[str, str]:
    """The fields of message type `kind` ("" the top level; a dependency by its MSG: name, which a
    field of the same package names without its package)."""
    if kind == "":
        return definitions[""]
    return next((fields for name, fields in definitions.items()
                 if name and name.split("/")[-1] == kind.split("/")[-1]), {})


def _resolve(definitions: dict, path: str) -> str:
    """The type a message path's fields lead to (each [k] on an array), AssertionError naming
    the first field that is not in the schema."""
    kind = ""
    for part in path.split("."):
        match = re.fullmatch(r"(\w+)(\[\d+\])?", part)
        assert match, part
        fields = _fields(definitions, kind)
        assert match[1] in fields, f"{path}: no field {match[1]!r} in {kind or 'the top-level message'}"
        kind = fields[match[1]]
        if match[2]:
            assert re.search(r"\[\d*\]$", kind), f"{path}: {match[1]} is no array"
            kind = re.sub(r"\[\d*\]$", "", kind)
        elif re.search(r"\[\d*\]$", kind):
            raise AssertionError(f"{path}: {match[1]} is an array, given no index")
    return kind


def _diagnostics_blocks(bag_folder: Path) -> dict[str, range]:
    """block -> the .data indices it spans, from the layout of the bag's first diagnostics."""
    bag = open_bag(str(bag_folder))
    message = next(bag.messages([fx.TOPIC_DIAGNOSTICS]))
    msg = deserialize_message(message.data, Float64MultiArray)
    blocks, at = {}, msg.layout.data_offset
    for dim in msg.layout.dim:
        blocks[fx.split_label(dim.label, dim.size)[0]] = range(at, at + dim.size)
        at += dim.size
    return blocks


def _check_layout(layout: dict, bag_folder: Path) -> int:
    """Every path of every panel names a topic and fields of the bag's schemas, and every
    diagnostics data[k] lies in the block its series is labelled with; the number of paths."""
    schemas, blocks = _schemas(bag_folder), _diagnostics_blocks(bag_folder)
    checked = 0
    for panel_id, config in layout["configById"].items():
        if panel_id.startswith("3D!"):
            assert set(config["topics"]) <= set(schemas), config["topics"]
            continue
        for series in config["paths"]:
            topic, _, fields = series["value"].partition(".")
            assert topic in schemas, series["value"]
            kind = _resolve(schemas[topic], fields)
            assert kind in ("float64", "float32", "int32", "uint32"), (series["value"], kind)
            if topic == fx.TOPIC_DIAGNOSTICS:
                index = int(re.fullmatch(r"data\[(\d+)\]", fields)[1])
                block, _, joint = series["label"].partition("[")
                span = blocks[block]
                assert index in span, (series, span)
                assert index - span.start == (int(joint.rstrip("]")) if joint else 0), series
            checked += 1
    return checked


def test_the_layout_names_only_what_the_bag_holds(bringup_bag):
    layout = foxglove_layout(("joint1", "joint2", "joint3"), "base_link")
    assert _check_layout(layout, bringup_bag) == 3 * 2 + 3 * 4 + 1  # q, q_d per joint; e, ė, s, τ per joint; k
    assert layout["configById"]["3D!arm"]["followTf"] == "base_link"


def test_a_moved_block_breaks_the_layout_check(bringup_bag):
    """The check can fail: a layout whose τ series points one entry off is refused."""
    layout = foxglove_layout(("joint1", "joint2", "joint3"), "base_link")
    series = layout["configById"]["Plot!tau"]["paths"][0]
    series["value"] = series["value"].replace(re.search(r"\d+", series["value"])[0],
                                              str(int(re.search(r"\d+", series["value"])[0]) - 1))
    with pytest.raises(AssertionError):
        _check_layout(layout, bringup_bag)
    broken = foxglove_layout(("joint1", "joint2", "joint3"), "base_link")
    broken["configById"]["Plot!q0"]["paths"][0]["value"] = "/joint_states.positions[0]"
    with pytest.raises(AssertionError, match="no field 'positions'"):
        _check_layout(broken, bringup_bag)


def test_the_report_writes_the_committed_arm3_layout(bringup_bag, tmp_path):
    out = tmp_path / "arm3.json"
    run = subprocess.run(["fxtsmc", "report", str(bringup_bag), "--foxglove-layout", str(out)],
                         capture_output=True, text=True, timeout=DEADLINE_S)
    assert run.returncode == 0, run.stderr
    assert out.read_text() == ARM3_LAYOUT.read_text(), "config/foxglove/arm3.json is not the generated layout"
    assert _check_layout(json.loads(out.read_text()), bringup_bag) > 0


def test_the_report_refuses_a_layout_for_a_bag_without_the_robot(tmp_path, bringup_bag):
    from fxtsmc_bag.storage import BagWriter

    bag = open_bag(str(bringup_bag))
    folder = tmp_path / "no_robot"
    writer = BagWriter(str(folder))
    for topic in bag.topics:
        if topic.name == fx.TOPIC_JOINT_STATES:
            writer.add_topic(topic)
    for message in bag.messages([fx.TOPIC_JOINT_STATES]):
        writer.write(message.topic, message.data, message.log_time_ns)
    writer.close()
    run = subprocess.run(["fxtsmc", "report", str(folder), "--foxglove-layout", str(tmp_path / "x.json")],
                         capture_output=True, text=True, timeout=DEADLINE_S)
    assert run.returncode == 2, run.stderr
    assert "has no /robot_description, which the layout needs" in run.stderr
    assert not (tmp_path / "x.json").exists()


def _hear_latched_topics(node, executor, heard: dict) -> None:
    """Subscribe now to /robot_description and /tf_static (transient local, as a viewer does) and
    wait until each has brought a message."""
    node.create_subscription(String, tf.TOPIC_ROBOT_DESCRIPTION, heard[tf.TOPIC_ROBOT_DESCRIPTION].append,
                             tf.ROBOT_DESCRIPTION_QOS)
    node.create_subscription(TFMessage, tf.TOPIC_TF_STATIC, heard[tf.TOPIC_TF_STATIC].append, tf.TF_STATIC_QOS)
    assert spin_until(executor, lambda: heard[tf.TOPIC_ROBOT_DESCRIPTION] and heard[tf.TOPIC_TF_STATIC],
                      DEADLINE_S), {topic: len(messages) for topic, messages in heard.items()}


def _interrupt(process: subprocess.Popen) -> None:
    """SIGINT, as Ctrl-C; SIGTERM, then SIGKILL, if it has not exited within DEADLINE_S."""
    process.send_signal(signal.SIGINT)
    try:
        process.communicate(timeout=DEADLINE_S)
    finally:
        if process.poll() is None:
            terminate(process, 10.0)


def test_play_offers_the_latched_topics_to_a_viewer_started_later(bringup_bag, ros_env, probe):
    """Our `ros2 bag play`: a viewer that subscribes once the play is past /robot_description
    and /tf_static (it has heard a /tf, recorded after them) still gets both (transient local)."""
    node, executor = probe
    heard = defaultdict(list)
    node.create_subscription(TFMessage, tf.TOPIC_TF, heard[tf.TOPIC_TF].append, tf.TF_QOS)
    play = subprocess.Popen([*PLAY, str(bringup_bag), "--rate", "0.2", "--topics", *VIEWER_TOPICS],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(executor, lambda: heard[tf.TOPIC_TF] or play.poll() is not None, DEADLINE_S)
        assert play.poll() is None, "the play ended before the viewer started"
        _hear_latched_topics(node, executor, heard), {topic: len(messages) for topic, messages in heard.items()}
    finally:
        _interrupt(play)
    assert heard[tf.TOPIC_ROBOT_DESCRIPTION][0].data == viewer_description(ARM3_URDF_PATH)
    assert len(heard[tf.TOPIC_ROBOT_DESCRIPTION]) == 1


def _plant_viewer_topics(probe, env, cwd, *ros_args: str) -> dict:
    """Start the plant node alone (it waits for a controller, so nothing moves), subscribe late
    to /robot_description and /tf_static, stop it: {topic: [messages]}."""
    node, executor = probe
    heard = defaultdict(list)
    plant = subprocess.Popen([*PLANT, "--ros-args", *ros_args], env=env, cwd=cwd, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        assert spin_until(executor, lambda: node.count_publishers(tf.TOPIC_TF_STATIC) or plant.poll() is not None,
                          DEADLINE_S)
        assert plant.poll() is None, plant.communicate()[0]
        _hear_latched_topics(node, executor, heard)
    finally:
        _interrupt(plant)
    return heard


def _fixed_transforms(urdf: Path):
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(urdf), useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
                                 physicsClientId=client)
        return link_transforms(client, body).fixed
    finally:
        pybullet.disconnect(physicsClientId=client)


def test_the_plant_publishes_the_iiwa7_it_loaded(probe, ros_env, tmp_path):
    """A built-in scenario's robot: its URDF's text with pybullet_data's relative meshes made
    absolute file:// URIs, each an existing file; no fixed joint, so an empty /tf_static."""
    heard = _plant_viewer_topics(probe, ros_env, tmp_path, "-p", "scenario:=iiwa7")
    (description,) = heard[tf.TOPIC_ROBOT_DESCRIPTION]
    assert description.data == viewer_description(IIWA7_URDF_PATH)
    meshes = re.findall(r'filename="([^"]+)"', description.data)
    assert meshes and all(m.startswith("file:///") and Path(m[7:]).is_file() for m in meshes)
    assert [len(m.transforms) for m in heard[tf.TOPIC_TF_STATIC]] == [0]


def test_the_plant_publishes_a_urdf_given_as_text_and_its_fixed_joints(probe, ros_env, tmp_path):
    """The Panda as robot_description text (a params file: rcl's -p folds the text), its meshes'
    folder as robot_description_root: /robot_description is the text with file:// meshes, and
    /tf_static holds its three fixed joints as PyBullet puts them."""
    text = PANDA_URDF_PATH.read_text()
    params = tmp_path / "panda.yaml"
    params.write_text(yaml.safe_dump({"fxtsmc_plant": {"ros__parameters": {
        "robot_description": text, "robot_description_root": str(PANDA_URDF_PATH.parent)}}}))
    heard = _plant_viewer_topics(probe, ros_env, tmp_path, "--params-file", str(params))
    (description,) = heard[tf.TOPIC_ROBOT_DESCRIPTION]
    assert description.data == viewer_description(text, mesh_dir=PANDA_URDF_PATH.parent)
    meshes = re.findall(r'filename="([^"]+)"', description.data)
    assert meshes and all(m.startswith("file:///") and Path(m[7:]).is_file() for m in meshes)
    (static,) = heard[tf.TOPIC_TF_STATIC]
    got, want = tf.transforms_from_msg(static), _fixed_transforms(PANDA_URDF_PATH)
    assert [(t.parent, t.child) for t in got] == [(t.parent, t.child) for t in want]
    assert [t.child for t in got] == ["panda_link8", "panda_hand", "panda_grasptarget"]
    for g, w in zip(got, want):
        np.testing.assert_allclose(g.translation, w.translation, rtol=0, atol=1e-12)
        np.testing.assert_allclose(g.rotation, w.rotation, rtol=0, atol=1e-12)


@pytest.mark.parametrize("value, line", [
    ("-1.0", "fxtsmc_plant: parameter refused: tf_rate_hz: must be a finite number"),
    (".nan", "fxtsmc_plant: parameter refused: tf_rate_hz: must be a finite number"),
])
def test_the_plant_refuses_a_bad_tf_rate(ros_env, tmp_path, value, line):
    run = subprocess.run([*PLANT, "--ros-args", "-p", f"tf_rate_hz:={value}"], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=DEADLINE_S)
    assert run.returncode == 2, run.stderr
    assert run.stderr.startswith(line), run.stderr


def test_the_committed_layout_is_the_generated_one():
    """config/foxglove/arm3.json, as foxglove_layout writes it for arm3 (no bag needed)."""
    assert ARM3_LAYOUT.read_text() == layout_text(foxglove_layout(("joint1", "joint2", "joint3"), "base_link"))


def test_the_rviz_config_shows_the_robot_model_and_tf():
    """config/rviz/arm3.rviz: a RobotModel on /robot_description asked transient local (else RViz
    never gets the plant's one message) and a TF display, fixed frame arm3's root link."""
    config = yaml.safe_load((REPOSITORY / "config" / "rviz" / "arm3.rviz").read_text())
    manager = config["Visualization Manager"]
    displays = {display["Class"]: display for display in manager["Displays"]}
    topic = displays["rviz_default_plugins/RobotModel"]["Description Topic"]
    assert (topic["Value"], topic["Durability Policy"]) == (tf.TOPIC_ROBOT_DESCRIPTION, "Transient Local")
    assert displays["rviz_default_plugins/TF"]["Enabled"] is True
    assert manager["Global Options"]["Fixed Frame"] == "base_link"


def test_free_running_publishes_tf_at_its_rate_too(tmp_path):
    """Free mode: /tf every 10 ms of sim time, each at a state's stamp, with
    /robot_description and /tf_static once, all in the bag."""
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    bag = tmp_path / "free"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    # a fifth of real time: 5 ms of wall time per step, so that a loaded machine keeps the pace
    plan = BringupPlan(scenario="paper68", mode="free", duration_s=DURATION_S, control_rate_hz=CONTROL_RATE_HZ,
                       physics_rate_hz=CONTROL_RATE_HZ, bag_dir=bag, real_time_factor=0.2)
    run = run_bringup(plan, env=env)
    assert run.outcome is Outcome.DONE, run.facts.get("error")
    recorded = open_bag(str(bag))
    assert recorded.counts[tf.TOPIC_ROBOT_DESCRIPTION] == 1 and recorded.counts[tf.TOPIC_TF_STATIC] == 1
    stamps = [tf.transforms_from_msg(deserialize_message(m.data, TFMessage))[0].t_ns
              for m in recorded.messages([tf.TOPIC_TF])]
    states = {fx.ns_from_stamp(deserialize_message(m.data, JointState).header.stamp)
              for m in recorded.messages([fx.TOPIC_JOINT_STATES])}
    assert stamps == [k * 10_000_000 for k in range(round(DURATION_S * TF_RATE_HZ) + 1)]
    assert set(stamps) <= states


def test_tf_steps_rule():
    from fxtsmc_sim.node_parameters import tf_steps_rule

    assert tf_steps_rule(100.0, 1000.0) == 10 and tf_steps_rule(100.0, 10000.0) == 100
    assert tf_steps_rule(0.0, 1000.0) == 0  # off
    assert tf_steps_rule(5000.0, 1000.0) == 1  # at most with every physics step (then with every state)
