"""Node `fxtsmc_view`: the arm and the controller live in a browser page (docs/view.md).

    ros2 run fxtsmc_bringup view [--ros-args -p port:=8080]      (or `fxtsmc view [--port N]`)

A local web page served by this process on 127.0.0.1 only (viser: its page ships in its wheel, no
internet, no build step); the URL is printed. Only the page it serves may drive it
(viser_internals.gated_serve: Host and Origin). What it shows:
- the arm in 3D from /robot_description (the URDF's text; the plant's own `robot_description`,
  `urdf` or `scenario` parameter while nobody publishes it), moved by /joint_states through the
  URDF's kinematics (view_model.UrdfKinematics, equal to the plant's link poses), and the
  reference q_d (/reference) as a ghost; the page is redrawn at most RENDER_RATE_HZ;
- plots of e, s, τ (and its limit) and k(t) over a sliding window of sim time
  (/fxtsmc_controller/diagnostics), and the status: RMS e over the last second, law, switching
  (the diagnostics), real-time factor, late commands, watchdog (/diagnostics, the plant's);
- every parameter of the controller as a field, set through its SetParameters service (the path
  of `ros2 param set`) when "Set the edited fields" is pressed (nothing is sent while typing): an
  accepted set shows the sim time of the step it took effect at, a
  refused one the node's reason; read-only ones are shown, not editable. Reset (the plant's
  ~/reset) and, in free mode, the plant's real-time factor.
Every reader is keep-last and best-effort: the view never paces the graph, and a stopped view
delays nothing (the plant's epoch acknowledgement and the nodes' flush wait only for reliable
readers).
"""

from __future__ import annotations

import queue
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import DescribeParameters, GetParameters, ListParameters, SetParameters
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

import viser
from viser.extras import ViserUrdf

from fxtsmc_bringup.viser_internals import gated_serve
from fxtsmc_bringup.view_model import (DEFAULT_PORT, SlidingWindow, UrdfKinematics, parameter_text, parameter_value,
                                       port_in_use, view_url)
from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py.transforms import TOPIC_ROBOT_DESCRIPTION
from fxtsmc_node.node_main import spin_node
from fxtsmc_node.parameter_table import ParameterError
from fxtsmc_robots.urdf_robot import viewer_description
from fxtsmc_sim.robot_source import scenario_of

NODE_NAME = "fxtsmc_view"
CONTROLLER = "/fxtsmc_controller"
PLANT = "/fxtsmc_plant"
RENDER_RATE_HZ = 30.0  # wall: the scene is redrawn at most this often, whatever the loop's rate (≤ 60)
PLOT_RATE_HZ = 5.0  # wall: plots and status
SERVICE_PERIOD_S = 0.05  # wall: the page's requests are sent from the executor's thread this often
DESCRIPTION_WAIT_S = 2.0  # wall: then the plant's parameters are asked for the robot
WATCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE)
STREAM_WATCH_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.BEST_EFFORT,
                              durability=DurabilityPolicy.VOLATILE)
# /robot_description is latched (transient local): a reader must be reliable and transient local to get
# it; its writer keeps one message, so this reader never paces anything.
DESCRIPTION_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
GHOST_COLOR = (0.35, 0.65, 1.0, 0.35)
JOINT_COLORS = ("#d62728", "#1f77b4", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f")


def _figure(values: dict, key: str) -> str:
    """A status figure (a string) to 3 digits, or as it is when it is no number ('–' when absent)."""
    try:
        return f"{float(values[key]):.3g}"
    except (KeyError, ValueError):
        return values.get(key, "–")


class ViewPage:
    """The page (viser) and what it shows; fed by ViewNode (live) or view_replay (a bag)."""

    def __init__(self, port: int, log=print) -> None:
        if port_in_use(port):
            raise ParameterError(f"port: 127.0.0.1:{port} is in use")
        self.refusals: list[str] = []
        with gated_serve(port, self.refusals.append):
            self.server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
        if self.server.get_port() != port:  # taken between the look and the bind
            self.server.stop()
            raise ParameterError(f"port: 127.0.0.1:{port} is in use")
        self.port = port
        self.log = log
        self.kinematics: UrdfKinematics | None = None
        self.reach = 1.0
        self.server.scene.set_up_direction("+z")
        self.server.on_client_connect(lambda client: self._aim(client) if self.kinematics is not None else None)
        self.arm = self.ghost = None
        gui = self.server.gui
        self.status = gui.add_markdown("**Waiting for the graph**: no /robot_description or plant yet.")
        self.robot_note = gui.add_markdown("")
        self.window = SlidingWindow()
        self.last_blocks: dict | None = None
        self.gain_set_times: dict[int, float] = {}  # gain-set count -> sim time of the first step with it
        self.plots: dict = {}
        self.torque_limit: np.ndarray | None = None
        self._cfg = self._ghost_cfg = None
        self._drawn = self._ghost_drawn = None
        self._plot_tabs = gui.add_folder("Plots (sliding window of sim time)")
        self.controls = gui.add_folder("Controller parameters")

    # ------------------------------------------------------------ the robot

    def show_robot(self, urdf_text: str, source: str) -> None:
        try:
            kinematics = UrdfKinematics(urdf_text)
        except Exception as error:  # an unusable URDF: said on the page, the rest goes on
            self.robot_note.content = f"**Robot**: cannot load the URDF from {source}: {error}"
            return
        for old in (self.arm, self.ghost):
            if old is not None:
                old.remove()
        self.kinematics = kinematics
        self.arm = ViserUrdf(self.server, kinematics.urdf, root_node_name="/arm")
        self.ghost = ViserUrdf(self.server, kinematics.urdf, root_node_name="/reference",
                               mesh_color_override=GHOST_COLOR)
        for link in kinematics.links:  # the frames, shown also where a mesh is missing
            self.server.scene.add_frame(f"/arm_frames/{link}", axes_length=0.05, axes_radius=0.003)
        missing = kinematics.missing_meshes
        self.robot_note.content = (f"**Robot** {kinematics.urdf.robot.name} from {source}: "
                                   f"{len(kinematics.joint_names)} joints" +
                                   (f"; **meshes not found** (frames shown): {', '.join(missing)}" if missing else ""))
        self._drawn = self._ghost_drawn = None
        frames = kinematics.link_frames(np.zeros(len(kinematics.joint_names)))
        self.reach = max(0.3, max(float(np.linalg.norm(pose[:3, 3])) for pose in frames.values()))
        for client in self.server.get_clients().values():
            self._aim(client)
        self.log(f"robot {kinematics.urdf.robot.name} from {source}" +
                 (f"; meshes not found: {', '.join(missing)}" if missing else ""))

    def _aim(self, client) -> None:
        """The camera on the whole arm (its reach from the root at q = 0)."""
        client.camera.up_direction = (0.0, 0.0, 1.0)
        client.camera.position = (1.6 * self.reach, 1.6 * self.reach, 1.1 * self.reach)
        client.camera.look_at = (0.0, 0.0, 0.4 * self.reach)

    def set_joints(self, names, q) -> None:
        if self.kinematics is not None:
            self._cfg = self.kinematics.configuration(names, q)

    def set_reference(self, names, q_d) -> None:
        if self.kinematics is not None:
            self._ghost_cfg = self.kinematics.configuration(names, q_d)

    def render(self) -> None:
        """Redraw the arm, its frames and the ghost where they changed (called at RENDER_RATE_HZ)."""
        if self.kinematics is None:
            return
        if self._cfg is not None and (self._drawn is None or not np.array_equal(self._cfg, self._drawn)):
            self.arm.update_cfg(self._cfg)
            for link, pose in self.kinematics.link_frames(self._cfg).items():
                frame = self.server.scene.add_frame(f"/arm_frames/{link}", axes_length=0.05, axes_radius=0.003)
                frame.position = pose[:3, 3]
                frame.wxyz = viser.transforms.SO3.from_matrix(pose[:3, :3]).wxyz
            self._drawn = self._cfg.copy()
        if self._ghost_cfg is not None and (self._ghost_drawn is None
                                            or not np.array_equal(self._ghost_cfg, self._ghost_drawn)):
            self.ghost.update_cfg(self._ghost_cfg)
            self._ghost_drawn = self._ghost_cfg.copy()

    # ------------------------------------------------------------ plots and status

    def add_diagnostics(self, blocks: dict) -> None:
        if self.last_blocks is not None and float(blocks["t"][0]) < float(self.last_blocks["t"][0]):
            self.gain_set_times.clear()  # a new run (reset)
        self.window.add(blocks)
        self.last_blocks = blocks
        count = int(blocks["gain_updates"][0])  # the controller's gain sets so far: where each took effect
        self.gain_set_times.setdefault(count, float(blocks["t"][0]))

    def draw_plots(self) -> None:
        series = self.window.series()
        if not series:
            return
        uplot = viser.uplot
        n = series["e"].shape[1]
        for key, title in (("e", "e = q − q_d (rad)"), ("s", "s (rad/s), eq. (7)"), ("tau", "τ (N·m)"),
                           ("k", "k(t) (N·m)")):
            columns = [series[key][:, j] for j in range(n)] if key != "k" else [series["k"]]
            labels = [f"joint {j + 1}" for j in range(n)] if key != "k" else ["k"]
            if key == "tau" and self.torque_limit is not None:  # the limit, one line per joint
                columns += [np.full_like(series["t"], self.torque_limit[j]) for j in range(n)]
                labels += [f"limit {j + 1}" for j in range(n)]
            data = (series["t"], *columns)
            if key not in self.plots:
                with self._plot_tabs:
                    self.plots[key] = self.server.gui.add_uplot(
                        data=data, title=title, aspect=2.0, scales={"x": uplot.Scale(time=False)},
                        series=(uplot.Series(label="t (s)"),
                                *(uplot.Series(label=label, stroke=JOINT_COLORS[i % n % len(JOINT_COLORS)],
                                               width=1, dash=[4, 4] if label.startswith("limit") else None)
                                  for i, label in enumerate(labels))))
            elif len(self.plots[key].data) == len(data):
                self.plots[key].data = data

    def draw_status(self, plant: dict | None) -> None:
        lines = []
        rms = self.window.rms_e()
        blocks = self.last_blocks
        if blocks is not None:
            names = fx.diagnostics_names(blocks)
            lines.append(f"**t** = {float(blocks['t'][0]):.3f} s · **law** {names['law']} · "
                         f"**switching** {names['switching']} · gain sets {int(blocks['gain_updates'][0])}")
        if rms is not None:
            lines.append("**RMS e (last 1 s)**: " + ", ".join(f"{v:.3g}" for v in rms) + " rad")
        if plant:
            lines.append(f"**plant** {plant.get('mode', '?')} · running {plant.get('running', '?')} · "
                         f"real-time factor {_figure(plant, 'real_time_factor_now')} (set "
                         f"{_figure(plant, 'real_time_factor_set')}) · late commands (last s) "
                         f"{_figure(plant, 'late_commands_last_s')} · watchdog tripped "
                         f"{plant.get('watchdog_tripped', '–')}")
        if lines:
            self.status.content = "  \n".join(lines)

    def stop(self) -> None:
        self.server.stop()


class ViewNode(Node):
    NODE_NAME = NODE_NAME

    def __init__(self) -> None:
        super().__init__(NODE_NAME)
        port = self.declare_parameter("port", DEFAULT_PORT).value
        if not isinstance(port, int) or not 1 <= port <= 65535:
            raise ParameterError(f"port: expected an integer in 1..65535, got {port!r}")
        self.page = ViewPage(port, log=lambda text: self.get_logger().info(text))
        print(f"{NODE_NAME}: open {view_url(port)} in a browser (served on 127.0.0.1 only)", flush=True)
        self.requests: queue.SimpleQueue = queue.SimpleQueue()  # from the page's thread to the executor's
        self.plant_status: dict | None = None
        self._joint_names: tuple = ()
        self._description_at = time.monotonic()
        self._described = False
        self._fields: dict = {}
        self._asked_parameters = False
        self._values: dict = {}
        self._view_clients = {name: self.create_client(kind, f"{node}/{name.split(':')[0]}")
                         for name, kind, node in (("list_parameters", ListParameters, CONTROLLER),
                                                  ("describe_parameters", DescribeParameters, CONTROLLER),
                                                  ("get_parameters", GetParameters, CONTROLLER),
                                                  ("set_parameters", SetParameters, CONTROLLER),
                                                  ("set_parameters:plant", SetParameters, PLANT),
                                                  ("get_parameters:plant", GetParameters, PLANT),
                                                  ("reset", Trigger, PLANT))}
        self.create_subscription(String, TOPIC_ROBOT_DESCRIPTION, self._on_description, DESCRIPTION_QOS)
        self.create_subscription(JointState, fx.TOPIC_JOINT_STATES, self._on_state, WATCH_QOS)
        self.create_subscription(JointTrajectory, fx.TOPIC_REFERENCE, self._on_reference, WATCH_QOS)
        self.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS, self._on_diagnostics, STREAM_WATCH_QOS)
        self.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, self._on_status, STREAM_WATCH_QOS)
        self.create_timer(1.0 / RENDER_RATE_HZ, self.page.render)
        self.create_timer(1.0 / PLOT_RATE_HZ, self._on_plot_timer)
        self.create_timer(SERVICE_PERIOD_S, self._on_service_timer)
        self._add_plant_controls()

    # ------------------------------------------------------------ topics

    def _on_description(self, msg: String) -> None:
        self._described = True
        self.page.show_robot(msg.data, TOPIC_ROBOT_DESCRIPTION)

    def _on_state(self, msg: JointState) -> None:
        self._joint_names = tuple(msg.name)
        self.page.set_joints(msg.name, msg.position)

    def _on_reference(self, msg: JointTrajectory) -> None:
        if msg.points:
            self.page.set_reference(msg.joint_names, msg.points[0].positions)

    def _on_diagnostics(self, msg: Float64MultiArray) -> None:
        try:
            self.page.add_diagnostics(fx.decode_blocks(msg))
        except (ValueError, KeyError) as error:
            self.get_logger().warning(f"diagnostics not shown: {error}", throttle_duration_sec=5.0)

    def _on_status(self, msg: DiagnosticArray) -> None:
        values = fx.status_values(msg, "fxtsmc_plant")
        if values is not None:
            self.plant_status = values

    def _on_plot_timer(self) -> None:
        self.page.draw_plots()
        self.page.draw_status(self.plant_status)
        if not self._described and time.monotonic() - self._description_at > DESCRIPTION_WAIT_S:
            self._ask_plant_for_robot()
        if not self._asked_parameters and self._view_clients["list_parameters"].service_is_ready():
            self._ask_parameters()

    # ------------------------------------------------------------ the robot from the plant's parameters

    def _ask_plant_for_robot(self) -> None:
        client = self._view_clients["get_parameters:plant"]
        self._description_at = time.monotonic()
        if not client.service_is_ready():
            return
        names = ["urdf", "robot_description", "robot_description_root", "scenario"]
        future = client.call_async(GetParameters.Request(names=names))
        future.add_done_callback(lambda f: self._on_plant_robot(dict(zip(
            names, (parameter_value_to_python(v) for v in f.result().values)))))

    def _on_plant_robot(self, values: dict) -> None:
        if self._described:
            return
        try:
            scenario = scenario_of(values["scenario"] or None, urdf=values["urdf"] or None,
                                   robot_description=values["robot_description"] or None,
                                   robot_description_root=values["robot_description_root"] or None)
            text = (viewer_description(values["robot_description"], mesh_dir=values["robot_description_root"] or None)
                    if values["robot_description"] else viewer_description(scenario.robot.urdf_path))
            self.page.torque_limit = np.asarray(scenario.robot.effort_limits, dtype=float)
        except (ValueError, KeyError, OSError) as error:
            self.page.robot_note.content = f"**Robot**: the plant's parameters name no robot shown here: {error}"
            self._described = True
            return
        self._described = True
        self.page.show_robot(text, "the plant's parameters (no /robot_description yet)")

    # ------------------------------------------------------------ parameters as fields

    def _ask_parameters(self) -> None:
        self._asked_parameters = True  # once
        future = self._view_clients["list_parameters"].call_async(ListParameters.Request())
        future.add_done_callback(self._on_list)

    def _on_list(self, future) -> None:
        names = sorted(n for n in future.result().result.names if n != "use_sim_time")
        describe = self._view_clients["describe_parameters"].call_async(DescribeParameters.Request(names=names))
        values = self._view_clients["get_parameters"].call_async(GetParameters.Request(names=names))
        describe.add_done_callback(lambda d: values.add_done_callback(
            lambda v: self._make_fields(names, d.result().descriptors, v.result().values)))

    def _make_fields(self, names, descriptors, values) -> None:
        gui = self.page.server.gui
        self._fields.clear()
        with self.page.controls:
            for name, descriptor, value in zip(names, descriptors, values):
                python = parameter_value_to_python(value)
                self._values[name] = python
                field = gui.add_text(name, parameter_text(python), disabled=descriptor.read_only,
                                     hint=(descriptor.description or name)[:200] +
                                     (" (read-only)" if descriptor.read_only else ""))
                note = gui.add_markdown("")
                self._fields[name] = (field, note)
            apply = gui.add_button("Set the edited fields (SetParameters)")
            apply.on_click(lambda _: self.requests.put(("apply",)))
        self.get_logger().info(f"{len(names)} controller parameters shown")

    def _add_plant_controls(self) -> None:
        gui = self.page.server.gui
        with gui.add_folder("Plant"):
            reset = gui.add_button("Reset (the plant's ~/reset)")
            reset.on_click(lambda _: self.requests.put(("reset",)))
            rtf = gui.add_number("real-time factor (free mode)", 1.0, min=0.01, step=0.05)
            rtf.on_update(lambda event: self.requests.put(("rtf", float(event.target.value))))
            self._plant_note = gui.add_markdown("")

    def _on_service_timer(self) -> None:
        while True:
            try:
                request = self.requests.get_nowait()
            except queue.Empty:
                return
            if request[0] == "apply":  # each edited field in a SetParameters of its own: its own answer
                for name, (field, note) in self._fields.items():
                    if not field.disabled and field.value != parameter_text(self._values[name]):
                        self._set_controller(name, field.value)
            elif request[0] == "reset":
                self._call(self._view_clients["reset"], Trigger.Request(),
                           lambda r: setattr(self._plant_note, "content", f"reset: {r.message}"))
            elif request[0] == "rtf":
                parameter = Parameter("real_time_factor", value=request[1]).to_parameter_msg()
                self._call(self._view_clients["set_parameters:plant"], SetParameters.Request(parameters=[parameter]),
                           lambda r: setattr(self._plant_note, "content", "real-time factor " + (
                               "set" if r.results[0].successful else f"refused: {r.results[0].reason}")))

    def _call(self, client, request, done) -> None:
        if not client.service_is_ready():
            self._plant_note.content = f"{client.srv_name}: not available (is the graph running?)"
            return
        client.call_async(request).add_done_callback(lambda f: done(f.result()))

    def _set_controller(self, name: str, text: str) -> None:
        field, note = self._fields[name]
        try:
            value = parameter_value(text, self._values[name])
        except ValueError as error:
            note.content = f"⚠ not sent: {error}"
            return
        blocks = self.page.last_blocks
        updates_before = int(blocks["gain_updates"][0]) if blocks is not None else 0
        message = Parameter(name, value=value).to_parameter_msg()
        future = self._view_clients["set_parameters"].call_async(SetParameters.Request(parameters=[message]))
        future.add_done_callback(lambda f: self._on_set(name, value, f.result().results[0], updates_before))

    def _on_set(self, name, value, result, updates_before: int) -> None:
        field, note = self._fields[name]
        if not result.successful:
            note.content = f"⚠ refused: {result.reason}"
            self.get_logger().info(f"{name} refused: {result.reason}")
            return
        self._values[name] = value
        field.value = parameter_text(value)
        note.content = "accepted; waiting for the step it takes effect at"
        self._watch_effect(name, updates_before, time.monotonic())

    def _watch_effect(self, name: str, updates_before: int, since: float) -> None:
        """Show the sim time of the first diagnostics whose gain-set count has gone up."""
        def look() -> None:
            field, note = self._fields[name]
            at = self.page.gain_set_times.get(updates_before + 1)
            if at is not None:
                note.content = f"✓ accepted; in force from the step at t = {at:.4f} s"
                self.get_logger().info(f"{name} accepted; in force from the step at t = {at:.4f} s")
                timer.cancel()
            elif time.monotonic() - since > 10.0:
                note.content = "✓ accepted (no control step since: is the graph running?)"
                timer.cancel()

        timer = self.create_timer(SERVICE_PERIOD_S, look)

    def destroy_node(self) -> None:
        self.page.stop()
        super().destroy_node()


def main(args=None) -> None:
    spin_node(ViewNode, args)


if __name__ == "__main__":
    main()
