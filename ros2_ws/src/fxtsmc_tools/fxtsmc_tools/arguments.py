"""What every `fxtsmc` command shares and nothing of any command: the exit codes (the README's table),
the limits of a run, and the argument types. Standard library only, so that `fxtsmc --help` and a
command's refusal of a bad argument load nothing heavy.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

# Exit codes of every fxtsmc command (the README's table).
EXIT_DONE = 0
EXIT_FAILURE = 1  # the work failed: a file not written, a solver stalled, out of memory
EXIT_USAGE = 2  # a refused argument, before any work (argparse's own code)
EXIT_GRAPH_FAILED = 3  # `fxtsmc bringup`: a node died, the recorder failed, or the run stalled
EXIT_PROTECTIVE_STOP = 4  # `fxtsmc bringup`: the controller's protective stop tripped
EXIT_DESIGN_FAILED = 5  # `fxtsmc design`: no gains, or gains that failed the design's own check
EXIT_INTERRUPTED = 130  # Ctrl-C, as a shell reports SIGINT

# The commands: name (its module in fxtsmc_tools.commands) -> what it does, as `fxtsmc --help` lists it.
COMMANDS = {
    "simulate": "run a scenario in-process (PyBullet plant, paper's law) and print its metrics",
    "bringup": "run a scenario through the ROS graph (plant, trajectory and controller nodes)",
    "report": "Tables 1-2, peak torques, settling time and figures of a bag",
    "compare": "the paper's law and three comparison laws on one scenario, side by side",
    "theory": "the paper's bounds (16)-(22) for our arm and gains, with equation numbers",
    "sweep": "many in-process runs (gain grid, Monte-Carlo initial errors) on every core or Dask",
    "design": "gains for any URDF from its sampled bounds (docs/design.md), checked in process",
    "robot": "a robot's parameters and sampled model bounds (arm3, iiwa7)",
    "fingerprint": "a hash of 1 s tapes (docs/portable_numbers.md): equal hashes, the same numbers",
    "view": "the arm and the controller live in a browser page on 127.0.0.1, tuned from there (docs/view.md)",
}

MAX_DURATION_S = 3600.0  # an hour of simulated time: the longest run any command takes
MAX_PHYSICS_STEPS = int(MAX_DURATION_S * 10_000)  # that hour at the paper's physics rate, 10 kHz
MAX_ROBOT_SAMPLES = 5_000_000  # `fxtsmc robot`: about 2.3 GB and 25 s for arm3, 10 min for iiwa7


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return value


def positive_at_most(text: str, maximum: float, rule: str) -> float:
    """A positive finite number no larger than `maximum`; `rule` says the limit in words."""
    value = positive_number(text)
    if value > maximum:
        raise argparse.ArgumentTypeError(f"{rule}, got {text!r}")
    return value


def run_duration(text: str) -> float:
    """An argparse type: simulated seconds, positive, at most MAX_DURATION_S."""
    return positive_at_most(text, MAX_DURATION_S, f"at most {MAX_DURATION_S:g} s, the longest run any command "
                                                  "takes (an hour of simulated time)")


def whole_number(minimum: int, maximum: int | None = None, why: str = ""):
    """An argparse type: a whole number in [minimum, maximum]; `why` says where the maximum comes from."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected a whole number >= {minimum}, got {text!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"at most {maximum} ({why}), got {text!r}")
        return value
    return parse


def non_negative_list(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated finite numbers ≥ 0."""
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if not values or not all(math.isfinite(v) and v >= 0 for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers >= 0, got {text!r}")
    return values


def positive_list(text: str) -> tuple[float, ...]:
    """An argparse type: comma-separated positive finite numbers."""
    try:
        return tuple(positive_number(part) for part in text.split(","))
    except argparse.ArgumentTypeError as error:
        raise argparse.ArgumentTypeError(f"expected comma-separated positive numbers, got {text!r}") from error


def domain_argument(text: str) -> int | str:
    """An argparse type: a ROS domain ID (0-232), or `auto`."""
    if text == "auto":
        return text
    try:
        domain = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a ROS domain ID (0-232) or auto, got {text!r}") from None
    if not 0 <= domain <= 232:
        raise argparse.ArgumentTypeError(f"a ROS domain ID is 0-232, got {domain}")
    return domain


def folder_problem(path: Path) -> str | None:
    """Why `path` cannot be, or become, a folder to write into; None if it can. A folder that
    does not exist yet is tried: its first missing ancestor is made and removed again."""
    if path.exists():
        if not path.is_dir():
            return f"{path} exists and is not a directory"
        return None if os.access(path, os.W_OK | os.X_OK) else f"{path} is not writable"
    missing = path.absolute()
    while not missing.parent.exists():
        missing = missing.parent
    try:
        missing.mkdir()
        missing.rmdir()
    except OSError as error:
        where = "" if missing == path.absolute() else f"{missing}: "
        return f"{path} cannot be created: {where}{error.strerror}"
    return None


def output_folder(text: str) -> Path:
    """An argparse type: a folder that exists or can be created, and can be written into."""
    problem = "expected a folder, got an empty string" if not text else folder_problem(Path(text))
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return Path(text)
