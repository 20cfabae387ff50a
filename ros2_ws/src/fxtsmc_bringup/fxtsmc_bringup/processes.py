"""Child processes for a bring-up: started together, watched, and all stopped, whatever happens.

Each child runs in its own session (a Ctrl-C at the terminal reaches only the supervisor,
which then stops the children in order) and is asked by the kernel to die with the
supervisor (PR_SET_PDEATHSIG), so even a SIGKILL of the supervisor leaves no orphans.
Stopping is SIGINT (rclpy shuts down cleanly), then SIGTERM, then SIGKILL.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import time
from dataclasses import dataclass

_PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)


def _die_with_parent() -> None:  # runs in the child between fork and exec
    _LIBC.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


@dataclass
class Child:
    name: str
    process: subprocess.Popen

    @property
    def returncode(self) -> int | None:
        return self.process.poll()


class ProcessGroup:
    """Start with `start`, check with `exited`, end with `stop` (or leave the `with` block)."""

    def __init__(self, env: dict[str, str] | None = None) -> None:
        self.env = env
        self.children: list[Child] = []

    def start(self, name: str, argv: list[str], *, nice: int = 0, **popen_kwargs) -> Child:
        """Start `argv` as child `name`; `nice` > 0 lowers its CPU priority by that much (every
        thread it starts inherits it; an unprivileged process may always lower its own)."""
        popen_kwargs.setdefault("stdin", subprocess.DEVNULL)

        def before_exec() -> None:
            _die_with_parent()
            if nice:
                os.nice(nice)

        process = subprocess.Popen(
            argv, env=self.env, start_new_session=True, preexec_fn=before_exec, **popen_kwargs,
        )
        child = Child(name, process)
        self.children.append(child)
        return child

    def exited(self) -> list[Child]:
        """Children that have ended (for whatever reason) so far."""
        return [child for child in self.children if child.returncode is not None]

    def stop(self, names: list[str] | None = None, *, grace_s: float = 5.0) -> dict[str, int]:
        """Stop the named children (all by default, in reverse start order); their exit codes."""
        targets = [c for c in reversed(self.children) if names is None or c.name in names]
        for sig, wait_s in ((signal.SIGINT, grace_s), (signal.SIGTERM, 2.0), (signal.SIGKILL, 5.0)):
            running = [c for c in targets if c.returncode is None]
            for child in running:
                try:
                    child.process.send_signal(sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait_s
            while any(c.returncode is None for c in running) and time.monotonic() < deadline:
                time.sleep(0.02)
        return {child.name: child.returncode for child in targets}

    def __enter__(self) -> "ProcessGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
