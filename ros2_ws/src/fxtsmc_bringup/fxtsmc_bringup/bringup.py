"""A bring-up: the plant, trajectory and controller nodes of a plan (fxtsmc_bringup.plan), composed in
one process (fxtsmc_bringup.graph) or a process each, run to the horizon, every process stopped,
the metrics of `fxtsmc simulate` in the result. In four phases, each a method of `Bringup`:

  start  the domain held on this host (fxtsmc_bringup.domains: one bring-up per domain), the
         recorder and the node processes started gated (they import, create nothing), then this
         process's own node (fxtsmc_bringup.monitor) while they import;
  gate   no other graph in the domain, the processes released, every node up and its parameters
         in, no second graph started meanwhile;
  run    the clock started, spun to the answer at the horizon (free-running: to the plant's stop),
         a node's death, another graph, a stall or a protective stop;
  stop   the nodes stopped (each flushes to the recorder), then the recorder; the bag's sidecar
         files written; one `BringupResult`.

The result's outcome says how it ended; the command maps outcomes to exit codes (fxtsmc_tools).
"""

from __future__ import annotations

import dataclasses
import enum
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from fxtsmc_arithmetic.pinning import pinned_environment
from fxtsmc_bringup.domains import MAX_PARTICIPANTS, DomainTaken, hold_domain, participants_in_domain
from fxtsmc_bringup.gated import gated_command, release
from fxtsmc_bringup.plan import BringupPlan, node_commands, nodes_params_yaml, process_names, recorder_command
from fxtsmc_bringup.processes import ProcessGroup
from fxtsmc_node.dds_transport import PROFILES_VARIABLE, SWITCH

STALL_TIMEOUT_S = 60.0  # wall seconds without a new diagnostics message
FREE_STOP_GRACE_S = 1.0  # wall; free mode: how long after the plant stopped its last answer may come
WATCHER_NICE = 10  # free mode: the recorder and this monitor yield the CPU to the nodes (lockstep waits for them)
CHECK_PERIOD_S = 0.1  # wall; how often the run loop looks at the processes and the progress
POLL_PERIOD_S = 0.01  # wall; how often start-up looks at the graph
DISCOVERY_WINDOW_S = 3.0  # wall: time to hear a graph already running in the domain (measured: < 2.3 s)
RECORDER_PRELOAD = ("fxtsmc_bag.main", "fxtsmc_bag.recorder")  # what `bag record` imports


class Outcome(enum.Enum):
    DONE = "done"
    GRAPH_FAILED = "graph failed"  # a node died, the recorder failed, the run stalled, another graph
    PROTECTIVE_STOP = "protective stop"  # the controller's protective stop tripped (its status said so)
    INTERRUPTED = "interrupted"  # Ctrl-C


@dataclasses.dataclass
class BringupResult:
    """How a bring-up ended and what it measured: `facts` is what `fxtsmc bringup --json` prints
    (the metrics, the run's facts, `error` when it did not end DONE, `protective_stop` on a trip)."""

    outcome: Outcome
    facts: dict


def boot_clock_s() -> float:
    """Now on CLOCK_BOOTTIME, the clock the kernel's process start times are on."""
    return time.clock_gettime(time.CLOCK_BOOTTIME)


def process_started_at() -> float:
    """When the kernel started this process, on CLOCK_BOOTTIME (/proc/self/stat's starttime, in
    clock ticks, truncated: at most 1/SC_CLK_TCK early), so interpreter start and imports count."""
    fields = Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()  # the name may hold spaces
    return int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22, starttime


class StartupPhases:
    """Wall seconds of each phase from `started_at` (CLOCK_BOOTTIME) to the first control step,
    each phase ending at its `end` call; they sum to `total_s`."""

    def __init__(self, started_at: float) -> None:
        self.started_at = self.last = started_at
        self.phases: dict[str, float] = {}

    def end(self, phase: str) -> None:
        now = boot_clock_s()
        self.phases[phase] = self.phases.get(phase, 0.0) + now - self.last
        self.last = now

    @property
    def total_s(self) -> float:
        return self.last - self.started_at

    def line(self) -> str:
        return (f"start-up {self.total_s:.2f} s: "
                + ", ".join(f"{phase} {seconds:.2f}" for phase, seconds in self.phases.items()))


class Progress:
    """One line on stderr: sim time / horizon and steps per wall second since `start` (the start
    of the clock), at most twice a second."""

    def __init__(self, plan: BringupPlan) -> None:
        self.plan, self.start, self.last = plan, time.monotonic(), 0.0
        self.tty = sys.stderr.isatty()

    def show(self, sim_time_s: float, steps: int, final: bool = False) -> None:
        now = time.monotonic()
        if not final and now - self.last < (0.5 if self.tty else 5.0):
            return
        self.last = now
        rate = steps / max(now - self.start, 1e-9)
        line = (f"{self.plan.scenario} {self.plan.mode}: t = {sim_time_s:7.3f} / {self.plan.duration_s:g} s, "
                f"{steps} steps, {rate:7.0f} steps/s")
        end = "\n" if final or not self.tty else ""
        print(("\r" if self.tty else "") + line, end=end, file=sys.stderr, flush=True)


class Bringup:
    """One bring-up of `plan`, phase by phase (module docstring); `env` the nodes' environment
    (default this process's), `started_at` where start-up counts from (CLOCK_BOOTTIME)."""

    def __init__(self, plan: BringupPlan, env: dict[str, str] | None = None, started_at: float | None = None) -> None:
        self.plan = plan
        self.startup = StartupPhases(boot_clock_s() if started_at is None else started_at)
        self.env = pinned_environment(os.environ if env is None else env)  # every node's numbers as this one's
        self.env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        os.environ.update({k: self.env[k] for k in ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", SWITCH,
                                                     PROFILES_VARIABLE) if k in self.env})
        self.group = ProcessGroup(self.env)
        self.recorder_log = None if plan.bag_dir is None else tempfile.TemporaryFile()  # into the bag at the end
        self.nodes_file = None
        self.monitor = self.node = None
        self.parameters = self.subscribers = None
        self.outcome, self.failure = Outcome.DONE, None
        self.running_since = time.monotonic()
        self.startup.end("python+imports")

    def start(self) -> None:
        """Phase 1. DomainTaken when another bring-up on this host holds the domain (nothing started)."""
        plan = self.plan
        hold_domain(int(os.environ.get("ROS_DOMAIN_ID", "0")))
        # Every process starts now and imports while this one imports and checks the domain; none
        # creates its node before the gate releases it (fxtsmc_bringup.gated).
        watcher_nice = WATCHER_NICE if plan.mode == "free" else 0
        if plan.bag_dir is not None:
            self.group.start("recorder", gated_command(recorder_command(plan.bag_dir), RECORDER_PRELOAD),
                             stdin=subprocess.PIPE, stdout=self.recorder_log, stderr=self.recorder_log,
                             nice=watcher_nice)
        self.nodes_file = tempfile.NamedTemporaryFile("w", prefix="fxtsmc-nodes-", suffix=".yaml")
        self.nodes_file.write(nodes_params_yaml(plan))
        self.nodes_file.flush()
        for name, argv in node_commands(plan, plan.controller_params_file(), Path(self.nodes_file.name)):
            self.group.start(name, gated_command(argv), stdin=subprocess.PIPE)
        if watcher_nice:
            os.nice(watcher_nice)  # before rclpy starts this process's DDS threads: they inherit it
        self.startup.end("processes started")
        # rclpy, the messages and the interface (about 0.3 s here) load while the nodes import
        from fxtsmc_bringup import monitor

        self._monitor_module = monitor
        self.others_here = participants_in_domain(int(os.environ.get("ROS_DOMAIN_ID", "0")), MAX_PARTICIPANTS)
        self.robot = plan.scenario_spec().robot
        self.monitor = monitor.RunMonitor(plan, self.robot.n_joints, self._first_step)
        self.node = monitor.MonitorNode(self.monitor)
        self.startup.end("rclpy init")

    def _first_step(self) -> None:
        if "first step" not in self.startup.phases:
            self.startup.end("first step")

    def gate(self) -> None:
        """Phase 2: no node of ours starts where another graph runs (its controller would answer that
        plant); the participants already in the domain are heard first, or the window passes. Then
        the clock waits until the plant serves ~/start, the controller publishes, the recorder hears
        every topic and every node has answered for its parameters (so it has matched us)."""
        started_at, node = time.monotonic(), self.node
        while (node.node_count() <= self.others_here and not node.another_graph(0)
               and time.monotonic() - started_at < DISCOVERY_WINDOW_S):
            node.spin_once(0.02)
        node.refuse_another_graph(0)
        self.startup.end("discovery check")
        release(self.group)
        fetch = self._monitor_module.ParameterFetch(node.node)
        while not fetch.done() or "nodes up" not in self.startup.phases:
            if "nodes up" not in self.startup.phases and node.nodes_up(self.plan.bag_dir is not None):
                self.startup.end("nodes up")
                continue
            node.spin_once(POLL_PERIOD_S)
            if self.group.exited() or time.monotonic() - started_at > STALL_TIMEOUT_S:
                raise RuntimeError("the nodes did not come up: " + (
                    ", ".join(f"{c.name} exited with {c.returncode}" for c in self.group.exited()) or "timed out"))
        self.parameters = fetch.parameters
        self.startup.end("parameters")
        node.refuse_another_graph(1)  # one started with this one
        self.subscribers = node.subscribers()

    def run(self) -> None:
        """Phase 3: done when the controller has answered the plant's last state, the one at the
        horizon (free-running, that answer may be superseded or lost: then FREE_STOP_GRACE_S after
        the plant said it stopped), or at a protective stop."""
        plan, node, monitor = self.plan, self.node, self.monitor
        node.start_the_clock()
        progress = Progress(plan)
        monitor.last_at = self.running_since = progress.start = time.monotonic()
        checked_at, startup_printed = time.monotonic(), False
        while not (monitor.final or monitor.trip is not None or (
                plan.mode == "free" and monitor.plant_stopped_at is not None
                and time.monotonic() - monitor.plant_stopped_at > FREE_STOP_GRACE_S)):
            node.spin_once(0.05)
            if not startup_printed and "first step" in self.startup.phases:
                print(self.startup.line(), file=sys.stderr, flush=True)  # once, before any progress line
                startup_printed = True
            if time.monotonic() - checked_at < CHECK_PERIOD_S:
                continue
            checked_at = time.monotonic()
            if startup_printed:
                progress.show(monitor.t, monitor.steps)
            dead = self.group.exited()
            if dead:
                raise RuntimeError(", ".join(f"{c.name} exited with {c.returncode}" for c in dead))
            if node.a_loop_topic_has_two_publishers():
                node.refuse_another_graph(1)  # one that joined
            if checked_at - monitor.last_at > STALL_TIMEOUT_S:
                raise RuntimeError(f"no progress for {STALL_TIMEOUT_S:g} s at t = {monitor.t:.4f} s")
        progress.show(monitor.t, monitor.steps, final=True)
        if monitor.trip is not None:  # the run ends at the stop: no more to learn from a held arm
            self.outcome, self.failure = Outcome.PROTECTIVE_STOP, monitor.trip.message()
        elif plan.mode == "lockstep" and monitor.steps != plan.expected_steps:  # never metrics with a gap
            raise RuntimeError(f"the bring-up heard the controller answer {monitor.steps} of the run's "
                               f"{plan.expected_steps} states; the metrics would leave the others out")

    def failed(self, error: BaseException) -> None:
        """How an exception out of gate or run ends the bring-up: Ctrl-C (rclpy may shut the context
        down under a call in flight, seen once as a pybind cast error) or a failed graph."""
        interrupted = isinstance(error, self._monitor_module.INTERRUPTIONS) or not self._monitor_module.context_ok()
        self.outcome = Outcome.INTERRUPTED if interrupted else Outcome.GRAPH_FAILED
        self.failure = "interrupted" if interrupted else str(error)

    def stop(self) -> BringupResult:
        """Phase 4: the nodes stop first (each waits until the recorder has acknowledged what it
        published), then the recorder (it takes what it holds, then closes the bag)."""
        plan = self.plan
        running = time.monotonic() - self.running_since
        codes = self.group.stop(process_names(plan))
        if self.nodes_file is not None:
            self.nodes_file.close()
        if plan.bag_dir is not None:
            codes.update(self.group.stop(["recorder"]))
        if self.node is not None:
            self.node.close()
        wall = boot_clock_s() - self.startup.started_at  # start-up and clean-up included
        if plan.bag_dir is not None:
            self._write_bag_sidecars(codes)
        monitor = self.monitor
        facts = {
            "scenario": plan.scenario, "robot": self.robot.name,
            "urdf": None if plan.urdf is None else str(plan.urdf), "params_file": str(plan.controller_params_file()),
            "mode": plan.mode, "control_rate_hz": plan.control_rate_hz, "physics_rate_hz": plan.physics_rate_hz,
            "duration_s": plan.duration_s, "steps": monitor.steps, "exit_codes": codes, "subscribers": self.subscribers,
            "bag": None if plan.bag_dir is None else str(plan.bag_dir),
            **monitor.counters, **monitor.names, **monitor.plant, "wall_time_s": wall, "run_wall_time_s": running,
            "startup_s": self.startup.total_s if "first step" in self.startup.phases else None,
            "startup_phases": self.startup.phases,
            "steps_per_s": monitor.steps * plan.physics_rate_hz / plan.control_rate_hz / max(running, 1e-9),
        }
        if monitor.trip is not None:
            facts["protective_stop"] = monitor.trip.values()
        if self.failure:
            facts["error"] = self.failure
            if self.outcome is not Outcome.PROTECTIVE_STOP:
                return BringupResult(self.outcome, facts)
        try:
            facts.update(monitor.accumulator.result().as_dict(), settling_tolerance_rad=monitor.accumulator.tolerance)
        except ValueError as error:  # a run shorter than the metric windows (benchmarks, a stop soon after the start)
            facts["metrics_error"] = str(error)
        return BringupResult(self.outcome, facts)

    def _write_bag_sidecars(self, codes: dict[str, int]) -> None:
        """The nodes' parameters and the recorder's log into the bag folder (the log on stderr
        when the recorder made no bag); a recorder that failed fails the bring-up."""
        bag_dir = self.plan.bag_dir
        if codes.get("recorder") != 0 and not self.failure:
            self.outcome, self.failure = Outcome.GRAPH_FAILED, f"the recorder exited with {codes.get('recorder')}"
        if self.parameters is not None and bag_dir.is_dir():
            (bag_dir / "parameters.yaml").write_text(yaml.safe_dump(self.parameters, sort_keys=False))
        self.recorder_log.seek(0)
        if bag_dir.is_dir():
            (bag_dir / "recorder.log").write_bytes(self.recorder_log.read())
        elif self.failure:
            sys.stderr.write(self.recorder_log.read().decode(errors="replace"))
        self.recorder_log.close()


def run_bringup(plan: BringupPlan, *, env: dict[str, str] | None = None,
                started_at: float | None = None) -> BringupResult:
    """Run the graph of `plan` through the four phases; its result. `startup_s` in the facts is from
    `started_at` (CLOCK_BOOTTIME; `fxtsmc bringup` passes its process's start, process_started_at();
    default: this call) to the first control step (the first diagnostics heard), `startup_phases` its
    parts; None and the phases so far when the run failed before it. `wall_time_s` is from
    `started_at` to every process stopped, `run_wall_time_s` from the start of the clock to the last
    answer, `steps_per_s` physics steps per wall second of that run. Another bring-up holding the
    domain on this host: GRAPH_FAILED naming it, with nothing started."""
    bringup = Bringup(plan, env, started_at)
    try:
        bringup.start()
    except DomainTaken as error:
        return BringupResult(Outcome.GRAPH_FAILED, {"scenario": plan.scenario, "error": str(error)})
    except BaseException:
        bringup.group.stop()
        raise
    try:
        bringup.gate()
        bringup.run()
    except (KeyboardInterrupt, RuntimeError, *bringup._monitor_module.INTERRUPTIONS) as error:
        bringup.failed(error)
    finally:
        result = bringup.stop()
    return result
