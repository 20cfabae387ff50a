"""The wheel-only `ros2` (fxtsmc_ros2cli) prints what Jazzy's ros2cli prints: the session
of tests/ros2cli_jazzy.py (every verb it offers, against tests/ros2cli_demo_node.py and the
controller), replayed in order against the same nodes (the steps between two that change a
node or list the graph only read, and run together: `batches`), each command's stdout, stderr
and exit code equal to those Jazzy's ros2cli gave (tests/data/ros2cli_jazzy.yaml, recorded with
the command its header names). Real processes over real DDS."""

from __future__ import annotations

import os
import re
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest
import yaml

from helpers.domains import fresh_domain_id
from ros2cli_jazzy import RECORDING, run_command, start_nodes, stop_nodes, wait_until_listed

STAND_IN = [sys.executable, "-m", "fxtsmc_ros2cli"]
LISTING_ATTEMPTS = 3  # a listing is retried while a node is still being discovered (no daemon here)
# `topic hz` gets its Ctrl-C later than in the recording: its first rate line needs discovery, then
# 1 s of messages to prime and 1 s more, which a loaded machine may stretch past the recording's 4 s
HZ_INTERRUPT_AFTER_S = 8.0
RECORDED = yaml.safe_load(RECORDING.read_text())["steps"]
# `topic hz` without a daemon: a WARNING first when the topic is not yet discovered at its first
# look (Jazzy's own hz printed one in the recording, its node having just started); left out.
NOT_YET_PUBLISHED = re.compile(r"^WARNING: topic \[.*\] does not appear to be published yet$")
CHANGES_STATE = (["param", "set"], ["param", "load"])  # what a later step may read back
AT_ONCE = 6  # commands of one batch run together: each mostly waits (discovery, a spin, a timeout)


def batches(steps: list[dict]) -> list[list[dict]]:
    """The steps in the recorded order, cut where order matters: a set or load, and a listing
    (it sees every node in the graph, the other commands' too), are a batch of their own; the
    steps between them only read a node or a topic, and run together."""
    def alone(step):
        return step["kind"] == "listing" or step["argv"][:2] in CHANGES_STATE

    out = []
    for step in steps:
        if alone(step) or not out or alone(out[-1][0]):
            out.append([step])
        else:
            out[-1].append(step)
    return out


def shape(text: str) -> list[str]:
    """An interrupted command's output with every number replaced by N, each line once, in
    order: rates and the count of reports vary from run to run."""
    lines = []
    for line in text.splitlines():
        line = re.sub(r"\d+(\.\d+)?", "N", line)
        if not NOT_YET_PUBLISHED.match(line) and line not in lines:
            lines.append(line)
    return lines


@pytest.fixture(scope="module")
def replayed():
    """{step id: the stand-in's result}, every step run in the recorded order against fresh nodes."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST", ROS_DOMAIN_ID=str(fresh_domain_id()))
    processes = start_nodes(env)
    try:
        wait_until_listed(STAND_IN, env)

        def replay(step):
            for _ in range(LISTING_ATTEMPTS if step["kind"] == "listing" else 1):
                result = run_command(STAND_IN, step["argv"], step["kind"], env, HZ_INTERRUPT_AFTER_S)
                if result["stdout"] == step["stdout"]:
                    break
            return result

        results = {}
        with ThreadPoolExecutor(AT_ONCE) as pool:
            for batch in batches(RECORDED):
                results.update(zip([step["id"] for step in batch], pool.map(replay, batch)))
        yield results
    finally:
        stop_nodes(processes)


def test_the_recording_covers_every_verb_the_stand_in_offers():
    verbs = {tuple(step["argv"][:1 if step["argv"][0] == "run" else 2]) for step in RECORDED}
    assert verbs == {("run",), ("node", "list"), ("param", "get"), ("param", "set"), ("param", "list"),
                     ("param", "describe"), ("param", "dump"), ("param", "load"), ("topic", "list"),
                     ("topic", "echo"), ("topic", "hz")}


@pytest.mark.parametrize("step", RECORDED, ids=[step["id"] for step in RECORDED])
def test_the_stand_in_prints_what_jazzy_s_ros2cli_printed(replayed, step):
    result = replayed[step["id"]]
    command = "ros2 " + " ".join(step["argv"])
    if step["kind"] == "interrupted":
        assert result["exit"] == step["exit"], command
        assert shape(result["stdout"]) == shape(step["stdout"]), command
        assert shape(result["stderr"]) == shape(step["stderr"]), command
    else:
        assert (result["exit"], result["stdout"], result["stderr"]) == \
            (step["exit"], step["stdout"], step["stderr"]), command
