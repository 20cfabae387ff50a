"""A robot row (`RobotSpec`) from any fixed-base URDF: a file, or a `robot_description` string.

The rule, read from the URDF's text (standard-library XML, in URDF order):
  - controlled: every `revolute` and `continuous` joint, each with `<limit effort>` > 0;
  - held fixed (`held_joints`), not controlled: every `prismatic` joint (e.g. grippers);
  - ignored: `fixed` joints; refused: `floating` and `planar` joints (a fixed-base arm only);
  - effort limits from `<limit effort>`, D from `<dynamics damping>` (0 where absent), position
    limits from `<limit lower upper>` (continuous: ±inf).
Every mesh must resolve: relative to `mesh_dir` (the URDF's folder for a file, the current
directory for a string), `file://` absolute, `package://PKG/rest` through `ament_index_python`
when PKG is installed, else as PyBullet looks it up (`PKG/rest` relative to `mesh_dir`, which is
how pybullet_data's own URDFs name their meshes). PyBullet loads a file path: a file source is
loaded as it is when PyBullet finds its meshes itself; otherwise (a string, or a mesh found only
through the ament index) a copy with every mesh as an absolute path is written to a private
temporary folder, removed when the process exits.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import shutil
import tempfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path

from fxtsmc_robots.robots import RobotSpec

ROBOT_DESCRIPTION = "robot_description"  # how a URDF given as a string is named in messages
CONTROLLED_TYPES = ("revolute", "continuous")
HELD_TYPES = ("prismatic",)
REFUSED_TYPES = ("floating", "planar")
_temporary_folder: Path | None = None  # the written copies, one per content


class UnusableUrdf(ValueError):
    """A URDF the plant cannot use; the message names the file (or robot_description) and why."""


def _is_xml_text(source) -> bool:
    return isinstance(source, str) and source.lstrip().startswith("<")


def _float_attribute(element, attribute: str, default: float | None, where: str, joint: str) -> float:
    text = element.get(attribute) if element is not None else None
    if text is None:
        if default is None:
            raise UnusableUrdf(f"{where}: joint {joint!r} has no <limit {attribute}>")
        return default
    try:
        value = float(text)
    except ValueError:
        raise UnusableUrdf(f"{where}: joint {joint!r} has {attribute}={text!r}, not a number") from None
    if math.isnan(value):
        raise UnusableUrdf(f"{where}: joint {joint!r} has {attribute}={text!r}, not a number")
    return value


def _package_share(package: str) -> Path | None:
    """The share folder of an installed ROS package, None if it (or the ament index) is absent."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:
        return None
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError):
        return None


def _resolve_mesh(uri: str, mesh_dir: Path, where: str) -> tuple[Path, bool]:
    """(the mesh file, whether PyBullet finds it by itself); UnusableUrdf if it does not exist."""
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://"):].partition("/")
        share = _package_share(package)
        candidates = ([(share / rest, False)] if share is not None else []) + [(mesh_dir / package / rest, True)]
    elif uri.startswith("file://"):
        candidates = [(Path(uri[len("file://"):]), True)]
    else:
        candidates = [(mesh_dir / uri, True)]
    for path, found_by_pybullet in candidates:
        if path.is_file():
            return path.resolve(), found_by_pybullet
    raise UnusableUrdf(f"{where}: mesh {uri!r} does not resolve (looked for "
                       f"{', '.join(str(path) for path, _ in candidates)})")


def _write_private_copy(root, robot_name: str) -> Path:
    """The URDF tree written to this process's temporary folder, named by its content."""
    global _temporary_folder
    if _temporary_folder is None:
        _temporary_folder = Path(tempfile.mkdtemp(prefix="fxtsmc_urdf_"))
        atexit.register(shutil.rmtree, _temporary_folder, ignore_errors=True)
    ElementTree.indent(root)  # one element a line: PyBullet's parser fails on a URDF folded into one line
    text = ElementTree.tostring(root, encoding="unicode")  # (as `-p robot_description:=...` folds it: YAML)
    path = _temporary_folder / f"{robot_name}-{hashlib.sha256(text.encode()).hexdigest()[:16]}.urdf"
    if not path.exists():
        path.write_text(text)
    return path


def _parse(source, where: str):
    if _is_xml_text(source):
        text = source.lstrip()  # an XML declaration must come first
    else:
        path = Path(source)
        if not path.is_file():
            raise UnusableUrdf(f"{where}: no such file")
        text = path.read_text()
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise UnusableUrdf(f"{where}: does not parse as XML ({error})") from None
    if root.tag != "robot":
        raise UnusableUrdf(f"{where}: not a URDF (its root element is <{root.tag}>, not <robot>)")
    return root


def robot_from_urdf(source, *, name: str | None = None, mesh_dir=None, params_file=None) -> RobotSpec:
    """The `RobotSpec` of a fixed-base URDF by the rule above (module docstring).

    source: a URDF file path, or the URDF's XML text (a string starting with "<" after
    whitespace, as in a `robot_description` parameter); name: the row's name (default the
    `<robot name>`); mesh_dir: the folder relative mesh paths resolve against; params_file: the
    controller's parameters (None: none yet). Raises `UnusableUrdf` (a ValueError) naming the
    file, or "robot_description", and the reason.
    """
    from_text = _is_xml_text(source)
    where = ROBOT_DESCRIPTION if from_text else str(source)
    root = _parse(source, where)
    mesh_dir = Path(mesh_dir) if mesh_dir is not None else (Path.cwd() if from_text else Path(source).parent)

    joint_names, held_joints, effort_limits, damping, position_limits = [], [], [], [], []
    for joint in root.findall("joint"):
        joint_name, joint_type = joint.get("name"), joint.get("type")
        if joint_type in REFUSED_TYPES:
            raise UnusableUrdf(f"{where}: joint {joint_name!r} is {joint_type}; only a fixed-base arm "
                               f"(revolute, continuous, prismatic held, fixed joints) can be used")
        if joint_type in HELD_TYPES:
            held_joints.append(joint_name)
        if joint_type not in CONTROLLED_TYPES:
            continue
        limit = joint.find("limit")
        effort = _float_attribute(limit, "effort", None, where, joint_name)
        if not effort > 0:
            raise UnusableUrdf(f"{where}: joint {joint_name!r} has effort limit {effort:g} N·m; "
                               f"a controlled joint needs one > 0")
        if joint_type == "continuous":
            lower, upper = -math.inf, math.inf
        else:
            lower = _float_attribute(limit, "lower", 0.0, where, joint_name)  # URDF default 0
            upper = _float_attribute(limit, "upper", 0.0, where, joint_name)
            if not lower < upper:
                raise UnusableUrdf(f"{where}: revolute joint {joint_name!r} has limits lower={lower:g} "
                                   f"≥ upper={upper:g} rad, so it cannot move")
        joint_names.append(joint_name)
        effort_limits.append(effort)
        damping.append(_float_attribute(joint.find("dynamics"), "damping", 0.0, where, joint_name))
        position_limits.append((lower, upper))
    if not joint_names:
        raise UnusableUrdf(f"{where}: no movable joint to control (needs a revolute or continuous joint)")

    pybullet_finds_every_mesh = True
    for mesh in root.iter("mesh"):
        path, found_by_pybullet = _resolve_mesh(mesh.get("filename", ""), mesh_dir, where)
        pybullet_finds_every_mesh &= found_by_pybullet
        mesh.set("filename", str(path))  # absolute, for a written copy
    robot_name = name or root.get("name") or (ROBOT_DESCRIPTION if from_text else Path(source).stem)
    if from_text or not pybullet_finds_every_mesh:
        urdf_path = _write_private_copy(root, robot_name)
    else:
        urdf_path = Path(source)
    return RobotSpec(
        name=robot_name,
        urdf_path=urdf_path,
        joint_names=tuple(joint_names),
        damping=tuple(damping),
        effort_limits=tuple(effort_limits),
        params_file=None if params_file is None else Path(params_file),
        position_limits=tuple(position_limits),
        held_joints=tuple(held_joints),
    )
