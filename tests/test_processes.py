"""The bring-up's process group: no orphans, even when the supervisor is killed."""

import ast
import os
import select
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from fxtsmc_bringup.processes import ProcessGroup


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # A zombie still answers kill(0); read its state.
    with open(f"/proc/{pid}/stat") as stat:
        return stat.read().split()[2] != "Z"


def _wait_until(condition, timeout_s: float = 30.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def _read_line(stream, timeout_s: float = 30.0) -> str:
    """The next line of a child's pipe, waiting at most timeout_s (a deadline, not a delay)."""
    ready, _, _ = select.select([stream], [], [], timeout_s)
    return stream.readline() if ready else ""


_CHILD = ("import signal, time; signal.signal(signal.SIGINT, signal.{disposition}); "
          "print('SIGINT set', flush=True); time.sleep(60)")


def test_stop_ends_every_child_and_reports_exit_codes():
    # Each child says when its SIGINT disposition is set: before that, a SIGINT would meet the
    # one it inherited (the test runner's, which is "ignore" when started in the background).
    with ProcessGroup() as group:
        sleeper = group.start("sleeper", [sys.executable, "-c", _CHILD.format(disposition="SIG_DFL")],
                              stdout=subprocess.PIPE, text=True)
        # A child that ignores SIGINT is escalated to SIGTERM.
        stubborn = group.start("stubborn", [sys.executable, "-c", _CHILD.format(disposition="SIG_IGN")],
                               stdout=subprocess.PIPE, text=True)
        for child in (sleeper, stubborn):
            with child.process.stdout:
                assert _read_line(child.process.stdout) == "SIGINT set\n"
        codes = group.stop(grace_s=0.5)
    assert codes == {"stubborn": -signal.SIGTERM, "sleeper": -signal.SIGINT}
    assert not _alive(sleeper.process.pid) and not _alive(stubborn.process.pid)


def test_a_crashed_child_is_reported():
    with ProcessGroup() as group:
        group.start("crasher", [sys.executable, "-c", "raise SystemExit(3)"])
        group.start("sleeper", ["sleep", "60"])
        assert _wait_until(lambda: group.exited())
        assert [(c.name, c.returncode) for c in group.exited()] == [("crasher", 3)]


def test_children_die_with_a_killed_supervisor(tmp_path):
    pid_file = tmp_path / "pids"
    supervisor = textwrap.dedent(f"""
        import time
        from fxtsmc_bringup.processes import ProcessGroup
        group = ProcessGroup()
        pids = [group.start(f"s{{i}}", ["sleep", "60"]).process.pid for i in range(2)]
        open({str(pid_file)!r}, "w").write(" ".join(map(str, pids)))
        time.sleep(60)
    """)
    process = subprocess.Popen([sys.executable, "-c", supervisor])
    try:
        assert _wait_until(lambda: pid_file.exists() and pid_file.read_text().strip())
        pids = [int(p) for p in pid_file.read_text().split()]
        assert all(_alive(p) for p in pids)
        process.kill()  # SIGKILL: no chance to clean up
        process.wait(timeout=10)
        assert _wait_until(lambda: not any(_alive(p) for p in pids))
    finally:
        process.kill()


def test_two_test_processes_never_draw_the_same_ros_domain(monkeypatch, tmp_path):
    """conftest.fresh_domain_id claims each domain with a file lock: a second process (another
    test run on this machine) never gets one this one holds, even from the same base. Both draw
    five from a range of ten, with locks in a folder of this test's own (so that another run
    of this test at the same time is not a third party)."""
    from helpers.domains import fresh_domain_id

    monkeypatch.setenv("FXTSMC_TEST_DOMAIN_LOCKS", str(tmp_path))
    monkeypatch.setenv("FXTSMC_TEST_DOMAINS", "220-229")
    monkeypatch.setenv("FXTSMC_TEST_DOMAIN_BASE", "0")
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)  # the whole range, not a worker's share
    mine = {fresh_domain_id() for _ in range(5)}
    script = ("import sys; sys.path.insert(0, %r); from helpers.domains import fresh_domain_id; "
              "print(sorted({fresh_domain_id() for _ in range(5)}))" % str(Path(__file__).parent))
    other = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=dict(os.environ),
                           timeout=60)
    assert other.returncode == 0, other.stderr
    theirs = set(ast.literal_eval(other.stdout.strip()))
    assert len(mine) == len(theirs) == 5 and not mine & theirs, (mine, theirs)
    assert mine | theirs == set(range(220, 230))


def test_the_workers_of_one_run_draw_from_disjoint_shares_of_the_range(monkeypatch):
    """Under pytest-xdist each worker draws from its own share of FXTSMC_TEST_DOMAINS: the shares
    are disjoint and cover the range, and a range too small for the workers is a clear error."""
    from helpers.domains import domains_of_this_process, worker_share

    shares = [worker_share(range(191, 216), k, 2) for k in range(2)]
    assert [(s.start, s.stop) for s in shares] == [(191, 203), (203, 216)]
    thirds = [set(worker_share(range(1, 102), k, 3)) for k in range(3)]
    assert set().union(*thirds) == set(range(1, 102)) and sum(map(len, thirds)) == 101
    monkeypatch.setenv("FXTSMC_TEST_DOMAINS", "191-215")
    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw1")
    monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "2")
    assert domains_of_this_process() == range(203, 216)
    monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "30")
    with pytest.raises(RuntimeError, match="30 test workers cannot share the 25 ROS domains 191-215"):
        domains_of_this_process()

