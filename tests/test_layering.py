"""The layers of docs/architecture.md, held against the code's own imports (tools/architecture.py reads
every import statement with `ast`, also those inside functions, so a circle a local import hides
shows too):

- a package imports only packages of the layers below its own, never a peer of its layer;
- no circle between modules, inside a package or across packages;
- no private name (a leading underscore) imported from another module;
- an import of a project module inside a function only where tools/architecture.py's LAZY_IMPORTS
  gives the start-up cost it saves;
- rclpy only in the node modules of the pure packages; the law never imports pybullet;
- each package's package.xml declares the packages it imports.

The checker itself is shown to fail on a planted circle, private import and upward import.
"""

import subprocess
import sys
from pathlib import Path

from architecture import (HOLDS, LAYERS, LAZY_IMPORTS, SRC, cycles, imports_of, lazy_imports, module_paths,
                          package_lines, packages, private_imports, project_graph, rclpy_outside_nodes, table,
                          upward_imports, without_line_counts)

ROOT = Path(__file__).resolve().parents[1]


def test_every_package_of_the_workspace_has_a_layer_and_says_what_it_holds():
    layered = [package for layer in LAYERS for package in layer]
    assert sorted(layered) == packages() == sorted(HOLDS)


def test_no_package_imports_one_above_it_or_beside_it():
    assert upward_imports() == []


def test_no_circle_between_modules():
    assert cycles(project_graph()) == []


def test_no_private_name_is_imported_across_modules():
    assert private_imports() == []


def test_imports_inside_functions_only_where_a_start_up_cost_says_so():
    assert lazy_imports() == []
    modules = module_paths()
    for (module, target), reason in LAZY_IMPORTS.items():  # each exemption still applies
        assert module in modules and reason, module
        assert any(i.in_function and target in (i.target, *(f"{i.target}.{n}" for n in i.names))
                   for i in imports_of(modules[module], module)), (module, target)


def test_rclpy_only_in_node_modules_of_the_pure_packages():
    assert rclpy_outside_nodes() == []


def test_the_law_never_imports_pybullet():
    offences = [name for name, path in module_paths().items() if name.startswith("fxtsmc_controller.")
                and any(i.target.split(".")[0] == "pybullet" for i in imports_of(path, name))]
    assert offences == []


def test_no_package_holds_more_than_a_third_of_the_lines():
    lines = package_lines()
    assert max(lines.values()) <= sum(lines.values()) / 3, lines


def test_package_xml_declares_the_packages_each_package_imports():
    graph = {}
    for module, targets in project_graph().items():
        graph.setdefault(module.split(".")[0], set()).update(t.split(".")[0] for t in targets)
    for package, used in graph.items():
        declared = (SRC / package / "package.xml").read_text()
        missing = [name for name in sorted(used - {package}) if f"<exec_depend>{name}</exec_depend>" not in declared]
        assert not missing, (package, missing)


def test_the_architecture_page_shows_the_layers_as_the_code_has_them():
    page = (ROOT / "docs" / "architecture.md").read_text()
    assert without_line_counts(table()) in without_line_counts(page), \
        "docs/architecture.md: run `python tools/architecture.py` (it rewrites the page's table)"
    assert (ROOT / "docs" / "architecture.svg").is_file()


# --- the checker fails where it should -----------------------------------------------------------

def _workspace(tmp_path: Path, files: dict[str, str]) -> Path:
    """A workspace of packages under tmp_path/src: {"pkg/module.py": source}."""
    src = tmp_path / "src"
    for relative, text in files.items():
        package, module = relative.split("/")
        folder = src / package / package
        folder.mkdir(parents=True, exist_ok=True)
        (src / package / "package.xml").write_text(f"<package><name>{package}</name></package>")
        (folder / "__init__.py").touch()
        (folder / module).write_text(text)
    return src


def test_the_checker_sees_a_planted_circle_even_behind_a_function_level_import(tmp_path):
    src = _workspace(tmp_path, {
        "fxtsmc_sim/a.py": "from fxtsmc_sim.b import B\n",
        "fxtsmc_sim/b.py": "def f():\n    from fxtsmc_sim import a\n",
    })
    assert cycles(project_graph(src)) == [["fxtsmc_sim.a", "fxtsmc_sim.b"]]
    assert lazy_imports(src) == ["fxtsmc_sim.b:2 -> fxtsmc_sim.a"]


def test_the_checker_sees_a_planted_private_import(tmp_path):
    src = _workspace(tmp_path, {"fxtsmc_sim/a.py": "_X = 1\n", "fxtsmc_sim/b.py": "from fxtsmc_sim.a import _X\n"})
    assert private_imports(src) == ["fxtsmc_sim.b:1 -> fxtsmc_sim.a _X"]


def test_the_checker_sees_a_planted_upward_and_a_sideways_import(tmp_path):
    src = _workspace(tmp_path, {
        "fxtsmc_controller/law.py": "import fxtsmc_tools.cli\n",
        "fxtsmc_sim/plant.py": "from fxtsmc_controller import law\n",
        "fxtsmc_tools/cli.py": "",
    })
    assert upward_imports(src) == ["fxtsmc_controller.law:1 -> fxtsmc_tools", "fxtsmc_sim.plant:1 -> fxtsmc_controller"]


def test_the_bringup_command_loads_no_rclpy_before_its_node_processes_start():
    """rclpy and the messages (about 1 s) load in `fxtsmc bringup` while its node processes start
    (fxtsmc_bringup.bringup imports the monitor in the start phase), not before they are spawned."""
    probe = "import sys, fxtsmc_tools.commands.bringup; print(sorted(m for m in sys.modules if m.split('.')[0] == 'rclpy'))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "[]", done.stdout
