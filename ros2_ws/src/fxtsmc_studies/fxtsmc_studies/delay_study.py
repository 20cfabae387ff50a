"""The delay study (`fxtsmc compare --delay-study`): how much command latency each law tolerates.

The in-process loop with the command of each state taking effect d physics steps after the
state (run_closed_loop's command_delay_steps), as a free-running graph delays it: d = 0 (the
lockstep loop) to 2 control periods. For the paper's law in each sampling of its switching
term and for each comparison law (their exact model of arm3): position RMSE over [2, 10] s,
max |e| there, and whether the run diverged (max |e| > DIVERGED_RAD). The latency budget of a
free-running graph is the largest d every law it should run tracks at.

The jitter case replays a measured latency: with a DelayHistogram (read_delay_histogram: the
command_delay_steps of a free-running bring-up's --json), one more run per case whose delays
are drawn per control step, i.i.d. from the histogram, with numpy's default Generator and a seed.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import re
from pathlib import Path

import numpy as np

from fxtsmc_controller.laws import law_for_robot
from fxtsmc_controller.sampled_law import Switching
from fxtsmc_sim.metrics import RMSE_WINDOW_S, in_window, rmse
from fxtsmc_studies.closed_loop import control_steps, run_closed_loop

# physics steps at 10 kHz: 0 to 2 control periods of 1 kHz
DELAYS_STEPS = (0, 2, 5, 7, 10, 15, 20)
CASES = (("fxtsmc", "explicit"), ("fxtsmc", "boundary_layer"), ("fxtsmc", "implicit"),
         ("computed_torque", None), ("boundary_layer_smc", None), ("ntsm", None))  # (law, switching)
DIVERGED_RAD = 0.1  # max |e| over the metric window past this: the run did not track
HISTOGRAM_KEY = "command_delay_steps"  # in bring-up's --json: {d as a decimal string: commands}
QUANTILES = {"p1": (1, 100), "p50": (1, 2), "p99": (99, 100), "p999": (999, 1000)}  # name: fraction


def case_name(law: str, switching: str | None) -> str:
    return law if switching is None else f"{law} ({switching})"


class JitterFileError(ValueError):
    """A --jitter file that cannot be replayed; the message names the file and the reason."""


@dataclasses.dataclass(frozen=True)
class DelayHistogram:
    """How many commands took effect d physics steps after the state they answer, by d."""

    counts: dict[int, int]  # d >= 0: commands, some > 0
    source: str = ""  # the file it was read from

    def summary(self) -> dict:
        """The commands and their delay in physics steps: mean, min, max and QUANTILES (the
        smallest d with at least that fraction of the commands at or below it)."""
        delays = sorted(d for d, count in self.counts.items() if count > 0)
        counts = [self.counts[d] for d in delays]
        total = sum(counts)

        def quantile(numerator: int, denominator: int) -> int:  # in whole numbers: exact
            return next(d for d, below in zip(delays, itertools.accumulate(counts))
                        if below * denominator >= numerator * total)

        return {"source": self.source, "commands": total,
                "mean_steps": sum(d * count for d, count in zip(delays, counts)) / total,
                "min_steps": delays[0], **{f"{name}_steps": quantile(*q) for name, q in QUANTILES.items()},
                "max_steps": delays[-1]}

    def draw(self, control_steps: int, seed: int) -> list[int]:
        """One delay per control step, i.i.d.: d with probability counts[d] / total (a whole
        number in [0, total) from default_rng(seed) per step, looked up in the cumulative counts)."""
        delays = np.array(sorted(self.counts))
        cumulative = np.cumsum([self.counts[d] for d in delays])
        draws = np.random.default_rng(seed).integers(cumulative[-1], size=control_steps)
        return delays[np.searchsorted(cumulative, draws, side="right")].tolist()


def read_delay_histogram(path, control_rate_hz: float, physics_rate_hz: float) -> DelayHistogram:
    """The HISTOGRAM_KEY of the JSON at `path` (`fxtsmc bringup --mode free --json`), if it was
    measured at these rates; JitterFileError otherwise. Its other counts (commands never
    applied) are not delays and are left out."""
    def refused(reason: str) -> JitterFileError:
        return JitterFileError(f"{path}: {reason}")

    try:
        data = json.loads(Path(path).read_bytes())
    except OSError as error:
        raise refused(f"cannot be read: {error.strerror or error}") from None
    except ValueError as error:  # not JSON, or not text
        raise refused(f"is not JSON: {error}") from None
    if not isinstance(data, dict) or HISTOGRAM_KEY not in data:
        raise refused(f"has no {HISTOGRAM_KEY!r} (expected the output of fxtsmc bringup --mode free --json)")
    for key, study_hz in (("physics_rate_hz", physics_rate_hz), ("control_rate_hz", control_rate_hz)):
        if key not in data:
            raise refused(f"has no {key!r}")
        if data[key] != study_hz or isinstance(data[key], bool):
            raise refused(f"{key} is {data[key]!r}, the study's is {study_hz:g}")
    histogram = data[HISTOGRAM_KEY]
    if not isinstance(histogram, dict):
        raise refused(f"{HISTOGRAM_KEY} is not an object of counts by delay, got {histogram!r}"[:300])
    counts = {}
    for key, count in histogram.items():
        if not re.fullmatch(r"0|-?[1-9][0-9]*", key):  # one decimal spelling per d
            raise refused(f"{HISTOGRAM_KEY}: key {key!r} is not a whole number of physics steps")
        if int(key) < 0:
            raise refused(f"{HISTOGRAM_KEY}: key {key!r} is a negative delay")
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise refused(f"{HISTOGRAM_KEY}[{key!r}]: the count {count!r} is not a whole number >= 0")
        counts[int(key)] = count
    if not any(counts.values()):
        raise refused(f"{HISTOGRAM_KEY} is empty: no command was applied")
    return DelayHistogram(counts, source=str(path))


def tracking(tape) -> dict:
    """rmse_position_rad (per joint) and max_abs_e_rad over the paper's metric window, [2, 10] s,
    and whether the run diverged there."""
    with np.errstate(all="ignore"):  # a diverged run's e may hold inf or nan
        e = tape.e[in_window(tape.t, RMSE_WINDOW_S)]
        error_rmse = rmse(e).tolist()
    max_abs_e = float(np.max(np.abs(e))) if np.all(np.isfinite(e)) else float("inf")
    return {"rmse_position_rad": error_rmse, "max_abs_e_rad": max_abs_e, "diverged": not max_abs_e <= DIVERGED_RAD}


def delay_study(scenario, control_rate_hz: float = 1000.0, physics_rate_hz: float = 10000.0,
                delays=DELAYS_STEPS, cases=CASES, jitter: DelayHistogram | None = None, seed: int = 0) -> dict:
    """{"rows": [{law, switching, jitter, delay_steps, delay_periods, rmse_position_rad,
    max_abs_e_rad, diverged}], ...} for every case and delay, and with `jitter` one more row per
    case (jitter true, delay_steps and delay_periods None, delay_histogram: its summary and the
    seed) whose delays are jitter.draw(control steps, seed), the same for every case (deterministic)."""
    substeps = round(physics_rate_hz / control_rate_hz)
    runs = [({"jitter": False, "delay_steps": int(d), "delay_periods": d / substeps}, int(d)) for d in delays]
    if jitter is not None:
        drawn = jitter.draw(control_steps(scenario.duration_s, control_rate_hz), seed)
        runs.append(({"jitter": True, "delay_steps": None, "delay_periods": None,
                      "delay_histogram": {**jitter.summary(), "seed": seed}}, drawn))
    rows = []
    for law, variant in cases:
        switching = Switching(variant or "explicit", period_s=1.0 / control_rate_hz)
        for delay, command_delay_steps in runs:
            with np.errstate(all="ignore"):  # a diverging run may overflow on its way
                tape = run_closed_loop(scenario=scenario, control_rate_hz=control_rate_hz,
                                       physics_rate_hz=physics_rate_hz, command_delay_steps=command_delay_steps,
                                       controller=law_for_robot(scenario.robot, law, switching=switching))
            rows.append({"law": law, "switching": variant, **delay, **tracking(tape)})
    return {"scenario": scenario.name, "control_rate_hz": control_rate_hz, "physics_rate_hz": physics_rate_hz,
            "diverged_rad": DIVERGED_RAD, "window_s": list(RMSE_WINDOW_S), "rows": rows}


def jitter_summary(result: dict) -> dict | None:
    """The delay_histogram of the study's jitter rows; None without a jitter case."""
    return next((row["delay_histogram"] for row in result["rows"] if row["jitter"]), None)


def jitter_label(summary: dict) -> str:
    return f"jitter (median d {summary['p50_steps']}, p99.9 d {summary['p999_steps']})"


def rows_by_case(result: dict) -> dict:
    """(law, switching): its rows, in the study's order (the jitter row last)."""
    cases = {}
    for row in result["rows"]:
        cases.setdefault((row["law"], row["switching"]), []).append(row)
    return cases


def largest_rmse(row: dict) -> float:
    return max(row["rmse_position_rad"])


def delay_table(result: dict, *, title: str) -> str:
    """One line per case: the largest joint RMSE at each delay and in the jitter case,
    "diverged" where it did."""
    cases = rows_by_case(result)
    substeps = result["physics_rate_hz"] / result["control_rate_hz"]
    headers = [jitter_label(row["delay_histogram"]) if row["jitter"] else f"{row['delay_steps']} "
               f"({row['delay_steps'] / substeps:g})" for row in next(iter(cases.values()))]
    widths = [max(12, len(header) + 2) for header in headers]
    lines = [title, f"  max over joints of the position RMSE [rad] on t in [{result['window_s'][0]:g}, "
             f"{result['window_s'][1]:g}] s; delay in physics steps (control periods); diverged: max |e| > "
             f"{result['diverged_rad']:g} rad"]
    summary = jitter_summary(result)
    if summary is not None:
        lines.append(f"  jitter: d drawn per control step from the {summary['commands']} commands of "
                     f"{summary['source']} (d: mean {summary['mean_steps']:.3g}, p1 {summary['p1_steps']}, "
                     f"p99 {summary['p99_steps']}, max {summary['max_steps']}), seed {summary['seed']}")
    lines.append(f"  {'law':30s}" + "".join(f"{header:>{width}s}" for header, width in zip(headers, widths)))
    for (law, variant), rows in cases.items():
        lines.append(f"  {case_name(law, variant):30s}" + "".join(
            f"{'diverged' if row['diverged'] else f'{largest_rmse(row):.2e}':>{width}s}"
            for row, width in zip(rows, widths)))
    return "\n".join(lines)


def write_delay_figure(result: dict, directory: Path) -> Path:
    """RMSE (max over joints) against the delay in control periods, one line per case; a
    diverged run drawn at the top of the axis with a cross. The jitter case: a diamond per case
    at the histogram's mean delay, its bar from p1 to p99.9."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    directory.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(7.0, 4.2))
    top = 1.0
    substeps = result["physics_rate_hz"] / result["control_rate_hz"]
    for (law, variant), rows in rows_by_case(result).items():
        fixed = [row for row in rows if not row["jitter"]]
        x = [row["delay_periods"] for row in fixed]
        y = [top if row["diverged"] else largest_rmse(row) for row in fixed]
        line, = axis.semilogy(x, y, marker="o", label=case_name(law, variant))
        for xi, row in zip(x, fixed):
            if row["diverged"]:
                axis.plot([xi], [top], marker="x", markersize=10, color=line.get_color())
        for row in rows[len(fixed):]:
            summary = row["delay_histogram"]
            mean, p1, p999 = (summary[key] / substeps for key in ("mean_steps", "p1_steps", "p999_steps"))
            bar = [[max(mean - p1, 0.0)], [max(p999 - mean, 0.0)]]  # a far tail can put the mean past p99.9
            axis.errorbar([mean], [top if row["diverged"] else largest_rmse(row)], xerr=bar,
                          marker="x" if row["diverged"] else "D", markersize=7, fillstyle="none", capsize=3,
                          color=line.get_color())
    handles, _ = axis.get_legend_handles_labels()
    summary = jitter_summary(result)
    if summary is not None:
        handles.append(Line2D([], [], marker="D", fillstyle="none", linestyle="none", color="0.3",
                              label=f"{jitter_label(summary)}: at the mean, bar p1-p99.9"))
    axis.set_xlabel("command delay [control periods]")
    axis.set_ylabel("position RMSE, max over joints [rad]")
    axis.set_title(f"{result['scenario']}: control {result['control_rate_hz']:g} Hz, physics "
                   f"{result['physics_rate_hz']:g} Hz (x: diverged)")
    axis.grid(True, which="both", alpha=0.3)
    axis.legend(handles=handles, fontsize=8)
    figure.tight_layout()
    path = directory / "delay_study.png"
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
