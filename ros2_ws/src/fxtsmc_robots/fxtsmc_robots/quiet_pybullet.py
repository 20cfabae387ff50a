"""PyBullet, imported without its banner: its import prints its build time on fd 1 (C stdio),
which would spoil the stdout of `--json` commands. Import `pybullet` from here."""

from __future__ import annotations

import contextlib
import ctypes
import os
import sys

_LIBC = ctypes.CDLL(None)


@contextlib.contextmanager
def _quiet_stdout():
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "wb") as devnull:
            os.dup2(devnull.fileno(), 1)
        yield
    finally:
        _LIBC.fflush(None)  # drop what C buffered while fd 1 was /dev/null
        os.dup2(saved, 1)
        os.close(saved)


with _quiet_stdout():
    import pybullet  # noqa: E402  (re-exported)

__all__ = ["pybullet"]
