"""The rooms of DESIGN §2: a package uses only the packages below it, never one above, and no
two use each other. Parsed from the source (every import statement, also inside functions),
not from what happens to be imported at run time."""

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
# Top to bottom (DESIGN §2); each may import only those after it.
ROOMS = ("fxtsmc_tools", "fxtsmc_sim", "fxtsmc_controller", "fxtsmc_robots", "fxtsmc_msgs_py")
# Side by side: neither may import the other.
PEERS = {("fxtsmc_sim", "fxtsmc_controller")}
# The pure core: the law never imports rclpy or pybullet; rclpy only in node modules.
NO_ROS = {"fxtsmc_controller": {"controller_node.py"}, "fxtsmc_sim": {"plant_node.py", "trajectory_node.py"},
          "fxtsmc_robots": set()}


def imported_packages(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), filename=str(path))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def modules(package: str):
    return sorted(p for p in (SRC / package / package).rglob("*.py"))


def test_every_room_is_a_package_in_the_workspace():
    assert sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file()) == sorted(ROOMS)


@pytest.mark.parametrize("package", ROOMS)
def test_a_package_imports_no_package_above_it_or_beside_it(package):
    index = ROOMS.index(package)
    forbidden = set(ROOMS[:index]) | {b for a, b in PEERS if a == package} | {a for a, b in PEERS if b == package}
    offences = {str(path.relative_to(SRC)): sorted(imported_packages(path) & forbidden) for path in modules(package)}
    assert not {path: names for path, names in offences.items() if names}


@pytest.mark.parametrize("package", sorted(NO_ROS))
def test_rclpy_only_in_node_modules(package):
    offences = [str(path.relative_to(SRC)) for path in modules(package)
                if path.name not in NO_ROS[package] and "rclpy" in imported_packages(path)]
    assert not offences


def test_the_law_never_imports_pybullet():
    offences = [str(path.relative_to(SRC)) for path in modules("fxtsmc_controller")
                if "pybullet" in imported_packages(path)]
    assert not offences


def test_package_xml_declares_the_rooms_each_package_imports():
    for package in ROOMS:
        declared = (SRC / package / "package.xml").read_text()
        used = set().union(*(imported_packages(p) for p in modules(package))) & set(ROOMS) - {package}
        assert all(f"<exec_depend>{name}</exec_depend>" in declared for name in used), (package, used)


def test_the_checker_sees_an_import_inside_a_function(tmp_path):
    path = tmp_path / "m.py"
    path.write_text("def f():\n    from fxtsmc_sim.robot import ARM3\n    import fxtsmc_tools.cli\n")
    assert imported_packages(path) == {"fxtsmc_sim", "fxtsmc_tools"}
