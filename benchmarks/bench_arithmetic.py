"""What the pinned arithmetic costs (docs/portable_numbers.md): the law's µs per call and the
in-process loop's control steps per second, with the pin and with the machine's own kernels.

Both are read when a process starts, so each measurement is a process of its own:
`python benchmarks/bench_arithmetic.py --one` measures once in this process and prints JSON;
`measure_arithmetic(rounds)` runs it pinned and native in interleaved rounds and takes medians.

    python benchmarks/bench_arithmetic.py       # prints the table and the JSON
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

LAW_CALLS = 20_000
LOOP_S = 1.0  # simulated seconds of paper68 per loop measurement
CONTROL_RATE_HZ = 1000.0
PHYSICS_RATES_HZ = (1000.0, 10_000.0)
ROUNDS = 5
MODES = ("pinned", "native")


def _measure_here() -> dict:
    import numpy as np

    from fxtsmc_arithmetic.numpy_internals import enabled_x86_levels
    from fxtsmc_arithmetic.pinning import state
    from fxtsmc_controller.gains import Gains
    from fxtsmc_controller.law import control_torque
    from fxtsmc_robots.robots import ARM3_ROBOT
    from fxtsmc_sim.scenarios import get_scenario
    from fxtsmc_studies.closed_loop import run_closed_loop

    rng = np.random.default_rng(0)
    gains, limit = Gains(), np.asarray(ARM3_ROBOT.effort_limits, dtype=float)
    rows = [[rng.normal(size=3) * scale for scale in (0.01, 0.1, 0.01, 0.1)] for _ in range(LAW_CALLS)]
    start = time.perf_counter()
    for q, q_dot, q_d, q_dot_d in rows:
        control_torque(q, q_dot, q_d, q_dot_d, gains, limit)
    law_us = 1e6 * (time.perf_counter() - start) / LAW_CALLS
    loop = {}
    for rate in PHYSICS_RATES_HZ:
        start = time.perf_counter()
        run_closed_loop(scenario=get_scenario("paper68"), control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=rate,
                        duration_s=LOOP_S)
        loop[f"{rate:g}"] = LOOP_S * CONTROL_RATE_HZ / (time.perf_counter() - start)
    return {"arithmetic": state(), "numpy_x86_levels": enabled_x86_levels(), "law_us": law_us,
            "loop_control_steps_per_s": loop}


def _environment(mode: str) -> dict:
    from fxtsmc_arithmetic.pinning import MODE_VARIABLE, NUMPY_VARIABLE, TUNABLES_VARIABLE, pinned_environment

    env = {k: v for k, v in os.environ.items() if k not in (NUMPY_VARIABLE, TUNABLES_VARIABLE, MODE_VARIABLE)}
    return pinned_environment(env) if mode == "pinned" else dict(env, **{MODE_VARIABLE: "native"})


def measure_arithmetic(rounds: int = ROUNDS) -> dict:
    """{mode: medians over `rounds` interleaved processes} and the ratios pinned / native."""
    samples = {mode: [] for mode in MODES}
    for _ in range(rounds):
        for mode in MODES:
            out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--one"], env=_environment(mode),
                                 capture_output=True, text=True, check=True)
            samples[mode].append(json.loads(out.stdout))
    result = {}
    for mode, runs in samples.items():
        assert {run["arithmetic"] for run in runs} == {mode}, runs
        result[mode] = {"numpy_x86_levels": runs[0]["numpy_x86_levels"],
                        "law_us": statistics.median(run["law_us"] for run in runs),
                        "loop_control_steps_per_s": {rate: statistics.median(run["loop_control_steps_per_s"][rate]
                                                                             for run in runs)
                                                     for rate in runs[0]["loop_control_steps_per_s"]}}
    pinned, native = result["pinned"], result["native"]
    result["ratio_pinned_over_native"] = {
        "law_us": pinned["law_us"] / native["law_us"],
        **{f"loop_{rate}": pinned["loop_control_steps_per_s"][rate] / native["loop_control_steps_per_s"][rate]
           for rate in pinned["loop_control_steps_per_s"]}}
    result["rounds"] = rounds
    return result


def print_arithmetic(result: dict) -> None:
    print(f"(j) the pinned arithmetic's cost (docs/portable_numbers.md), median of {result['rounds']} interleaved "
          "processes each")
    for mode in MODES:
        row = result[mode]
        loop = ", ".join(f"physics {rate} Hz {steps:7.0f}" for rate, steps in row["loop_control_steps_per_s"].items())
        print(f"  {mode:6s} (numpy {'+'.join(row['numpy_x86_levels']) or 'baseline'}): law {row['law_us']:5.2f} µs "
              f"per call; in-process loop control steps/s: {loop}")
    ratio = result["ratio_pinned_over_native"]
    print("  pinned / native: law time x{:.3f}; loop steps/s {}".format(
        ratio["law_us"], ", ".join(f"x{v:.3f} ({k.removeprefix('loop_')} Hz)" for k, v in ratio.items()
                                   if k.startswith("loop_"))))


if __name__ == "__main__":
    if sys.argv[1:] == ["--one"]:
        print(json.dumps(_measure_here()))
    else:
        measured = measure_arithmetic()
        print_arithmetic(measured)
        print(json.dumps(measured))
