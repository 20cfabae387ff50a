"""The standard `main()` of the suite's nodes (the ros2/examples skeleton).

SIGINT and SIGTERM stop a node cleanly, with exit code 0: it flushes its reliable publishers
(bounded by FLUSH_TIMEOUT_S), destroys itself and shuts rclpy down; a second signal meanwhile
is ignored.

The nodes spin LoopExecutor (fxtsmc_node.loop_executor: rclpy's executor contract with a
lighter spin); nodes composed in one process take each other's messages in-process
(fxtsmc_node.intra_process; FXTSMC_INTRA_PROCESS=off: over DDS, as between processes).
FXTSMC_EXECUTOR=single spins rclpy's SingleThreadedExecutor instead. (rclpy's C++ EventsExecutor
lost loop messages in our lockstep run and is not offered: docs/performance.md.)
"""

from __future__ import annotations

import contextlib
import gc
import os
import signal
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from fxtsmc_arithmetic.pinning import pin_this_process
from fxtsmc_node import intra_process as local_delivery
from fxtsmc_node.dds_transport import TransportError, init_rclpy
from fxtsmc_node.loop_executor import LoopExecutor
from fxtsmc_node.parameter_table import ParameterError

EXECUTORS = {"loop": LoopExecutor, "single": SingleThreadedExecutor}
DEFAULT_EXECUTOR = "loop"
SPIN_TIMEOUT_S = 0.1  # wall; how often the loop looks at rclpy.ok() when nothing happens
EXIT_BAD_PARAMETER = 2  # a parameter refused at start-up (as a command-line usage error)
FLUSH_TIMEOUT_S = 2.0  # wall; at stop, the longest wait for subscribers to acknowledge (a dead one)
GC_SWITCH = "FXTSMC_GC"  # "freeze": what start-up made is kept out of the collector's passes
GC_CHOICES = ("default", "freeze")  # freeze moved no figure consistently (docs/benchmark.md (l))


def executor_choice() -> str:
    """The executor FXTSMC_EXECUTOR names (default: loop); ValueError for another."""
    choice = os.environ.get("FXTSMC_EXECUTOR", DEFAULT_EXECUTOR)
    if choice not in EXECUTORS:
        raise ValueError(f"FXTSMC_EXECUTOR: expected one of {sorted(EXECUTORS)}, got {choice!r}")
    return choice


def gc_freezes() -> bool:
    """Whether the objects alive once the nodes are created are frozen (gc.freeze: the cyclic
    collector no longer walks them; not the default); ValueError for another value of GC_SWITCH."""
    return local_delivery.switch_choice(GC_SWITCH, GC_CHOICES) == "freeze"


def make_executor(intra_process: bool = False, dds_ignores_local: bool = False,
                  outside_after_local: bool = False, answers_in_callback: bool = False):
    """The executor the nodes spin: LoopExecutor (delivering the messages of the nodes it spins
    to each other in-process with `intra_process`: fxtsmc_node.intra_process), or the one
    FXTSMC_EXECUTOR names."""
    choice = executor_choice()
    if choice != "loop":
        return EXECUTORS[choice]()
    return LoopExecutor(intra_process=intra_process, dds_ignores_local=dds_ignores_local,
                        outside_after_local=outside_after_local, answers_in_callback=answers_in_callback)


class StopRequest:
    """Set by a signal handler: a plain attribute, no lock. A second signal can interrupt the
    first one's handler (launch and a terminal both send one), and a lock taken there again
    deadlocks the process: threading.Event.set is such a lock (most likely why, under load, a
    node given two SIGINTs did not stop within 60 s)."""

    POLL_S = 0.01

    def __init__(self) -> None:
        self.requested = False

    def set(self) -> None:
        self.requested = True

    def is_set(self) -> bool:
        return self.requested

    def wait(self, timeout_s: float) -> bool:
        """Sleep up to timeout_s, or until set; whether it is set."""
        deadline = time.monotonic() + timeout_s
        while not self.requested and time.monotonic() < deadline:
            time.sleep(min(self.POLL_S, max(0.0, deadline - time.monotonic())))
        return self.requested


def stop_on_signals() -> StopRequest:
    """A stop request set by SIGINT or SIGTERM, in place of rclpy's handlers: the process stops
    at its next look, a second signal while it stops changes nothing, and no KeyboardInterrupt
    can land inside an rclpy call."""
    stop = StopRequest()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    return stop


def ignore_signals() -> None:
    """SIGINT and SIGTERM ignored from now on: the process is on its way out."""
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, signal.SIG_IGN)


def flush_publishers(node, timeout_s: float = FLUSH_TIMEOUT_S) -> bool:
    """Wait until every matched subscriber has acknowledged what the node published (a recorder
    that lags the loop takes the last messages before their writer goes); True if all did."""
    deadline = time.monotonic() + timeout_s
    acked = True
    for publisher in node.publishers:
        left = max(0.0, deadline - time.monotonic())
        acked = publisher.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
    return acked


def spin_node(node_class, args=None) -> None:
    """The process of one node: spin_nodes((node_class,), args)."""
    spin_nodes((node_class,), args)


def spin_nodes(node_classes, args=None) -> None:
    """Create the nodes (in this order), spin them in one executor until SIGINT or SIGTERM,
    flush their publishers and shut down. A parameter refused at start-up (ParameterError, or
    rclpy's own refusal while declaring), or a bad FXTSMC_DDS, ends the process with one line on
    stderr naming the node, and exit code 2. A process started without the pinned arithmetic runs
    itself again with it first (fxtsmc_arithmetic.pinning)."""
    names = [getattr(node_class, "NODE_NAME", node_class.__name__) for node_class in node_classes]
    try:
        pin_this_process()  # the same numbers on every machine (fxtsmc_arithmetic.pinning)
    except ValueError as error:
        print(f"{names[0]}: {error}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETER) from None
    try:  # nodes composed in one process take each other's messages in-process, unless switched off
        intra_process = len(node_classes) > 1 and local_delivery.enabled() and executor_choice() == "loop"
        outside_after_local = local_delivery.outside_after_local()
        answers_in_callback = local_delivery.answers_in_callback()
        freeze = gc_freezes()
    except ValueError as error:
        print(f"{names[0]}: {error}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETER) from None
    stop = stop_on_signals()
    try:
        dds_ignores_local = init_rclpy(ignore_local_endpoints=intra_process, args=args,
                                       signal_handler_options=SignalHandlerOptions.NO)
    except TransportError as error:
        print(f"{names[0]}: {error}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETER) from None
    nodes = []
    refused = None
    try:
        executor = make_executor(intra_process, dds_ignores_local, outside_after_local, answers_in_callback)
        with getattr(executor, "creating_nodes", contextlib.nullcontext)():
            for node_class in node_classes:
                nodes.append(node_class())
        for node in nodes:
            executor.add_node(node)
        if freeze:
            gc.collect()
            gc.freeze()
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_TIMEOUT_S)
    except (ParameterError, ParameterException) as error:
        refused = (names[len(nodes)], error)
    except ExternalShutdownException:
        pass
    finally:
        if rclpy.ok():
            for node in nodes:
                flush_publishers(node)
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
        ignore_signals()  # Python's exit would give them their default (death by signal) back
    if refused is not None:
        print(f"{refused[0]}: parameter refused: {refused[1]}", file=sys.stderr)
        raise SystemExit(EXIT_BAD_PARAMETER)
