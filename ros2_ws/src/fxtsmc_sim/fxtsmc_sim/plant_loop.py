"""The plant node's loop: one physics core, and the two ways of pacing it (fxtsmc_sim.plant_node).

`PlantLoop` holds what both pacings share: the PyBullet plant of the scenario, τ_p in tables of
the plant's own steps, the delayed commands of the fault injection, the horizon, and the state,
/clock, /perturbation and /tf messages (published through the node's publishers; /tf, the
movable joints' link transforms at the true q, at the first state at or after each tick of
`tf_steps` physics steps and with the last state). A pacing decides when the physics runs and
which command acts:

- `LockstepPacing`: publish state k, wait for the command that answers it, hold it over the
  physics substeps, publish state k+1; republish a state unanswered for `republish_timeout_s`.
- `FreeRunningPacing`: the physics paced by the wall clock at `real_time_factor`
  (fxtsmc_sim.free_running), the newest command held, a watchdog, the figures of the run.

No rclpy here: the node passes its publishers, a logger and a timer factory.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from fxtsmc_msgs_py import interface as fx
from fxtsmc_msgs_py import wire
from fxtsmc_msgs_py.transforms import tf_message
from fxtsmc_sim.free_running import APPLIED, STALE, FreeRunStats, RealTimePace
from fxtsmc_sim.perturbation import perturbation_table
from fxtsmc_sim.plant import PyBulletPlant

WARN_PERIOD_S = 2.0
PERTURBATION_CHUNK_STEPS = 1000  # τ_p computed for this many plant steps at a time
MAX_BEHIND_S = 0.5  # wall; free mode: a plant this far behind its pace re-anchors it (and says so)


class PlantLoop:
    """The physics of one run and the messages it publishes, for either pacing."""

    def __init__(self, plant: PyBulletPlant, scenario, *, substeps: int, tick_steps: int, duration_s: float,
                 perturbation_on: bool, command_delay_steps: int, publishers: dict, logger,
                 tf_steps: int = 0) -> None:
        self.plant, self.scenario = plant, scenario
        self.substeps, self.tick_steps, self.duration_s = substeps, tick_steps, duration_s
        self.tf_steps = tf_steps  # physics steps between /tf ticks; 0: no /tf (publishers["tf"] then unused)
        self.perturbation_on, self.command_delay_steps = perturbation_on, command_delay_steps
        self._publishers, self.logger = publishers, logger
        self._tau_p_first, self._tau_p_table = 0, np.empty((0, plant.n_joints))  # τ_p from that step on
        self.tau_p_stale = False  # `perturbation` was set: the window published no longer holds
        self.delayed = []  # (physics step due, τ, stamp answered) of delayed commands, in the order received
        self.bad_commands = 0
        self.done = False
        self.next_tick = 0  # the physics step from which the next state brings a clock tick
        self.next_tf = 0  # likewise for /tf
        self.published_step = 0  # the physics step of the state published last
        self.waiting_ns: int | None = None  # the stamp of the state published last (awaiting its answer)
        self.published_at = 0.0  # wall time of that publication
        self.on_published: Callable[[int, int, float], None] | None = None  # (stamp, step, wall): free run's figures
        self.hold: Callable[[np.ndarray, int | None], None] = lambda tau, answers_ns: self.plant.set_torque(tau)
        self.state_step_of: Callable[[int], int | None] = lambda answers_ns: None  # the step a stamp's state was at

    def restart(self) -> None:
        """The scenario from t = 0."""
        self.plant.reset(self.scenario.q0, self.scenario.q_dot0)
        self.done, self.next_tick, self.next_tf = False, 0, 0
        self.delayed.clear()

    def perturbation(self) -> np.ndarray | None:
        """τ_p now, from a table of the next PERTURBATION_CHUNK_STEPS plant steps (one vectorised
        call, the floats of torque(plant.time) at each step, as the in-process loop uses)."""
        if not self.perturbation_on:
            return None
        k = self.plant.step_count
        if not 0 <= k - self._tau_p_first < len(self._tau_p_table):
            self._tau_p_first, self._tau_p_table = k, perturbation_table(
                self.scenario.perturbation, PERTURBATION_CHUNK_STEPS, self.plant.time_step, first_step=k)
        return self._tau_p_table[k - self._tau_p_first]

    def step(self) -> None:
        """One physics step with the held torque and τ_p(t); a delayed command due by now first."""
        if self.delayed:
            self._apply_delayed()
        self.plant.step(self.perturbation())

    def at_horizon(self) -> bool:
        return self.plant.time >= self.duration_s - 0.5 * self.plant.time_step

    def publish_state(self, again: bool = False) -> None:
        """/joint_states (first: the controller waits for it); with it a /clock tick when one is
        due, the state is published `again` or it is the last, and /perturbation from it to the
        next tick when a tick is due or the window published no longer holds."""
        t_ns = fx.time_to_ns(self.plant.time)
        state = self.plant.measured_state()  # q as the encoder gives it (plant.py)
        self._publishers["state"].publish(wire.joint_state_bytes(
            self.plant.joint_names, state.q, state.q_dot, self.plant.applied_torque, t_ns))
        self.waiting_ns, self.published_at = t_ns, time.monotonic()
        k = self.published_step = self.plant.step_count
        if self.on_published is not None:
            self.on_published(t_ns, k, self.published_at)
        due = k >= self.next_tick
        if due or again or self.done:
            self._publishers["clock"].publish(wire.clock_bytes(t_ns))
        if due:
            self.next_tick = (k // self.tick_steps + 1) * self.tick_steps
        if due or self.tau_p_stale:
            self._publish_perturbation_window(k)
        if self.tf_steps and (k >= self.next_tf or self.done):
            self._publishers["tf"].publish(tf_message(self.plant.link_transforms().movable, t_ns))
            self.next_tf = (k // self.tf_steps + 1) * self.tf_steps

    def _publish_perturbation_window(self, first_step: int) -> None:
        """τ_p at the states from first_step until the next tick (none past the horizon): the
        floats the plant applies at those physics steps (perturbation_table's, elementwise)."""
        physics_rate_hz = 1.0 / self.plant.time_step
        end = self.next_tick if math.isinf(self.duration_s) else min(
            self.next_tick, round(self.duration_s * physics_rate_hz) + 1)
        steps = range(first_step, end, self.substeps)
        if not steps:
            return
        tau_p = (perturbation_table(self.scenario.perturbation, steps[-1] + 1 - first_step, self.plant.time_step,
                                    first_step=first_step)[::self.substeps] if self.perturbation_on
                 else np.zeros((len(steps), self.plant.n_joints)))
        self._publishers["perturbation"].publish(wire.perturbation_bytes(
            [fx.time_to_ns(step * self.plant.time_step) for step in steps], tau_p))
        self.tau_p_stale = False

    def read_command(self, raw: bytes) -> tuple[np.ndarray | None, int | None]:
        """(τ, stamp it answers) of a serialized command; τ is None for a refused one (counted,
        warned)."""
        try:
            return wire.command_from_bytes(raw, self.plant.n_joints)
        except ValueError as error:
            self.bad_commands += 1
            self.logger.warning(f"command refused ({self.bad_commands} so far), torque held: {error}",
                                throttle_duration_sec=WARN_PERIOD_S)
            return None, None

    def delay(self, tau: np.ndarray, answers_ns: int | None) -> bool:
        """Hold back a command until command_delay_steps after its state's physics step (True); False
        when it is due already or no delay is injected: the caller applies it now, and it supersedes
        any command still held back."""
        if self.command_delay_steps:
            state_step = None if answers_ns is None else self.state_step_of(answers_ns)
            due = (self.published_step if state_step is None else state_step) + self.command_delay_steps
            if due > self.plant.step_count:
                self.delayed.append((due, tau, answers_ns))
                return True
        self.delayed.clear()
        return False

    def _apply_delayed(self) -> None:
        """The newest delayed command due by this step, held from it; the older ones dropped (superseded)."""
        step = self.plant.step_count
        due = [i for i, (at, _, _) in enumerate(self.delayed) if at <= step]
        if due:
            _, tau, answers_ns = self.delayed[due[-1]]
            del self.delayed[:due[-1] + 1]
            self.hold(tau, answers_ns)


class LockstepPacing:
    """Publish a state, wait for its answer, hold it over the substeps, publish the next state."""

    mode = "lockstep"

    def __init__(self, loop: PlantLoop, republish_timeout_s: float) -> None:
        self.loop, self.republish_timeout_s = loop, republish_timeout_s

    def start(self) -> None:
        self.loop.publish_state()

    def check(self) -> None:
        """Every handshake period: a state unanswered for republish_timeout_s goes out again."""
        loop = self.loop
        if time.monotonic() - loop.published_at > self.republish_timeout_s:
            loop.logger.info(f"no answer to the state at t = {loop.waiting_ns / 1e9:.6f} s; republishing",
                             throttle_duration_sec=WARN_PERIOD_S)
            loop.publish_state(again=True)

    def on_command(self, raw: bytes) -> None:
        loop = self.loop
        if loop.waiting_ns is None:
            return  # not started, or at the horizon
        tau, answers_ns = loop.read_command(raw)
        if tau is not None:
            if answers_ns not in (None, loop.waiting_ns):
                return  # a late answer to a state already answered
            if not loop.delay(tau, answers_ns):
                loop.plant.set_torque(tau)
        for _ in range(loop.substeps):  # zero-order hold over the physics substeps
            loop.step()
        loop.done = loop.at_horizon()
        loop.publish_state()
        if loop.done:
            loop.waiting_ns = None
            loop.logger.info(f"horizon {loop.duration_s:g} s reached; stopped")

    def restart(self, was_done: bool) -> None:
        """After ~/reset: nothing to restart (the node publishes the new run's first state)."""


class FreeRunningPacing:
    """The physics paced by the wall clock at `real_time_factor`: at every control tick of a steady
    timer, and whenever a command arrives, the physics steps due by then are computed (a late tick
    catches up in whole steps) and each state is published as its time comes. The newest command is
    held from the step due when it arrived; the answer to the newest state then has the rest of its
    period computed at once; a command answering an older state, or one published longer ago than
    the watchdog timeout, is never applied; the torque is zeroed when no command came for that long.
    `answer_published()`, called as each state is published by `advance` (right after
    /joint_states, before the tick's /clock, /perturbation and /tf), lets a controller of this
    process answer it at once (fxtsmc_node's LoopExecutor.answer_local): a late tick's owed states
    are then each answered, and the answer held, before the next is computed. A command that comes
    in there is judged and held without advancing again; the rest of its period is computed once
    the state's messages are out."""

    mode = "free"

    def __init__(self, loop: PlantLoop, *, real_time_factor: float, watchdog_timeout_s: float,
                 create_timer: Callable[[float, Callable[[], None]], object], on_stop: Callable[[], None],
                 answer_published: Callable[[], None] = lambda: None) -> None:
        self.loop, self.real_time_factor = loop, real_time_factor
        self._answer_published = answer_published
        self._advancing = False  # inside advance: a command answered there does not advance again
        self._held_ns: int | None = None  # the stamp the command held last answers
        self._create_timer, self._on_stop = create_timer, on_stop
        self.physics_rate_hz = 1.0 / loop.plant.time_step
        self.pace: RealTimePace | None = None  # from the start on
        # the watchdog timeout lives in the figures' judge of commands (one copy)
        self.figures = FreeRunStats(loop.substeps, self.control_period_wall_s(), watchdog_timeout_s)
        self.tick_timer = None
        self.pace_resets = 0
        self.last_command_at = -np.inf  # the watchdog's, wall time
        self.pending_command = None  # (τ, stamp answered): held from the next state on
        loop.hold = self.hold
        loop.on_published = self._published
        loop.state_step_of = lambda answers_ns: None if self.pace is None else self.figures.state_step(answers_ns)

    def control_period_wall_s(self) -> float:
        return self.loop.substeps / (self.physics_rate_hz * self.real_time_factor)

    def start(self) -> None:
        self.pace = RealTimePace(self.physics_rate_hz, self.real_time_factor, time.monotonic())
        self.tick_timer = self._create_timer(self.control_period_wall_s(), self.on_tick)
        self.loop.publish_state()

    def check(self) -> None:
        """Every handshake period: nothing (the tick timer paces the run)."""

    def _published(self, t_ns: int, step: int, wall_s: float) -> None:
        """A state is out: its figures; in advance, the command held from it on, then the answer of
        this process's controller (answer_published)."""
        if self.pace is not None:
            self.figures.state_published(t_ns, step, wall_s, self.pace.due_at_s(step))
        if self._advancing:
            if self.pending_command is not None:
                (tau, answers_ns), self.pending_command = self.pending_command, None
                self.hold(tau, answers_ns)
            self._answer_published()

    def watchdog_tripped(self, now: float) -> bool:
        return self.pace is not None and now - self.last_command_at > self.figures.watchdog_timeout_s

    def advance(self, now: float) -> None:
        """The physics steps due at wall time `now`, each state published on the way (a late tick
        catches up); the watchdog first. A plant more than MAX_BEHIND_S behind its pace cannot keep
        the factor: it re-anchors the pace at now, counted and warned about."""
        loop, plant = self.loop, self.loop.plant
        if now - self.last_command_at > self.figures.watchdog_timeout_s and np.any(plant.applied_torque != 0.0):
            plant.set_torque(np.zeros(plant.n_joints))  # stale commands: zero torque
            self.figures.watchdog_trips += 1
            loop.logger.warning(
                f"no command for {self.figures.watchdog_timeout_s:g} s: torque zeroed by the watchdog "
                f"(watchdog trips so far: {self.figures.watchdog_trips})", throttle_duration_sec=WARN_PERIOD_S)
        if now - self.pace.due_at_s(plant.step_count) > MAX_BEHIND_S:
            self.pace_resets += 1
            self.pace.anchor(now, plant.step_count)
            loop.logger.warning(
                f"{MAX_BEHIND_S:g} s behind real time x {self.real_time_factor:g}: the pace re-anchored at "
                f"t = {plant.time:.3f} s ({self.pace_resets} times so far)", throttle_duration_sec=WARN_PERIOD_S)
        due = self.pace.due_steps(now)
        self._advancing = True
        try:
            while not loop.done:
                next_state = loop.published_step + loop.substeps
                while plant.step_count < min(due, next_state):
                    loop.step()
                if due < next_state:
                    break
                loop.done = loop.at_horizon()
                loop.publish_state()  # computed now, or ahead; answered in it, maybe (_published)
                if self._held_ns == loop.waiting_ns:
                    self._period_ahead()
        finally:
            self._advancing = False
        if loop.done:
            self.tick_timer.cancel()
            self._on_stop()
            loop.logger.info(f"horizon {loop.duration_s:g} s reached; stopped")

    def hold(self, tau: np.ndarray, answers_ns: int | None) -> None:
        """τ held from the next physics step computed."""
        self.loop.plant.set_torque(tau)
        self._held_ns = answers_ns
        if answers_ns is not None:
            self.figures.took_effect(answers_ns, self.loop.plant.step_count)

    def _period_ahead(self) -> None:
        """The answer to the newest state is held: the rest of its period's physics now."""
        loop = self.loop
        while loop.plant.step_count < loop.published_step + loop.substeps:
            loop.step()

    def on_command(self, raw: bytes) -> None:
        """Physics up to now with the torque held so far, then the command judged
        (FreeRunStats.judge_command) and, if applied, held from the next step. The answer to the
        newest state is the period's one command: the rest of the period's steps are computed at
        once (the next state then goes out as soon as it is due, with no physics left to do); a
        command that comes after that acts from the next state on."""
        loop = self.loop
        if self.pace is None or loop.done:
            return  # not started, or stopped
        tau, answers_ns = loop.read_command(raw)
        if tau is None:
            return
        now = time.monotonic()
        if not self._advancing:
            self.advance(now)
        verdict = self.figures.judge_command(answers_ns, now)
        if verdict == APPLIED:
            self.last_command_at = now
            if loop.delay(tau, answers_ns):
                return  # held back: step() applies it when due
            next_state = loop.published_step + loop.substeps
            if loop.plant.step_count == next_state:  # the period's steps are computed already
                self.pending_command = (tau, answers_ns)
                return
            self.hold(tau, answers_ns)
            if answers_ns == loop.waiting_ns and not self._advancing:  # (advance computes it once the state is out)
                self._period_ahead()
        elif verdict == STALE:
            loop.logger.warning(
                f"command answering t = {answers_ns / 1e9:.6f} s not applied: its state was published more than "
                f"{self.figures.watchdog_timeout_s:g} s ago ({self.figures.commands[STALE]} such so far)",
                throttle_duration_sec=WARN_PERIOD_S)

    def on_tick(self) -> None:
        if not self.loop.done:
            self.advance(time.monotonic())

    def set_real_time_factor(self, factor: float) -> None:
        """What was due at the old pace, then the new one from now."""
        if self.pace is not None and not self.loop.done:
            now = time.monotonic()
            self.advance(now)
            self.pace.anchor(now, self.loop.plant.step_count, factor)
        self.real_time_factor = factor
        self.figures.control_period_s = self.control_period_wall_s()
        if self.tick_timer is not None:
            self.tick_timer.timer_period_ns = round(self.figures.control_period_s * 1e9)

    def restart(self, was_done: bool) -> None:
        """After ~/reset: the new run's pace starts now."""
        self.last_command_at = -np.inf
        if self.pace is not None:
            self.figures.new_run()
            self.pending_command = None
            self.pace.anchor(time.monotonic(), 0)
            if was_done:
                self.tick_timer.reset()
