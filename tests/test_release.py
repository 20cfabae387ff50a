"""What a released tool has: one version everywhere (`fxtsmc --version`, every package's setup.py and
package.xml, the CHANGELOG's latest entry), a LICENSE matching the packages' license, a CITATION.cff."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p for p in (ROOT / "ros2_ws" / "src").iterdir() if (p / "package.xml").is_file())


def _printed_version() -> str:
    done = subprocess.run([sys.executable, "-m", "fxtsmc_tools.cli", "--version"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    match = re.fullmatch(r"fxtsmc (\d+\.\d+\.\d+)\n", done.stdout)
    assert match, done.stdout
    return match.group(1)


def test_one_version_in_the_command_every_package_and_the_changelog():
    version = _printed_version()
    for package in PACKAGES:
        assert ElementTree.parse(package / "package.xml").findtext("version") == version, package.name
        assert f'version="{version}"' in (package / "setup.py").read_text(), package.name
    latest = re.search(r"^## (?!\[Unreleased\])(\S+)", (ROOT / "CHANGELOG.md").read_text(), flags=re.M)
    assert latest and latest.group(1) == version


def test_the_license_is_the_packages_and_the_citation_names_the_paper():
    assert "Apache License" in (ROOT / "LICENSE").read_text() and "Version 2.0" in (ROOT / "LICENSE").read_text()
    for package in PACKAGES:
        assert ElementTree.parse(package / "package.xml").findtext("license") == "Apache-2.0", package.name
    citation = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert citation["cff-version"].startswith("1.2")
    assert "Arteaga" in yaml.safe_dump(citation["preferred-citation"])
