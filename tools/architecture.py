"""The packages' layers, read from the code's own imports (docs/architecture.md).

    python tools/architecture.py    # writes docs/architecture.svg, the page's package table, prints it

One place for the rules tests/test_layering.py holds: LAYERS (top to bottom; a package imports
only packages in layers below its own, never a peer of its layer), the pure core (NO_ROS), and
the imports a module may make inside a function (LAZY_IMPORTS, each with its measured reason).
Every import statement of every module is read with `ast`, also those inside functions, so a
circle hidden by a local import shows too.
"""

from __future__ import annotations

import ast
import dataclasses
import re
import sys
from pathlib import Path

REPOSITORY = Path(__file__).resolve().parents[1]
SRC = REPOSITORY / "ros2_ws" / "src"
DRAWING = REPOSITORY / "docs" / "architecture.svg"
PAGE = REPOSITORY / "docs" / "architecture.md"

# Top to bottom. A package may import the packages of the layers below its own; the packages of
# one layer are peers and import none of each other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("fxtsmc_tools",),
    ("fxtsmc_bringup",),
    ("fxtsmc_studies", "fxtsmc_ros2cli"),
    ("fxtsmc_bag",),
    ("fxtsmc_sim", "fxtsmc_controller"),
    ("fxtsmc_node",),
    ("fxtsmc_robots", "fxtsmc_msgs_py"),
    ("fxtsmc_arithmetic",),
)
HOLDS = {
    "fxtsmc_tools": "the fxtsmc command: thin subcommands, argument types and exit codes, the bag report, tables, figures",
    "fxtsmc_bringup": "bring-up as phases, processes and domains, the composed graph, launch files, the live view",
    "fxtsmc_studies": "the in-process loop, the continuous run, compare, delay, sensing, sweep, design, theory audit (no rclpy)",
    "fxtsmc_ros2cli": "a stand-in for ros2cli's verbs, for wheel-only installs",
    "fxtsmc_bag": "a stand-in for rosbag2 (MCAP), for wheel-only installs",
    "fxtsmc_sim": "the PyBullet plant, its two pacings, reference, perturbation, scenarios, metrics, plant and trajectory nodes",
    "fxtsmc_controller": "the law (pure numpy), gains, samplings, comparison laws, protective stop, the controller node",
    "fxtsmc_node": "the node runtime: executor, main, parameter tables, DDS profile, reset epoch",
    "fxtsmc_robots": "every fact about a robot: URDFs, joints, limits, models, default gains files",
    "fxtsmc_msgs_py": "the interface: topic names, QoS, message <-> numpy, the wire format, diagnostics layouts, the Foxglove layout of them",
    "fxtsmc_arithmetic": "the same numbers on every machine: the pinned kernels, small products off BLAS",
}
# The pure core: rclpy only in these modules of these packages (None: any module may).
NO_ROS = {
    "fxtsmc_arithmetic": set(), "fxtsmc_robots": set(), "fxtsmc_studies": set(),
    "fxtsmc_controller": {"controller_node.py"}, "fxtsmc_sim": {"plant_node.py", "trajectory_node.py"},
}
# Imports a module makes inside a function, each for a start-up cost measured on this machine
# (python -X importtime, 2 cores): (importing module, imported module) -> why.
LAZY_IMPORTS: dict[tuple[str, str], str] = {
    ("fxtsmc_bringup.bringup", "fxtsmc_bringup.monitor"):
        "rclpy, the messages and the interface (0.7 s) load while the node processes start (bench (f))",
    ("fxtsmc_bag.main", "fxtsmc_bag.recorder"): "`ros2 bag` loads rclpy and the messages (0.55 s) for record only",
    ("fxtsmc_bag.main", "fxtsmc_bag.player"): "`ros2 bag` loads rclpy and the messages (0.55 s) for play only",
    ("fxtsmc_ros2cli.main", "fxtsmc_bag.main"): "`ros2 node|param|topic` skip the bag verbs and mcap (0.16 s)",
    ("fxtsmc_tools.commands.bringup", "fxtsmc_tools.report"): "the bag report and matplotlib (0.5 s): --plots only",
    ("fxtsmc_tools.commands.simulate", "fxtsmc_studies.continuous"): "scipy (1.4 s): --continuous only",
}


def packages() -> list[str]:
    """The workspace's packages (a folder with package.xml), sorted."""
    return sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())


def layer_of(package: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if package in layer)


@dataclasses.dataclass(frozen=True)
class Import:
    module: str  # the importing module, dotted
    target: str  # the imported module (or the module a name is taken from), dotted
    names: tuple[str, ...]  # the names taken (`from target import names`); () for `import target`
    line: int
    in_function: bool


def module_name(path: Path, src: Path) -> str:
    """The dotted name of a module under src/<package>/<package>/."""
    relative = path.relative_to(src).parts[1:]  # drop the workspace folder of the package
    parts = [*relative[:-1], relative[-1].removesuffix(".py")]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_paths(src: Path = SRC) -> dict[str, Path]:
    """{dotted module name: path} of every package module (not setup.py, tests or launch files)."""
    found = {}
    for package_dir in sorted(p for p in src.iterdir() if (p / "package.xml").is_file()):
        for path in sorted((package_dir / package_dir.name).rglob("*.py")):
            found[module_name(path, src)] = path
    return found


def imports_of(path: Path, module: str, is_package: bool = False) -> list[Import]:
    """Every import statement of a module, resolved to absolute module names."""
    tree = ast.parse(path.read_text(), filename=str(path))
    functions = {id(node) for top in ast.walk(tree) if isinstance(top, (ast.FunctionDef, ast.AsyncFunctionDef))
                 for node in ast.walk(top)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                found.append(Import(module, alias.name, (), node.lineno, id(node) in functions))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative: from the package this module is in
                package = module if is_package else module.rpartition(".")[0]
                for _ in range(node.level - 1):
                    package = package.rpartition(".")[0]
                base = f"{package}.{base}" if base else package
            found.append(Import(module, base, tuple(a.name for a in node.names), node.lineno, id(node) in functions))
    return found


def project_graph(src: Path = SRC) -> dict[str, set[str]]:
    """{module: the project modules it imports}; `from package import module` counts as the module."""
    paths = module_paths(src)
    graph = {name: set() for name in paths}
    for name, path in paths.items():
        for imp in imports_of(path, name, path.name == "__init__.py"):
            for target in (imp.target, *(f"{imp.target}.{n}" for n in imp.names)):
                if target in paths and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The circles of a directed graph (its strongly connected components of more than one node),
    each sorted; Tarjan's algorithm, iterative."""
    index, low, on_stack, stack, found, counter = {}, {}, set(), [], [], 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
            elif child not in index:
                index[child] = low[child] = counter
                counter += 1
                stack.append(child)
                on_stack.add(child)
                work.append((child, iter(sorted(graph.get(child, ())))))
            elif child in on_stack:
                low[node] = min(low[node], index[child])
    return sorted(found)


def upward_imports(src: Path = SRC) -> list[str]:
    """'module -> package' for every import of a package in a layer above the module's, or of a peer."""
    offences = []
    for name, path in module_paths(src).items():
        own = name.split(".")[0]
        for imp in imports_of(path, name, path.name == "__init__.py"):
            other = imp.target.split(".")[0]
            if other != own and other in HOLDS and layer_of(other) <= layer_of(own):
                offences.append(f"{name}:{imp.line} -> {other}")
    return offences


def private_imports(src: Path = SRC) -> list[str]:
    """'module -> target.name' for every private name (a leading underscore) a module takes from
    another project module, and every private module it imports."""
    paths = module_paths(src)
    offences = []
    for name, path in paths.items():
        for imp in imports_of(path, name, path.name == "__init__.py"):
            if imp.target.split(".")[0] not in HOLDS:
                continue
            private = [n for n in imp.names if n.startswith("_") and n != "__version__"]
            private += [part for part in imp.target.split(".") if part.startswith("_")]
            if private and imp.target != name:
                offences.append(f"{name}:{imp.line} -> {imp.target} {', '.join(private)}")
    return offences


def lazy_imports(src: Path = SRC) -> list[str]:
    """'module -> target' for every project-module import inside a function that LAZY_IMPORTS
    does not give a reason for (`from package import module` names the module)."""
    paths = module_paths(src)
    offences = []
    for name, path in paths.items():
        for imp in imports_of(path, name, path.name == "__init__.py"):
            if not imp.in_function or imp.target.split(".")[0] not in HOLDS:
                continue
            for target in [f"{imp.target}.{n}" for n in imp.names if f"{imp.target}.{n}" in paths] or [imp.target]:
                if (name, target) not in LAZY_IMPORTS:
                    offences.append(f"{name}:{imp.line} -> {target}")
    return offences


def rclpy_outside_nodes(src: Path = SRC) -> list[str]:
    offences = []
    for name, path in module_paths(src).items():
        package = name.split(".")[0]
        if package in NO_ROS and path.name not in NO_ROS[package]:
            if any(imp.target.split(".")[0] == "rclpy" for imp in imports_of(path, name)):
                offences.append(name)
    return offences


def package_lines(src: Path = SRC) -> dict[str, int]:
    """Lines of Python per package (its modules, setup.py and launch files)."""
    return {package: sum(len(p.read_text().splitlines()) for p in (src / package).rglob("*.py"))
            for package in packages()}


def package_graph(src: Path = SRC) -> dict[str, set[str]]:
    """{package: the project packages its modules import}."""
    graph = {package: set() for package in packages()}
    for module, targets in project_graph(src).items():
        graph[module.split(".")[0]].update(t.split(".")[0] for t in targets if t.split(".")[0] != module.split(".")[0])
    return graph


def draw(path: Path = DRAWING) -> None:
    """docs/architecture.svg: the layers top to bottom, each package a box with its lines, an arrow
    for each package it imports (deterministic SVG: no date, fixed ids)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    matplotlib.rcParams["svg.hashsalt"] = "fxtsmc-architecture"
    lines, graph = package_lines(), package_graph()
    width, row = 12.0, 1.15
    figure, axes = plt.subplots(figsize=(width, row * len(LAYERS) + 0.4))
    axes.set_xlim(0, width)
    axes.set_ylim(-0.2, row * len(LAYERS) + 0.2)
    axes.axis("off")
    centres, half_widths = {}, {}
    for depth, layer in enumerate(LAYERS):
        y = row * (len(LAYERS) - depth - 0.5)
        slot = width / len(layer)
        for k, package in enumerate(layer):
            x, half = slot * (k + 0.5), min(slot * 0.42, 2.4)
            centres[package], half_widths[package] = (x, y), half
            axes.add_patch(plt.Rectangle((x - half, y - 0.32), 2 * half, 0.64, facecolor="#eef3fb",
                                         edgecolor="#3465a4", linewidth=1.2, zorder=3))
            axes.text(x, y + 0.1, package, ha="center", va="center", fontsize=10, fontweight="bold", zorder=4)
            axes.text(x, y - 0.15, f"{lines.get(package, 0):,} lines", ha="center", va="center", fontsize=8,
                      zorder=4)
    for package, targets in sorted(graph.items()):
        for target in sorted(targets):
            (x0, y0), (x1, y1) = centres[package], centres[target]
            # leave and reach each box at a point of its edge towards the other box
            start = x0 + max(-1.0, min(1.0, (x1 - x0) / width)) * 0.8 * half_widths[package]
            end = x1 + max(-1.0, min(1.0, (x0 - x1) / width)) * 0.8 * half_widths[target]
            axes.annotate("", xy=(end, y1 + 0.32), xytext=(start, y0 - 0.32), zorder=1,
                          arrowprops={"arrowstyle": "->", "color": "#9a9a9a", "linewidth": 0.7,
                                      "shrinkA": 0, "shrinkB": 0, "connectionstyle": "arc3,rad=0.05"})
    figure.savefig(path, format="svg", bbox_inches="tight", metadata={"Date": None})
    plt.close(figure)


def table() -> str:
    """The Markdown table of the packages, top to bottom: layer, package, lines, what it holds."""
    lines = package_lines()
    rows = ["| layer | package | lines | holds |", "|---|---|---|---|"]
    for depth, layer in enumerate(LAYERS, start=1):
        for package in layer:
            rows.append(f"| {depth} | `{package}` | {lines.get(package, 0):,} | {HOLDS[package]} |")
    return "\n".join(rows)


def without_line_counts(text: str) -> str:
    """The table rows with their lines column blanked: the page's counts are those of its last
    regeneration, the rest (layers, packages, what each holds) must be the code's."""
    return re.sub(r"^(\| \d+ \| `\w+` \| )[\d,]+( \|)", r"\1…\2", text, flags=re.M)


def write_page(page: Path = PAGE) -> None:
    """Replace the package table in docs/architecture.md by the code's."""
    text = page.read_text()
    start = text.index("| layer | package | lines | holds |")
    end = text.index("\n\n", start)
    page.write_text(text[:start] + table() + text[end:])


if __name__ == "__main__":
    draw(Path(sys.argv[1]) if len(sys.argv) > 1 else DRAWING)
    write_page()
    print(table())
