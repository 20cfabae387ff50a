"""CPU per control step of each process of the lockstep graph, over the steady window.

    python benchmarks/graph_cpu.py [--rounds 3] [--physics-rates 1000 10000] [--record no yes]

Runs `fxtsmc bringup --scenario paper68 --control-rate 1000 ... --duration 10 --json` for every
(physics rate, recorded) pair in interleaved rounds (benchmarks/bringup_command.py), reads
/proc/<pid>/stat of the bring-up and of its children every SAMPLE_PERIOD_S, and prints the
medians of: the wall µs per step over the steady window (run_wall_time_s), and each process's
CPU µs per step (user + system) inside that window, from the start call (the final progress
line − run_wall_time_s) to the final progress line. Their sum against cores × wall says how
CPU-bound the graph is; each row says where the CPU of a step goes. A measurement aid for
finding what a step costs, not part of `make bench` (the sampling itself costs a little CPU).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from bringup_command import bringup_argv, run_bringup_command

SAMPLE_PERIOD_S = 0.2
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
ROLES = {  # a process's role by what its command line runs
    "fxtsmc_sim.plant_node": "plant", "fxtsmc_controller.controller_node": "controller",
    "fxtsmc_sim.trajectory_node": "trajectory", "fxtsmc_bag": "recorder", "bringup": "bring-up",
    "fxtsmc_bringup.graph": "graph",
}


def _role(pid: int) -> str | None:
    argv = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
    words = [word.decode(errors="replace") for word in argv]
    return next((role for key, role in ROLES.items() if key in words), None)


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / CLOCK_TICKS  # utime + stime


def _children(pid: int) -> list[int]:
    found = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        found += [int(child) for child in (task / "children").read_text().split()]
    return found


class Sampler:
    """CPU seconds of the bring-up and its children over time: {pid: (role, [(t, cpu_s)])}."""

    def __init__(self) -> None:
        self.series: dict[int, tuple[str, list[tuple[float, float]]]] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self, pid: int) -> None:
        self._thread = threading.Thread(target=self._run, args=(pid,), daemon=True)
        self._thread.start()

    def _run(self, root: int) -> None:
        while not self._stop.is_set():
            try:
                pids = [root, *_children(root)]
            except OSError:  # the bring-up has exited
                return
            for pid in pids:
                try:  # the role read each time: a child just forked shows its parent's command line until exec
                    role = _role(pid)
                    if role is not None:
                        samples = self.series.get(pid, (role, []))[1]
                        samples.append((time.perf_counter(), _cpu_s(pid)))
                        self.series[pid] = (role, samples)
                except OSError:  # exited between the listing and the read
                    pass
            time.sleep(SAMPLE_PERIOD_S)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def cpu_between(self, low: float, high: float) -> dict[str, float]:
        """CPU seconds of each role between perf_counter times low and high (last samples before)."""

        def at(samples: list[tuple[float, float]], when: float) -> float:
            before = [cpu for t, cpu in samples if t <= when]
            return before[-1] if before else 0.0

        cpu: dict[str, float] = {}
        for role, samples in self.series.values():
            cpu[role] = cpu.get(role, 0.0) + at(samples, high) - at(samples, low)
        return cpu


def measure(physics_rate_hz: float, recorded: bool, env: dict, bag_dir: Path, real_time_factor: float | None = None
            ) -> dict:
    """One run (free-running at real_time_factor when given): wall and per-role CPU µs per step
    inside the steady window."""
    sampler, began = Sampler(), []

    def on_start(process, started: float) -> None:
        began.append(started)
        sampler.start(process.pid)

    run = run_bringup_command(bringup_argv("paper68", 1000.0, physics_rate_hz, 10.0, bag_dir if recorded else None,
                                           real_time_factor=real_time_factor), env, on_start=on_start)
    sampler.stop()
    if recorded:
        shutil.rmtree(bag_dir, ignore_errors=True)
    command, steps = run["command"], run["steps"]
    end = began[0] + command["final_line_s"]
    cpu = sampler.cpu_between(end - run["run_wall_time_s"], end)
    return {"wall_us_per_step": 1e6 * run["run_wall_time_s"] / steps,
            "cpu_us_per_step": {role: 1e6 * s / steps for role, s in sorted(cpu.items())}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="graph_cpu", description=__doc__.strip().splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--physics-rates", type=float, nargs="+", default=[1000.0, 10000.0])
    parser.add_argument("--record", choices=("no", "yes"), nargs="+", default=["no", "yes"])
    parser.add_argument("--free", type=float, metavar="F", help="free-running at real-time factor F")
    args = parser.parse_args(argv)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    configs = [(rate, record == "yes") for record in args.record for rate in args.physics_rates]
    rows: dict[tuple[float, bool], list[dict]] = {config: [] for config in configs}
    with tempfile.TemporaryDirectory(prefix="fxtsmc-graph-cpu-") as workdir:
        for k in range(args.rounds):
            for rate, recorded in configs[k % len(configs):] + configs[:k % len(configs)]:
                rows[(rate, recorded)].append(measure(rate, recorded, env, Path(workdir) / f"bag-{k}", args.free))
    print(f"CPU µs per step inside the steady window, median of {args.rounds} interleaved rounds "
          f"(paper68, control 1 kHz, {'lockstep' if args.free is None else f'free at x {args.free:g}'}, "
          f"{os.cpu_count()} cores)")
    result = {}
    for (rate, recorded), runs in rows.items():
        roles = sorted({role for run in runs for role in run["cpu_us_per_step"]})
        cpu = {role: statistics.median(run["cpu_us_per_step"].get(role, 0.0) for run in runs) for role in roles}
        wall = statistics.median(run["wall_us_per_step"] for run in runs)
        name = f"physics {rate:g} Hz, {'recorded' if recorded else 'not recorded'}"
        result[name] = {"wall_us_per_step": wall, "cpu_us_per_step": cpu, "rounds": runs}
        print(f"  {name:32s} wall {wall:5.0f} µs/step; CPU " + ", ".join(f"{role} {us:.0f}" for role, us in cpu.items())
              + f"; sum {sum(cpu.values()):.0f} µs ({sum(cpu.values()) / wall:.2f} cores busy)")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
