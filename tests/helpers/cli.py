"""The `fxtsmc` command as a subprocess, as a user runs it (DDS kept on this host)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from fxtsmc_tools.arguments import EXIT_USAGE

FXTSMC = [sys.executable, "-m", "fxtsmc_tools.cli"]  # `fxtsmc` of this interpreter's install
CLI_TIMEOUT_S = 600.0  # wall, bounds a failure only (a sweep takes minutes on a loaded machine)


def cli_env(env: dict | None = None) -> dict:
    """`env` (default: this process's) with localhost-only discovery."""
    return dict(os.environ if env is None else env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")


def fxtsmc(*args: str, env: dict | None = None, timeout: float = CLI_TIMEOUT_S, **run) -> subprocess.CompletedProcess:
    """`fxtsmc ARGS...` run to its end, its output captured as text."""
    return subprocess.run([*FXTSMC, *args], capture_output=True, text=True, env=cli_env(env), timeout=timeout, **run)


def fxtsmc_process(*args: str, env: dict | None = None, **popen) -> subprocess.Popen:
    """`fxtsmc ARGS...` started (stdout and stderr piped, as text, unless given)."""
    popen.setdefault("stdout", subprocess.PIPE)
    popen.setdefault("stderr", subprocess.PIPE)
    return subprocess.Popen([*FXTSMC, *args], text=True, env=cli_env(env), **popen)


def run_in_session(argv: list[str], env: dict | None = None, cwd=None, timeout_s: float = 60) -> subprocess.CompletedProcess:
    """`argv` in a session of its own; past the timeout every process of it is killed (a graph's
    nodes too) and the test fails."""
    env = dict(os.environ if env is None else env, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=cwd,
                          start_new_session=True) as process:
        try:
            stdout, stderr = process.communicate(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            process.communicate()
            pytest.fail(f"{' '.join(argv)} still ran after {timeout_s:g} s")
    return subprocess.CompletedProcess(argv, process.returncode, stdout, stderr)


def assert_one_line(result: subprocess.CompletedProcess, code: int, *fragments: str) -> str:
    """Exit `code`, no traceback, and stderr one line (after argparse's usage block for exit 2),
    holding every fragment; that line."""
    assert "Traceback" not in result.stderr, result.stderr
    assert result.returncode == code, result.stderr
    lines = result.stderr.splitlines()
    assert lines, "nothing on stderr"
    if lines[0].startswith("usage:"):  # argparse: usage, its indented continuation lines, the error
        assert code == EXIT_USAGE and all(line.startswith(" ") for line in lines[1:-1]), result.stderr
    else:
        assert len(lines) == 1, result.stderr
    for fragment in fragments:
        assert fragment in lines[-1], lines[-1]
    return lines[-1]
