"""Stopping a node (fxtsmc_node.node_main): SIGINT or SIGTERM, once or twice, as launch and
a terminal send them, ends each node quietly with exit code 0.

Before issue 15, a SIGINT during shutdown under `ros2 launch` once ended in a KeyboardInterrupt
traceback inside destroy_node and exit code -2 on all three nodes.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pytest

from helpers.waiting import spin_until

NODES = ("fxtsmc_plant", "fxtsmc_controller", "fxtsmc_trajectory")
PROCESSES = {  # the nodes a process each, or composed in one (fxtsmc_bringup.graph)
    "separate": {"fxtsmc_plant": "fxtsmc_sim.plant_node", "fxtsmc_controller": "fxtsmc_controller.controller_node",
                 "fxtsmc_trajectory": "fxtsmc_sim.trajectory_node"},
    "composed": {"graph": "fxtsmc_bringup.graph"},
}
DEADLINE_S = 60.0


@pytest.mark.parametrize("signals", [(signal.SIGINT,), (signal.SIGINT, signal.SIGINT), (signal.SIGTERM, signal.SIGINT)],
                         ids=["sigint", "sigint-twice", "sigterm-then-sigint"])
@pytest.mark.parametrize("layout", list(PROCESSES))
def test_every_node_stops_quietly_on_one_or_two_signals(probe, ros_env, signals, layout):
    node, executor = probe
    processes = {name: subprocess.Popen([sys.executable, "-m", module], env=ros_env, stdout=subprocess.PIPE,
                                        stderr=subprocess.PIPE, text=True) for name, module in PROCESSES[layout].items()}
    try:
        assert spin_until(executor, lambda: set(NODES) <= {n for n, _ in node.get_node_names_and_namespaces()},
                          DEADLINE_S)
        for signum in signals:
            for process in processes.values():
                process.send_signal(signum)
            time.sleep(0.02)  # the second arrives while the first is being handled
        for name, process in processes.items():
            out, err = process.communicate(timeout=DEADLINE_S)
            assert process.returncode == 0, (name, err)
            assert "Traceback" not in err and "KeyboardInterrupt" not in err, (name, err)
    finally:
        for process in processes.values():
            process.kill()
