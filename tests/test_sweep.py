"""`fxtsmc sweep`: run specs (pure, seeded), one run in-process, and the command as a user runs it
with the local process pool and with Dask (a LocalCluster it starts, and one started here)."""

import csv
import dataclasses
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from helpers.processes import terminate
from fxtsmc_sim.scenarios import get_scenario
from fxtsmc_studies.sweep import RunSpec, SweepError, SweepSettings, build_sweep, parse_grid, run_spec
from helpers.cli import fxtsmc

PAPER68 = get_scenario("paper68")
# Small runs: 9.6 s is the shortest horizon the metric windows allow (Figure 5's [9.5, 9.6] s).
FAST = ["--control-rate", "1000", "--physics-rate", "1000", "--duration", "9.6", "--no-progress"]


# --- run specs ------------------------------------------------------------------------------------

def test_monte_carlo_specs_are_deterministic_and_independent_of_n():
    def sweep(n: int, seed: int = 7):
        return build_sweep(PAPER68, monte_carlo=n, seed=seed, initial_error_deg=100.0,
                           random_perturbation=True)

    ten = sweep(10)
    assert ten == sweep(10)
    # Draw j is SeedSequence(seed).spawn(N)[j] whatever N: the first 4 of 10 are the 4 of a 4-run sweep.
    assert sweep(4) == ten[:4] and sweep(30)[:10] == ten
    child = np.random.SeedSequence(7).spawn(10)[6]
    expected = np.radians(np.random.default_rng(child).uniform(-100.0, 100.0, 3))
    assert ten[6].initial_error_rad == tuple(expected)
    assert [spec.index for spec in ten] == list(range(10)) and [spec.draw for spec in ten] == list(range(10))
    assert len({spec.initial_error_rad for spec in ten}) == 10
    assert len({spec.perturbation_seed for spec in ten}) == 10
    other = build_sweep(PAPER68, monte_carlo=10, seed=8, initial_error_deg=100.0)
    assert all(a.initial_error_rad != b.initial_error_rad for a, b in zip(ten, other))
    assert all(spec.perturbation_seed is None for spec in other)  # the scenario's τ_p


def test_initial_errors_are_uniform_within_the_bound():
    specs = build_sweep(PAPER68, monte_carlo=400, seed=0, initial_error_deg=100.0)
    errors = np.degrees([spec.initial_error_rad for spec in specs])
    assert errors.shape == (400, 3) and np.all(np.abs(errors) <= 100.0)
    # U(±100°) has mean 0 and standard deviation 100/√3 ≈ 57.7°; 400 samples: standard error ≈ 2.9°.
    assert np.all(np.abs(errors.mean(axis=0)) < 15.0)
    assert np.all(np.abs(errors.std(axis=0) - 100.0 / np.sqrt(3.0)) < 8.0)


def test_a_grid_is_the_product_and_shares_the_draws():
    grid = parse_grid(["lambda_diag=50,100,200", "k_s=35,200:100:35"])
    assert grid == {"lambda_diag": [(50.0,), (100.0,), (200.0,)], "k_s": [(35.0,), (200.0, 100.0, 35.0)]}
    specs = build_sweep(PAPER68, grid=grid, monte_carlo=2, seed=1, initial_error_deg=50.0)
    assert len(specs) == 12 and [spec.index for spec in specs] == list(range(12))
    assert specs[0].gains == (("lambda_diag", (50.0,)), ("k_s", (35.0,)))
    assert specs[-1].gains == (("lambda_diag", (200.0,)), ("k_s", (200.0, 100.0, 35.0)))
    # Every grid point sees the same two draws (common random numbers across gains).
    assert all(spec.initial_error_rad == specs[spec.index % 2].initial_error_rad for spec in specs)
    only_grid = build_sweep(PAPER68, grid={"lambda_e": [(3.0,), (4.0,)]})
    assert [spec.initial_error_rad for spec in only_grid] == [tuple(PAPER68.initial_error)] * 2
    assert all(spec.seed is None and spec.draw is None for spec in only_grid)


@pytest.mark.parametrize("call, message", [
    (lambda: parse_grid(["lambda=1,2"]), "unknown gain 'lambda'"),
    (lambda: parse_grid(["k_s=1,abc"]), "expected numbers"),
    (lambda: parse_grid(["k_s"]), "expected NAME=V1,V2"),
    (lambda: parse_grid(["k_s=1", "k_s=2"]), "given twice"),
    (lambda: build_sweep(PAPER68, grid={"k_s": [(-1.0,)]}), "k_s: every entry must be >= 0"),
    (lambda: build_sweep(PAPER68, grid={"k_s": [(1.0, 2.0)]}), "k_s: needs one entry per joint"),
    (lambda: build_sweep(PAPER68, monte_carlo=0, initial_error_deg=10.0), "--monte-carlo must be"),
    (lambda: build_sweep(PAPER68, monte_carlo=3), "needs something to draw"),
    (lambda: build_sweep(PAPER68, initial_error_deg=10.0), "give --monte-carlo N"),
])
def test_bad_sweeps_are_clear_errors(call, message):
    with pytest.raises(SweepError, match=message.replace("(", r"\(")):
        call()


def test_one_run_is_the_closed_loop_with_its_initial_error_and_gains():
    from fxtsmc_controller.gains import Gains
    from fxtsmc_studies.closed_loop import run_closed_loop
    from fxtsmc_sim.metrics import tape_metrics

    settings = SweepSettings("paper68", 1000.0, 1000.0, 9.6)
    spec = RunSpec(index=3, seed=None, draw=None, initial_error_rad=(0.5, -0.5, 0.2), perturbation_seed=None,
                   gains=(("lambda_diag", (50.0,)),))
    row = run_spec(settings, spec)
    q0 = PAPER68.reference.sample(0.0).q_d + np.array([0.5, -0.5, 0.2])
    tape = run_closed_loop(scenario=dataclasses.replace(PAPER68, q0=q0), control_rate_hz=1000.0,
                           physics_rate_hz=1000.0, gains=Gains().replace(lambda_diag=(50.0,) * 3),
                           duration_s=9.6)
    metrics = tape_metrics(tape)
    assert [row[f"rmse_e_rad_{i}"] for i in (1, 2, 3)] == metrics.rmse_position_rad  # bit for bit
    assert row["settling_time_s"] == metrics.settling_time_s
    assert row["converged"] == (metrics.settling_time_s is not None and metrics.settling_time_s <= 2.0)
    assert row["gain_lambda_diag"] == "50.0" and row["e0_rad_2"] == -0.5


# --- the command ----------------------------------------------------------------------------------

# 2 grid points x 2 draws, random perturbations: every kind of spec column.
SMALL = ["sweep", "--scenario", "paper68", "--monte-carlo", "2", "--seed", "3", "--initial-error-deg", "100",
         "--random-perturbation", "--grid", "lambda_diag=50,100", "--workers", "2", *FAST]


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep-local")
    result = fxtsmc(*SMALL, "--executor", "local", "--out", str(out))
    assert result.returncode == 0, result.stderr
    return out, result


def test_the_command_writes_the_table_the_summary_and_the_figure(local_sweep):
    out, result = local_sweep
    with open(out / "runs.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert [row["index"] for row in rows] == ["0", "1", "2", "3"]
    assert [row["gain_lambda_diag"] for row in rows] == ["50.0", "50.0", "100.0", "100.0"]
    assert rows[0]["e0_rad_1"] == rows[2]["e0_rad_1"] != rows[1]["e0_rad_1"]  # same draws per grid point
    specs = build_sweep(PAPER68, grid={"lambda_diag": [(50.0,), (100.0,)]}, monte_carlo=2, seed=3,
                        initial_error_deg=100.0, random_perturbation=True)
    assert [float(row["e0_rad_3"]) for row in rows] == [spec.initial_error_rad[2] for spec in specs]
    assert [int(row["perturbation_seed"]) for row in rows] == [spec.perturbation_seed for spec in specs]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"] == 4
    assert summary["converged"] == sum(row["converged"] == "True" for row in rows)
    worst = max(float(row["rmse_e_rad_2"]) for row in rows)
    assert summary["worst_rmse_e_rad"][1]["rmse_rad"] == worst
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "converged" in result.stdout and "wrote" in result.stdout


def test_dask_local_cluster_gives_the_same_table_byte_for_byte(local_sweep, tmp_path):
    out, _ = local_sweep
    result = fxtsmc(*SMALL, "--executor", "dask-local", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "runs.csv").read_bytes() == (out / "runs.csv").read_bytes()


def test_an_existing_dask_cluster_gives_the_same_table(local_sweep, tmp_path):
    """A scheduler and a worker started as separate processes (the `dask` commands), on 127.0.0.1."""
    out, _ = local_sweep
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    scheduler_file = tmp_path / "scheduler.json"
    dask = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen([*dask, "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                  "--scheduler-file", str(scheduler_file)], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = None
    try:
        for _ in range(300):
            if scheduler_file.exists() and scheduler_file.stat().st_size:
                break
            assert scheduler.poll() is None, "the scheduler exited"
            subprocess.run(["sleep", "0.1"])
        address = json.loads(scheduler_file.read_text())["address"]
        worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address, "--host",
                                   "127.0.0.1", "--nthreads", "1", "--nworkers", "1", "--no-dashboard"],
                                  env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        result = fxtsmc(*SMALL, "--executor", "dask", "--scheduler", address, "--out", str(tmp_path / "out"))
        assert result.returncode == 0, result.stderr
        assert (tmp_path / "out" / "runs.csv").read_bytes() == (out / "runs.csv").read_bytes()
    finally:
        for process in (worker, scheduler):
            if process is not None:
                terminate(process, 30)


@pytest.mark.parametrize("args, message", [
    (["--grid", "lambda=1,2"], "unknown gain 'lambda'"),
    (["--grid", "k_s=-3"], "every entry must be >= 0"),
    (["--monte-carlo", "0", "--initial-error-deg", "100"], "expected a whole number >= 1, got '0'"),
    (["--monte-carlo", "2.5", "--initial-error-deg", "100"], "expected a whole number, got '2.5'"),
    (["--monte-carlo", "2"], "needs something to draw"),
    (["--monte-carlo", "2", "--initial-error-deg", "abc"], "expected a number, got 'abc'"),
    (["--executor", "ray"], "invalid choice: 'ray'"),
    (["--executor", "dask"], "--executor dask needs --scheduler"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--scheduler is for --executor dask"),
    (["--executor", "dask", "--scheduler", "127.0.0.1:8786"], "expected tcp://HOST:PORT"),
    (["--duration", "3"], "--duration must be at least 9.6 s"),
    (["--control-rate", "3000", "--physics-rate", "10000"], "whole multiple"),
])
def test_bad_input_is_a_clear_error_with_exit_code_2(args, message, tmp_path):
    result = fxtsmc("sweep", "--scenario", "paper68", "--out", str(tmp_path / "out"), *args)
    assert result.returncode == 2, result.stderr
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "out").exists()
