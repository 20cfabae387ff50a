"""(l) Intra-process delivery in the composed graph (issue 34; fxtsmc_node.intra_process): the
lockstep graph of paper68 (the three nodes composed, `fxtsmc bringup`'s default) with
FXTSMC_INTRA_PROCESS on (the defaults: the outside copies written after the wake's local work,
the plant's states answered inside its callback), on with the outside copies written at each publish
(FXTSMC_INTRA_OUTSIDE_WRITES=at_publish), and off, against the in-process loop of the same rates
measured in the same rounds: control 1 kHz with physics 1 kHz unrecorded and recorded, and
physics 10 kHz unrecorded (INTRA_S of sim time each); then free-running at real time, 1 kHz /
10 kHz, FREE_S recorded, the paper's law as printed (explicit), with those switches and two levers
of the free run alone (FREE_ONLY: the answers after the plant's callback,
FXTSMC_INTRA_ANSWERS=after_callback; start-up's objects frozen out of the garbage collector,
FXTSMC_GC=freeze): late ticks,
late commands, command latency p50/p99, watchdog trips, and the position RMSE against the
lockstep run's, beside the machine's own 1 kHz floor (`tick_floor`: an empty Python loop sleeping
to 1 kHz deadlines) measured in the same rounds. INTRA_ROUNDS interleaved rounds (the order of the
switches rotated each round), medians. Run: `FXTSMC_BENCH_ONLY=intra python benchmarks/bench.py`
(also part of `make bench`).
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

INTRA_S = float(os.environ.get("FXTSMC_BENCH_INTRA_S", "10"))
FREE_S = float(os.environ.get("FXTSMC_BENCH_INTRA_FREE_S", "20"))
INTRA_ROUNDS = int(os.environ.get("FXTSMC_BENCH_INTRA_ROUNDS", "3"))
ON = {"FXTSMC_INTRA_PROCESS": "on", "FXTSMC_INTRA_OUTSIDE_WRITES": "after_local", "FXTSMC_INTRA_ANSWERS": "in_callback",
      "FXTSMC_GC": "default"}  # the defaults, spelled out
SWITCHES = {  # name: the composed process's environment
    "on": ON,
    "on, writes at publish": dict(ON, FXTSMC_INTRA_OUTSIDE_WRITES="at_publish"),
    "on, answers after the callback": dict(ON, FXTSMC_INTRA_ANSWERS="after_callback"),
    "on, gc frozen": dict(ON, FXTSMC_GC="freeze"),
    "off": dict(ON, FXTSMC_INTRA_PROCESS="off"),
}
FREE_ONLY = ("on, answers after the callback", "on, gc frozen")  # levers of the free run only
LOCKSTEP_SWITCHES = tuple(switch for switch in SWITCHES if switch not in FREE_ONLY)
LOCKSTEP_RUNS = {  # name: (physics rate, recorded)
    "1k/1k": (1000.0, False),
    "1k/1k rec": (1000.0, True),
    "1k/10k": (10000.0, False),
}
CONTROL_HZ = 1000.0


def _in_process_us_per_step(physics_rate_hz: float) -> float:
    from fxtsmc_sim.scenarios import get_scenario
    from fxtsmc_studies.closed_loop import run_closed_loop

    start = time.perf_counter()
    run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=CONTROL_HZ, physics_rate_hz=physics_rate_hz,
                    duration_s=INTRA_S)
    return (time.perf_counter() - start) / (INTRA_S * CONTROL_HZ) * 1e6


def _graph(switch: str, env: dict, workdir: Path, *, physics_rate_hz: float, recorded: bool,
           mode: str = "lockstep", duration_s: float = INTRA_S) -> dict:
    from fxtsmc_bringup.bringup import Outcome, run_bringup
    from fxtsmc_bringup.plan import BringupPlan

    bag = workdir / f"{switch.replace(', ', '-')}-{mode}-{physics_rate_hz:g}-{time.monotonic_ns()}" if recorded else None
    plan = BringupPlan(scenario="paper68", mode=mode, duration_s=duration_s, control_rate_hz=CONTROL_HZ,
                       physics_rate_hz=physics_rate_hz, bag_dir=bag,
                       **({"real_time_factor": 1.0} if mode == "free" else {}))
    run = run_bringup(plan, env=dict(env, **SWITCHES[switch]))
    if bag is not None:
        shutil.rmtree(bag, ignore_errors=True)
    if run.outcome is not Outcome.DONE:
        return {"failed": run.facts.get("error", str(run.outcome))}
    facts = run.facts
    result = {"us_per_step": facts["run_wall_time_s"] / (duration_s * CONTROL_HZ) * 1e6,
              "rmse_position_rad": facts.get("rmse_position_rad")}
    if mode == "free":
        result.update(late_commands=facts["late_commands"], watchdog_trips=facts["watchdog_trips"],
                      late_ticks=facts["late_ticks"], max_tick_lateness_ms=facts["max_tick_lateness_s"] * 1e3,
                      latency_p50_ms=facts["command_latency_s"]["p50"] * 1e3,
                      latency_p99_ms=facts["command_latency_s"]["p99"] * 1e3)
    return result


def measure_intra_process(env: dict, tick_floor) -> dict:
    """The section's rounds; `tick_floor()` measures the machine's 1 kHz floor (bench.py's)."""
    workdir = Path(tempfile.mkdtemp(prefix="fxtsmc-bench-intra-"))
    rows = {"in-process": {name: [] for name in LOCKSTEP_RUNS}, "floor": {"free": []}, **{
        switch: {**{name: [] for name in LOCKSTEP_RUNS}, "free": []} for switch in SWITCHES}}
    domain = int(env["ROS_DOMAIN_ID"])
    try:
        for k in range(INTRA_ROUNDS):
            names = list(SWITCHES)
            switches = names[k % len(names):] + names[:k % len(names)]
            for name, (physics_rate_hz, recorded) in LOCKSTEP_RUNS.items():
                rows["in-process"][name].append({"us_per_step": _in_process_us_per_step(physics_rate_hz)})
                for switch in (switch for switch in switches if switch in LOCKSTEP_SWITCHES):
                    domain = domain % 100 + 1  # a domain per run, in turn: a graph shutting down is never heard
                    rows[switch][name].append(_graph(switch, dict(env, ROS_DOMAIN_ID=str(domain)), workdir,
                                                     physics_rate_hz=physics_rate_hz, recorded=recorded))
            rows["floor"]["free"].append(tick_floor())
            for switch in switches:
                domain = domain % 100 + 1
                rows[switch]["free"].append(_graph(switch, dict(env, ROS_DOMAIN_ID=str(domain)), workdir,
                                                   physics_rate_hz=10000.0, recorded=True, mode="free",
                                                   duration_s=FREE_S))
    finally:
        shutil.rmtree(workdir, ignore_errors=True)
    return {"rows": rows, "medians": {who: {name: _medians(runs) for name, runs in by_run.items()}
                                      for who, by_run in rows.items()}}


def _medians(runs: list[dict]) -> dict:
    ok = [r for r in runs if "failed" not in r]
    keys = [key for key in (ok[0] if ok else {}) if key != "rmse_position_rad"]  # the RMSE per joint, below
    medians = {key: statistics.median(r[key] for r in ok) for key in keys}
    if ok and ok[0].get("rmse_position_rad") is not None:
        medians["rmse_position_rad"] = [statistics.median(r["rmse_position_rad"][j] for r in ok)
                                        for j in range(len(ok[0]["rmse_position_rad"]))]
    medians["failed"] = [r["failed"] for r in runs if "failed" in r]
    return medians


def print_intra_process(section: dict) -> None:
    m = section["medians"]
    print(f"(l) intra-process delivery in the composed lockstep graph, paper68, {INTRA_S:g} s, "
          f"{INTRA_ROUNDS} interleaved rounds, medians; steps/s as control steps, ratio to the in-process loop")
    for name in LOCKSTEP_RUNS:
        loop_us = m["in-process"][name]["us_per_step"]
        cells = []
        for switch in LOCKSTEP_SWITCHES:
            run = m[switch][name]
            if "us_per_step" not in run:
                cells.append(f"intra {switch}: failed {run['failed']}")
                continue
            cells.append(f"intra {switch} {1e6 / run['us_per_step']:6.0f} steps/s ({run['us_per_step']:5.0f} µs, "
                         f"x{loop_us / run['us_per_step']:.3f})")
        print(f"  {name:9s} in-process {1e6 / loop_us:6.0f} steps/s ({loop_us:5.1f} µs)   " + "   ".join(cells))
    step_10k = {switch: m[switch]["1k/10k"].get("us_per_step") for switch in LOCKSTEP_SWITCHES}
    limit = m["in-process"]["1k/10k"]["us_per_step"] + 100.0
    print("  physics 10 kHz: graph step " + ", ".join(f"{us:.0f} µs (intra {switch})" for switch, us in step_10k.items())
          + f"; target <= in-process step + 100 µs = {limit:.0f} µs")
    lockstep = m["on"]["1k/10k"].get("rmse_position_rad")
    floor = m["floor"]["free"]
    print(f"  free-running at real time, 1 kHz / 10 kHz, {FREE_S:g} s recorded, explicit; the machine's floor (an "
          f"empty Python loop sleeping to 1 kHz deadlines): late p50 {floor['lateness_p50_s'] * 1e6:.0f} µs, p99 "
          f"{floor['lateness_p99_s'] * 1e6:.0f} µs, max {floor['max_lateness_s'] * 1e3:.1f} ms, ticks more than 1 ms "
          f"late {floor['late_ticks']:.3%}")
    for switch in SWITCHES:
        run = m[switch]["free"]
        if "late_commands" not in run:
            print(f"    intra {switch}: failed {run['failed']}")
            continue
        ratio = "" if lockstep is None or run.get("rmse_position_rad") is None else "RMSE / lockstep " + ", ".join(
            f"{a / b:.2f}" for a, b in zip(run["rmse_position_rad"], lockstep))
        print(f"    intra {switch}: late ticks {run['late_ticks']:.2%} (latest {run['max_tick_lateness_ms']:.1f} ms), "
              f"late commands {run['late_commands']:.2%}, latency p50 {run['latency_p50_ms']:.3f} ms "
              f"p99 {run['latency_p99_ms']:.3f} ms, watchdog trips {run['watchdog_trips']:g}; {ratio}"
              f"{'; failed: ' + str(run['failed']) if run['failed'] else ''}")
