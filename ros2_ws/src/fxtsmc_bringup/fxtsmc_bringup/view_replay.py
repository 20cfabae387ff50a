"""`fxtsmc view BAG`: a recorded run in the live view's page (view_node.ViewPage), from the bag alone.

A time slider over the run's sim time and play/pause at ×0.1–×10 (sim s per wall s). The arm
follows /joint_states, the ghost /reference (its first point at or before the slider's time), the
plots and the status the controller's diagnostics over the sliding window that ends there. The
robot is the bag's /robot_description when it was recorded; else the built-in robot whose joint
names are the bag's (the page says which).
"""

from __future__ import annotations

import bisect
import threading
import time

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory

from fxtsmc_bag.storage import open_bag
from fxtsmc_bringup.view_model import SlidingWindow
from fxtsmc_bringup.view_node import RENDER_RATE_HZ, PLOT_RATE_HZ, ViewPage
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.transforms import TOPIC_ROBOT_DESCRIPTION
from fxtsmc_robots.robots import ROBOTS
from fxtsmc_robots.urdf_robot import UnusableUrdf, robot_from_urdf, viewer_description

SPEEDS = ("×0.1", "×0.25", "×0.5", "×1", "×2", "×5", "×10")


def urdf_effort_limits(urdf_text: str, joints) -> np.ndarray | None:
    """The effort limits of `joints` as urdf_robot reads the URDF (its controlled joints' `<limit
    effort>`), in their order; None where it cannot read them (the plots then draw no limit)."""
    try:
        robot = robot_from_urdf(urdf_text)
    except (UnusableUrdf, OSError):  # UnusableUrdf is a ValueError: every refusal of the reader
        return None
    limits = dict(zip(robot.joint_names, robot.effort_limits))
    return np.array([limits[name] for name in joints]) if all(name in limits for name in joints) else None


class Recording:
    """What the view needs of a bag, decoded: states, references and diagnostics by sim time."""

    def __init__(self, path: str) -> None:
        bag = open_bag(path)
        self.states: list[tuple[float, tuple, np.ndarray]] = []  # (t, names, q)
        self.references: list[tuple[float, tuple, np.ndarray]] = []
        self.diagnostics: list[dict] = []
        self.description: str | None = None
        kinds = {fx.TOPIC_JOINT_STATES: JointState, fx.TOPIC_REFERENCE: JointTrajectory,
                 fx.TOPIC_DIAGNOSTICS: Float64MultiArray, TOPIC_ROBOT_DESCRIPTION: String}
        for message in bag.messages(kinds):
            msg = deserialize_message(message.data, kinds[message.topic])
            if message.topic == fx.TOPIC_JOINT_STATES:
                self.states.append((fx.ns_from_stamp(msg.header.stamp) / 1e9, tuple(msg.name),
                                    np.array(msg.position)))
            elif message.topic == fx.TOPIC_REFERENCE and msg.points:
                t0 = fx.ns_from_stamp(msg.header.stamp)
                for point in msg.points:
                    t = (t0 + point.time_from_start.sec * 1_000_000_000 + point.time_from_start.nanosec) / 1e9
                    self.references.append((t, tuple(msg.joint_names), np.array(point.positions)))
            elif message.topic == fx.TOPIC_DIAGNOSTICS:
                self.diagnostics.append(fx.decode_blocks(msg))
            else:
                self.description = msg.data
        if not self.states:
            raise ValueError(f"{path}: the bag holds no {fx.TOPIC_JOINT_STATES}: nothing to replay")
        self.states.sort(key=lambda row: row[0])
        self.references.sort(key=lambda row: row[0])
        self.diagnostics.sort(key=lambda blocks: float(blocks["t"][0]))
        self._state_t = [row[0] for row in self.states]
        self._reference_t = [row[0] for row in self.references]
        self._diagnostics_t = [float(blocks["t"][0]) for blocks in self.diagnostics]
        self.end_s = self.states[-1][0]

    def robot(self) -> tuple[str, str, np.ndarray | None]:
        """(the URDF's text, where it came from, the torque limits or None)."""
        names = self.states[0][1]
        if self.description:
            return self.description, f"the bag's {TOPIC_ROBOT_DESCRIPTION}", urdf_effort_limits(self.description, names)
        for robot in ROBOTS.values():
            if tuple(robot.joint_names) == names:
                return (viewer_description(robot.urdf_path),
                        f"the built-in robot {robot.name} (its joint names; the bag holds no {TOPIC_ROBOT_DESCRIPTION})",
                        np.asarray(robot.effort_limits, dtype=float))
        raise ValueError(f"the bag holds no {TOPIC_ROBOT_DESCRIPTION} and its joints {list(names)} are no built-in "
                         "robot's")

    @staticmethod
    def _at(times: list, rows: list, t: float):
        k = bisect.bisect_right(times, t) - 1
        return rows[max(k, 0)] if rows else None

    def state_at(self, t: float):
        return self._at(self._state_t, self.states, t)

    def reference_at(self, t: float):
        return self._at(self._reference_t, self.references, t)

    def diagnostics_at(self, t: float) -> dict | None:
        return self._at(self._diagnostics_t, self.diagnostics, t) if self._diagnostics_t and t >= self._diagnostics_t[0] \
            else None

    def window_at(self, t: float, window: SlidingWindow) -> SlidingWindow:
        """`window` refilled with the diagnostics of (t − window_s, t]."""
        window.rows.clear()
        start = bisect.bisect_left(self._diagnostics_t, t - window.window_s)
        for blocks in self.diagnostics[start:bisect.bisect_right(self._diagnostics_t, t)]:
            window.add(blocks)
        return window


class Replay:
    """The page of a recording: slider, play/pause, speed; a thread advances the time."""

    def __init__(self, recording: Recording, port: int) -> None:
        self.recording = recording
        self.page = ViewPage(port)
        text, source, limits = recording.robot()
        self.page.torque_limit = limits
        self.page.show_robot(text, source)
        gui = self.page.server.gui
        with gui.add_folder("Replay"):
            self.slider = gui.add_slider("sim time (s)", min=0.0, max=max(recording.end_s, 1e-3), step=1e-3,
                                         initial_value=0.0)
            self.play = gui.add_button("play / pause")
            self.speed = gui.add_dropdown("speed", SPEEDS, initial_value="×1")
            self.position = gui.add_markdown("")
        self.playing = False
        self.play.on_click(lambda _: setattr(self, "playing", not self.playing))
        self.stopped = threading.Event()

    def show(self, t: float) -> None:
        state = self.recording.state_at(t)
        self.page.set_joints(state[1], state[2])
        reference = self.recording.reference_at(t)
        if reference is not None:
            self.page.set_reference(reference[1], reference[2])
        self.recording.window_at(t, self.page.window)
        self.page.last_blocks = self.recording.diagnostics_at(t)
        self.position.content = f"replay at t = {state[0]:.3f} s of {self.recording.end_s:.3f} s" + (
            " (the last message)" if state[0] >= self.recording.end_s else "")

    def run(self) -> None:
        """Until stopped: advance while playing, redraw at RENDER_RATE_HZ, plots at PLOT_RATE_HZ."""
        last, plotted = time.monotonic(), 0.0
        while not self.stopped.wait(1.0 / RENDER_RATE_HZ):
            now = time.monotonic()
            if self.playing:
                speed = float(self.speed.value.lstrip("×"))
                t = min(self.slider.value + speed * (now - last), self.recording.end_s)
                self.slider.value = t
                if t >= self.recording.end_s:
                    self.playing = False
            last = now
            self.show(self.slider.value)
            self.page.render()
            if now - plotted >= 1.0 / PLOT_RATE_HZ:
                self.page.draw_plots()
                self.page.draw_status(None)
                plotted = now
