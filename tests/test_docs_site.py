"""The documentation site: the generated reference pages are what their sources give, `mkdocs build
--strict` passes and the built pages fetch nothing from outside, and every `fxtsmc` command line
of the README and the getting-started page names a subcommand and flags that exist."""

from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from reference import PAGES

from fxtsmc_tools.arguments import COMMANDS
from fxtsmc_tools.cli import command_module

ROOT = Path(__file__).resolve().parents[1]
COMMAND_PAGES = (ROOT / "README.md", ROOT / "docs" / "getting-started.md")
OUTSIDE_ASSET = re.compile(r"<(?:script|link|img|iframe)\b[^>]*\b(?:src|href)=\"(?:https?:)?//", re.I)


@pytest.mark.parametrize("page", sorted(PAGES))
def test_a_generated_page_is_what_its_source_gives(page):
    committed = (ROOT / "docs" / page).read_text()
    assert committed == PAGES[page](), f"docs/{page} is stale: run `python tools/reference.py`"


def test_the_parameter_page_lists_every_parameter_with_units_and_range():
    from fxtsmc_controller.parameters import PARAMETERS
    from fxtsmc_sim.node_parameters import PLANT_PARAMETERS, TRAJECTORY_PARAMETERS

    rows = {line.split("|")[1].strip(" `"): line for line in (ROOT / "docs" / "parameters.md").read_text().splitlines()
            if line.startswith("| `")}
    for spec in (*PLANT_PARAMETERS, *TRAJECTORY_PARAMETERS, *PARAMETERS):
        assert spec.name in rows, spec.name
        cells = [cell.strip() for cell in rows[spec.name].split("|")[1:-1]]
        assert cells[3] == spec.units, spec.name
        assert (cells[4] != "") == bool(spec.range or spec.choices), spec.name


def test_the_site_builds_strict_and_fetches_nothing_from_outside(tmp_path):
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300,
                          env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert done.returncode == 0, done.stderr
    pages = list((tmp_path / "site").rglob("*.html"))
    assert len(pages) > 20
    outside = {str(page.relative_to(tmp_path)): OUTSIDE_ASSET.findall(page.read_text()) for page in pages}
    assert not {page: found for page, found in outside.items() if found}


def _fxtsmc_lines(page: Path) -> list[str]:
    """The `fxtsmc ...` lines of a page's code blocks, comments cut."""
    lines = []
    for block in re.findall(r"```\n(.*?)```", page.read_text(), flags=re.S):
        for line in block.splitlines():
            line = line.split("  #")[0].strip()
            if line.startswith("fxtsmc "):
                lines.append(line)
    return lines


@pytest.mark.parametrize("page", COMMAND_PAGES, ids=lambda p: p.name)
def test_every_command_line_names_a_subcommand_and_flags_that_exist(page):
    lines = _fxtsmc_lines(page)
    assert lines, page
    for line in lines:
        words = shlex.split(line.replace("[", " ").replace("]", " ").replace("|", " "))
        command = words[1]
        if command.startswith("-"):
            continue  # fxtsmc --help / --version
        assert command in COMMANDS, line
        parser = command_module(command).build_parser()
        known = set(re.findall(r"(?<![\w-])--[\w-]+", parser.format_help()))
        for flag in (w.split("=")[0] for w in words[2:] if w.startswith("--")):
            assert flag in known, f"{page.name}: `{line}`: {flag} is not an option of fxtsmc {command}"


def _code_lines(page: Path, prefix: str) -> list[list[str]]:
    """The words of a page's code-block lines that start with `prefix`, comments cut."""
    found = []
    for block in re.findall(r"```\n(.*?)```", page.read_text(), flags=re.S):
        for line in block.splitlines():
            line = line.split("  #")[0].split(" & ")[0].strip().rstrip("\\").strip()
            if line.startswith(prefix):
                found.append(shlex.split(line))
    return found


@pytest.mark.parametrize("page", COMMAND_PAGES, ids=lambda p: p.name)
def test_every_ros2_run_launch_and_make_line_names_what_exists(page):
    from ament_index_python.packages import get_package_prefix, get_package_share_directory

    for words in _code_lines(page, "ros2 run "):
        package, executable = words[2:4]
        assert (Path(get_package_prefix(package)) / "lib" / package / executable).is_file(), words
    for words in _code_lines(page, "ros2 launch "):
        package, launch_file = words[2:4]
        assert (Path(get_package_share_directory(package)) / "launch" / launch_file).is_file(), words
    targets = set(re.findall(r"^([\w-]+):", (ROOT / "Makefile").read_text(), flags=re.M))
    for words in _code_lines(page, "make "):
        assert words[1] in targets, words
