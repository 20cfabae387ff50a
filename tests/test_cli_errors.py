"""Every CLI error is one line on stderr and an exit code of the README's table, never a
traceback (issue 15, item 3). Real processes; every refusal comes before any work, so each test
takes about a second. An uncreatable folder is one under a regular file, or under /proc: this
machine runs as root, where a chmod-read-only folder stops nothing.
"""

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from helpers.cli import FXTSMC, assert_one_line, run_in_session as run
from fxtsmc_tools.arguments import (EXIT_DESIGN_FAILED, EXIT_FAILURE, EXIT_GRAPH_FAILED as FAILED_NODE_EXIT, EXIT_INTERRUPTED as INTERRUPTED_EXIT,
                                    EXIT_PROTECTIVE_STOP as PROTECTIVE_STOP_EXIT, EXIT_USAGE)

ROS2_BAG = [sys.executable, "-m", "fxtsmc_bag"]
EXIT_CODES_PAGE = Path(__file__).resolve().parents[1] / "docs" / "getting-started.md"  # the exit-code table


@pytest.fixture
def no_folder_here(tmp_path) -> Path:
    """A path no folder can be made at: under a regular file."""
    regular = tmp_path / "regular_file"
    regular.write_text("")
    return regular / "sub"


def small_bag(folder: Path, payload: bytes | None = None) -> Path:
    """A complete bag of the controller's diagnostics at 100 Hz over [0, 10] s, every metric window
    covered, so that `fxtsmc report` reads it through (or, with `payload`, those bytes in every
    message)."""
    from rclpy.serialization import serialize_message

    from fxtsmc_msgs_py import interface as fx
    from fxtsmc_bag.storage import BagWriter, TopicInfo

    writer = BagWriter(str(folder))
    writer.add_topic(TopicInfo(name=fx.TOPIC_DIAGNOSTICS, type="std_msgs/msg/Float64MultiArray"))
    zeros = [0.0, 0.0, 0.0]
    for k in range(1001):
        message = fx.diagnostics_msg(t=k / 100, e=zeros, e_dot=zeros, s=zeros, tau=zeros, k=1.0, theorem_ok=1.0,
                                     law="fxtsmc", switching="explicit", commands=float(k + 1),
                                     bad_joint_states=0.0, bad_references=0.0, unreferenced_states=0.0, gain_updates=0.0)
        writer.write(fx.TOPIC_DIAGNOSTICS, payload or serialize_message(message), log_time_ns=10**9 + k * 10**7)
    writer.close()
    return folder


def test_the_small_bag_reports(tmp_path):
    result = run([*FXTSMC, "report", str(small_bag(tmp_path / "bag")), "--json"])
    assert result.returncode == 0 and "rmse_position_rad" in result.stdout, result.stderr


# --- the README's table is the codes the commands use ---------------------------------------------

def test_the_readme_lists_every_exit_code():
    table = EXIT_CODES_PAGE.read_text().split("| code | meaning |")[1].split("\n\n")[0]
    assert [int(code) for code in re.findall(r"^\| (\d+) \|", table, re.M)] == \
        [0, EXIT_FAILURE, EXIT_USAGE, FAILED_NODE_EXIT, PROTECTIVE_STOP_EXIT, EXIT_DESIGN_FAILED, INTERRUPTED_EXIT]


# --- limits on runs: refused before anything is allocated or started -------------------------------

def _run_options(command: str, tmp_path) -> list[str]:
    """What `command` needs besides the scenario: no bag for bringup, a folder for sweep."""
    return {"bringup": ["--no-record"], "sweep": ["--out", str(tmp_path / "out")]}.get(command, [])


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep"])
def test_a_duration_beyond_an_hour_is_refused(command, tmp_path, ros_env):
    # Before: simulate and sweep allocated the tape (218 TiB: a MemoryError traceback); bringup ran
    # until interrupted.
    result = run([*FXTSMC, command, "--scenario", "paper68", "--duration", "1e9", *_run_options(command, tmp_path)],
                 env=ros_env)
    assert_one_line(result, EXIT_USAGE, "--duration", "at most 3600 s")


@pytest.mark.parametrize("command", ["simulate", "bringup", "sweep", "compare"])
def test_rates_beyond_the_step_limit_are_refused(command, tmp_path, ros_env):
    # Before: a 218 TiB MemoryError (simulate, sweep, compare); bringup ran until interrupted.
    result = run([*FXTSMC, command, "--scenario", "paper68", "--control-rate", "1e12", "--physics-rate", "1e12",
                  *_run_options(command, tmp_path)], env=ros_env)
    assert_one_line(result, EXIT_USAGE, "1e+13 physics steps", "more than 3.6e+07")


def test_the_rate_curve_at_a_physics_rate_beyond_the_step_limit_is_refused():
    result = run([*FXTSMC, "compare", "--scenario", "paper68", "--rate-curve", "--physics-rate", "1e12"])
    assert_one_line(result, EXIT_USAGE, "physics steps")


def test_a_run_beyond_the_memory_budget_is_refused():
    # An hour at 10 kHz fits the step limit but not the in-process tape: about 46 GiB.
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--control-rate", "10000", "--duration", "3600"])
    assert_one_line(result, EXIT_USAGE, "GiB in memory", "budget of 4 GiB", "at most")


def test_a_continuous_run_beyond_the_memory_budget_is_refused():
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--continuous", "--duration", "3600"])
    assert_one_line(result, EXIT_USAGE, "budget of 4 GiB")


@pytest.mark.parametrize("solver, max_step", [("rk4", "1e-12"), ("rk45", "1e-7")])
def test_a_continuous_step_beyond_the_solvers_budget_is_refused(solver, max_step):
    # Before: rk4 at 1e-12 s ran until interrupted; rk45 at 1e-7 s ran its 2e7 evaluations out.
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--continuous", "--solver", solver,
                  "--max-step", max_step])
    assert_one_line(result, EXIT_USAGE, "right-hand-side evaluations", "budget")


@pytest.mark.parametrize("rate, duration, missed", [("0.001", "10", "no sample at all"),
                                                    ("10.05", "9.6", "(9.5, 9.6)")])
def test_a_control_rate_that_misses_a_metric_window_is_refused(rate, duration, missed):
    # Before: the run, then tape_metrics' ValueError traceback.
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--control-rate", rate, "--physics-rate", rate,
                  "--duration", duration])
    assert_one_line(result, EXIT_USAGE, f"--control-rate {rate} Hz", missed)


def test_an_inertia_bound_of_the_wrong_length_is_refused_before_the_run():
    result = run([*FXTSMC, "simulate", "--scenario", "paper68", "--switching", "implicit",
                  "--inertia-bound", "1,2"])
    assert_one_line(result, EXIT_USAGE, "inertia_bound: has 2 entries, the law has 3 joints")


def test_theory_measuring_beyond_the_memory_budget_is_one_line():
    # fxtsmc theory checks no sizes itself: the in-process loop's refusal reaches fxtsmc's main.
    result = run([*FXTSMC, "theory", "--measure", "--duration", "1e9"])
    assert_one_line(result, EXIT_USAGE, "fxtsmc theory: error:", "budget of 4 GiB")


def test_robot_samples_beyond_the_limit_are_refused():
    result = run([*FXTSMC, "robot", "--samples", "100000000000"])  # before: 2.18 TiB MemoryError
    assert_one_line(result, EXIT_USAGE, "--samples", "at most 5000000")


def test_a_negative_robot_seed_is_refused():
    result = run([*FXTSMC, "robot", "--seed", "-1"])  # before: numpy's ValueError traceback
    assert_one_line(result, EXIT_USAGE, "--seed", ">= 0")


def test_a_sweep_beyond_the_run_limit_is_refused(tmp_path):
    result = run([*FXTSMC, "sweep", "--scenario", "paper68", "--monte-carlo", "100000000", "--initial-error-deg",
                  "1", "--out", str(tmp_path / "out")])  # before: drew 1e8 specs until out of memory
    assert_one_line(result, EXIT_USAGE, "--monte-carlo", "at most 100000")
    grid = ",".join(str(k) for k in range(1, 102))
    result = run([*FXTSMC, "sweep", "--scenario", "paper68", "--monte-carlo", "1000", "--initial-error-deg", "1",
                  "--grid", f"k_s={grid}", "--out", str(tmp_path / "out")])
    assert_one_line(result, EXIT_USAGE, "101000 runs", "more than 100000")
    assert not (tmp_path / "out").exists()


# --- output folders that cannot be made: refused before the work, not after ------------------------

def test_report_plots_into_an_uncreatable_folder(tmp_path, no_folder_here):
    bag = small_bag(tmp_path / "bag")  # a bag it would read; the folder is refused first
    result = run([*FXTSMC, "report", str(bag), "--plots", str(no_folder_here)])  # before: NotADirectoryError
    assert_one_line(result, EXIT_USAGE, "--plots", "cannot be created", "Not a directory")


def test_report_plots_under_proc(tmp_path):
    result = run([*FXTSMC, "report", str(small_bag(tmp_path / "bag")), "--plots", "/proc/fxtsmc-no-such/figures"])
    assert_one_line(result, EXIT_USAGE, "--plots", "cannot be created")  # before: FileNotFoundError


def test_report_plots_onto_a_file(tmp_path, no_folder_here):
    result = run([*FXTSMC, "report", str(small_bag(tmp_path / "bag")), "--plots", str(no_folder_here.parent)])
    assert_one_line(result, EXIT_USAGE, "exists and is not a directory")  # before: FileExistsError


@pytest.mark.parametrize("command", ["report", "sweep"])
def test_an_empty_folder_name_is_refused(command, tmp_path):
    # Before: '' was the current folder, and the figures or tables were written there.
    argv = ([*FXTSMC, "report", str(small_bag(tmp_path / "bag")), "--plots", ""] if command == "report" else
            [*FXTSMC, "sweep", "--scenario", "paper68", "--out", ""])
    result = run(argv, cwd=tmp_path / "bag" if command == "report" else tmp_path)
    assert_one_line(result, EXIT_USAGE, "expected a folder, got an empty string")
    assert not list(tmp_path.glob("**/*.png")) and not (tmp_path / "runs.csv").exists()


@pytest.mark.parametrize("option", ["--output", "--plots"])
def test_bringup_into_an_uncreatable_folder(option, tmp_path, no_folder_here, ros_env):
    # Before: --output started the graph, the recorder failed (exit 3, its traceback on stderr);
    # --plots ran the whole scenario, then a NotADirectoryError traceback.
    result = run([*FXTSMC, "bringup", "--scenario", "paper68", option, str(no_folder_here)], env=ros_env,
                 cwd=tmp_path)
    assert_one_line(result, EXIT_USAGE, option, "cannot be created")
    assert not (tmp_path / "bags").exists()


def test_bringup_output_under_proc(tmp_path, ros_env):
    result = run([*FXTSMC, "bringup", "--scenario", "paper68", "--output", "/proc/fxtsmc-no-such/bag"], env=ros_env,
                 cwd=tmp_path)
    assert_one_line(result, EXIT_USAGE, "--output", "cannot be created")


def test_compare_plots_into_an_uncreatable_folder(no_folder_here):
    result = run([*FXTSMC, "compare", "--scenario", "paper68", "--plots", str(no_folder_here)])
    assert_one_line(result, EXIT_USAGE, "--plots", "cannot be created")  # before: after every law had run


def test_sweep_out_into_an_uncreatable_folder(no_folder_here):
    result = run([*FXTSMC, "sweep", "--scenario", "paper68", "--out", str(no_folder_here), "--no-progress"])
    assert_one_line(result, EXIT_USAGE, "--out", "cannot be created")  # before: after the sweep had run


def test_theory_plots_into_an_uncreatable_folder(no_folder_here):
    result = run([*FXTSMC, "theory", "--plots", str(no_folder_here)])
    assert_one_line(result, EXIT_FAILURE, "fxtsmc theory: error:", "Not a directory")


# --- bags the report cannot use ---------------------------------------------------------------------

def test_report_on_a_bag_whose_messages_are_not_their_type(tmp_path):
    bag = small_bag(tmp_path / "garbage", payload=os.urandom(64))  # before: rclpy's RMWError traceback
    assert_one_line(run([*FXTSMC, "report", str(bag)]), EXIT_USAGE, "/fxtsmc_controller/diagnostics",
                    "is not a Float64MultiArray")


def test_report_on_a_bag_with_a_broken_parameters_file(tmp_path):
    folder = tmp_path / "bag"
    folder.mkdir()
    (folder / "parameters.yaml").write_text("fxtsmc_plant: [unclosed\n")
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load((folder / "parameters.yaml").read_text())
    result = run([*FXTSMC, "report", str(folder)])  # before: exit 2, yaml's message over 7 lines
    assert_one_line(result, EXIT_USAGE, "parameters.yaml: cannot be read")


# --- interruptions and closed pipes -----------------------------------------------------------------

def _interrupted(argv: list[str], after_s: float, tmp_path) -> tuple[subprocess.CompletedProcess, float]:
    """Ctrl-C as a terminal sends it, to the whole process group, `after_s` into the run; the
    result and the seconds it took to end after it."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                               cwd=tmp_path, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(after_s)
    assert process.poll() is None, process.communicate()
    os.killpg(process.pid, signal.SIGINT)
    sent = time.monotonic()
    try:
        stdout, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
    return subprocess.CompletedProcess(argv, process.returncode, stdout, stderr), time.monotonic() - sent


def test_an_interrupted_simulation_is_one_line_and_130(tmp_path):
    # 10 kHz control: far longer than the 3 s before the Ctrl-C (the default 1 kHz may end first)
    result, _ = _interrupted([*FXTSMC, "simulate", "--scenario", "paper68", "--control-rate", "10000"], 3.0, tmp_path)
    assert_one_line(result, INTERRUPTED_EXIT, "fxtsmc simulate: interrupted")  # before: KeyboardInterrupt


def test_an_interrupted_sweep_stops_at_once(tmp_path):
    result, took_s = _interrupted([*FXTSMC, "sweep", "--scenario", "paper68", "--monte-carlo", "20",
                                   "--initial-error-deg", "10", "--workers", "2", "--no-progress",
                                   "--out", str(tmp_path / "out")], 5.0, tmp_path)
    assert_one_line(result, INTERRUPTED_EXIT, "fxtsmc sweep: interrupted")
    assert took_s < 10.0  # before: about 25 s, the queued runs run out (one run takes 1-2 s)


def test_a_reader_that_goes_away_is_no_traceback():
    # As `fxtsmc robot | head -1`, with the reader gone before the first write.
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    with subprocess.Popen([*FXTSMC, "robot", "--samples", "1000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          text=True, env=env) as process:
        process.stdout.close()
        stderr = process.stderr.read()
    assert process.returncode == EXIT_FAILURE and stderr == ""  # before: a BrokenPipeError traceback


# --- ros2 bag: rosbag2's argument checks, NaN and inf refused too -------------------------------------

@pytest.mark.parametrize("option, value", [("--rate", "nan"), ("--rate", "inf"), ("--start-offset", "nan"),
                                           ("--start-offset", "-1"), ("--delay", "-1"), ("--clock", "-5"),
                                           ("--wait-for-subscribers", "nan"), ("--wait-for-all-acked", "-1")])
def test_bag_play_refuses_bad_numbers(option, value, tmp_path, ros_env):
    # Before: --rate nan played forever, --start-offset nan was a traceback, the rest were taken.
    bag = small_bag(tmp_path / "bag")
    result = run([*ROS2_BAG, "play", str(bag), option, value], env=ros_env, timeout_s=30)
    assert_one_line(result, EXIT_USAGE, option, f"{value} is not in the valid range")


@pytest.mark.parametrize("option, value, message", [
    ("--regex", "(", "is not a regular expression"),  # before: re.error traceback
    ("--exclude-regex", "[", "is not a regular expression"),
    ("--polling-interval", "-5", "is not in the valid range"),  # before: rcl's timer error, a traceback
    ("--max-cache-size", "-1", "is not in the valid range"),  # before: taken, recorded until interrupted
])
def test_bag_record_refuses_bad_options(option, value, message, tmp_path, ros_env):
    folder = tmp_path / "recorded"
    result = run([*ROS2_BAG, "record", "-o", str(folder), option, value, "/clock"], env=ros_env, timeout_s=30)
    assert_one_line(result, EXIT_USAGE, option, message)
    assert not folder.exists()


@pytest.mark.parametrize("arguments, fragment", [
    (["--real-time-factor", "0.5"], "--real-time-factor paces a free-running plant; add --mode free"),
    (["--mode", "free", "--real-time-factor", "0"], "expected a positive finite number, got '0'"),
    (["--mode", "free", "--real-time-factor", "nan"], "expected a positive finite number, got 'nan'"),
    (["--mode", "free", "--real-time-factor", "101"], "a real-time factor is at most 100 (sim s per wall s), got '101'"),
])
def test_bringup_refuses_a_real_time_factor_it_cannot_honour(arguments, fragment, ros_env):
    result = run([*FXTSMC, "bringup", "--scenario", "paper68", "--no-record", *arguments], env=ros_env)
    assert_one_line(result, EXIT_USAGE, fragment)
