"""benchmarks/graph_cpu.py's sampler: the processes it finds and the CPU it attributes (nothing
here is timed)."""

import os
import pathlib
import subprocess
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "benchmarks"))
from graph_cpu import Sampler, _children, _cpu_s, _role  # noqa: E402


def test_cpu_between_takes_the_last_sample_before_each_bound_and_sums_a_role():
    sampler = Sampler()
    sampler.series = {1: ("plant", [(0.0, 1.0), (1.0, 1.5), (2.0, 2.5), (3.0, 4.0)]),
                      2: ("recorder", [(0.5, 0.0), (2.5, 0.25)]),
                      3: ("plant", [(1.2, 0.0), (2.2, 0.5)])}
    cpu = sampler.cpu_between(1.1, 2.9)
    assert cpu == {"plant": (2.5 - 1.5) + (0.5 - 0.0), "recorder": 0.25 - 0.0}


def test_a_child_is_found_by_what_it_runs():
    child = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read()", "fxtsmc_sim.plant_node"],
                             stdin=subprocess.PIPE)
    try:
        assert child.pid in _children(os.getpid())
        deadline = time.monotonic() + 10.0  # in the middle of its exec a process shows no command line
        while _role(child.pid) is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert _role(child.pid) == "plant"
        assert _cpu_s(child.pid) >= 0.0
    finally:
        child.communicate(b"")
    assert _role(os.getpid()) is None
