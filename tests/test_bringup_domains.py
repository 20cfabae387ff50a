"""Bring-ups that cannot mix (docs/reliability.md): a second graph in a domain is refused, and
`--domain auto` gives each run a domain of its own.

Before issue 15, `bringup --scenario paper68` and `bringup --scenario paper69 --no-record`
started together in one domain both exited 0 with 25 374 steps instead of 10 000 and the same
wrong metrics: each controller answered both plants.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys

from helpers.cli import FXTSMC
from helpers.waiting import spin_until

RATES = ("--control-rate", "1000", "--physics-rate", "1000")
REFUSAL = re.compile(r"ROS_DOMAIN_ID \d+ has another graph: (the bring-up of PID \d+: [^\n]+; stop it|nodes /fxtsmc_\w+|"
                     r"/[\w/]+ \(published by)")
DEADLINE_S = 300.0
# The CLI runs at least the metric windows (9.6 s); shorter runs go through run_bringup itself.
SHORT_RUN = """
import json, sys
from fxtsmc_bringup.bringup import Outcome, run_bringup
from fxtsmc_bringup.plan import BringupPlan
from fxtsmc_tools.commands.bringup import EXIT_OF
plan = BringupPlan(scenario=sys.argv[1], mode="lockstep", duration_s=float(sys.argv[2]), control_rate_hz=1000.0,
                   physics_rate_hz=1000.0, bag_dir=None)
run = run_bringup(plan)
print(run.facts.get("error", ""), file=sys.stderr)
print(json.dumps(run.facts))
sys.exit(EXIT_OF[run.outcome])
"""


def short_bringup(env, scenario: str, duration_s: float) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", SHORT_RUN, scenario, str(duration_s)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def bringup(env, scenario: str, *extra: str) -> subprocess.Popen:
    """`fxtsmc bringup` for the scenario's 10 s, unrecorded."""
    return subprocess.Popen([*FXTSMC, "bringup", "--scenario", scenario,
                             *RATES, "--no-record", "--json", *extra], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process: subprocess.Popen) -> tuple[int, dict | None, str]:
    out, err = process.communicate(timeout=DEADLINE_S)
    return process.returncode, json.loads(out) if out.strip() else None, err


def in_process(scenario: str, env) -> dict:
    done = subprocess.run([*FXTSMC, "simulate", "--scenario", scenario, *RATES,
                           "--json"], env=env, capture_output=True, text=True, timeout=DEADLINE_S, check=True)
    return json.loads(done.stdout)


OCCUPYING_S = 30.0  # sim time of the graph that holds the domain: it must outlive the second's start-up
# (once, under a busy process on both cores, that took 7.5 s, and a 4 s run had ended before it)


def test_a_bringup_refuses_a_domain_where_a_graph_runs(probe, ros_env):
    node, executor = probe
    first = short_bringup(ros_env, "paper68", OCCUPYING_S)
    try:
        assert spin_until(executor, lambda: node.count_publishers("/fxtsmc_controller/diagnostics") > 0,
                          DEADLINE_S)
        code, _, err = finish(bringup(ros_env, "paper69"))
        assert code == 3, err
        assert REFUSAL.search(err), err
        assert "--domain auto" in err
        code, result, err = finish(first)
        assert code == 0, err
        assert result["steps"] == round(OCCUPYING_S * 1000)  # its own plant's, answered once each
    finally:
        first.kill()


RACE_ROUNDS = 20
HOLDER = re.compile(r"ROS_DOMAIN_ID (\d+) has another graph: the bring-up of PID (\d+): ")


def test_of_two_bringups_started_together_exactly_one_runs_every_time(ros_env):
    """The start-up race (docs/reliability.md, "The start-up race"): two bring-ups started at the
    same moment in one domain, RACE_ROUNDS times. Each time exactly one runs its own steps and
    the other refuses (exit 3) naming the one that runs, by PID; never both refused, never both
    run. Before the domain's lock, the one that ran could see the other's /fxtsmc_bringup node
    in its discovery check and refuse too."""
    domain = ros_env["ROS_DOMAIN_ID"]
    for round_ in range(RACE_ROUNDS):
        runs = [short_bringup(ros_env, scenario, 0.1) for scenario in ("paper68", "paper69")]
        outcomes = [finish(run) for run in runs]
        codes = sorted(code for code, _, _ in outcomes)
        assert codes == [0, 3], f"round {round_}: exit codes {codes}: {[err for _, _, err in outcomes]}"
        ran = next(k for k, (code, _, _) in enumerate(outcomes) if code == 0)
        code, result, err = outcomes[ran]
        assert result["steps"] == 100, (round_, err)  # its own plant's, answered once each
        _, _, refused = outcomes[1 - ran]
        named = HOLDER.search(refused)
        assert named, (round_, refused)
        assert named.groups() == (domain, str(runs[ran].pid)), (round_, refused)


def test_domain_auto_gives_two_bringups_a_domain_each(ros_env):
    outcomes = [finish(run) for run in (bringup(ros_env, "paper68", "--domain", "auto"),
                                        bringup(ros_env, "paper69", "--domain", "auto"))]
    domains = []
    for (code, result, err), scenario in zip(outcomes, ("paper68", "paper69")):
        assert code == 0, err
        chosen = re.search(r"fxtsmc bringup: ROS_DOMAIN_ID=(\d+) \(export ROS_DOMAIN_ID=\1 to join it\)", err)
        assert chosen, err
        domains.append(int(chosen.group(1)))
        expected = in_process(scenario, ros_env)  # each answered by its own nodes only: bit for bit
        assert result["steps"] == 10000
        assert [result[k] for k in ("rmse_position_rad", "peak_torque_start_nm")] == \
            [expected[k] for k in ("rmse_position_rad", "peak_torque_start_nm")]
    assert domains[0] != domains[1]


def test_a_bad_domain_is_a_usage_error(ros_env):
    done = subprocess.run([*FXTSMC, "bringup", "--scenario", "paper68",
                           "--domain", "300"], env=ros_env, capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "a ROS domain ID is 0-232, got 300" in done.stderr
    assert "Traceback" not in done.stderr


def test_a_refused_bringup_never_names_the_holder_before_the_one_that_holds_the_lock(tmp_path):
    """The lock file still names the previous holder (exited) until the new one has written its
    line: that stale line is not the holder; a live holder's line is."""
    from fxtsmc_bringup import domains

    exited = subprocess.Popen([sys.executable, "-c", "pass"])
    exited.wait()
    (tmp_path / "7.lock").write_text(f"PID {exited.pid}: fxtsmc bringup --scenario paper68")
    assert domains.holder_of(7, tmp_path) == "a process that has not said who it is yet"
    alive = f"PID {os.getpid()}: fxtsmc bringup --scenario paper69"
    (tmp_path / "7.lock").write_text(alive)
    assert domains.holder_of(7, tmp_path) == alive
