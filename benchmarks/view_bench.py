"""The live view's cost to a lockstep run (docs/view.md, "Bench"): `fxtsmc bringup` (paper68,
lockstep, control 1 kHz, physics 10 kHz, 10 s, no bag) three ways: without a view; with
`--view` and a client connected that reads the page's stream without rendering it (a WebSocket
from this script, the page's Origin); with `--view` and the page rendered by headless chromium
(software WebGL), whose CPU time is read from /proc. Prints the steps/s of each and the ratios.
With `--mode free` the same three ways free-running as the README's interactive command runs
(real-time factor 0.5; 20 s of paper68): the late commands, the command latency p99, the
watchdog trips and any protective stop of each (a run the controller stopped, exit 4, counts
with the figures up to its stop). The ways are interleaved, a
round each; the ratios are of sums (steps/s) and medians (late commands).

    source env.sh && python benchmarks/view_bench.py [--rounds N] [--mode lockstep|free]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import statistics
import subprocess
import threading
import time

STEPS = re.compile(r"the run ([0-9.]+) s, ([0-9]+) physics steps/s")
CLK = os.sysconf("SC_CLK_TCK")


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def cpu_seconds(pids) -> float:
    total = 0.0
    for pid in pids:
        try:
            fields = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / CLK
        except (FileNotFoundError, ProcessLookupError):
            pass
    return total


def descendants(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid="], capture_output=True, text=True).stdout.split()
    children: dict[int, list[int]] = {}
    for child, parent in zip(out[::2], out[1::2]):
        children.setdefault(int(parent), []).append(int(child))
    found, todo = [], [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.append(child)
            todo.append(child)
    return found


def reader(port: int, stop: threading.Event, counts: list) -> None:
    from websockets.exceptions import ConnectionClosed
    from websockets.sync.client import connect

    import viser

    with connect(f"ws://127.0.0.1:{port}/", origin=f"http://127.0.0.1:{port}",
                 subprotocols=[f"viser-v{viser.__version__}"], open_timeout=30, max_size=None) as ws:
        while not stop.is_set():
            try:
                ws.recv(timeout=0.5)
                counts[0] += 1
            except TimeoutError:
                pass
            except ConnectionClosed:  # the view stopped with the run
                return


def run(view: str | None, domain: int, mode: str = "lockstep") -> dict:
    port = free_port()
    free = ["--mode", "free", "--real-time-factor", "0.5", "--duration", "20", "--json"] if mode == "free" else [
        "--duration", "10"]
    argv = ["fxtsmc", "bringup", "--scenario", "paper68", "--control-rate", "1000", "--physics-rate", "10000",
            *free, "--no-record", "--domain", str(domain)] + (["--view", str(port)] if view else [])
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stop, counts, extra = threading.Event(), [0], {}
    helper = driver = None
    if view:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # the view's server is up
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        if view == "client":
            helper = threading.Thread(target=reader, args=(port, stop, counts), daemon=True)
            helper.start()
        else:
            from selenium import webdriver
            from selenium.webdriver.chrome.service import Service

            options = webdriver.ChromeOptions()
            for argument in ("--headless=new", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                             "--no-sandbox", "--window-size=800,600"):
                options.add_argument(argument)
            service = Service("/usr/bin/chromedriver")
            driver = webdriver.Chrome(service=service, options=options)
            driver.get(f"http://127.0.0.1:{port}/")
            browser = [service.process.pid, *descendants(service.process.pid)]
            extra["browser_cpu_start"] = cpu_seconds(browser)
    out, err = process.communicate(timeout=900)
    if driver is not None:
        browser = [service.process.pid, *descendants(service.process.pid)]
        extra["browser_cpu_s"] = cpu_seconds(browser) - extra.pop("browser_cpu_start")
        driver.quit()
    stop.set()
    if process.returncode not in ((0, 4) if mode == "free" else (0,)):
        raise RuntimeError(f"{argv}: exit {process.returncode}\n{out[-2000:]}\n{err[-2000:]}")
    if mode == "free":
        facts = json.loads(out)
        result = {"view": view or "none", "run_wall_s": facts["run_wall_time_s"],
                  "late_commands": facts["late_commands"], "latency_p99_ms": facts["command_latency_s"]["p99"] * 1e3,
                  "watchdog_trips": facts["watchdog_trips"],
                  "stopped_at_s": facts.get("protective_stop", {}).get("stop_t"), **extra}
    else:
        match = STEPS.search(out)
        if match is None:
            raise RuntimeError(f"{argv}: no steps/s in its output\n{out[-2000:]}")
        result = {"view": view or "none", "run_wall_s": float(match.group(1)), "steps_per_s": int(match.group(2)),
                  **extra}
    if view == "client":
        result["messages_read"] = counts[0]
    if "browser_cpu_s" in result:
        result["browser_cpu_per_wall"] = result["browser_cpu_s"] / result["run_wall_s"]
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "221")))
    parser.add_argument("--mode", choices=("lockstep", "free"), default="lockstep")
    args = parser.parse_args()
    results = [run(view, args.domain, args.mode) for _ in range(args.rounds) for view in (None, "client", "chromium")]
    for result in results:
        print(json.dumps(result), flush=True)
    if args.mode == "free":
        for view in ("none", "client", "chromium"):
            runs = [r for r in results if r["view"] == view]
            late = [r["late_commands"] for r in runs]
            print(f"{view}: late commands median {statistics.median(late):.2%} "
                  f"(each: {', '.join(f'{x:.2%}' for x in late)}), latency p99 median "
                  f"{statistics.median(r['latency_p99_ms'] for r in runs):.3f} ms, watchdog trips "
                  f"{sum(r['watchdog_trips'] for r in runs)}, protective stops "
                  f"{sum(r['stopped_at_s'] is not None for r in runs)}")
        return
    for view in ("client", "chromium"):
        base = [r["steps_per_s"] for r in results if r["view"] == "none"]
        with_view = [r["steps_per_s"] for r in results if r["view"] == view]
        print(f"{view}: {sum(with_view) / sum(base):.3f} x the steps/s without a view")


if __name__ == "__main__":
    main()
