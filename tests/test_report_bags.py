"""`fxtsmc report` on small bags written here with the bag writer (no ROS graph): the law and
switching by name, from the labels of today's diagnostics and from the positions of a bag
recorded before the names (the old layout, kept as a fixture built message by message), and
the scenario from what the bag folder says (parameters.yaml), never from the folder's name.
"""

import json
import subprocess

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message

from fxtsmc_msgs_py import interface as fx
from fxtsmc_tools.commands import report
from fxtsmc_bag.storage import BagWriter, TopicInfo
from helpers.cli import FXTSMC

RATE_HZ = 100  # diagnostics per second: 1001 over 0..10 s cover every metric window
METRIC_KEYS = ("rmse_position_rad", "rmse_velocity_rad_s", "peak_torque_start_nm", "peak_torque_steady_nm",
               "settling_time_s")


def _numbers(k: int) -> dict:
    """The numeric blocks of diagnostics step k (a decaying error, a torque that varies)."""
    t = k / RATE_HZ
    e = 1e-2 * np.exp(-3.0 * t) * np.array([1.0, -2.0, 0.5]) + 1e-5 * np.sin([t, 2 * t, 3 * t])
    return dict(t=t, e=e, e_dot=-3.0 * e, s=e, tau=np.array([50.0, -20.0, 5.0]) * np.cos(t), k=1.0, theorem_ok=1.0)


def _counters(k: int) -> dict:
    return dict(commands=float(k + 1), bad_joint_states=0.0, bad_references=0.0, unreferenced_states=0.0, gain_updates=0.0)


def old_layout_message(k: int, law_index: int, switching_index: int):
    """Diagnostics as recorded up to commit 48c982c: law and switching as one float each, their
    positions in LAW_NAMES and SWITCHING_VARIANTS of that time, under the plain labels."""
    blocks = _numbers(k)
    blocks.update(law=float(law_index), switching=float(switching_index), **_counters(k))
    msg = fx.blocks_msg(blocks)
    assert [dim.label for dim in msg.layout.dim] == list(fx.DIAGNOSTIC_BLOCKS)  # the old labels
    assert [dim.size for dim in msg.layout.dim][7:9] == [1, 1]
    return msg


def write_bag(folder, messages, scenario: str | None = None) -> str:
    """A bag folder with the diagnostics `messages` (and parameters.yaml naming `scenario`)."""
    writer = BagWriter(str(folder))
    writer.add_topic(TopicInfo(name=fx.TOPIC_DIAGNOSTICS, type="std_msgs/msg/Float64MultiArray"))
    for k, msg in enumerate(messages):
        writer.write(fx.TOPIC_DIAGNOSTICS, serialize_message(msg), log_time_ns=1_000_000_000 + k * 10_000_000)
    writer.close()
    if scenario is not None:  # as fxtsmc bringup writes it
        (folder / "parameters.yaml").write_text(yaml.safe_dump({
            "fxtsmc_controller": {"ros__parameters": {"law": "fxtsmc"}},
            "fxtsmc_plant": {"ros__parameters": {"scenario": scenario, "mode": "lockstep"}},
        }, sort_keys=False))
    return str(folder)


@pytest.fixture
def old_bag(tmp_path):
    """A bag of the old layout, law 3 (ntsm) and switching 2 (implicit), in a folder whose name
    says paper68 but with no parameters.yaml: the scenario is not recorded."""
    return write_bag(tmp_path / "paper68-2025_01_01-00_00_00",
                     [old_layout_message(k, 3, 2) for k in range(10 * RATE_HZ + 1)])


@pytest.fixture
def new_bag(tmp_path):
    """Today's layout, the same numbers, fxtsmc/explicit then ntsm/explicit from t = 5 s (a law
    set at run time), with bring-up's parameters.yaml naming paper68."""
    def names(k):
        return ("fxtsmc", "explicit") if k < 5 * RATE_HZ else ("ntsm", "explicit")

    messages = [fx.diagnostics_msg(**_numbers(k), law=names(k)[0], switching=names(k)[1], **_counters(k))
                for k in range(10 * RATE_HZ + 1)]
    return write_bag(tmp_path / "run", messages, scenario="paper68")


def run_report(capsys, *argv) -> tuple[int, str, str]:
    code = report.main([*argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_an_old_layout_bag_reads_with_the_laws_name(old_bag, new_bag, capsys):
    code, out, err = run_report(capsys, old_bag, "--json")
    assert code == 0, err
    old = json.loads(out)
    assert old["law"] == "ntsm" and old["switching"] == "implicit" and old["law_changes"] == []
    # the numbers do not depend on the layout: the same as today's bag of the same steps
    code, out, err = run_report(capsys, new_bag, "--json")
    assert code == 0, err
    new = json.loads(out)
    for key in METRIC_KEYS:
        assert old[key] == new[key], key


def test_the_old_layout_through_the_fxtsmc_command(old_bag):
    """`fxtsmc report BAG` as a user runs it, on the old-layout fixture."""
    result = subprocess.run([*FXTSMC, "report", old_bag], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "law ntsm (switching implicit)" in result.stdout.splitlines()[0]


def test_a_law_set_at_run_time_is_reported_by_name_with_its_time(new_bag, capsys):
    code, out, err = run_report(capsys, new_bag, "--json")
    result = json.loads(out)
    assert result["law"] == "fxtsmc" and result["switching"] == "explicit"
    assert result["law_changes"] == [{"t_s": 5.0, "law": "ntsm", "switching": "explicit"}]
    code, out, err = run_report(capsys, new_bag)
    assert code == 0 and "from t = 5 s: law ntsm (switching explicit)" in out


def test_the_scenario_is_what_the_bag_says_not_the_folders_name(old_bag, new_bag, capsys):
    # bring-up's parameters.yaml: the plant's scenario, and the paper's columns
    code, out, err = run_report(capsys, new_bag)
    assert code == 0 and err == ""
    assert "scenario paper68" in out.splitlines()[0] and "paper (8)" in out
    assert json.loads(run_report(capsys, new_bag, "--json")[1])["scenario"] == "paper68"
    # no parameters.yaml: a folder called paper68-... does not make it paper68; the report says so
    code, out, err = run_report(capsys, old_bag)
    assert code == 0
    assert "scenario not recorded" in out.splitlines()[0] and "paper (8)" not in out
    assert err.startswith("fxtsmc report: note: the bag does not say which scenario ran") and "--scenario" in err
    code, out, err = run_report(capsys, old_bag, "--json")
    assert code == 0 and json.loads(out)["scenario"] is None
    # --scenario names it for such a bag
    code, out, err = run_report(capsys, old_bag, "--scenario", "paper68")
    assert code == 0 and err == "" and "scenario paper68" in out and "paper (8)" in out
    # and is refused when it contradicts the bag, or is no scenario at all (exit 2, one line)
    code, out, err = run_report(capsys, new_bag, "--scenario", "paper69")
    assert code == 2 and err.startswith("fxtsmc report: error: --scenario paper69: the bag says it ran paper68")
    code, out, err = run_report(capsys, old_bag, "--scenario", "nope")
    assert code == 2 and err.startswith("fxtsmc report: error: --scenario: unknown scenario 'nope'")


def test_a_bag_whose_law_block_is_neither_is_a_clear_error(tmp_path, capsys):
    bag = write_bag(tmp_path / "bad", [old_layout_message(k, 9, 0) for k in range(10 * RATE_HZ + 1)])
    code, out, err = run_report(capsys, bag)
    assert code == 2 and err.startswith("fxtsmc report: error:") and "neither a name" in err


def write_run_bag(folder, steps: int) -> tuple[str, list]:
    """A bag of `steps` answered states: each joint state at t_k, then the diagnostics answering it
    (as the graph records them); plus a state no diagnostics answers (the horizon's). The states."""
    from sensor_msgs.msg import JointState

    writer = BagWriter(str(folder))
    writer.add_topic(TopicInfo(name=fx.TOPIC_JOINT_STATES, type="sensor_msgs/msg/JointState"))
    writer.add_topic(TopicInfo(name=fx.TOPIC_DIAGNOSTICS, type="std_msgs/msg/Float64MultiArray"))
    states = []
    for k in range(steps + 1):
        numbers = _numbers(k)
        state = JointState(name=["joint1", "joint2", "joint3"], position=list(0.3 * np.cos([k, 2 * k, 3 * k])))
        state.header.stamp = fx.stamp_from_ns(fx.time_to_ns(numbers["t"]))
        writer.write(fx.TOPIC_JOINT_STATES, serialize_message(state), log_time_ns=1_000_000_000 + k * 10_000_000)
        states.append(np.array(state.position))
        if k < steps:
            msg = fx.diagnostics_msg(**numbers, law="fxtsmc", switching="explicit", **_counters(k))
            writer.write(fx.TOPIC_DIAGNOSTICS, serialize_message(msg), log_time_ns=1_000_000_000 + k * 10_000_000 + 1)
    writer.close()
    return str(folder), states


@pytest.mark.parametrize("export_format", ["csv", "npz"])
def test_export_writes_every_answered_state_s_signals(tmp_path, capsys, export_format):
    bag, states = write_run_bag(tmp_path / "run", 50)
    out = tmp_path / f"signals.{export_format}"
    code, printed, err = run_report(capsys, bag, "--export", export_format, "--export-to", str(out))
    assert code == 0, err
    assert printed == f"fxtsmc report: 50 rows of {bag} written to {out}\n"
    if export_format == "csv":
        table = np.genfromtxt(out, delimiter=",", names=True)
        header = out.read_text().splitlines()[0].split(",")
        assert header[:4] == ["t", "q_joint1", "q_joint2", "q_joint3"] and header[-1] == "k" and len(header) == 20
        t, q, e, k = table["t"], np.column_stack([table[f"q_joint{i}"] for i in (1, 2, 3)]), \
            np.column_stack([table[f"e_joint{i}"] for i in (1, 2, 3)]), table["k"]
        q_d = np.column_stack([table[f"q_d_joint{i}"] for i in (1, 2, 3)])
        tau = np.column_stack([table[f"tau_joint{i}"] for i in (1, 2, 3)])
    else:
        data = np.load(out)
        assert list(data["joints"]) == ["joint1", "joint2", "joint3"]
        t, q, e, k, q_d, tau = (data[name] for name in ("t", "q", "e", "k", "q_d", "tau"))
    expected = [_numbers(i) for i in range(50)]
    np.testing.assert_array_equal(t, [x["t"] for x in expected])  # repr in the CSV: floats exact
    np.testing.assert_array_equal(e, [x["e"] for x in expected])
    np.testing.assert_array_equal(tau, [x["tau"] for x in expected])
    np.testing.assert_array_equal(k, np.ones(50))
    np.testing.assert_array_equal(q, states[:50])  # the state with the answered stamp, not the horizon's
    np.testing.assert_array_equal(q_d, np.array(states[:50]) - e)


def test_export_of_a_bag_without_diagnostics_or_without_states(tmp_path, capsys):
    empty = BagWriter(str(tmp_path / "empty"))
    empty.add_topic(TopicInfo(name=fx.TOPIC_JOINT_STATES, type="sensor_msgs/msg/JointState"))
    empty.close()
    code, _, err = run_report(capsys, str(tmp_path / "empty"), "--export", "csv", "--export-to", str(tmp_path / "x.csv"))
    assert code == 2 and "has no messages on /fxtsmc_controller/diagnostics" in err
    bag = write_bag(tmp_path / "diagnostics_only", [fx.diagnostics_msg(**_numbers(i), law="fxtsmc", switching="explicit",
                                                                      **_counters(i)) for i in range(3)])
    code, _, err = run_report(capsys, bag, "--export", "npz", "--export-to", str(tmp_path / "x.npz"))
    assert code == 0, err
    assert np.isnan(np.load(tmp_path / "x.npz")["q"]).all()  # no state recorded: q unknown, said as NaN
    with pytest.raises(SystemExit):
        report.main([bag, "--export-to", "x.csv"])  # --export-to alone: a usage error
    assert "--export-to needs --export" in capsys.readouterr().err
