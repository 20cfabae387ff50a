"""One fixed path for the experiments' floating-point arithmetic, on every x86-64 machine.

Two libraries pick their kernels by the CPU when a process starts, and the kernels' results differ
in the last bit; the sampled law (8) turns a last-bit difference into a few percent of RMSE
(docs/portable_numbers.md):

- numpy 2.x dispatches its vectorised tanh, exp, log, sin, cos, power, ... by feature level
  (X86_V3: AVX2 and FMA3; X86_V4: AVX-512). ``NPY_ENABLE_CPU_FEATURES=X86_V2`` keeps its baseline
  kernels on every level. numpy reads it when it is imported.
- glibc's libm (2.36) picks FMA variants of exp, log, pow, sin, cos, tan, atan and atan2 where the
  CPU has FMA and AVX2. numpy's scalar paths, Python's ``math`` and PyBullet call them.
  ``GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-FMA4`` makes it pick the SSE2 variants, those
  of an x86-64 without FMA. The dynamic loader reads it when the process starts.

BLAS is not pinned here: the loop's small products are kept off it (fxtsmc_arithmetic.small_linalg).

Both variables must be in a process's environment when it starts. So env.sh exports them, the
bring-up and the launch files give them to every node, and an entry point started without them
runs itself again with them (`pin_this_process`): the same command line, the same PID.
``FXTSMC_ARITHMETIC=native`` leaves the machine's own kernels in place (other digits on other CPUs).
Pure standard library: it must run before numpy is imported.
"""

from __future__ import annotations

import os
import platform
import shlex
import sys
from typing import Mapping

MODE_VARIABLE = "FXTSMC_ARITHMETIC"  # "pinned" (default) or "native"
MODES = ("pinned", "native")
NUMPY_VARIABLE, NUMPY_LEVEL = "NPY_ENABLE_CPU_FEATURES", "X86_V2"
NUMPY_EXCLUSIVE = "NPY_DISABLE_CPU_FEATURES"  # numpy refuses it beside NPY_ENABLE_CPU_FEATURES
TUNABLES_VARIABLE, HWCAPS_TUNABLE = "GLIBC_TUNABLES", "glibc.cpu.hwcaps"
HWCAPS_MASKS = ("-AVX2", "-FMA", "-AVX", "-FMA4")  # libm's ifuncs then choose SSE2
_REEXEC_MARK = "_FXTSMC_ARITHMETIC_REEXEC"  # the PID that ran itself again (never twice)


def applies_here() -> bool:
    """The pin is defined for x86-64 Linux (glibc): elsewhere there is nothing to pin by name."""
    return sys.platform == "linux" and platform.machine() in ("x86_64", "AMD64")


def mode(environ: Mapping[str, str] | None = None) -> str:
    """FXTSMC_ARITHMETIC of `environ` (os.environ), "pinned" when unset; ValueError otherwise."""
    value = (os.environ if environ is None else environ).get(MODE_VARIABLE, "pinned")
    if value not in MODES:
        raise ValueError(f"{MODE_VARIABLE}: expected one of {', '.join(MODES)}, got {value!r}")
    return value


def _with_hwcaps(tunables: str) -> str:
    """GLIBC_TUNABLES with HWCAPS_MASKS added to its glibc.cpu.hwcaps (kept: every other tunable)."""
    entries = [entry for entry in tunables.split(":") if entry]
    for i, entry in enumerate(entries):
        name, _, value = entry.partition("=")
        if name == HWCAPS_TUNABLE:
            masks = [mask for mask in value.split(",") if mask]
            entries[i] = f"{name}=" + ",".join(masks + [m for m in HWCAPS_MASKS if m not in masks])
            return ":".join(entries)
    # First: glibc (2.36) keeps only the first entry in the process's initial environment block
    # (what /proc/PID/environ shows), so a reader there sees the hwcaps only when it comes first.
    return ":".join([f"{HWCAPS_TUNABLE}=" + ",".join(HWCAPS_MASKS), *entries])


def pinned_environment(environ: Mapping[str, str] | None = None) -> dict[str, str]:
    """A copy of `environ` (os.environ) in which a process starts with the pinned arithmetic; the
    copy itself where FXTSMC_ARITHMETIC=native or the pin does not apply."""
    env = dict(os.environ if environ is None else environ)
    if mode(env) == "native" or not applies_here():
        return env
    env.pop(NUMPY_EXCLUSIVE, None)
    env[NUMPY_VARIABLE] = NUMPY_LEVEL
    env[TUNABLES_VARIABLE] = _with_hwcaps(env.get(TUNABLES_VARIABLE, ""))
    return env


def pinned_variables(environ: Mapping[str, str] | None = None) -> dict[str, str]:
    """Only the variables the pin sets, as pinned_environment(environ) has them ({} where
    FXTSMC_ARITHMETIC=native or the pin does not apply): what a launcher adds to a process's
    environment (launch_ros' additional_env)."""
    env = dict(os.environ if environ is None else environ)
    if mode(env) == "native" or not applies_here():
        return {}
    pinned = pinned_environment(env)
    return {name: pinned[name] for name in (NUMPY_VARIABLE, TUNABLES_VARIABLE)}


def is_pinned(environ: Mapping[str, str]) -> bool:
    """Whether a process started with `environ` runs the pinned arithmetic."""
    if environ.get(NUMPY_VARIABLE) != NUMPY_LEVEL or NUMPY_EXCLUSIVE in environ:
        return False
    for entry in environ.get(TUNABLES_VARIABLE, "").split(":"):
        name, _, value = entry.partition("=")
        if name == HWCAPS_TUNABLE:
            return set(HWCAPS_MASKS) <= set(value.split(","))
    return False


def state() -> str:
    """What is in force in this process (as its environment says: both variables are read at
    start): "pinned", "native" (asked for) or "unpinned"."""
    if mode() == "native":
        return "native"
    return "pinned" if applies_here() and is_pinned(os.environ) else "unpinned"


def pin_this_process() -> None:
    """Make sure this process runs the pinned arithmetic: if it started without it (and
    FXTSMC_ARITHMETIC is not native, on x86-64 Linux), run the same command line again in its place
    with the pinned environment (os.execve: the PID, stdio and signals stay). Call it first thing in
    an entry point, before any thread starts. ValueError for a bad FXTSMC_ARITHMETIC."""
    if mode() == "native" or not applies_here() or is_pinned(os.environ):
        return
    if os.environ.get(_REEXEC_MARK) == str(os.getpid()):
        raise RuntimeError(f"{NUMPY_VARIABLE} / {TUNABLES_VARIABLE}: this process was started again with "
                           "the pinned arithmetic and still does not have it")
    env = pinned_environment()
    env[_REEXEC_MARK] = str(os.getpid())
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    os.execve(sys.executable, [sys.executable, *sys.orig_argv[1:]], env)


def shell_exports(environ: Mapping[str, str] | None = None) -> str:
    """The POSIX shell lines that give a shell the pinned environment of `environ` (os.environ):
    what env.sh evaluates."""
    env = os.environ if environ is None else environ
    pinned = pinned_environment(env)
    lines = [f"export {name}={shlex.quote(pinned[name])}" for name in (NUMPY_VARIABLE, TUNABLES_VARIABLE)
             if name in pinned and pinned[name] != env.get(name)]
    return "\n".join([*lines, *(f"unset {name}" for name in env if name not in pinned)])


if __name__ == "__main__":
    if sys.argv[1:] != ["--shell"]:
        sys.exit("usage: python -m fxtsmc_arithmetic.pinning --shell")
    try:
        print(shell_exports())
    except ValueError as error:  # a bad FXTSMC_ARITHMETIC: said once, nothing exported
        sys.exit(f"env.sh: {error}")
