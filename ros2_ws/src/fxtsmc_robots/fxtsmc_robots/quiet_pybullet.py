"""PyBullet, imported without its banner: its import prints its build time through C stdio
(on fd 1 or fd 2, depending on the build), which would spoil the stdout of `--json` commands
and the one-line refusal of a node given a bad parameter. Import `pybullet` from here."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def _quiet_stdio():
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "wb") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
        yield
    finally:
        _LIBC.fflush(None)  # drop what C buffered while fds 1 and 2 were /dev/null
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)


with _quiet_stdio():
    import pybullet  # noqa: E402  (re-exported)

__all__ = ["pybullet"]
