"""The live view (`fxtsmc view`, fxtsmc_bringup.view_node, docs/view.md).

Without a browser: the view's kinematics equal the plant's link poses (fxtsmc_sim.link_poses) to
1e-9 for arm3, the iiwa7 and the Franka Panda; a URDF whose meshes cannot be found still gives
every link frame and names the missing meshes; the sliding window; the fields' text; the server
answers only requests for itself (Host) and a WebSocket only from its own page (Origin); a port
in use is one line and exit 2, from `fxtsmc view` and from the node.

In a real browser (Debian's chromium, headless, software WebGL; `@pytest.mark.browser`, skipped
with the reason where chromium or its driver is missing), against a real free-running graph: the
page loads with every other host unreachable (offline), the canvas shows the arm and its pixels
change as the joints move, a gain typed into the page reaches `ros2 param get` and the
controller's diagnostics at the step the page names, a refused value shows the node's reason; the
page's Reset resets the plant (a new epoch) and its real-time factor reaches the plant's parameter.
With FXTSMC_VIEW_SCREENSHOTS=DIR the test writes its screenshot there (`make view-screenshots`).
"""

from __future__ import annotations

import io
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers.foxglove import PANDA_URDF_PATH
from helpers.processes import terminate
from helpers.waiting import listening, spin_until
from fxtsmc_bringup.view_model import (SlidingWindow, UrdfKinematics, gate, missing_meshes, parameter_text,
                                       parameter_value)
from fxtsmc_robots.arm3 import ARM3_URDF_PATH
from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH
from fxtsmc_robots.quiet_pybullet import pybullet
from fxtsmc_robots.urdf_robot import viewer_description
from fxtsmc_sim.link_poses import link_transforms, link_tree

CHROMIUM, CHROMEDRIVER = shutil.which("chromium"), shutil.which("chromedriver")
NO_BROWSER = ("Debian's chromium and chromium-driver are not installed (README, set-up: "
              "apt-get install -y chromium chromium-driver)")
DEADLINE_S = 120.0  # wall: bounds a failure only (the machine is shared: chromium renders in software)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def rotation_matrix(q) -> np.ndarray:
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


# ------------------------------------------------------------------ kinematics


@pytest.mark.parametrize("urdf_path", [ARM3_URDF_PATH, IIWA7_URDF_PATH, PANDA_URDF_PATH])
def test_the_views_kinematics_equal_the_plants_link_poses(urdf_path):
    kinematics = UrdfKinematics(viewer_description(urdf_path), load_meshes=False)
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(urdf_path), useFixedBase=True, physicsClientId=client)
        tree = link_tree(client, body)
        movable = [j for j in range(pybullet.getNumJoints(body, physicsClientId=client))
                   if pybullet.getJointInfo(body, j, physicsClientId=client)[2] != pybullet.JOINT_FIXED]
        names = [pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode() for j in movable]
        mimics = {name: kinematics.urdf.joint_map[name].mimic for name in names if name not in kinematics.joint_names}
        assert sorted(set(names) - set(mimics)) == sorted(kinematics.joint_names)  # the Panda's finger_joint2 mimics
        rng = np.random.default_rng(7)
        for _ in range(5):
            q = rng.uniform(-2.0, 2.0, len(movable))
            for name, mimic in mimics.items():  # PyBullet knows no mimic joints: the URDF's rule set by hand
                q[names.index(name)] = mimic.multiplier * q[names.index(mimic.joint)] + mimic.offset
            for joint, value in zip(movable, q):
                pybullet.resetJointState(body, joint, value, physicsClientId=client)
            transforms = link_transforms(client, body, tree)
            cfg = kinematics.configuration(names, q)
            for transform in (*transforms.movable, *transforms.fixed):
                pose = kinematics.joint_transform(transform.parent, transform.child, cfg)
                np.testing.assert_allclose(pose[:3, 3], transform.translation, rtol=0, atol=1e-9)
                np.testing.assert_allclose(pose[:3, :3], rotation_matrix(transform.rotation), rtol=0, atol=1e-9)
    finally:
        pybullet.disconnect(client)


def test_a_urdf_whose_meshes_are_missing_still_gives_its_frames_and_names_them():
    text = viewer_description(IIWA7_URDF_PATH)
    first = re.search(r'filename="([^"]+)"', text).group(1)
    broken = text.replace(first, "file:///nowhere/link_0.stl")
    assert missing_meshes(broken) == ["file:///nowhere/link_0.stl"]
    kinematics = UrdfKinematics(broken)
    assert kinematics.missing_meshes == ["file:///nowhere/link_0.stl"]
    frames = kinematics.link_frames(np.full(7, 0.3))
    assert set(frames) == set(kinematics.links) and len(frames) >= 8
    assert UrdfKinematics(text).missing_meshes == []


def test_an_unusable_description_is_refused_in_one_line():
    with pytest.raises(ValueError, match="robot_description: expected the URDF's XML text"):
        UrdfKinematics("not xml")


# ------------------------------------------------------------------ plots, fields


def _blocks(t, e):
    return {"t": np.array([t]), "e": np.array(e), "s": np.array(e) * 2, "tau": np.array(e) * 3, "k": np.array([t])}


def test_the_sliding_window_keeps_the_last_seconds_and_starts_again_at_a_reset():
    window = SlidingWindow(window_s=1.0)
    for k in range(3001):
        window.add(_blocks(k * 1e-3, [1.0, -2.0] if k * 1e-3 > 2.5 else [0.0, 0.0]))
    series = window.series(max_points=100)
    assert series["t"][0] >= 2.0 - 1e-12 and series["t"][-1] == 3.0 and len(series["t"]) == 100
    assert series["e"].shape == (100, 2)
    np.testing.assert_allclose(window.rms_e(over_s=0.4), [1.0, 2.0])
    window.add(_blocks(0.0, [0.5, 0.5]))  # time went back: a new run
    assert len(window.rows) == 1


def test_fields_show_values_and_read_them_back_as_the_parameters_kind():
    assert parameter_text([300.0, 150.0, 50.0]) == "300.0, 150.0, 50.0"
    assert parameter_value("300, 150, 50.5", [1.0, 2.0, 3.0]) == [300.0, 150.0, 50.5]
    assert parameter_value(parameter_text(0.25), 1.0) == 0.25
    assert parameter_value("implicit", "explicit") == "implicit"
    assert parameter_value("true", False) is True
    assert parameter_value("12", 3) == 12
    for text, like, said in (("abc", 1.0, "a real number"), ("1.5", 3, "an integer"), ("1", True, "true or false"),
                             ("[", [1.0], "expected list values")):
        with pytest.raises(ValueError, match=said):
            parameter_value(text, like)


# ------------------------------------------------------------------ the server's gate


def test_the_gate_answers_only_the_views_own_host_and_page():
    assert gate(8080, "127.0.0.1:8080", None, websocket=False) is None
    assert gate(8080, "localhost:8080", "http://localhost:8080", websocket=True) is None
    assert "Host 'evil.example:8080'" in gate(8080, "evil.example:8080", "http://evil.example:8080", websocket=False)
    assert "Origin 'http://evil.example'" in gate(8080, "127.0.0.1:8080", "http://evil.example", websocket=True)
    assert "Origin None" in gate(8080, "127.0.0.1:8080", None, websocket=True)
    assert gate(8080, "127.0.0.1:8081", "http://127.0.0.1:8081", websocket=True) is not None


def test_the_server_refuses_a_foreign_origin_or_host_and_serves_its_own_page():
    import urllib.error
    import urllib.request

    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    from fxtsmc_bringup.view_node import ViewPage

    port = free_port()
    page = ViewPage(port, log=lambda text: None)
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as answer:
            assert answer.status == 200 and b"<html" in answer.read().lower()
        request = urllib.request.Request(f"http://127.0.0.1:{port}/", headers={"Host": f"evil.example:{port}"})
        with pytest.raises(urllib.error.HTTPError, match="403"):
            urllib.request.urlopen(request, timeout=10)
        for origin in ("http://evil.example", f"http://evil.example:{port}", None):
            with pytest.raises(InvalidStatus, match="403"):
                connect(f"ws://127.0.0.1:{port}/", origin=origin, subprotocols=["viser-v1.1.1"], open_timeout=10)
        with connect(f"ws://127.0.0.1:{port}/", origin=f"http://127.0.0.1:{port}", subprotocols=["viser-v1.1.1"],
                     open_timeout=10) as socket_:
            assert socket_.subprotocol == "viser-v1.1.1"
        assert any("evil.example" in reason for reason in page.refusals) and any("None" in r for r in page.refusals)
    finally:
        page.stop()


def test_a_port_in_use_is_one_line_and_exit_2(ros_env):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        for argv, said in (([sys.executable, "-m", "fxtsmc_tools.cli", "view", "--port", str(port)],
                            f"fxtsmc view: error: port {port} on 127.0.0.1 is in use"),
                           ([sys.executable, "-m", "fxtsmc_bringup.view_node", "--ros-args", "-p", f"port:={port}"],
                            f"fxtsmc_view: parameter refused: port: 127.0.0.1:{port} is in use")):
            done = subprocess.run(argv, env=ros_env, capture_output=True, text=True, timeout=DEADLINE_S)
            assert done.returncode == 2, done.stderr
            lines = done.stderr.strip().splitlines()
            assert len(lines) == 1 and lines[0].startswith(said), done.stderr


# ------------------------------------------------------------------ in a real browser


def chromium(width: int = 800, height: int = 600):
    """Headless chromium with software WebGL and every host but 127.0.0.1 unreachable (offline)."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for argument in ("--headless=new", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox",
                     f"--window-size={width},{height}", "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1"):
        options.add_argument(argument)
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=options)
    driver.set_page_load_timeout(DEADLINE_S)
    return driver


def screenshot(driver, tries: int = 6) -> bytes:
    """The page as PNG. On 2 shared cores the software renderer can miss chromedriver's 10 s for
    one frame: asked again then (a failure still fails after `tries`)."""
    from selenium.common.exceptions import TimeoutException

    for attempt in range(tries):
        try:
            return driver.get_screenshot_as_png()
        except TimeoutException:
            if attempt == tries - 1:
                raise
    raise AssertionError("unreachable")


def canvas_pixels(driver) -> np.ndarray:
    """The 3D canvas's pixels (RGB) in a screenshot of the page."""
    from PIL import Image
    from selenium.webdriver.common.by import By

    rect = driver.find_element(By.TAG_NAME, "canvas").rect
    image = Image.open(io.BytesIO(screenshot(driver))).convert("RGB")
    box = (int(rect["x"]), int(rect["y"]), int(rect["x"] + rect["width"]), int(rect["y"] + rect["height"]))
    return np.asarray(image.crop(box)).astype(int)


def page_text(driver) -> str:
    from selenium.webdriver.common.by import By

    return driver.find_element(By.TAG_NAME, "body").text


def wait_for(condition, timeout_s: float = DEADLINE_S, period_s: float = 0.5):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = condition()
        if value:
            return value
        time.sleep(period_s)
    return condition()


@pytest.fixture
def free_graph(probe, ros_env, tmp_path):
    """The composed graph, free-running at ×0.25 for 120 s of sim time, started: (its log, its process)."""
    from std_srvs.srv import Trigger

    from fxtsmc_bringup.plan import BringupPlan
    from fxtsmc_msgs_py import interface as fx
    from helpers.graph import call, composed

    node, executor = probe
    plan = BringupPlan(scenario="paper68", mode="free", duration_s=120.0, control_rate_hz=1000.0,
                       physics_rate_hz=10_000.0, bag_dir=None, real_time_factor=0.25)
    process, log_path = composed(plan, ros_env, tmp_path)
    try:
        assert spin_until(executor, lambda: node.count_publishers(fx.TOPIC_DIAGNOSTICS) >= 1, DEADLINE_S)
        assert call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request()).success
        yield log_path, process
    finally:
        terminate(process, 10)


@pytest.fixture
def view(ros_env, tmp_path):
    """The view node's process on a free port: (its URL, its log's path, the process)."""
    port = free_port()
    log_path = tmp_path / "view.log"
    with open(log_path, "wb") as log:
        process = subprocess.Popen([sys.executable, "-m", "fxtsmc_bringup.view_node", "--ros-args", "-p",
                                    f"port:={port}"], env=ros_env, stdout=log, stderr=subprocess.STDOUT)
    try:
        assert wait_for(lambda: f"http://127.0.0.1:{port}/" in log_path.read_text(), 60), log_path.read_text()
        yield f"http://127.0.0.1:{port}/", log_path, process
    finally:
        terminate(process, 10)


@pytest.mark.browser
@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason=NO_BROWSER)
def test_in_a_browser_two_pages_opened_before_the_graph_say_they_wait(view):
    url, view_log, _ = view
    drivers = [chromium(), chromium()]
    try:
        for driver in drivers:
            driver.get(url)
        for driver in drivers:
            assert wait_for(lambda: "Waiting for the graph" in page_text(driver)), page_text(driver)
    finally:
        for driver in drivers:
            driver.quit()


@pytest.mark.browser
@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason=NO_BROWSER)
def test_in_a_browser_the_arm_moves_and_a_gain_typed_in_reaches_the_controller(probe, ros_env, view, free_graph):
    from rcl_interfaces.srv import GetParameters
    from selenium.webdriver.common.by import By
    from std_msgs.msg import Float64MultiArray

    from fxtsmc_msgs_py import interface as fx
    from helpers.graph import get_double_array

    node, executor = probe
    url, view_log, _ = view
    graph_log, _ = free_graph
    diagnostics = []  # every one, heard in a thread of its own while the test waits on the page or ros2
    with listening(node.context, Float64MultiArray, fx.TOPIC_DIAGNOSTICS, fx.STREAM_QOS,
                   lambda msg: diagnostics.append(fx.decode_blocks(msg))):
        driver = chromium()
        try:
            driver.get(url)
            assert wait_for(lambda: "Robot arm3" in page_text(driver) and "k_s" in page_text(driver)), page_text(driver)
            assert "t = " in wait_for(lambda: page_text(driver) if "t = " in page_text(driver) else "")
            # the arm is drawn (the canvas is not one colour) and moves
            first = canvas_pixels(driver)
            assert len(np.unique(first.reshape(-1, 3), axis=0)) > 20
            moved = wait_for(lambda: (np.abs(canvas_pixels(driver) - first).sum(axis=2) > 30).sum() > 50, 60, 1.0)
            assert moved, "the canvas did not change while the joints moved"
            shots = os.environ.get("FXTSMC_VIEW_SCREENSHOTS")
            if shots:
                (Path(shots) / "view_live.png").write_bytes(screenshot(driver))
            # a refused value: the node's reason next to the field
            field = driver.find_element(By.XPATH, "//label[normalize-space()='k_s']/following::input[1]")
            apply = driver.find_element(By.XPATH, "//button[contains(normalize-space(), 'Set the edited fields')]")
            field.clear()
            field.send_keys("-300, 100, 35")
            apply.click()
            assert wait_for(lambda: "refused: k_s" in page_text(driver)), page_text(driver)[-2000:]
            assert ">= 0" in page_text(driver)
            # an accepted one: ros2 param get, the diagnostics, the step the page names
            field.clear()
            field.send_keys("300, 150, 50")
            apply.click()
            shown = wait_for(lambda: re.search(r"in force from the step at t = ([0-9.]+) s", page_text(driver)))
            assert shown, page_text(driver)[-2000:]
            got = subprocess.run(["ros2", "param", "get", "/fxtsmc_controller", "k_s"], env=ros_env,
                                 capture_output=True, text=True, timeout=DEADLINE_S)
            assert got.returncode == 0 and "300.0" in got.stdout and "150.0" in got.stdout, got.stdout + got.stderr
            assert get_double_array(executor, node.create_client(GetParameters, "/fxtsmc_controller/get_parameters"),
                                    "k_s") == [300.0, 150.0, 50.0]
            at_s = float(shown.group(1))
            assert wait_for(lambda: diagnostics and diagnostics[-1]["t"][0] > at_s + 0.05, DEADLINE_S, 0.05)
            first_with = next(d for d in diagnostics if d["gain_updates"][0] >= 1)
            assert round(float(first_with["t"][0]), 4) == at_s  # the step the page names is the controller's
            accepted = re.findall(r"k_s accepted; in force from the next control step \(the last state answered: t = "
                                  r"([0-9.]+) s\)", graph_log.read_text())
            # the controller answered its last state with the old gains at `accepted`; the next state it
            # answered (free-running on a loaded machine it may skip states that came meanwhile) is at_s
            assert len(accepted) == 1 and float(accepted[0]) < at_s, (accepted, at_s)
            assert all(d["gain_updates"][0] == 0 for d in diagnostics if d["t"][0] <= float(accepted[0]) + 1e-9)
            assert not [d["t"][0] for d in diagnostics if float(accepted[0]) + 1e-9 < d["t"][0] < at_s - 1e-9]
        finally:
            driver.quit()


@pytest.mark.browser
@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason=NO_BROWSER)
def test_in_a_browser_reset_and_the_real_time_factor_reach_the_plant(ros_env, view, free_graph):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys

    url, _, _ = view
    driver = chromium()
    try:
        driver.get(url)
        assert wait_for(lambda: "t = " in page_text(driver) and "Reset" in page_text(driver)), page_text(driver)
        reset = driver.find_element(By.XPATH, "//button[contains(normalize-space(), '~/reset')]")
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", reset)
        reset.click()
        # the plant's own answer to ~/reset, as the page shows it
        assert wait_for(lambda: "reset: paper68 reset to t = 0 (epoch 1)" in page_text(driver)), page_text(driver)[-2000:]
        field = driver.find_element(By.XPATH, "//label[contains(normalize-space(), 'real-time factor')]"
                                              "/following::input[1]")
        driver.execute_script("arguments[0].scrollIntoView({block: 'center'});", field)
        field.send_keys(Keys.CONTROL, "a")
        field.send_keys("0.5", Keys.TAB)

        def plant_rtf() -> str:
            got = subprocess.run(["ros2", "param", "get", "/fxtsmc_plant", "real_time_factor"], env=ros_env,
                                 capture_output=True, text=True, timeout=DEADLINE_S)
            return got.stdout.strip()

        assert wait_for(lambda: plant_rtf() == "Double value is: 0.5", 60, 1.0), plant_rtf()
        assert wait_for(lambda: "real-time factor set" in page_text(driver)), page_text(driver)[-2000:]
    finally:
        driver.quit()


@pytest.fixture(scope="module")
def recorded_bag(tmp_path_factory):
    """A short lockstep run recorded by `fxtsmc bringup` (its shortest: the metric windows)."""
    from conftest import fresh_domain_id

    bag = tmp_path_factory.mktemp("view") / "bag"
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    done = subprocess.run(["fxtsmc", "bringup", "--scenario", "paper68", "--duration", "9.6", "--control-rate", "500",
                           "--physics-rate", "5000", "--output", str(bag), "--domain", str(fresh_domain_id())],
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return bag


def test_a_recording_is_read_from_the_bag_alone(recorded_bag):
    from fxtsmc_bringup.view_replay import Recording

    recording = Recording(str(recorded_bag))
    assert recording.end_s == pytest.approx(9.6) and len(recording.states) == len(recording.diagnostics) == 4801
    text, source, limits = recording.robot()
    # the robot from the bag alone: the plant's /robot_description, recorded with the run
    assert source == "the bag's /robot_description" and "<robot" in text and limits.tolist() == [1000.0, 800.0, 500.0]
    t, names, q = recording.state_at(5.0)
    assert t == pytest.approx(5.0) and names == ("joint1", "joint2", "joint3")
    window = recording.window_at(5.0, SlidingWindow(window_s=1.0))
    assert window.rows[0][0] == pytest.approx(4.0) and window.rows[-1][0] == pytest.approx(5.0)
    assert float(recording.diagnostics_at(5.0)["t"][0]) == pytest.approx(5.0)


@pytest.mark.browser
@pytest.mark.skipif(not (CHROMIUM and CHROMEDRIVER), reason=NO_BROWSER)
def test_in_a_browser_a_replay_plays_to_the_last_message(recorded_bag, tmp_path):
    from selenium.webdriver.common.by import By

    port = free_port()
    log_path = tmp_path / "replay.log"
    with open(log_path, "wb") as log:
        process = subprocess.Popen(["fxtsmc", "view", str(recorded_bag), "--port", str(port)],
                                   stdout=log, stderr=subprocess.STDOUT)
    driver = None
    try:
        assert wait_for(lambda: f"http://127.0.0.1:{port}/" in log_path.read_text(), 60), log_path.read_text()
        driver = chromium()
        driver.get(f"http://127.0.0.1:{port}/")
        assert wait_for(lambda: "replay at t = 0.000 s of 9.600 s" in page_text(driver)), page_text(driver)
        assert "Robot arm3" in page_text(driver)
        before = canvas_pixels(driver)
        driver.find_element(By.XPATH, "//button[contains(normalize-space(), 'play / pause')]").click()
        assert wait_for(lambda: "(the last message)" in page_text(driver), 60), page_text(driver)
        assert "replay at t = 9.600 s of 9.600 s" in page_text(driver)
        assert (np.abs(canvas_pixels(driver) - before).sum(axis=2) > 30).sum() > 50  # the arm moved
        shots = os.environ.get("FXTSMC_VIEW_SCREENSHOTS")
        if shots:
            (Path(shots) / "view_replay.png").write_bytes(screenshot(driver))
    finally:
        if driver is not None:
            driver.quit()
        terminate(process, 10)


# ------------------------------------------------------------------ the view never disturbs the run


def _loop_messages(bag: Path) -> dict[str, list[bytes]]:
    """The bag's joint states and diagnostics, each topic's in the order recorded (two writers'
    messages interleave in the order the recorder heard them, which timing decides)."""
    from fxtsmc_bag.storage import open_bag

    topics = ["/joint_states", "/fxtsmc_controller/diagnostics"]
    by_topic = {topic: [] for topic in topics}
    for message in open_bag(str(bag)).messages(topics):
        by_topic[message.topic].append(message.data)
    return by_topic


def test_a_view_stopped_for_5_s_changes_nothing_in_the_bag(recorded_bag, tmp_path):
    """The same lockstep run as `recorded_bag`, with a view attached and SIGSTOPped for 5 s mid-run:
    the bag's states and diagnostics are the same bytes."""
    import signal

    from conftest import fresh_domain_id

    domain = fresh_domain_id()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(domain))
    view_log = tmp_path / "view.log"
    with open(view_log, "wb") as log:
        view = subprocess.Popen(["fxtsmc", "view", "--port", str(free_port())], env=env, stdout=log,
                                stderr=subprocess.STDOUT)
    bag = tmp_path / "bag"
    try:
        assert wait_for(lambda: "in a browser" in view_log.read_text(), 60), view_log.read_text()
        run = subprocess.Popen(["fxtsmc", "bringup", "--scenario", "paper68", "--duration", "9.6", "--control-rate",
                                "500", "--physics-rate", "5000", "--output", str(bag), "--domain", str(domain)],
                               env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        time.sleep(5.0)  # into the run (its start-up takes about 3.5 s here)
        view.send_signal(signal.SIGSTOP)
        time.sleep(5.0)
        view.send_signal(signal.SIGCONT)
        out, _ = run.communicate(timeout=600)
        assert run.returncode == 0, out[-3000:]
    finally:
        view.send_signal(signal.SIGCONT)
        terminate(view, 10)
    assert "controller parameters shown" in view_log.read_text()  # it was attached to this graph
    assert _loop_messages(bag) == _loop_messages(recorded_bag)


def test_a_stopped_view_delays_no_reset_and_no_shutdown(probe, ros_env, view, free_graph):
    import signal

    from std_srvs.srv import Trigger

    from helpers.graph import call

    node, executor = probe
    url, view_log, view_process = view
    graph_log, graph = free_graph
    assert wait_for(lambda: "controller parameters shown" in view_log.read_text(), 60), view_log.read_text()
    pid = view_process.pid
    os.kill(pid, signal.SIGSTOP)
    try:
        answer = call(executor, node.create_client(Trigger, "/fxtsmc_plant/reset"), Trigger.Request(), 20.0)
        assert answer.success and "epoch 1" in answer.message, answer.message
        graph.send_signal(signal.SIGINT)  # a stop while the view is still stopped
        assert wait_for(lambda: graph.poll() is not None, 20.0, 0.2), "the graph did not stop while the view was stopped"
        assert graph.returncode == 0
    finally:
        os.kill(pid, signal.SIGCONT)
    assert "not acknowledged" not in graph_log.read_text(), graph_log.read_text()[-2000:]
