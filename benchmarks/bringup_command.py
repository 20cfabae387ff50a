"""`fxtsmc bringup ... --json` as the user runs it: a subprocess, timed from outside.

`run_bringup_command(...)` runs the real command and returns its --json result dict (the keys
of run_bringup's result) with what only the caller can see added under "command":
  wall_s        process start (Popen) to exit: what the user waits for, start-up and shut-down
                included;
  final_line_s  process start to the moment bring-up's final progress line is read on its
                stderr (printed right after the controller's last answer: the end of the run);
  startup_s     process start to the first control step: bring-up's own `startup_s` when its
                --json has one, else the fallback `final_line_s - run_wall_time_s` (process
                start to the plant's start call, the first step one round trip later);
  startup_source "bring-up" or "fallback", so a printout says which it shows;
  shutdown_s    wall_s - final_line_s: stopping the nodes (and the recorder) after the run.

    python benchmarks/bringup_command.py [fxtsmc bringup options]   # prints the dict as JSON
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

TIMEOUT_S = 600.0
PROGRESS_MARK = " steps/s"  # bring-up's progress lines end with the rate ("..., 1234 steps/s")


def bringup_argv(scenario: str, control_rate_hz: float, physics_rate_hz: float, duration_s: float,
                 bag_dir: Path | None, separate: bool = False, real_time_factor: float | None = None,
                 switching: str = "explicit") -> list[str]:
    """The command line of one run, lockstep or (real_time_factor given) free-running at that
    factor, of the paper's law sampled as `switching` says; bag_dir None: --no-record; separate:
    a process per node (bring-up's --separate; default the three composed in one)."""
    record = ["--no-record"] if bag_dir is None else ["--output", str(bag_dir)]
    free = [] if real_time_factor is None else ["--mode", "free", "--real-time-factor", f"{real_time_factor:g}"]
    return ["fxtsmc", "bringup", "--scenario", scenario, "--control-rate", f"{control_rate_hz:g}",
            "--physics-rate", f"{physics_rate_hz:g}", "--duration", f"{duration_s:g}", "--json", *record,
            *(["--separate"] if separate else []), *free, *(["--switching", switching] if switching != "explicit" else [])]


def startup_of(result: dict, final_line_s: float | None) -> tuple[float | None, str]:
    """(seconds from process start to the first control step, "bring-up" or "fallback")."""
    if "startup_s" in result:
        return result["startup_s"], "bring-up"
    if final_line_s is None or "run_wall_time_s" not in result:
        return None, "fallback"
    return final_line_s - result["run_wall_time_s"], "fallback"


def run_bringup_command(argv: list[str], env: dict, timeout_s: float = TIMEOUT_S,
                        on_start: Callable[[subprocess.Popen, float], None] | None = None) -> dict:
    """Run `argv` (an `fxtsmc bringup ... --json` line); its result dict with "command" added.
    `on_start(process, started)` is called once it runs (started: its perf_counter start, the
    zero of the "command" times). Raises RuntimeError when it fails."""
    stderr_lines: list[str] = []
    last_progress = [None]  # perf_counter when the latest progress line was read
    started = time.perf_counter()
    with subprocess.Popen(argv, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) as process:

        def read_stderr() -> None:
            for line in process.stderr:
                if line.rstrip().endswith(PROGRESS_MARK):
                    last_progress[0] = time.perf_counter()
                stderr_lines.append(line)

        reader = threading.Thread(target=read_stderr, daemon=True)
        reader.start()
        if on_start is not None:
            on_start(process, started)
        killer = threading.Timer(timeout_s, process.kill)  # a run that hangs is ended, and said so
        killer.start()
        try:
            stdout = process.stdout.read()
            process.wait()
        finally:
            killer.cancel()
        wall_s = time.perf_counter() - started
        reader.join(timeout=5.0)
    if process.returncode != 0:
        tail = "".join(stderr_lines[-5:]).strip()
        raise RuntimeError(f"{' '.join(argv)} exited with {process.returncode}: {tail}")
    result = json.loads(stdout)
    final_line_s = None if last_progress[0] is None else last_progress[0] - started
    startup_s, source = startup_of(result, final_line_s)
    result["command"] = {
        "argv": argv, "wall_s": wall_s, "final_line_s": final_line_s, "startup_s": startup_s,
        "startup_source": source, "shutdown_s": None if final_line_s is None else wall_s - final_line_s,
    }
    return result


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    result = run_bringup_command(["fxtsmc", "bringup", *argv, *([] if "--json" in argv else ["--json"])],
                                 dict(os.environ))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
