"""`python -m fxtsmc_bringup.gated [--preload MODULE]... -m MODULE ARGS...`: import MODULE (and
the preloads) now, run it as `python -m MODULE ARGS...` once a line comes on stdin; at end of
file, or on SIGINT/SIGTERM before that, exit 0 having created nothing.

Bring-up starts its processes this way before it has checked the domain: their interpreter
start and imports (rclpy, numpy, PyBullet: most of a node's start-up) overlap the bring-up's
own, while no node exists until the check has passed.
"""

from __future__ import annotations

import importlib
import os
import runpy
import signal
import sys

USAGE = "usage: python -m fxtsmc_bringup.gated [--preload MODULE]... -m MODULE [ARGS...]"


def gated_command(argv: list[str], preload: tuple[str, ...] = ()) -> list[str]:
    """`python -m MODULE ARGS` as a process that imports MODULE (and `preload`) at once and runs
    it at `release`."""
    python, option, module, *arguments = argv
    assert option == "-m", argv
    return [python, "-m", "fxtsmc_bringup.gated", *[x for name in preload for x in ("--preload", name)], "-m", module, *arguments]


def release(group) -> None:
    """Let every gated process of a ProcessGroup run its module (each creates its node now)."""
    for child in group.children:
        try:
            child.process.stdin.write(b"\n")
            child.process.stdin.close()
        except BrokenPipeError:  # it has ended: the start-up loop reports its exit code
            pass


def main(argv: list[str]) -> int:
    preloads = []
    while argv[:1] == ["--preload"] and len(argv) > 1:
        preloads.append(argv[1])
        argv = argv[2:]
    if argv[:1] != ["-m"] or len(argv) < 2:
        print(USAGE, file=sys.stderr)
        return 2
    module, arguments = argv[1], argv[2:]
    for signum in (signal.SIGINT, signal.SIGTERM):  # stopped while waiting: nothing to clean up
        signal.signal(signum, lambda *_: os._exit(0))
    for name in (module, *preloads):
        importlib.import_module(name)
    if not sys.stdin.readline():  # end of file: told not to start
        return 0
    signal.signal(signal.SIGINT, signal.default_int_handler)  # as the module would start with them
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    sys.argv = [module, *arguments]
    del sys.modules[module]  # it runs again as __main__ (what it imports stays loaded)
    runpy.run_module(module, run_name="__main__", alter_sys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
