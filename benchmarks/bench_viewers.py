"""(k) What the viewer topics cost (issue 31): the recorded lockstep graph of paper68, control and
physics 1 kHz, VIEWERS_S of sim time, with the plant's /tf at its default 100 Hz of sim time and
with tf_rate_hz 0 (no /tf: what the graph published before; /robot_description and /tf_static,
one message each, are in both), in VIEWERS_ROUNDS interleaved rounds (the order swapped each
round), medians: steps/s over the steady window (the plant's start call to the last answer) and
the bag's bytes per simulated second. Run: `FXTSMC_BENCH_ONLY=viewers python benchmarks/bench.py`.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
from pathlib import Path

VIEWERS_S = float(os.environ.get("FXTSMC_BENCH_VIEWERS_S", "10"))
VIEWERS_ROUNDS = int(os.environ.get("FXTSMC_BENCH_VIEWERS_ROUNDS", "3"))
TF_RATES_HZ = {"tf 100 Hz (default)": 100.0, "tf off (before)": 0.0}


def _run(tf_rate_hz: float, bag: Path, env: dict) -> dict:
    from fxtsmc_bag.storage import open_bag
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    plan = BringupPlan(scenario="paper68", mode="lockstep", duration_s=VIEWERS_S, control_rate_hz=1000.0,
                       physics_rate_hz=1000.0, bag_dir=bag, tf_rate_hz=tf_rate_hz)
    run = run_bringup(plan, env=env)
    if run.outcome is not Outcome.DONE:
        raise RuntimeError(f"tf_rate_hz {tf_rate_hz}: {run.facts.get('error')}")
    recorded = open_bag(str(bag))
    return {"steps_per_s": run.facts["steps"] / run.facts["run_wall_time_s"],
            "bag_bytes_per_sim_s": recorded.size_bytes / VIEWERS_S, "tf_messages": recorded.counts.get("/tf", 0)}


def measure_viewers(env: dict) -> dict:
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-viewers-"))
    rounds = {name: [] for name in TF_RATES_HZ}
    try:
        for k in range(VIEWERS_ROUNDS):
            names = list(TF_RATES_HZ) if k % 2 == 0 else list(reversed(TF_RATES_HZ))
            for name in names:
                bag = workdir / f"r{k}-{TF_RATES_HZ[name]:g}"
                # a domain per run, in turn: a graph still shutting down is never heard as another
                domain = int(env["ROS_DOMAIN_ID"]) + len(rounds[name]) * 2 + names.index(name)
                rounds[name].append(_run(TF_RATES_HZ[name], bag, dict(env, ROS_DOMAIN_ID=str(domain))))
                shutil.rmtree(bag, ignore_errors=True)
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return {name: {"median": {key: statistics.median(r[key] for r in runs) for key in runs[0]}, "rounds": runs}
            for name, runs in rounds.items()}


def print_viewers(section: dict) -> None:
    print(f"(k) viewer topics: recorded lockstep paper68 1 kHz/1 kHz, {VIEWERS_S:g} s, "
          f"{VIEWERS_ROUNDS} interleaved rounds, medians")
    for name, entry in section.items():
        m = entry["median"]
        print(f"  {name:20s} {m['steps_per_s']:8.0f} steps/s  {m['bag_bytes_per_sim_s'] / 1024:8.1f} KiB per sim s"
              f"  ({m['tf_messages']:.0f} /tf messages)")
    on, off = (section[name]["median"] for name in TF_RATES_HZ)
    print(f"  with /tf: steps/s x {on['steps_per_s'] / off['steps_per_s']:.3f}, "
          f"bag size x {on['bag_bytes_per_sim_s'] / off['bag_bytes_per_sim_s']:.3f}")
