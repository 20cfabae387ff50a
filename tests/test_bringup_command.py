"""The bench's runner of the user's bring-up command (benchmarks/bringup_command.py): the start-up
it reports, and one real run timed from outside (nothing here is a timing test)."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
from bringup_command import bringup_argv, run_bringup_command, startup_of  # noqa: E402


def test_startup_is_bringups_own_when_its_json_has_one():
    assert startup_of({"startup_s": 0.9, "run_wall_time_s": 8.0}, 12.0) == (0.9, "bring-up")


def test_startup_falls_back_to_the_final_progress_line_less_the_steady_window():
    assert startup_of({"run_wall_time_s": 8.0}, 12.0) == (pytest.approx(4.0), "fallback")
    assert startup_of({"run_wall_time_s": 8.0}, None) == (None, "fallback")


def test_argv_records_to_the_folder_given_or_not_at_all(tmp_path):
    assert bringup_argv("paper68", 1000.0, 10000.0, 10.0, None)[-2:] == ["--json", "--no-record"]
    assert bringup_argv("paper68", 1000.0, 10000.0, 10.0, tmp_path)[-3:] == ["--json", "--output", str(tmp_path)]
    assert bringup_argv("paper68", 1000.0, 10000.0, 10.0, None)[:10] == [
        "fxtsmc", "bringup", "--scenario", "paper68", "--control-rate", "1000", "--physics-rate", "10000",
        "--duration", "10"]


def test_a_real_run_is_timed_from_outside(ros_env):
    run = run_bringup_command(bringup_argv("paper68", 1000.0, 1000.0, 10.0, None), ros_env)
    command = run["command"]
    assert run["steps"] == 10000 and run["bag"] is None
    assert command["final_line_s"] is not None, "bring-up printed no final progress line"
    assert 0.0 < command["startup_s"] < command["final_line_s"] <= command["wall_s"]
    assert command["shutdown_s"] >= 0.0
    assert command["startup_source"] in ("bring-up", "fallback")


def test_a_failing_command_is_an_error_with_its_message(ros_env):
    with pytest.raises(RuntimeError, match=r"(?s)exited with 2:.*--duration must be at least"):
        run_bringup_command(bringup_argv("paper68", 1000.0, 1000.0, 1.0, None), ros_env)
