"""Free-running at real time, without ROS: the pace, the command rules and what was achieved.

The plant node runs physics to the wall clock: at wall time w after its anchor it has
computed ⌊(w − w₀)·F·f⌋ physics steps (F the real-time factor, f the physics rate), so a step is
computed once its end is due and a state is published once its sim time has come. It advances at
every control tick (catching up in whole steps when the tick is late) and whenever a command
arrives (so a command that arrives L wall seconds after its state acts from the physics step
⌊L·F·f⌋ after it: the delay study's d, fxtsmc_studies.delay_study). The answer to the newest state
is the period's one command, so the node then computes the rest of the period at once: the next
state is ready when it is due, and the tick only publishes it.

`RealTimePace` says how many steps are due; `FreeRunStats` judges each command (the newest wins;
one answering a state older than the watchdog timeout is never applied) and keeps what the plant
reports: achieved real-time factor, late ticks, late commands (over the run, and over the last
RECENT_S of sim time, which the status WARNs on), command latency and the delay in physics steps
with which each command took effect.
"""

from __future__ import annotations

import math
from collections import OrderedDict, deque

import numpy as np

MAX_REAL_TIME_FACTOR = 100.0  # sim s per wall s; beyond it a plant could not keep up anyway
KEPT_STATES = 4096  # the states whose publication time is kept to judge the commands answering them
RECENT_S = 1.0  # sim time over which the status's recent late commands are counted
DEFAULT_WARN_LATE_COMMANDS = 0.5  # the status WARNs above this fraction of late commands over RECENT_S


class RealTimePace:
    """Physics steps due at wall time `now_s` (seconds on a monotonic clock): the anchor step plus
    ⌊(now_s − anchor_s)·F·f⌋. `anchor` re-anchors (a new factor, a reset, a plant too slow)."""

    def __init__(self, physics_rate_hz: float, real_time_factor: float, now_s: float, step: int = 0) -> None:
        self.physics_rate_hz = physics_rate_hz
        self.anchor(now_s, step, real_time_factor)

    def anchor(self, now_s: float, step: int, real_time_factor: float | None = None) -> None:
        if real_time_factor is not None:
            self.real_time_factor = real_time_factor
        self._anchor_s, self._anchor_step = now_s, step
        self._steps_per_s = self.real_time_factor * self.physics_rate_hz  # sim steps per wall second

    def due_steps(self, now_s: float) -> int:
        return self._anchor_step + max(0, math.floor((now_s - self._anchor_s) * self._steps_per_s))

    def due_at_s(self, step: int) -> float:
        """The wall time at which `step` steps are due."""
        return self._anchor_s + (step - self._anchor_step) / self._steps_per_s


class LatencyHistogram:
    """Latencies in seconds, in constant memory: logarithmic bins of relative width RELATIVE_WIDTH
    from MIN_S up (a quantile is the upper edge of its bin, at most 1 % high, and never above the
    largest latency, which is kept exactly)."""

    MIN_S, MAX_S, RELATIVE_WIDTH = 1e-6, 100.0, 0.01

    def __init__(self) -> None:
        self._log_width = math.log1p(self.RELATIVE_WIDTH)
        self._counts = np.zeros(math.ceil(math.log(self.MAX_S / self.MIN_S) / self._log_width) + 2, dtype=np.int64)
        self.count, self.max_s = 0, 0.0

    def add(self, latency_s: float) -> None:
        latency_s = max(latency_s, 0.0)
        index = 0 if latency_s <= self.MIN_S else min(
            len(self._counts) - 1, 1 + int(math.log(latency_s / self.MIN_S) / self._log_width))
        self._counts[index] += 1
        self.count += 1
        self.max_s = max(self.max_s, latency_s)

    def quantiles(self, fractions) -> list[float]:
        """The latency below which each fraction of them lies (NaN before the first)."""
        if not self.count:
            return [math.nan] * len(fractions)
        cumulative = np.cumsum(self._counts)
        indices = np.searchsorted(cumulative, [math.ceil(q * self.count) for q in fractions])
        return [min(self.max_s, self.MIN_S * math.exp(self._log_width * int(i))) for i in indices]


LATENCY_QUANTILES = {"p50": 0.5, "p99": 0.99, "p999": 0.999}

APPLIED, SUPERSEDED, STALE, REPEATED = "applied", "superseded", "stale", "repeated"


class FreeRunStats:
    """What a free-running plant achieved, from the events it reports: each state published
    (with its due wall time), each command received (judged here), each watchdog trip.

    control_period_s: the wall time of one control period at the factor in force (a tick later
    than it is late); watchdog_timeout_s: a command answering a state published longer ago is
    stale. Wall times in seconds on one monotonic clock; stamps in sim ns."""

    def __init__(self, steps_per_control: int, control_period_s: float, watchdog_timeout_s: float) -> None:
        self.steps_per_control = steps_per_control
        self.control_period_s, self.watchdog_timeout_s = control_period_s, watchdog_timeout_s
        self.latency = LatencyHistogram()
        self.delay_steps: dict[int, int] = {}  # physics steps from a state to its command taking effect: count
        self.commands = {APPLIED: 0, SUPERSEDED: 0, STALE: 0, REPEATED: 0}
        self.states = self.late_ticks = self.late_commands = self.watchdog_trips = 0
        self.max_tick_lateness_s = 0.0
        self._published: OrderedDict[int, tuple[float, int]] = OrderedDict()  # stamp: (wall, physics step)
        self._newest_applied_ns = -1
        self._answered_ns = -1  # the newest stamp any command answered
        self.first = self.last = None  # (wall, sim s) of the first and the last state published
        self._recent: deque[tuple[int, bool]] = deque()  # (sim ns, its period's command late) over RECENT_S
        self._recent_late = 0

    def new_run(self) -> None:
        """A reset: the states of the last run answer nothing any more (the figures go on)."""
        self._published.clear()
        self._newest_applied_ns, self._answered_ns = -1, -1
        self.first = self.last = None
        self._recent.clear()
        self._recent_late = 0

    def state_step(self, t_ns: int) -> int | None:
        """The physics step of the state published at t_ns (None: not among those kept)."""
        published = self._published.get(t_ns)
        return None if published is None else published[1]

    def recent_late_commands(self) -> float:
        """The fraction of the control periods of the last RECENT_S of sim time whose command came
        after the next state (NaN before the second state)."""
        return self._recent_late / len(self._recent) if self._recent else math.nan

    def state_published(self, t_ns: int, step: int, now_s: float, due_s: float) -> None:
        """State at sim t_ns (physics step `step`) published at now_s, due at due_s. A control period
        whose command had not come when the next state went out is a late command."""
        if self._published:
            last_ns = next(reversed(self._published))
            late = self._answered_ns < last_ns
            self.late_commands += late
            self._recent.append((t_ns, late))
            self._recent_late += late
            while self._recent[0][0] <= t_ns - round(RECENT_S * 1e9):
                self._recent_late -= self._recent.popleft()[1]
        self._published[t_ns] = (now_s, step)
        if len(self._published) > KEPT_STATES:
            self._published.popitem(last=False)
        self.states += 1
        lateness = now_s - due_s
        self.max_tick_lateness_s = max(self.max_tick_lateness_s, lateness)
        if lateness > self.control_period_s:
            self.late_ticks += 1
        if self.first is None:
            self.first = (now_s, t_ns / 1e9)
        self.last = (now_s, t_ns / 1e9)

    def judge_command(self, answers_ns: int | None, now_s: float) -> str:
        """APPLIED (take it), SUPERSEDED (a newer state's command was applied already), REPEATED
        (the one applied, again) or STALE (its state was published longer ago than the watchdog
        timeout, or is not among the states kept). An unlabelled command is taken as the newest."""
        if answers_ns is None:
            verdict = APPLIED
        elif answers_ns == self._newest_applied_ns:
            verdict = REPEATED
        elif answers_ns < self._newest_applied_ns:
            verdict = SUPERSEDED
        elif answers_ns not in self._published or now_s - self._published[answers_ns][0] > self.watchdog_timeout_s:
            verdict = STALE
        else:
            verdict = APPLIED
            self._newest_applied_ns = answers_ns
            self.latency.add(now_s - self._published[answers_ns][0])
        if answers_ns is not None and answers_ns in self._published:
            self._answered_ns = max(self._answered_ns, answers_ns)
        self.commands[verdict] += 1
        return verdict

    def took_effect(self, answers_ns: int, step: int) -> None:
        """The command answering answers_ns acts from physics step `step` on."""
        d = step - self._published[answers_ns][1]
        self.delay_steps[d] = self.delay_steps.get(d, 0) + 1

    def real_time_factor(self) -> float:
        """Sim time advanced per wall second, from the first state published to the last."""
        if self.first is None or self.last[0] <= self.first[0]:
            return math.nan
        return (self.last[1] - self.first[1]) / (self.last[0] - self.first[0])

    def figures(self) -> dict:
        """The report: rates as fractions of the control periods (states after the first)."""
        periods = max(self.states - 1, 1)
        latency = dict(zip(LATENCY_QUANTILES, self.latency.quantiles(tuple(LATENCY_QUANTILES.values()))))
        return {
            "real_time_factor": self.real_time_factor(),
            "states": self.states,
            "late_ticks": self.late_ticks / periods, "max_tick_lateness_s": self.max_tick_lateness_s,
            "late_commands": self.late_commands / periods, "late_commands_last_s": self.recent_late_commands(),
            "watchdog_trips": self.watchdog_trips,
            "commands_applied": self.commands[APPLIED], "commands_superseded": self.commands[SUPERSEDED],
            "commands_stale": self.commands[STALE],
            "command_latency_s": {**latency, "max": self.latency.max_s if self.latency.count else math.nan},
            "command_delay_steps": {str(d): n for d, n in sorted(self.delay_steps.items())},
        }


# ---------------------------------------------------------------- the plant's status

def status_values(*, mode: str, t: float, running: bool, real_time_factor_set: float, real_time_factor_now: float,
                  bad_commands: int, pace_resets: int, watchdog_tripped: bool,
                  free: FreeRunStats | None, command_delay_steps: int = 0,
                  warn_late_commands: float = DEFAULT_WARN_LATE_COMMANDS) -> tuple[bool, str, dict]:
    """(warn, one-line message, {key: value}) of the plant's status; `free` None in lockstep (or
    before a free run starts). warn while a command delay is injected (command_delay_steps > 0),
    while the watchdog holds zero torque, while the pace lags the factor by more than 10 % over
    the last period, or while more than warn_late_commands of the last second's commands came
    late. Read back with figures_from_status."""
    values = {"mode": mode, "t": t, "running": running, "bad_commands": bad_commands,
              "command_delay_steps": command_delay_steps}
    injected = [f"command delay injected: {command_delay_steps} physics steps"] if command_delay_steps else []
    if free is None:
        return bool(injected), "; ".join([*injected, f"{mode}, t = {t:.3f} s" + ("" if running else ", stopped")]), values
    figures = free.figures()
    latency = figures.pop("command_latency_s")
    delays = figures.pop("command_delay_steps")
    values.update({"real_time_factor_set": real_time_factor_set, "real_time_factor_now": real_time_factor_now,
                   **figures, "pace_resets": pace_resets, "watchdog_tripped": watchdog_tripped,
                   **{f"command_latency_s.{name}": value for name, value in latency.items()},
                   "command_delay_steps": ",".join(f"{d}:{n}" for d, n in delays.items())})
    values["warn_late_commands"] = warn_late_commands
    lagging = real_time_factor_now < 0.9 * real_time_factor_set
    recent = figures["late_commands_last_s"]
    late = [f"late commands {recent:.0%} over the last {RECENT_S:g} s > warn_late_commands {warn_late_commands:g}"
            ] if recent > warn_late_commands else []
    warn = watchdog_tripped or lagging or bool(late) or bool(injected)
    message = (f"free, t = {t:.3f} s, real time x {figures['real_time_factor']:.3f} (now {real_time_factor_now:.3f}), "
               f"command latency p50 {latency['p50'] * 1e3:.2f} ms p99 {latency['p99'] * 1e3:.2f} ms, "
               f"late commands {figures['late_commands']:.2%} ({recent:.0%} over the last {RECENT_S:g} s), "
               f"watchdog trips {figures['watchdog_trips']}"
               + (" (torque zeroed now)" if watchdog_tripped else "") + ("" if running else ", stopped"))
    return warn, "; ".join([*injected, *late, message]), values


def figures_from_status(values: dict[str, str]) -> dict:
    """The free-run figures of a plant status's {key: string} (FreeRunStats.figures' shape, with
    real_time_factor, late_ticks, ... and the command_latency_s and command_delay_steps dicts);
    {} for a lockstep status."""
    if "real_time_factor" not in values:
        return {}
    counts = ("states", "watchdog_trips", "commands_applied", "commands_superseded", "commands_stale", "pace_resets")
    fractions = ("real_time_factor", "late_ticks", "max_tick_lateness_s", "late_commands", "late_commands_last_s")
    figures = {name: int(values[name]) for name in counts}
    figures.update({name: float(values[name]) for name in fractions})
    prefix = "command_latency_s."
    figures["command_latency_s"] = {key[len(prefix):]: float(value) for key, value in values.items()
                                    if key.startswith(prefix)}
    pairs = [pair.split(":") for pair in values["command_delay_steps"].split(",") if pair]
    figures["command_delay_steps"] = {d: int(n) for d, n in pairs}
    return figures
