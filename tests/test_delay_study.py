"""The command delay of the in-process loop (run_closed_loop's command_delay_steps) and the delay
study built on it (fxtsmc_studies.delay_study; issue 17: the latency budget of a free-running
graph). PyBullet in-process, no ROS."""

import dataclasses
import json
import re

import numpy as np
import pytest

from fxtsmc_controller.law import LawTerms
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_tools.commands import compare
from fxtsmc_tools.arguments import EXIT_USAGE
from fxtsmc_studies.closed_loop import run_closed_loop
from fxtsmc_studies.delay_study import (DelayHistogram, JitterFileError, delay_study, delay_table,
                                      read_delay_histogram, write_delay_figure)

SCENARIO = get_scenario("paper68")
SHORT = dataclasses.replace(SCENARIO, duration_s=2.5)  # the metric window [2, 10] s cut to [2, 2.5] s
EXPLICIT = (("fxtsmc", "explicit"),)
# a free-running bring-up's --json, as read_delay_histogram takes it: a spread of 2-11 physics steps
BENCH = {"scenario": "paper68", "physics_rate_hz": 10000.0, "control_rate_hz": 1000.0,
         "command_delay_steps": {"2": 5, "3": 80, "4": 14, "11": 1}, "command_latency_s": {"p50": 3e-4}}


def counting_controller():
    """A controller whose command at control step k is [k + 1, 0, 0] N·m: which command is held
    when shows in the tape."""
    calls = []

    def controller(q, q_dot, reference):
        calls.append(len(calls))
        zeros = np.zeros(3)
        return LawTerms(tau=np.array([len(calls), 0.0, 0.0]), e=zeros, e_dot=zeros, s=zeros, k=0.0)

    return controller


@pytest.mark.parametrize("delay_steps, held", [
    (0, lambda i: i + 1),  # lockstep: each step holds its own command
    (15, lambda i: max(i - 1, 0)),  # command k takes effect at physics step 10k + 15: step i holds k = i - 2
    (10, lambda i: i),  # one control period: step i holds the command of step i - 1
])
def test_a_command_takes_effect_d_physics_steps_after_its_state(delay_steps, held):
    tape = run_closed_loop(scenario=SCENARIO, control_rate_hz=1000.0, physics_rate_hz=10000.0, duration_s=0.02,
                           controller=counting_controller(), command_delay_steps=delay_steps)
    assert tape.tau[:, 0].tolist() == [float(held(i)) for i in range(20)]  # zero until the first one arrives


def test_a_latency_that_varies_applies_commands_in_the_order_they_arrive():
    # step 0's command arrives at physics step 25, step 1's at 12 (overtaking it), step 2's at 20
    delays = [25, 2, 0] + [0] * 7
    tape = run_closed_loop(scenario=SCENARIO, control_rate_hz=1000.0, physics_rate_hz=10000.0, duration_s=0.01,
                           controller=counting_controller(), command_delay_steps=delays)
    assert tape.tau[:4, 0].tolist() == [0.0, 0.0, 3.0, 4.0]  # at physics 20 step 2's, then step 3's at 30
    assert tape.tau[2, 0] == 3.0  # step 0's (arriving at 25, after step 2's) was held over 25..29 only


@pytest.mark.parametrize("bad", [-1, 1.5, True, [0, 1]])
def test_a_bad_delay_is_refused(bad):
    with pytest.raises(ValueError, match="command_delay_steps: expected an int >= 0 or 10 of them"):
        run_closed_loop(scenario=SCENARIO, control_rate_hz=1000.0, physics_rate_hz=10000.0, duration_s=0.01,
                        command_delay_steps=bad)


def test_the_delay_study_tells_a_run_that_tracks_from_one_that_diverges():
    result = delay_study(SCENARIO, 1000.0, 10000.0, delays=(0, 40), cases=(("fxtsmc", "explicit"),))
    tracks, diverges = result["rows"]
    assert not tracks["diverged"] and max(tracks["rmse_position_rad"]) < 1e-3
    assert diverges["diverged"] and diverges["max_abs_e_rad"] > result["diverged_rad"]
    table = delay_table(result, title="t")
    assert "fxtsmc (explicit)" in table and "diverged" in table.splitlines()[-1]


def test_a_delay_histogram_is_summed_up_in_whole_steps():
    summary = DelayHistogram({0: 1, 3: 989, 4: 9, 11: 1, 20: 0}).summary()
    # cumulative counts 1, 990, 999, 1000: p1 (10 commands) and p99 (990) are 3, p99.9 (999) is 4
    assert summary == {"source": "", "commands": 1000, "mean_steps": 3.014, "min_steps": 0, "p1_steps": 3,
                       "p50_steps": 3, "p99_steps": 3, "p999_steps": 4, "max_steps": 11}


def test_the_drawn_delays_follow_the_histogram_and_the_seed():
    histogram = DelayHistogram({2: 1, 5: 3, 9: 0})
    drawn = histogram.draw(4000, seed=0)
    assert drawn == histogram.draw(4000, seed=0) != histogram.draw(4000, seed=1)
    assert set(drawn) == {2, 5}  # never a delay no command had
    assert drawn.count(5) / 4000 == pytest.approx(0.75, abs=0.03)  # 3 of 4; 0.03 is 4 standard deviations


def test_a_histogram_on_one_delay_gives_that_delays_row():
    result = delay_study(SHORT, delays=(3,), cases=EXPLICIT, jitter=DelayHistogram({3: 7}))
    fixed, jitter = result["rows"]
    assert not fixed["jitter"] and jitter["jitter"]
    for key in ("rmse_position_rad", "max_abs_e_rad", "diverged"):
        assert jitter[key] == fixed[key]  # exactly: every command 3 steps late in both


def test_the_jitter_case_repeats_bit_for_bit_for_a_file_and_seed(tmp_path):
    path = tmp_path / "bench.json"
    path.write_text(json.dumps(BENCH))

    def study(seed):
        return delay_study(SHORT, delays=(), cases=EXPLICIT, jitter=read_delay_histogram(path, 1000.0, 10000.0),
                           seed=seed)

    first = study(0)
    assert json.dumps(first) == json.dumps(study(0))  # the rows as --json prints them
    row, = first["rows"]
    assert row["jitter"] and row["delay_steps"] is None
    # BENCH's 100 commands: mean (10 + 240 + 56 + 11) / 100; p99.9 the 100th, at 11
    assert row["delay_histogram"] == {"source": str(path), "commands": 100, "mean_steps": 3.17, "min_steps": 2,
                                      "p1_steps": 2, "p50_steps": 3, "p99_steps": 4, "p999_steps": 11,
                                      "max_steps": 11, "seed": 0}
    assert study(1)["rows"][0]["rmse_position_rad"] != row["rmse_position_rad"]  # other draws, another run
    table = delay_table(first, title="t")
    assert "jitter (median d 3, p99.9 d 11)" in table and f"of {path} " in table
    assert write_delay_figure(first, tmp_path).is_file()


REFUSALS = [  # (what the file holds, what the error says)
    ("{", "is not JSON"),
    ([1, 2], "has no 'command_delay_steps'"),
    ({key: value for key, value in BENCH.items() if key != "command_delay_steps"}, "has no 'command_delay_steps'"),
    ({**BENCH, "physics_rate_hz": 5000.0}, "physics_rate_hz is 5000.0, the study's is 10000"),
    ({**BENCH, "control_rate_hz": 500.0}, "control_rate_hz is 500.0, the study's is 1000"),
    ({key: value for key, value in BENCH.items() if key != "control_rate_hz"}, "has no 'control_rate_hz'"),
    ({**BENCH, "command_delay_steps": [3, 4]}, "command_delay_steps is not an object of counts by delay"),
    ({**BENCH, "command_delay_steps": {}}, "command_delay_steps is empty"),
    ({**BENCH, "command_delay_steps": {"3": 0}}, "command_delay_steps is empty"),
    ({**BENCH, "command_delay_steps": {"3": 5, "-1": 2}}, "key '-1' is a negative delay"),
    ({**BENCH, "command_delay_steps": {"3.5": 2}}, "key '3.5' is not a whole number of physics steps"),
    ({**BENCH, "command_delay_steps": {"03": 2}}, "key '03' is not a whole number of physics steps"),
    ({**BENCH, "command_delay_steps": {"3": -2}}, "the count -2 is not a whole number >= 0"),
    ({**BENCH, "command_delay_steps": {"3": 2.5}}, "the count 2.5 is not a whole number >= 0"),
    ({**BENCH, "command_delay_steps": {"3": True}}, "the count True is not a whole number >= 0"),
]


@pytest.mark.parametrize("content, reason", REFUSALS)
def test_a_jitter_file_that_cannot_be_replayed_is_refused_with_its_reason(tmp_path, capsys, content, reason):
    path = tmp_path / "bench.json"
    path.write_text(content if isinstance(content, str) else json.dumps(content))
    with pytest.raises(JitterFileError, match=f"^{re.escape(str(path))}: "):
        read_delay_histogram(path, 1000.0, 10000.0)
    with pytest.raises(SystemExit) as exit_code:  # refused before any run
        compare.main(["--scenario", "paper68", "--delay-study", "--control-rate", "1000", "--jitter", str(path)])
    assert exit_code.value.code == EXIT_USAGE  # argparse's, as every refused argument
    error = capsys.readouterr().err.splitlines()[-1]
    assert error.startswith(f"fxtsmc compare: error: --jitter {path}: ") and reason in error


@pytest.mark.parametrize("argv, reason", [
    (["--jitter", "missing.json"], "--jitter goes with --delay-study"),
    (["--delay-study", "--seed", "1"], "--seed goes with --jitter"),
    (["--delay-study", "--jitter", "missing.json"], "--jitter missing.json: cannot be read: No such file"),
])
def test_the_jitter_options_are_refused_where_they_make_no_sense(capsys, argv, reason):
    with pytest.raises(SystemExit) as exit_code:
        compare.main(["--scenario", "paper68", "--control-rate", "1000", *argv])
    assert exit_code.value.code == EXIT_USAGE and reason in capsys.readouterr().err.splitlines()[-1]
