"""The command delay of the in-process loop (run_closed_loop's command_delay_steps) and the delay
study built on it (fxtsmc_tools.delay_study; issue 17: the latency budget of a free-running
graph). PyBullet in-process, no ROS."""

import numpy as np
import pytest

from fxtsmc_controller.law import LawTerms
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_tools.closed_loop import run_closed_loop
from fxtsmc_tools.delay_study import delay_study, delay_table

SCENARIO = get_scenario("paper68")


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
