"""`fxtsmc sweep`: many in-process runs of one scenario (a gain grid, a Monte-Carlo set of initial
errors and perturbations, or both) across all cores or a Dask cluster; one table of metrics.

    fxtsmc sweep --scenario paper68 --monte-carlo 200 --seed 0 --initial-error-deg 100 --out DIR
    fxtsmc sweep --scenario paper68 --grid lambda_diag=50,100,200 --grid k_s=35,100 --out DIR
    fxtsmc sweep --urdf FILE --params gains.yaml --monte-carlo 20 --out DIR   (any URDF robot)
    fxtsmc sweep ... --executor local|dask-local [--workers N] | --executor dask --scheduler tcp://HOST:PORT

A sweep is a pure list of frozen `RunSpec`s, deterministic from the seed: Monte-Carlo draw j
takes its randomness from `SeedSequence(seed, spawn_key=(j,))`, the j-th child that
`SeedSequence(seed).spawn(N)` would give, so draw j is the same whatever N and whichever
executor runs it in whatever order. Draws are in the manner of the paper's Remark 8 and
scenario (69), whose initial error is e(0) = [−100°, 100°, −100°]: each e_i(0) uniform in
±E degrees, q(0) = q_d(0) + e(0), at rest; with --random-perturbation, τ_p of the form of
`PAPER_PERTURBATION` (same amplitudes, so the same δ of Assumption 1) with seeded frequencies
and phases. Each run is `run_closed_loop` and `tape_metrics` (Tables 1-2, Figure 5, the
settling time), nothing else.

A run is *settled* if every |e_i| < 1e-3 rad from its settling time to the end, and
*converged* if it is settled by 2 s: every |e_i| < 1e-3 rad on [2 s, T], the window of
Tables 1-2. The rows are sorted by run index before they are written, so `runs.csv` is the
same byte for byte whichever executor ran it.

Output in --out DIR: runs.csv (one row per run: spec columns, then metric columns),
summary.json (counts, worst cases with their run index, medians, wall time) and summary.png
(histograms of settling time and of RMSE(e_i)).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import itertools
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

from fxtsmc_controller.gains import GainError, Gains
from fxtsmc_controller.laws import PAPER_LAW, law_for_robot
from fxtsmc_controller.robot_gains import controller_config
from fxtsmc_sim.metrics import tape_metrics
from fxtsmc_sim.perturbation import SmoothPerturbation
from fxtsmc_sim.robot_source import scenario_of
from fxtsmc_studies.closed_loop import run_closed_loop

EXECUTORS = ("local", "dask-local", "dask")
MAX_RUNS = 100_000  # runs of one sweep: its specs and rows are held in memory, and a run takes 1-2 s
CONVERGED_BY_S = 2.0  # the start of the RMSE window of Tables 1-2 (fxtsmc_sim.metrics.RMSE_WINDOW_S)


@dataclasses.dataclass(frozen=True)
class SweepSettings:
    """What every run of a sweep shares: the scenario (a built-in one's name, or a URDF robot's
    with its file, fxtsmc_sim.robot_source) and the simulation's rates and horizon."""

    scenario: str
    control_rate_hz: float
    physics_rate_hz: float
    duration_s: float
    urdf: str | None = None  # the robot's URDF file; None: the built-in scenario's robot
    params_file: str | None = None  # the controller's params file; None: the robot's default


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One run: e(0) = q(0) − q_d(0) rad (n,), τ_p and gain overrides of the paper's gains.

    index              row of the table, 0..len(sweep)-1
    seed               the sweep's seed (Monte-Carlo draws only; None in a pure grid)
    draw               Monte-Carlo draw j, the spawn key of its SeedSequence (None in a pure grid)
    initial_error_rad  e(0), rad; the scenario's own unless drawn
    perturbation_seed  seed of `SmoothPerturbation.seeded`; None: the scenario's τ_p
    gains              ((name, values), ...) replacing fields of the robot's `Gains` (its params file's)
    """

    index: int
    seed: int | None
    draw: int | None
    initial_error_rad: tuple[float, ...]
    perturbation_seed: int | None
    gains: tuple[tuple[str, tuple[float, ...]], ...] = ()


class SweepError(ValueError):
    """A sweep that cannot be built; the message names the option and what is wrong."""


def gain_names() -> tuple[str, ...]:
    return tuple(field.name for field in dataclasses.fields(Gains))


def parse_grid(items: list[str]) -> dict[str, list[tuple[float, ...]]]:
    """`NAME=V1,V2,...` per item; each value a number (every entry of the gain) or `a:b:c`
    (one entry per joint). {name: [values, ...]} in the order given."""
    grid: dict[str, list[tuple[float, ...]]] = {}
    known = gain_names()
    for item in items:
        name, sep, values = item.partition("=")
        name = name.strip()
        if not sep or not values.strip():
            raise SweepError(f"--grid {item!r}: expected NAME=V1,V2,... (e.g. lambda_diag=50,100,200)")
        if name not in known:
            raise SweepError(f"--grid {item!r}: unknown gain {name!r}; known: {', '.join(known)}")
        if name in grid:
            raise SweepError(f"--grid {name}: given twice")
        points = []
        for value in values.split(","):
            try:
                entries = tuple(float(x) for x in value.split(":"))
            except ValueError:
                raise SweepError(f"--grid {name}: expected numbers (or a:b:c per joint), "
                                 f"got {value!r}") from None
            if not all(math.isfinite(x) for x in entries):
                raise SweepError(f"--grid {name}: expected finite numbers, got {value!r}")
            points.append(entries)
        grid[name] = points
    return grid


def _resolve_gains(overrides: dict[str, tuple[float, ...]], base=None):
    """`base` (default the paper's `Gains`) with `overrides` (a single number fills every entry);
    GainError if invalid."""
    base = Gains() if base is None else base
    changes = {}
    for name, values in overrides.items():
        size = getattr(base, name).size
        changes[name] = values * size if len(values) == 1 else values
    return base.replace(**changes)


def build_sweep(
    scenario,
    *,
    grid: dict[str, list[tuple[float, ...]]] | None = None,
    monte_carlo: int | None = None,
    seed: int = 0,
    initial_error_deg: float | None = None,
    random_perturbation: bool = False,
) -> list[RunSpec]:
    """The runs: every grid point (the product of `grid`'s values; one point without a grid)
    times every Monte-Carlo draw (one draw, the scenario's state, without --monte-carlo).

    Draw j: rng = default_rng(SeedSequence(seed, spawn_key=(j,))); e(0) ~ U(±initial_error_deg)
    per joint (Remark 8 / eq. 69 have |e_i(0)| = 100°), then the perturbation seed. Run index
    = grid point · draws + j. SweepError for a sweep that makes no sense."""
    grid = grid or {}
    if monte_carlo is not None:
        if isinstance(monte_carlo, bool) or not isinstance(monte_carlo, int) or monte_carlo < 1:
            raise SweepError(f"--monte-carlo must be a whole number of runs >= 1, got {monte_carlo!r}")
        if initial_error_deg is None and not random_perturbation:
            raise SweepError("--monte-carlo needs something to draw: --initial-error-deg and/or "
                             "--random-perturbation")
    elif initial_error_deg is not None or random_perturbation:
        raise SweepError("--initial-error-deg and --random-perturbation are Monte-Carlo draws: "
                         "give --monte-carlo N")
    if initial_error_deg is not None and not (math.isfinite(initial_error_deg) and initial_error_deg > 0):
        raise SweepError(f"--initial-error-deg must be a positive number of degrees, "
                         f"got {initial_error_deg!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SweepError(f"--seed must be a whole number >= 0, got {seed!r}")

    runs = math.prod(len(values) for values in grid.values()) * (monte_carlo or 1)
    if runs > MAX_RUNS:
        raise SweepError(f"the sweep has {runs} runs (grid points × draws), more than {MAX_RUNS} "
                         "(its specs and rows are held in memory)")
    points = [dict(zip(grid, values)) for values in itertools.product(*grid.values())]
    gain_points = []
    for point in points:
        try:
            _resolve_gains(point, controller_config(scenario.robot).gains)
        except GainError as error:
            raise SweepError(f"--grid {point}: {error}") from None
        gain_points.append(tuple((name, tuple(values)) for name, values in point.items()))

    n = scenario.robot.n_joints
    scenario_error = tuple(float(x) for x in scenario.initial_error)
    draws = []  # (seed, draw, e(0), perturbation seed)
    if monte_carlo is None:
        draws.append((None, None, scenario_error, None))
    else:
        for j in range(monte_carlo):
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(j,)))
            error = scenario_error
            if initial_error_deg is not None:
                drawn_deg = rng.uniform(-initial_error_deg, initial_error_deg, n)  # e_i(0) ~ U(±E)
                error = tuple(float(x) for x in np.radians(drawn_deg))
            perturbation_seed = int(rng.integers(2**32)) if random_perturbation else None
            draws.append((seed, j, error, perturbation_seed))
    return [
        RunSpec(index=p * len(draws) + j, seed=s, draw=d, initial_error_rad=e, perturbation_seed=ps, gains=g)
        for p, g in enumerate(gain_points)
        for j, (s, d, e, ps) in enumerate(draws)
    ]


def spec_scenario(settings: SweepSettings, spec: RunSpec):
    """The scenario of one run: q(0) = q_d(0) + e(0) at rest, and its τ_p."""
    scenario = scenario_of(None if settings.urdf else settings.scenario, urdf=settings.urdf,
                           params_file=settings.params_file)
    q_d0 = scenario.reference.sample(0.0).q_d
    perturbation = scenario.perturbation
    if spec.perturbation_seed is not None:
        perturbation = SmoothPerturbation.seeded(scenario.perturbation.amplitude, spec.perturbation_seed)
    return dataclasses.replace(
        scenario, name=f"{scenario.name}-sweep{spec.index}", q0=q_d0 + np.asarray(spec.initial_error_rad),
        q_dot0=np.zeros(scenario.robot.n_joints), perturbation=perturbation,
    )


def _per_joint(prefix: str, values) -> dict:
    return {f"{prefix}_{i + 1}": float(v) for i, v in enumerate(values)}


def spec_tape(settings: SweepSettings, spec: RunSpec):
    """The closed-loop tape of one spec, run in this process with the robot's params file's law
    and sampling."""
    scenario = spec_scenario(settings, spec)
    config = controller_config(scenario.robot)
    gains = _resolve_gains(dict(spec.gains), config.gains)
    law = law_for_robot(scenario.robot, config.parameters.get("law", PAPER_LAW), gains=gains,
                        torque_limit=config.torque_limit,
                        switching=config.switching(1.0 / settings.control_rate_hz))  # the file's law and sampling
    return run_closed_loop(
        scenario=scenario, control_rate_hz=settings.control_rate_hz, physics_rate_hz=settings.physics_rate_hz,
        gains=gains, duration_s=settings.duration_s, controller=law,
    )


def run_spec(settings: SweepSettings, spec: RunSpec) -> dict:
    """Run one spec in this process; one flat row: spec columns, then `tape_metrics` columns,
    then settled / converged (see the module docstring)."""
    metrics = tape_metrics(spec_tape(settings, spec))
    settling = metrics.settling_time_s
    return {
        "index": spec.index,
        "seed": spec.seed,
        "draw": spec.draw,
        **_per_joint("e0_rad", spec.initial_error_rad),
        "perturbation_seed": spec.perturbation_seed,
        **{f"gain_{name}": ":".join(repr(v) for v in values) for name, values in spec.gains},
        **_per_joint("rmse_e_rad", metrics.rmse_position_rad),
        **_per_joint("rmse_e_dot_rad_s", metrics.rmse_velocity_rad_s),
        **_per_joint("peak_tau_start_nm", metrics.peak_torque_start_nm),
        **_per_joint("peak_tau_steady_nm", metrics.peak_torque_steady_nm),
        "settling_time_s": settling,
        "settled": settling is not None,
        "converged": settling is not None and settling <= CONVERGED_BY_S,
    }


def _progress(total: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc="fxtsmc sweep", unit="run", file=sys.stderr, disable=not enabled,
                mininterval=1.0, dynamic_ncols=True)


def run_local(settings: SweepSettings, specs: list[RunSpec], workers: int,
              progress: bool = True) -> list[dict]:
    """Every spec in a pool of `workers` processes (spawned: no fork of a threaded parent)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    rows = []
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=max(1, min(workers, len(specs))), mp_context=context) as pool, \
            _progress(len(specs), progress) as bar:
        futures = [pool.submit(run_spec, settings, spec) for spec in specs]
        try:
            for future in as_completed(futures):
                rows.append(future.result())
                bar.update(1)
        except KeyboardInterrupt:  # Ctrl-C: no run is waited for, not even those under way
            pool.shutdown(wait=False, cancel_futures=True)
            for worker in multiprocessing.active_children():
                worker.terminate()
            raise
    return sorted(rows, key=lambda row: row["index"])


def run_dask(settings: SweepSettings, specs: list[RunSpec], *, scheduler: str | None = None,
             workers: int = 1, progress: bool = True) -> list[dict]:
    """Every spec on a Dask cluster: the one at `scheduler` (tcp://HOST:PORT; its workers must
    import fxtsmc_tools), or a LocalCluster of `workers` single-threaded processes on 127.0.0.1
    with no dashboard."""
    import contextlib
    import logging

    from distributed import Client, LocalCluster, as_completed

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(LocalCluster(
                n_workers=max(1, min(workers, len(specs))), threads_per_worker=1, processes=True,
                host="127.0.0.1", scheduler_port=0, dashboard_address=None, silence_logs=logging.ERROR,
            ))
            client = stack.enter_context(Client(cluster))
        else:
            client = stack.enter_context(Client(scheduler, timeout=30))
        bar = stack.enter_context(_progress(len(specs), progress))
        futures = [client.submit(run_spec, settings, spec, key=f"fxtsmc-sweep-{os.getpid()}-{time.time_ns()}-"
                                 f"{spec.index}") for spec in specs]
        rows = []
        for future in as_completed(futures):
            rows.append(future.result())
            bar.update(1)
    return sorted(rows, key=lambda row: row["index"])


def _cell(value) -> str:
    """Exact text for a table cell: repr of a float round-trips bit for bit; None is empty."""
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value)


def table_csv(rows: list[dict]) -> str:
    """runs.csv: the columns of the first row, one line per row, in row order."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    columns = list(rows[0])
    writer.writerow(columns)
    for row in rows:
        writer.writerow([_cell(row[c]) for c in columns])
    return buffer.getvalue()


def summarize(rows: list[dict]) -> dict:
    """Counts, worst cases (with their run index) and medians of the table."""
    n = sum(1 for key in rows[0] if key.startswith("rmse_e_rad_"))
    settled = [row for row in rows if row["settled"]]
    summary = {
        "runs": len(rows),
        "converged": sum(row["converged"] for row in rows),
        "settled": len(settled),
        "definitions": {
            "settled": "every |e_i| < 1e-3 rad from the settling time to the end of the run",
            "converged": f"settled by {CONVERGED_BY_S:g} s: every |e_i| < 1e-3 rad on [2 s, T] (Tables 1-2)",
            "rmse": "RMSE of e_i over [2, 10] s (Table 1)",
        },
        "not_converged_indices": [row["index"] for row in rows if not row["converged"]],
        "never_settled_indices": [row["index"] for row in rows if not row["settled"]],
        "worst_settling_time": None,
        "median_settling_time_s": None,
        "worst_rmse_e_rad": [],
        "median_rmse_e_rad": [],
    }
    if settled:
        worst = max(settled, key=lambda row: (row["settling_time_s"], -row["index"]))
        summary["worst_settling_time"] = {"settling_time_s": worst["settling_time_s"],
                                          "index": worst["index"]}
        summary["median_settling_time_s"] = float(np.median([row["settling_time_s"] for row in settled]))
    for i in range(1, n + 1):
        key = f"rmse_e_rad_{i}"
        worst = max(rows, key=lambda row: (row[key], -row["index"]))
        summary["worst_rmse_e_rad"].append({"joint": i, "rmse_rad": worst[key], "index": worst["index"]})
        summary["median_rmse_e_rad"].append(float(np.median([row[key] for row in rows])))
    return summary


def write_summary_figure(rows: list[dict], path: Path, *, title: str = "") -> Path:
    """summary.png: histogram of the settling time, and of RMSE(e_i) per joint on log bins;
    converged runs and the others stacked in two colours."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    n = sum(1 for key in rows[0] if key.startswith("rmse_e_rad_"))
    groups = (("converged", [r for r in rows if r["converged"]], "tab:blue"),
              ("not converged", [r for r in rows if not r["converged"]], "tab:red"))
    fig, axes = plt.subplots(1, n + 1, figsize=(4.2 * (n + 1), 3.6))
    never = sum(not r["settled"] for r in rows)
    settle = [[r["settling_time_s"] for r in group if r["settled"]] for _, group, _ in groups]
    every = [x for part in settle for x in part]
    bins = np.linspace(min(every), max(every), 31) if every and max(every) > min(every) else 30
    axes[0].hist(settle, bins=bins, stacked=True, color=[c for *_, c in groups],
                 label=[f"{name} ({len(g)})" for name, g, _ in groups])
    axes[0].axvline(CONVERGED_BY_S, color="k", ls=":", lw=0.8, label=f"{CONVERGED_BY_S:g} s")
    axes[0].set_xlabel("settling time [s] (every |e_i| < 1e-3 rad from then on)")
    axes[0].set_ylabel("runs")
    axes[0].set_title(f"settling time; never settled: {never}")
    axes[0].legend(fontsize=7)
    for i in range(1, n + 1):
        values = [[r[f"rmse_e_rad_{i}"] for r in group] for _, group, _ in groups]
        every = np.array([x for part in values for x in part])
        positive = every[every > 0]
        if positive.size == every.size and positive.size and positive.max() > 10.0 * positive.min():
            bins = np.geomspace(positive.min(), positive.max(), 31)  # spread over decades: log bins
            axes[i].set_xscale("log")
        else:
            bins = 30
            axes[i].ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
            axes[i].xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))
        axes[i].hist(values, bins=bins, stacked=True, color=[c for *_, c in groups])
        axes[i].set_yscale("log")  # a few slow runs beside a tall peak: show both
        axes[i].set_ylabel("runs (log)")
        axes[i].set_xlabel(f"RMSE(e_{i}) over [2, 10] s [rad]")
        axes[i].set_title(f"joint {i} (Table 1)")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
