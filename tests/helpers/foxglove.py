"""Foxglove's own readers of a bag (tests/js: @mcap/core, @mcap/support, @foxglove/rosmsg,
@foxglove/rosmsg2-serialization, run by Node), and the Panda's URDF of pybullet_data."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from fxtsmc_robots.iiwa7 import IIWA7_URDF_PATH

JS = Path(__file__).resolve().parents[1] / "js"
DECODE = JS / "decode_bag.mjs"
PANDA_URDF_PATH = IIWA7_URDF_PATH.parents[1] / "franka_panda" / "panda.urdf"


def decode_with_foxglove(mcap_path: Path, *topics: str) -> dict:
    """What tests/js/decode_bag.mjs prints for the file: {"channels": [...], "messages": [...]}."""
    if not (JS / "node_modules" / "@mcap" / "core").is_dir():
        pytest.fail(f"{JS}/node_modules is missing: `make build` installs it (npm ci in tests/js)")
    node = shutil.which("node")
    assert node, "node (>= 20) is needed to run Foxglove's decoders"
    result = subprocess.run([node, str(DECODE), str(mcap_path), *topics], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)
