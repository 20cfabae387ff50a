"""The free-running plant's pure core (fxtsmc_sim.free_running): the pace, the command rules and
the figures it reports, without ROS (the node is tested through real processes in
test_graph_lockstep.py, test_node_parameters.py and test_live_tuning.py)."""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from fxtsmc_sim.free_running import (
    APPLIED, REPEATED, STALE, SUPERSEDED, FreeRunStats, LatencyHistogram, RealTimePace, figures_from_status,
    status_values,
)
from fxtsmc_msgs_py import interface as fx

MS = 1_000_000  # ns


def test_the_pace_is_whole_steps_of_wall_time_times_the_factor():
    pace = RealTimePace(10_000.0, 1.0, now_s=100.0)
    assert pace.due_steps(100.0) == 0 and pace.due_steps(99.0) == 0  # never negative
    assert pace.due_steps(100.00099) == 9 and pace.due_steps(100.00111) == 11  # ⌊Δw·F·f⌋
    assert pace.due_at_s(10) == pytest.approx(100.001)
    pace.anchor(100.002, 20, real_time_factor=0.5)  # a new factor from where the plant is
    assert pace.due_steps(100.004) == 30 and pace.due_at_s(30) == pytest.approx(100.004)


def test_latency_quantiles_are_within_one_bin_of_numpy_and_never_above_the_largest():
    rng = np.random.default_rng(3)
    latencies = rng.lognormal(mean=math.log(3e-4), sigma=0.5, size=20_000)
    histogram = LatencyHistogram()
    for latency in latencies:
        histogram.add(float(latency))
    fractions = (0.5, 0.99, 0.999)
    for q, exact in zip(histogram.quantiles(fractions), np.quantile(latencies, fractions, method="inverted_cdf")):
        assert exact <= q <= exact * (1 + LatencyHistogram.RELATIVE_WIDTH) + 1e-12
    assert histogram.max_s == latencies.max() and histogram.quantiles((1.0,)) == [latencies.max()]
    assert all(math.isnan(q) for q in LatencyHistogram().quantiles(fractions))


def _published(stats: FreeRunStats, k: int, wall_s: float, due_s: float | None = None) -> None:
    stats.state_published(k * MS, 10 * k, wall_s, k * 1e-3 if due_s is None else due_s)


def test_the_newest_command_wins_and_a_stale_one_is_never_applied():
    stats = FreeRunStats(steps_per_control=10, control_period_s=1e-3, watchdog_timeout_s=0.1)
    for k in range(3):
        _published(stats, k, k * 1e-3)
    assert stats.judge_command(1 * MS, 0.0015) == APPLIED  # latency 0.5 ms
    assert stats.judge_command(1 * MS, 0.0026) == REPEATED
    assert stats.judge_command(0, 0.0027) == SUPERSEDED  # older than the one applied
    assert stats.judge_command(None, 0.0028) == APPLIED  # unlabelled (ros2_control): taken as the newest
    assert stats.judge_command(2 * MS, 0.2) == STALE  # its state is 0.198 s old
    assert stats.judge_command(7 * MS, 0.003) == STALE  # a state this plant never published
    assert stats.commands == {APPLIED: 2, REPEATED: 1, SUPERSEDED: 1, STALE: 2}
    assert stats.latency.count == 1 and stats.latency.max_s == pytest.approx(5e-4)


def test_late_ticks_late_commands_delays_and_the_factor_achieved():
    stats = FreeRunStats(steps_per_control=10, control_period_s=1e-3, watchdog_timeout_s=0.1)
    _published(stats, 0, 0.0)
    stats.judge_command(0, 0.0003)  # in time: it acts 3 steps after its state
    stats.took_effect(0, 3)
    _published(stats, 1, 0.001)
    _published(stats, 2, 0.0042)  # 2.2 ms late: a late tick; state 1 had no answer: a late command
    stats.judge_command(2 * MS, 0.0045)
    stats.took_effect(2 * MS, 20)  # at the step of its own state (caught up)
    _published(stats, 3, 0.0046, due_s=0.003)  # caught up: 1.6 ms late
    figures = stats.figures()
    assert figures["states"] == 4 and figures["late_ticks"] == pytest.approx(2 / 3)
    assert figures["max_tick_lateness_s"] == pytest.approx(0.0022)
    assert figures["late_commands"] == pytest.approx(1 / 3)  # state 1's period; states 0 and 2 were answered
    assert figures["command_delay_steps"] == {"0": 1, "3": 1}
    assert figures["real_time_factor"] == pytest.approx(0.003 / 0.0046)
    stats.new_run()  # a reset: the old states answer nothing, the figures go on
    assert stats.judge_command(2 * MS, 0.0047) == STALE and stats.figures()["states"] == 4


def test_the_status_reads_back_exactly_through_its_strings():
    stats = FreeRunStats(steps_per_control=10, control_period_s=1e-3, watchdog_timeout_s=0.1)
    for k in range(50):
        _published(stats, k, k * 1e-3 + 1e-5)
        stats.judge_command(k * MS, k * 1e-3 + 2.7e-4 + k * 1e-7)
        stats.took_effect(k * MS, 10 * k + 2)
    warn, message, values = status_values(
        mode="free", t=0.049, running=False, real_time_factor_set=1.0, real_time_factor_now=0.5, bad_commands=0,
        pace_resets=0, watchdog_tripped=False, free=stats)
    assert warn and "stopped" in message  # lagging the factor by more than 10 %: WARN
    strings = fx.status_values(fx.status_array("fxtsmc_plant", fx.STATUS_WARN, message, values, 0), "fxtsmc_plant")
    read = figures_from_status(strings)
    expected = stats.figures()
    assert read == {**expected, "pace_resets": 0}
    assert figures_from_status(fx.status_values(fx.status_array(
        "fxtsmc_plant", 0, "", status_values(mode="lockstep", t=1.0, running=True, real_time_factor_set=1.0,
                                             real_time_factor_now=1.0, bad_commands=0, pace_resets=0,
                                             watchdog_tripped=False, free=None)[2], 0), "fxtsmc_plant")) == {}



class _Publisher:
    """A node publisher as PlantLoop uses one: each publish runs `on_publish`."""

    def __init__(self, on_publish=lambda message: None) -> None:
        self.on_publish = on_publish

    def publish(self, message) -> None:
        self.on_publish(message)


class _QuietLogger:
    def warning(self, *_, **__) -> None: ...

    info = warning


@pytest.mark.parametrize("answered_at_once", [True, False])
def test_a_late_tick_has_each_owed_state_answered_before_the_next_when_a_controller_answers_at_once(
        answered_at_once, monkeypatch):
    """A tick five periods late: the plant owes six states at once. A controller of its process
    that answers each as it is published (answer_published) has every answer held from the next
    physics step on, none late. Answered after the tick (a depth-1 reader then holds the newest
    state only), the first answer is held all through the catch-up, and the five owed states
    before the newest are never answered: five late commands."""
    from fxtsmc_msgs_py import wire
    from fxtsmc_sim import plant_loop
    from fxtsmc_sim.plant import PyBulletPlant
    from fxtsmc_sim.plant_loop import FreeRunningPacing, PlantLoop
    from fxtsmc_sim.scenarios import get_scenario

    wall = types.SimpleNamespace(now_s=100.0)  # the loop's wall clock, set by the test
    monkeypatch.setattr(plant_loop, "time", types.SimpleNamespace(monotonic=lambda: wall.now_s))
    scenario = get_scenario("paper68")  # the 3-joint arm
    stamps, owed = [], []  # the states' stamps in publication order; those not answered yet
    effort_published = []  # the effort each state went out with

    def answer(stamp):  # the answer to the k-th state published: τ = k (k from 1)
        pacing.on_command(wire.command_bytes(np.full(3, float(stamps.index(stamp) + 1)), stamp))

    def answer_each():
        while owed:
            answer(owed.pop(0))

    def answer_newest():  # what a depth-1 keep-last reader has after the tick: the newest state
        if owed:
            answer(owed[-1])
            owed.clear()

    def state_published(raw):
        stamps.append(fx.time_to_ns(plant.time))
        owed.append(stamps[-1])
        effort_published.append(plant.applied_torque.copy())

    with PyBulletPlant.of_robot(scenario.robot, 10_000.0) as plant:
        plant.reset(scenario.q0, scenario.q_dot0)
        publishers = {"state": _Publisher(state_published), **{
            name: _Publisher() for name in ("clock", "perturbation", "tf")}}
        loop = PlantLoop(plant, scenario, substeps=10, tick_steps=10, duration_s=math.inf, perturbation_on=False,
                         command_delay_steps=0, publishers=publishers, logger=_QuietLogger())
        pacing = FreeRunningPacing(loop, real_time_factor=1.0, watchdog_timeout_s=10.0, on_stop=lambda: None,
                                   create_timer=lambda period_s, callback: None,
                                   answer_published=answer_each if answered_at_once else lambda: None)
        pacing.start()
        answer_newest()  # the first state's answer, in time
        wall.now_s = pacing.pace.due_at_s(60) + 1e-6  # steps 10 to 60 due: six states owed
        pacing.on_tick()
        answer_newest()  # after the tick
        figures = pacing.figures.figures()
    assert figures["states"] == 7 and len(effort_published) == 7
    if answered_at_once:
        assert figures["commands_applied"] == 7 and figures["late_commands"] == 0.0
        for k in range(1, 7):  # each state went out with the answer to the one before it
            np.testing.assert_array_equal(effort_published[k], np.full(3, float(k)))
        assert figures["command_delay_steps"] == {"0": 7}
    else:
        assert figures["late_commands"] == pytest.approx(5 / 6)
        assert figures["commands_applied"] == 2  # the first state's answer, and then the newest's
        for k in range(1, 7):  # the first answer held all through the catch-up
            np.testing.assert_array_equal(effort_published[k], np.full(3, 1.0))
