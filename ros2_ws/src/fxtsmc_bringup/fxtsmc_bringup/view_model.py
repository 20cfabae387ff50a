"""What the live view (`fxtsmc view`, docs/view.md) shows, without ROS and without the page.

- `UrdfKinematics`: the robot of a URDF's text (as /robot_description carries it), its link frames
  for a joint vector by the URDF's own kinematics (yourdfpy), equal to the plant's link poses
  (fxtsmc_sim.link_poses, tests/test_view.py) to 1e-9; the meshes that cannot be found.
- `SlidingWindow`: the controller's diagnostics over the last `window_s` of sim time (e, s, τ,
  k(t)), and the RMS of e over the last second.
- `gate`: which HTTP requests the view's server answers: only those for 127.0.0.1/localhost at its
  own port (DNS rebinding), and a WebSocket (the channel that drives the view) only from a page
  whose Origin is the view's own, so that another web site open in the same browser cannot set
  gains through it.
- `parameter_text` / `parameter_value`: a parameter's value as a page field shows it and back.
"""

from __future__ import annotations

import io
import math
import socket
import xml.etree.ElementTree as ElementTree
from collections import deque
from pathlib import Path
from urllib.parse import unquote, urlparse

import numpy as np
import yaml

WINDOW_S = 5.0  # sim s: the plots' sliding window
RMS_WINDOW_S = 1.0  # sim s: the status's RMS e
MAX_PLOT_POINTS = 600  # per series: what a page redraws at its rate


def mesh_path(filename: str, urdf_dir: Path | None) -> Path | None:
    """The file a URDF's `<mesh filename>` names, if it is a local one (file:// URI, absolute or
    relative path); None for package:// (resolved by whoever wrote the description)."""
    parsed = urlparse(filename)
    if parsed.scheme == "file":
        return Path(unquote(parsed.path))
    if parsed.scheme == "":
        path = Path(filename)
        return path if path.is_absolute() or urdf_dir is None else urdf_dir / path
    return None


def missing_meshes(urdf_text: str, urdf_dir: Path | None = None) -> list[str]:
    """The `<mesh filename>`s of the URDF that name no file here (in their order, once each)."""
    missing = []
    for mesh in ElementTree.fromstring(urdf_text.lstrip()).iter("mesh"):
        name = mesh.get("filename", "")
        path = mesh_path(name, urdf_dir)
        if (path is None or not path.is_file()) and name not in missing:
            missing.append(name)
    return missing


def _without_meshes(urdf_text: str, missing: list[str]) -> str:
    """The URDF's text with every visual/collision whose mesh is missing left out, so that the rest
    of the robot still loads and draws (its frames always do)."""
    root = ElementTree.fromstring(urdf_text.lstrip().split("?>", 1)[-1] if urdf_text.lstrip().startswith("<?xml")
                                  else urdf_text.lstrip())
    for link in root.iter("link"):
        for kind in ("visual", "collision"):
            for element in list(link.findall(kind)):
                mesh = element.find("geometry/mesh")
                if mesh is not None and mesh.get("filename", "") in missing:
                    link.remove(element)
    return ElementTree.tostring(root, encoding="unicode")


def _file_uri_handler(fname: str) -> str:
    """yourdfpy's filename_handler: file:// URIs (viewer_description's) as paths."""
    parsed = urlparse(fname)
    return unquote(parsed.path) if parsed.scheme == "file" else fname


class UrdfKinematics:
    """A URDF's robot and its forward kinematics (yourdfpy): link frames in the root link's frame."""

    def __init__(self, urdf_text: str, *, load_meshes: bool = True, urdf_dir: Path | None = None) -> None:
        import yourdfpy  # loads trimesh (0.5 s): only a view that has a robot to show needs it

        if not isinstance(urdf_text, str) or not urdf_text.strip().startswith("<"):
            raise ValueError(f"robot_description: expected the URDF's XML text, got {str(urdf_text)[:60]!r}")
        self.missing_meshes = missing_meshes(urdf_text, urdf_dir)
        text = _without_meshes(urdf_text, self.missing_meshes) if self.missing_meshes else urdf_text
        self.urdf = yourdfpy.URDF.load(io.StringIO(text), build_scene_graph=True, load_meshes=load_meshes,
                                       build_collision_scene_graph=False, load_collision_meshes=False,
                                       filename_handler=_file_uri_handler)
        self.joint_names = tuple(self.urdf.actuated_joint_names)
        self.root = self.urdf.base_link
        self.links = tuple(self.urdf.link_map)

    def configuration(self, names, q) -> np.ndarray:
        """The URDF's actuated-joint vector from a joint state's names and positions (joints it
        does not name stay at 0)."""
        by_name = dict(zip(names, np.asarray(q, dtype=float)))
        return np.array([by_name.get(name, 0.0) for name in self.joint_names])

    def link_frames(self, cfg: np.ndarray) -> dict[str, np.ndarray]:
        """{link: 4×4 pose in the root link's frame} at the actuated-joint vector `cfg`."""
        self.urdf.update_cfg(np.asarray(cfg, dtype=float))
        return {link: np.array(self.urdf.get_transform(link, self.root)) for link in self.links}

    def joint_transform(self, parent: str, child: str, cfg: np.ndarray) -> np.ndarray:
        """T_parent_child (4×4) at `cfg`: the child link's frame in its parent's."""
        self.urdf.update_cfg(np.asarray(cfg, dtype=float))
        return np.array(self.urdf.get_transform(child, parent))


class SlidingWindow:
    """The controller's diagnostics (decoded blocks) over the last `window_s` of sim time. A time
    that goes back (a reset) starts the window again."""

    def __init__(self, window_s: float = WINDOW_S) -> None:
        self.window_s = window_s
        self.rows: deque = deque()  # (t, e, s, tau, k)

    def add(self, blocks: dict) -> None:
        t = float(blocks["t"][0])
        if self.rows and t < self.rows[-1][0]:
            self.rows.clear()
        self.rows.append((t, np.array(blocks["e"]), np.array(blocks["s"]), np.array(blocks["tau"]),
                          float(blocks["k"][0])))
        while self.rows and self.rows[0][0] < t - self.window_s:
            self.rows.popleft()

    def series(self, max_points: int = MAX_PLOT_POINTS) -> dict[str, np.ndarray]:
        """{"t": (m,), "e"/"s"/"tau": (m, n), "k": (m,)} of at most max_points rows (evenly thinned)."""
        rows = list(self.rows)
        if len(rows) > max_points:
            rows = [rows[i] for i in np.linspace(0, len(rows) - 1, max_points).round().astype(int)]
        if not rows:
            return {}
        return {"t": np.array([r[0] for r in rows]), "e": np.array([r[1] for r in rows]),
                "s": np.array([r[2] for r in rows]), "tau": np.array([r[3] for r in rows]),
                "k": np.array([r[4] for r in rows])}

    def rms_e(self, over_s: float = RMS_WINDOW_S) -> np.ndarray | None:
        """RMS of e per joint over the last `over_s` of sim time (None before any)."""
        if not self.rows:
            return None
        t_end = self.rows[-1][0]
        e = np.array([r[1] for r in self.rows if r[0] >= t_end - over_s])
        return np.sqrt(np.mean(e ** 2, axis=0))


# ---------------------------------------------------------------- the server's gate

LOOPBACK_HOSTS = ("127.0.0.1", "localhost")
DEFAULT_PORT = 8080


def port_in_use(port: int) -> bool:
    """Whether 127.0.0.1:port cannot be bound (another server has it)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        try:
            probe.bind(("127.0.0.1", port))
        except OSError:
            return True
    return False


def view_url(port: int) -> str:
    return f"http://127.0.0.1:{port}/"


def allowed_origins(port: int) -> set[str]:
    return {f"http://{host}:{port}" for host in LOOPBACK_HOSTS}


def gate(port: int, host_header: str | None, origin: str | None, websocket: bool) -> str | None:
    """Why the view refuses a request (None: answered). Every request must be addressed to the
    loopback at the view's port (the Host header: a foreign name rebound to 127.0.0.1 is refused);
    a WebSocket, the channel that sets gains, must come from the view's own page (its Origin)."""
    if host_header not in {f"{host}:{port}" for host in LOOPBACK_HOSTS}:
        return f"Host {host_header!r} is not this view (127.0.0.1:{port})"
    if websocket and origin not in allowed_origins(port):
        return f"Origin {origin!r} is not this view's page (http://127.0.0.1:{port})"
    return None


# ---------------------------------------------------------------- parameters as fields

def parameter_text(value) -> str:
    """A parameter's value as a page field shows it: lists as `a, b, c`, the rest as YAML writes it."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return ", ".join(_number_text(v) for v in value)
    if isinstance(value, float):
        return _number_text(value)
    return str(value).lower() if isinstance(value, bool) else str(value)


def _number_text(v) -> str:
    return repr(float(v)) if isinstance(v, (float, np.floating)) else str(v)


def parameter_value(text: str, like):
    """The value of a page field's text, of the kind of the parameter's current value `like`
    (a list of floats, float, int, bool, str). ValueError naming what was expected."""
    text = text.strip()
    if isinstance(like, str):
        return text
    try:
        if isinstance(like, (list, tuple, np.ndarray)):
            parsed = yaml.safe_load(f"[{text}]")
            kind = float if len(like) == 0 or isinstance(like[0], (float, np.floating)) else type(like[0])
            return [kind(v) for v in parsed]
        parsed = yaml.safe_load(text)
    except (yaml.YAMLError, TypeError, ValueError):
        raise ValueError(f"expected {type(like).__name__} values, got {text!r}") from None
    if isinstance(like, bool):
        if not isinstance(parsed, bool):
            raise ValueError(f"expected true or false, got {text!r}")
        return parsed
    if isinstance(like, int):
        if not isinstance(parsed, int) or isinstance(parsed, bool):
            raise ValueError(f"expected an integer, got {text!r}")
        return parsed
    if isinstance(like, float):
        if not isinstance(parsed, (int, float)) or isinstance(parsed, bool) or not math.isfinite(float(parsed)):
            raise ValueError(f"expected a real number, got {text!r}")
        return float(parsed)
    raise ValueError(f"cannot edit a parameter of type {type(like).__name__}")
