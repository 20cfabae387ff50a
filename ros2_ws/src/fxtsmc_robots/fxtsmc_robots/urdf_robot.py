"""A robot row (`RobotSpec`) from any fixed-base URDF: a file, or a `robot_description` string.

The rule, read from the URDF's text (standard-library XML, in URDF order):
  - controlled: every `revolute` and `continuous` joint, each with `<limit effort>` > 0;
  - held fixed (`held_joints`), not controlled: every `prismatic` joint (e.g. grippers);
  - ignored: `fixed` joints; refused: `floating` and `planar` joints (a fixed-base arm only);
  - effort limits from `<limit effort>`, D from `<dynamics damping>` (0 where absent), position
    limits from `<limit lower upper>` (continuous: ±inf).
  - refused, naming the joint: a controlled joint with `<mimic>` (PyBullet's loader ignores it, so
    the plant would drive the joint on its own, not as the URDF couples it); a prismatic joint
    with a controlled joint beyond it (held, it would change the arm's geometry under load
    while the controller and the designer take it as rigid: only end-of-chain prismatic joints,
    grippers, are held); a controlled joint that moves no mass (every link beyond it has an
    `<inertial>` of zero mass and zero inertia: H(q) is singular there; a link without `<inertial>`
    is PyBullet's default, mass 1 kg and inertia diag(1, 1, 1) kg·m²).
  - inertia: every `<inertial><inertia>` tensor must be one PyBullet accepts. PyBullet (with
    URDF_USE_INERTIA_FROM_FILE, as the plant and the designer load it) diagonalises the tensor and
    zeroes it, printing "Bad inertia tensor properties, setting inertia to zero", when a principal
    moment is negative or a triangle inequality I_a + I_b ≥ I_c fails: the link would then turn
    without inertia. Such a tensor is refused, naming the link and the inequality
    (`inertia_problem`), unless `repair_inertia`: then `repaired_inertia` raises it (negative
    principal moments to 0, then the smallest to INERTIA_REPAIR_MARGIN (I_max − I_mid), which meets
    every inequality), keeps its principal axes, and the plant and the designer load the repaired
    copy (the same model in both).
Every mesh must resolve: relative to `mesh_dir` (the URDF's folder for a file; for a string,
the folder given as `robot_description_root`, else the current directory), `file://` absolute,
`package://PKG/rest` through `ament_index_python` when PKG is installed, else as PyBullet looks
it up (`PKG/rest` relative to `mesh_dir`, which is how pybullet_data's own URDFs name their
meshes: `package://meshes/...` beside the URDF). PyBullet loads a file path: a file source is
loaded as it is when PyBullet finds its meshes itself; otherwise (a string, or a mesh found only
through the ament index) a copy with every mesh as an absolute path is written to a private
temporary folder, removed when the process exits. `viewer_description` gives the URDF's text
for /robot_description with every mesh as an absolute `file://` URI, which a viewer on this
machine resolves whatever its own package path.
"""

from __future__ import annotations

import atexit
import hashlib
import math
import re
import shutil
import tempfile
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from fxtsmc_robots.robots import RobotSpec

ROBOT_DESCRIPTION = "robot_description"  # how a URDF given as a string is named in messages
# the folder a robot_description's relative (and package-less package://) meshes resolve from
ROBOT_DESCRIPTION_ROOT = "robot_description_root"
CONTROLLED_TYPES = ("revolute", "continuous")
HELD_TYPES = ("prismatic",)
REFUSED_TYPES = ("floating", "planar")
_temporary_folder: Path | None = None  # the written copies, one per content
INERTIA_REPAIR_MARGIN = 1.001  # the smallest principal moment raised to this times (I_max − I_mid)
INERTIA_NAMES = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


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


def _tensor(inertia) -> np.ndarray:
    ixx, ixy, ixz, iyy, iyz, izz = (float(inertia.get(name, "0")) for name in INERTIA_NAMES)
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def inertia_problem(tensor) -> str | None:
    """Why PyBullet rejects (and zeroes) a 3×3 inertia tensor, None if it accepts it: a negative
    principal moment, or the triangle inequality it breaks (I1 ≤ I2 ≤ I3 the principal moments)."""
    moments = np.linalg.eigvalsh(np.asarray(tensor, dtype=float))
    scale = max(float(np.abs(moments).max()), 1e-300)
    if moments[0] < -1e-12 * scale:
        return f"principal moment {moments[0]:.4g} kg·m² < 0 (principal moments {_moments(moments)})"
    if moments[0] + moments[1] < moments[2] * (1 - 1e-12):
        return (f"principal moments {_moments(moments)} break the triangle inequality I1 + I2 ≥ I3: "
                f"{moments[0] + moments[1]:.4g} < {moments[2]:.4g}")
    return None


def _moments(moments) -> str:
    return ", ".join(f"{m:.4g}" for m in moments)


def repaired_inertia(tensor) -> np.ndarray:
    """The tensor with its principal axes kept and its principal moments raised (module docstring):
    negative ones to 0, then the smallest to INERTIA_REPAIR_MARGIN (I3 − I2) if below it."""
    moments, axes = np.linalg.eigh(np.asarray(tensor, dtype=float))
    moments = np.maximum(moments, 0.0)
    moments[0] = max(moments[0], INERTIA_REPAIR_MARGIN * (moments[2] - moments[1]))
    return axes @ np.diag(moments) @ axes.T


def _check_inertias(root, where: str, repair: bool) -> list[str]:
    """Refuse (UnusableUrdf) or repair in `root` every tensor PyBullet rejects; the repairs made,
    one line each."""
    repairs = []
    for link in root.findall("link"):
        inertia = link.find("inertial/inertia")
        if inertia is None:
            continue
        try:
            tensor = _tensor(inertia)
        except ValueError:
            raise UnusableUrdf(f"{where}: link {link.get('name')!r} has an <inertia> that is not numbers") from None
        problem = inertia_problem(tensor)
        if problem is None:
            continue
        if not repair:
            raise UnusableUrdf(f"{where}: link {link.get('name')!r}: inertia tensor PyBullet rejects and zeroes: "
                               f"{problem}; fix the URDF or pass --repair-inertia (docs/design.md)")
        fixed = repaired_inertia(tensor)
        for name, (row, column) in zip(INERTIA_NAMES, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
            inertia.set(name, repr(float(fixed[row, column])))
        repairs.append(f"link {link.get('name')!r}: {problem}; repaired to principal moments "
                       f"{_moments(np.linalg.eigvalsh(fixed))}")
    return repairs


def _check_chain(root, where: str) -> None:
    """The refusals of the module docstring for mimic joints, prismatic joints inside the chain and
    controlled joints that move no mass."""
    joints = root.findall("joint")
    children = {}  # link -> the joints leaving it
    for joint in joints:
        parent = joint.find("parent")
        children.setdefault(parent.get("link") if parent is not None else None, []).append(joint)
    links = {link.get("name"): link for link in root.findall("link")}

    def beyond(joint):  # the joints and links after `joint`
        child = joint.find("child")
        stack, found_joints, found_links = [child.get("link") if child is not None else None], [], []
        while stack:
            link = stack.pop()
            found_links.append(link)
            for after in children.get(link, []):
                found_joints.append(after)
                child = after.find("child")
                stack.append(child.get("link") if child is not None else None)
        return found_joints, found_links

    def moves_mass(link_name) -> bool:
        if link_name not in links:
            return False
        inertial = links[link_name].find("inertial")
        if inertial is None:
            return True  # PyBullet gives a link without <inertial> mass 1 and inertia diag(1, 1, 1)
        mass = inertial.find("mass")
        inertia = inertial.find("inertia")
        try:
            return (mass is not None and float(mass.get("value", "0")) > 0) or (
                inertia is not None and bool(np.any(_tensor(inertia) != 0)))
        except ValueError:
            return True  # the inertia check names a tensor that is not numbers

    for joint in joints:
        name, kind = joint.get("name"), joint.get("type")
        if kind in CONTROLLED_TYPES and joint.find("mimic") is not None:
            raise UnusableUrdf(f"{where}: joint {name!r} mimics {joint.find('mimic').get('joint')!r}; PyBullet's "
                               f"loader ignores <mimic>, so the plant would drive it on its own: make it fixed, "
                               f"or a controlled joint without <mimic>")
        after_joints, after_links = beyond(joint)
        if kind in HELD_TYPES and any(j.get("type") in CONTROLLED_TYPES for j in after_joints):
            inner = next(j.get("name") for j in after_joints if j.get("type") in CONTROLLED_TYPES)
            raise UnusableUrdf(f"{where}: prismatic joint {name!r} lies between controlled joints (joint {inner!r} "
                               f"is beyond it); a prismatic joint is only held at the end of the chain (a gripper), "
                               f"and it cannot be controlled by the paper's law of revolute joints")
        if kind in CONTROLLED_TYPES and not any(moves_mass(link) for link in after_links):
            raise UnusableUrdf(f"{where}: joint {name!r} moves no mass: every link beyond it has zero mass and "
                               f"inertia, so H(q) is singular (give its link an <inertial>)")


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


def _resolve_mesh(uri: str, mesh_dir: Path, where: str, hint: str = "") -> tuple[Path, bool]:
    """(the mesh file, whether PyBullet finds it by itself); UnusableUrdf naming the mesh, where
    it looked, and `hint`, if it does not exist."""
    unindexed = ""
    if uri.startswith("package://"):
        package, _, rest = uri[len("package://"):].partition("/")
        share = _package_share(package)
        candidates = ([(share / rest, False)] if share is not None else []) + [(mesh_dir / package / rest, True)]
        unindexed = "" if share is not None else f"; no package {package!r} in the ament index"
    elif uri.startswith("file://"):
        candidates = [(Path(unquote(uri[len("file://"):])), True)]  # as Path.as_uri() writes it
    else:
        candidates = [(mesh_dir / uri, True)]
    for path, found_by_pybullet in candidates:
        if path.is_file():
            return path.resolve(), found_by_pybullet
    raise UnusableUrdf(f"{where}: mesh {uri!r} does not resolve (looked for "
                       f"{', '.join(str(path) for path, _ in candidates)}{unindexed}){hint}")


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


def _source_facts(source, mesh_dir) -> tuple[bool, str, Path]:
    """(whether `source` is XML text, how messages name it, the folder relative meshes resolve
    against: `mesh_dir` if given, else the current directory for text, the file's folder for a file)."""
    from_text = _is_xml_text(source)
    where = ROBOT_DESCRIPTION if from_text else str(source)
    folder = Path(mesh_dir) if mesh_dir is not None else (Path.cwd() if from_text else Path(source).parent)
    return from_text, where, folder


def _text(source, where: str) -> str:
    if _is_xml_text(source):
        return source.lstrip()  # an XML declaration must come first
    path = Path(source)
    if not path.is_file():
        raise UnusableUrdf(f"{where}: no such file")
    return path.read_text()


def _parse(source, where: str):
    return _parse_text(_text(source, where), where)


def _parse_text(text: str, where: str, *, keep_comments: bool = False):
    parser = ElementTree.XMLParser(target=ElementTree.TreeBuilder(insert_comments=keep_comments,
                                                                  insert_pis=keep_comments))
    try:
        root = ElementTree.fromstring(text, parser=parser)
    except ElementTree.ParseError as error:
        raise UnusableUrdf(f"{where}: does not parse as XML ({error})") from None
    if root.tag != "robot":
        raise UnusableUrdf(f"{where}: not a URDF (its root element is <{root.tag}>, not <robot>)")
    return root


def robot_from_urdf(source, *, name: str | None = None, mesh_dir=None, params_file=None,
                    repair_inertia: bool = False) -> RobotSpec:
    """The `RobotSpec` of a fixed-base URDF by the rule above (module docstring).

    source: a URDF file path, or the URDF's XML text (a string starting with "<" after
    whitespace, as in a `robot_description` parameter); name: the row's name (default the
    `<robot name>`); mesh_dir: the folder relative mesh paths resolve against (default: the
    file's folder; for XML text, the working directory); params_file: the
    controller's parameters (None: none yet); repair_inertia: repair the inertia tensors PyBullet
    rejects instead of refusing them (the row's `inertia_repairs` say which). Raises `UnusableUrdf`
    (a ValueError) naming the file, or "robot_description", and the reason.
    """
    # XML text resolved from the working directory by default: a refusal says how to name its folder
    hint = (f"; give {ROBOT_DESCRIPTION_ROOT}, the folder its meshes are relative to"
            if _is_xml_text(source) and mesh_dir is None else "")
    from_text, where, mesh_dir = _source_facts(source, mesh_dir)
    root = _parse(source, where)
    _check_chain(root, where)
    inertia_repairs = _check_inertias(root, where, repair_inertia)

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
        path, found_by_pybullet = _resolve_mesh(mesh.get("filename", ""), mesh_dir, where, hint)
        pybullet_finds_every_mesh &= found_by_pybullet
        mesh.set("filename", str(path))  # absolute, for a written copy
    robot_name = name or root.get("name") or (ROBOT_DESCRIPTION if from_text else Path(source).stem)
    if from_text or not pybullet_finds_every_mesh or inertia_repairs:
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
        inertia_repairs=tuple(inertia_repairs),
    )


def viewer_description(source, *, mesh_dir=None) -> str:
    """The URDF's text for /robot_description, every `<mesh filename>` an absolute `file://` URI.

    A viewer on this machine (RViz, Foxglove) then finds every mesh whatever its own package
    path, also those only PyBullet's lookup finds (pybullet_data's `package://meshes/...`, which
    names no ROS package). Meshes resolve as for `robot_from_urdf` (module docstring), `source`
    and `mesh_dir` as there. The rest of the text is kept: elements, attributes and their order,
    comments, the XML declaration (formatting inside tags and the root's own line breaks aside). `UnusableUrdf` naming the file
    (or robot_description) and the mesh that does not resolve.
    """
    _, where, mesh_dir = _source_facts(source, mesh_dir)
    text = _text(source, where)
    root = _parse_text(text, where, keep_comments=True)
    for mesh in root.iter("mesh"):
        path, _ = _resolve_mesh(mesh.get("filename", ""), mesh_dir, where)
        mesh.set("filename", path.as_uri())
    return _prolog(text) + ElementTree.tostring(root, encoding="unicode")


_PROLOG_ITEM = re.compile(r"\s*(?:<\?.*?\?>|<!--.*?-->|<!DOCTYPE[^>]*>)", re.DOTALL)


def _prolog(text: str) -> str:
    """What comes before the root element: the XML declaration, comments (ElementTree keeps only
    those inside the root), processing instructions; verbatim."""
    end = 0
    while match := _PROLOG_ITEM.match(text, end):
        end = match.end()
    return text[:end] + ("\n" if end else "")
