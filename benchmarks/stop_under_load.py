"""The README's interactive scenario under a CPU hog on both cores: does a free run track, or stop
safely with ERROR, and never run away silently? (Issue 27; a measurement, not a test.)

    python benchmarks/stop_under_load.py [--rounds 5] [--hog-s 30] [--configs composed separate]

Each round runs each configuration once, in turn: the graph free-running as the launch file
free_running.launch.py starts it (paper68, control 1 kHz, physics 10 kHz, config/paper.yaml,
switching implicit, real time ×0.5), composed in one process (`python -m fxtsmc_bringup.graph`) or
a process per node. Once it has run WARM_S of wall time, HOGS busy-looping processes start (one
per core) for --hog-s, and the user's sets go out through `ros2 param set` (a new DDS participant
each, as typed in a terminal): k_s [300, 100, 35] at +2 s, the plant's real_time_factor 1.0 at
+5 s, switching explicit at +15 s. The run ends TAIL_S after the hog.

An rclpy listener (this process, at nice 10) keeps every status on /diagnostics: the
controller's level, sim time, the RMS and the largest |e| of its last second (`rms_e_rad`,
`peak_e_rad`), the protective stop; the plant's late commands over the last second and its
watchdog trips. Per run it prints one row: the outcome (tracked, or stopped with the trip),
the largest RMS and |e| the statuses saw, the statuses by level, whether a WARN came before the
ERROR, the number of OK statuses whose last second held an |e| past warn_error_fraction of the
stop's bound ("silent": must be 0), the late commands and watchdog trips the plant reported, the
largest |q̇| of the last joint state (an arm braked by a stop is at rest), and the 1-minute load
average before the run and its largest during the hog. The statuses cover every state's second as
long as they come at least once per second of sim time.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAPER_YAML = ROOT / "config" / "paper.yaml"
WARM_S = 6.0  # wall before the hog: the run has converged (3 s of sim time at ×0.5)
TAIL_S = 5.0  # wall after the hog
DRAIN_S = 3.0  # wall before a run: the last graph's statuses still in flight are heard and dropped
HOGS = os.cpu_count() or 2
SETS = ((2.0, "/fxtsmc_controller", "k_s", "[300.0, 100.0, 35.0]"),
        (5.0, "/fxtsmc_plant", "real_time_factor", "1.0"),
        (15.0, "/fxtsmc_controller", "switching", "explicit"))  # (wall s after the hog starts, node, name, value)
PLANT = ["-p", "scenario:=paper68", "-p", "mode:=free", "-p", "physics_rate_hz:=10000.0",
         "-p", "control_rate_hz:=1000.0", "-p", "real_time_factor:=0.5"]
TRAJECTORY = ["-p", "scenario:=paper68", "-p", "time_grid_hz:=10000.0", "-p", "control_rate_hz:=1000.0"]
CONTROLLER = ["--params-file", str(PAPER_YAML), "-p", "law:=fxtsmc", "-p", "switching:=implicit",
              "-p", "control_period_s:=0.001"]
MODULES = {"trajectory": ("fxtsmc_sim.trajectory_node", TRAJECTORY),
           "controller": ("fxtsmc_controller.controller_node", CONTROLLER),
           "plant": ("fxtsmc_sim.plant_node", PLANT)}


def graph_commands(config: str) -> list[list[str]]:
    python = sys.executable
    if config == "composed":  # a -p reaches every node of the process that declares the name
        return [[python, "-m", "fxtsmc_bringup.graph", "--ros-args", *CONTROLLER, *PLANT, *TRAJECTORY[2:4]]]
    return [[python, "-m", module, "--ros-args", *args] for module, args in MODULES.values()]


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")] if text not in ("", "none") else []


class Listener:
    """Every status of the controller and the plant, as (wall s, level, {key: value})."""

    def __init__(self, node) -> None:
        from diagnostic_msgs.msg import DiagnosticArray

        from fxtsmc_msgs_py import interface as fx

        from sensor_msgs.msg import JointState

        self.controller, self.plant, self.last_state = [], [], None
        node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS, self._on_status, fx.STATUS_QOS)
        node.create_subscription(JointState, fx.TOPIC_JOINT_STATES, self._on_state, fx.LOOP_QOS, raw=True)

    def _on_state(self, raw: bytes) -> None:
        self.last_state = raw  # decoded once, at the end of a run

    def speed(self) -> float:
        """The largest |q̇| of the last joint state heard (rad/s)."""
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        return max(map(abs, deserialize_message(self.last_state, JointState).velocity)) if self.last_state else math.nan

    def _on_status(self, msg) -> None:
        for status in msg.status:
            heard = (time.monotonic(), status.level[0], {kv.key: kv.value for kv in status.values})
            if status.name == "fxtsmc_controller":
                self.controller.append(heard)
            elif status.name == "fxtsmc_plant":
                self.plant.append(heard)


def one_run(config: str, hog_s: float, env: dict, executor, listener, log_dir: Path) -> dict:
    from fxtsmc_controller.protective_stop import trip_from_values
    from fxtsmc_bringup.processes import ProcessGroup

    drained = time.monotonic()
    while time.monotonic() - drained < DRAIN_S:
        executor.spin_once(timeout_sec=0.05)
    listener.controller.clear()
    listener.plant.clear()
    listener.last_state = None
    load_before = os.getloadavg()[0]
    logs = [open(log_dir / f"{config}-{i}.log", "wb") for i in range(3)]
    group, hogs = ProcessGroup(env), ProcessGroup()  # each dies with this process
    for i, (argv, log) in enumerate(zip(graph_commands(config), logs)):
        group.start(f"graph{i}", argv, stdout=log, stderr=subprocess.STDOUT)
    loads = []
    try:
        started = time.monotonic()
        while not any(v.get("t", "none") != "none" for _, _, v in listener.controller):  # the first state answered
            executor.spin_once(timeout_sec=0.05)
            if time.monotonic() - started > 120:
                raise RuntimeError(f"{config}: the graph did not start")
        first_answer = time.monotonic()
        while time.monotonic() - first_answer < WARM_S:
            executor.spin_once(timeout_sec=0.05)
        hog_start = time.monotonic()
        for i in range(HOGS):
            hogs.start(f"hog{i}", [sys.executable, "-c", "while True: pass"])
        pending = list(SETS)
        while time.monotonic() - hog_start < hog_s + TAIL_S:
            executor.spin_once(timeout_sec=0.05)
            now = time.monotonic() - hog_start
            if now >= hog_s:
                hogs.stop(grace_s=0.0)
            elif not loads or now - loads[-1][0] >= 1.0:
                loads.append((now, os.getloadavg()[0]))
            if pending and now >= pending[0][0]:
                _, target, name, value = pending.pop(0)
                subprocess.Popen(["ros2", "param", "set", target, name, value], env=env,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        speed = listener.speed()  # at the end, the graph still running
    finally:
        hogs.stop(grace_s=0.0)
        group.stop()
        for log in logs:
            log.close()
    statuses = [(wall - hog_start, level, values) for wall, level, values in listener.controller
                if values.get("t", "none") != "none"]
    during = statuses  # from the first state answered
    hog_t = next((float(v["t"]) for wall, _, v in statuses if wall >= 0.0), float("nan"))  # sim s at the hog
    trip = next((trip_from_values(v) for _, _, v in during if trip_from_values(v) is not None), None)
    first_error = next((i for i, (_, level, _) in enumerate(during) if level == 2), None)
    levels = [level for _, level, _ in during]
    silent = 0
    for _, level, values in during:
        bound, peak = floats(values.get("stop_error_rad", "none")), floats(values.get("peak_e_rad", "none"))
        fraction = float(values.get("warn_error_fraction", "0.2"))
        if level == 0 and bound and peak and max(p / b for p, b in zip(peak, bound)) > fraction:
            silent += 1
    rms = [max(floats(v["rms_e_rad"])) for _, _, v in during if v["rms_e_rad"] != "none"]
    peaks = [max(floats(v["peak_e_rad"])) for _, _, v in during if v.get("peak_e_rad", "none") != "none"]
    plant = [v for _, _, v in listener.plant if v.get("late_commands_last_s") not in (None, "nan")]
    return {
        "config": config, "trip": trip,
        "max_rms": max(rms, default=float("nan")), "max_peak": max(peaks, default=float("nan")),
        "ok": levels.count(0), "warn": levels.count(1), "error": levels.count(2),
        "warn_before_error": first_error is not None and 1 in levels[:first_error], "silent": silent,
        "t_end": float(during[-1][2]["t"]) if during else float("nan"),
        "late_max": max((float(v["late_commands_last_s"]) for v in plant), default=float("nan")),
        "watchdog_trips": int(plant[-1]["watchdog_trips"]) if plant else -1,
        "load": max((load for _, load in loads), default=float("nan")), "load_before": load_before,
        "speed": speed, "hog_t": hog_t,
    }


def row(n: int, r: dict) -> str:
    trip = r["trip"]
    outcome = ("tracked" if trip is None else
               f"stopped at t = {trip.t_ns / 1e9:.2f} s: {trip.quantity} of {trip.joint or '-'} {trip.value:.3g} > "
               f"{trip.bound:.3g}") + f" (hog from t = {r['hog_t']:.1f} s)"
    return (f"| {n} | {r['config']} | {outcome} | {r['max_rms']:.2g} | {r['max_peak']:.2g} | "
            f"{r['ok']} / {r['warn']} / {r['error']} | {'yes' if r['warn_before_error'] else ('-' if trip is None else 'no')} "
            f"| {r['silent']} | {r['late_max']:.0%} | {r['watchdog_trips']} | {r['speed']:.2g} | "
            f"{r['load_before']:.1f} / {r['load']:.1f} |")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--hog-s", type=float, default=30.0)
    parser.add_argument("--configs", nargs="+", default=["composed", "separate"], choices=["composed", "separate"])
    parser.add_argument("--logs", type=Path, default=Path("/tmp/fxtsmc-stop-under-load"))
    args = parser.parse_args()
    args.logs.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    os.nice(10)  # the listener yields to the graph (the hogs and the graph at 0)
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fxtsmc_node.dds_transport import init_rclpy

    init_rclpy()
    node = rclpy.create_node("fxtsmc_stop_under_load")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    listener = Listener(node)
    print(f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '0')}, {HOGS} hogs for {args.hog_s:g} s, "
          f"sets at +{', +'.join(f'{s[0]:g} s {s[2]} {s[3]}' for s in SETS)}", flush=True)
    print("| round | graph | outcome | max RMS e, rad | max \\|e\\|, rad | statuses OK / WARN / ERROR | WARN before "
          "ERROR | silent | late commands, worst second | watchdog trips | \\|q̇\\| at the end, rad/s | "
          "load average before / with the hog |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    try:
        for n in range(1, args.rounds + 1):
            for config in args.configs:
                print(row(n, one_run(config, args.hog_s, env, executor, listener, args.logs)), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
