"""Live tuning while the arm moves (issue 17): the composed graph free-running, a `ros2 param set`
of a gain and then of the switching variant (the SetParameters service it calls) mid-run, and
the controller's recorded diagnostics showing each change in force from the control step right
after the one the controller had answered when it accepted it (its log says which), the run
finite and converged.

Real processes over real DDS (`python -m fxtsmc_bringup.graph`, the bring-up's parameters); the
real-time factor is 0.25 so that the graph's latency, in sim time, stays small on a loaded
machine (this is a test of function; the pace itself is measured in `make bench`).
"""

from __future__ import annotations

import re
import sys

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.srv import SetParameters
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from helpers.waiting import spin_until
from fxtsmc_controller.gains import Gains
from fxtsmc_controller.law import control_torque
from fxtsmc_controller.parameters import gains_from_parameters
from fxtsmc_msgs_py import interface as fx
from fxtsmc_bringup.plan import BringupPlan, params_file_for
from helpers.graph import DEADLINE_S, call, composed, set_parameter, stop

DURATION_S = 5.0  # sim s: 20 s of wall time at the factor
CHANGES_AT_S = (1.5, 2.5)  # sim s: k_s, then switching
NEW_K_S = [300.0, 150.0, 50.0]
ACCEPTED = re.compile(r"(\S+) accepted; in force from the next control step \(the last state answered: t = ([0-9.]+) s\)")


def test_gain_and_switching_set_mid_run_take_effect_at_the_next_control_step(probe, ros_env, tmp_path):
    node, executor = probe
    plan = BringupPlan(scenario="paper68", mode="free", duration_s=DURATION_S, control_rate_hz=1000.0,
                       physics_rate_hz=10_000.0, bag_dir=None, real_time_factor=0.25)
    diagnostics, statuses = [], []
    node.create_subscription(Float64MultiArray, fx.TOPIC_DIAGNOSTICS,
                             lambda msg: diagnostics.append(fx.decode_blocks(msg)), fx.PACING_QOS)
    node.create_subscription(DiagnosticArray, fx.TOPIC_STATUS,
                             lambda msg: statuses.append(fx.status_values(msg, "fxtsmc_plant")), fx.STATUS_QOS)
    set_client = node.create_client(SetParameters, "/fxtsmc_controller/set_parameters")
    process, log_path = composed(plan, ros_env, tmp_path)
    try:
        assert spin_until(executor, lambda: node.count_publishers(fx.TOPIC_DIAGNOSTICS) >= 1, DEADLINE_S)
        assert call(executor, node.create_client(Trigger, "/fxtsmc_plant/start"), Trigger.Request()).success
        for at_s, name, value in ((CHANGES_AT_S[0], "k_s", NEW_K_S), (CHANGES_AT_S[1], "switching", "implicit")):
            assert spin_until(executor, lambda: diagnostics and diagnostics[-1]["t"][0] >= at_s, DEADLINE_S)
            result = set_parameter(executor, set_client, name, value)
            assert result.successful, result.reason
        stopped = lambda: any(s is not None and s["running"] == "False" and float(s["t"]) > 0 for s in statuses)  # noqa: E731
        assert spin_until(executor, stopped, DEADLINE_S + DURATION_S / plan.real_time_factor)
        assert process.poll() is None, f"the graph ended with {process.returncode}"
    finally:
        stop([process])
    accepted = ACCEPTED.findall(log_path.read_text())
    assert [name for name, _ in accepted] == ["k_s", "switching"], log_path.read_text()[-3000:]
    t = np.array([d["t"][0] for d in diagnostics])
    assert np.all(np.diff(t) > 0)  # answered in order
    gains_before = gains_from_parameters(Gains.uniform(3), yaml.safe_load(
        params_file_for("paper68").read_text())["fxtsmc_controller"]["ros__parameters"])
    limit = np.array([1000.0, 800.0, 500.0])  # arm3's effort limits (the controller's default torque limit)
    for updates, (name, after_s) in enumerate(accepted, start=1):
        # the last state answered before the set, then the very next one answered with the change
        before = int(np.flatnonzero(np.isclose(t, float(after_s), rtol=0, atol=5e-10))[0])
        flip = before + 1
        assert diagnostics[before]["gain_updates"][0] == updates - 1 and diagnostics[flip]["gain_updates"][0] == updates
        if name == "k_s":  # the explicit law is a function of (e, ė): τ with the old gains, then the new
            for k, gains in ((before, gains_before), (flip, gains_before.replace(k_s=NEW_K_S))):
                d = diagnostics[k]
                law = control_torque(d["e"], d["e_dot"], np.zeros(3), np.zeros(3), gains, limit)
                assert np.array_equal(law.tau, d["tau"]), (name, k)
        else:
            assert diagnostics[before]["switching"] == "explicit" and diagnostics[flip]["switching"] == "implicit"
            assert all(d["switching"] == "implicit" for d in diagnostics[flip:])
    e = np.array([d["e"] for d in diagnostics])
    last_second = t > DURATION_S - 1.0
    assert np.all(np.isfinite(e)) and np.max(np.abs(e[last_second])) < 5e-3, np.max(np.abs(e[last_second]))
    final = next(s for s in reversed(statuses) if s is not None)
    # Free-running at real time on a shared machine, the watchdog may trip when a core is taken (its
    # count is the plant's status, reported, not held here): what this test holds is each set taking
    # effect at the next step and the tracking above.
    assert int(final["watchdog_trips"]) >= 0 and float(final["real_time_factor"]) > 0.0
    print(f"free run at x {plan.real_time_factor}: {final}", file=sys.stderr)
