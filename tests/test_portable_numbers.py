"""The same numbers on every machine (docs/portable_numbers.md).

- The pin itself (fxtsmc_arithmetic.pinning): the environment it gives, merged with a user's own
  GLIBC_TUNABLES, and a process started without it running itself again with it.
- Every kind of process the suite starts runs pinned, also when started without env.sh: the CLI, a
  node through `ros2 run`, the composed graph, the recorder, a bring-up's children, this pytest.
- The fingerprint (`fxtsmc fingerprint`: 1 s tapes of paper68, paper69, iiwa7, a URDF robot and two
  Monte-Carlo draws): pinned it equals FINGERPRINT below, whatever kernels OpenBLAS picks (its core
  type forced to others: nothing of the loop's arithmetic goes through BLAS); with the machine's own
  kernels it differs where this CPU has X86_V3 (AVX2, FMA3), so the check can fail; each half of the
  pin (numpy's, libm's) matters on its own.

FINGERPRINT was computed here (AMD EPYC, X86_V3) with the pin, and equally under qemu-user as a
Nehalem (no AVX, no FMA: both halves of the pin are that CPU's own kernels) and as a Haswell; the
table of docs/portable_numbers.md prints it (held below).
"""

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from helpers.processes import terminate

from fxtsmc_arithmetic import pinning
from fxtsmc_arithmetic.numpy_internals import enabled_x86_levels

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "portable_numbers.md"
FINGERPRINT = {
    "paper68": "9c389cc07afa28c5", "paper69": "e35c3767dbbe658d", "iiwa7": "33045142bcd64000",
    "urdf:iiwa7": "65a46fe71467ac02", "monte_carlo:0": "b4bc9de02b500abc", "monte_carlo:101": "da8bbe3a73c0d3e3",
    "all": "630bdff7f22caaa4",
}
CPU_FLAGS = set(next(line for line in Path("/proc/cpuinfo").read_text().splitlines()
                     if line.startswith("flags")).partition(":")[2].split())
HAS_X86_V3 = pinning.applies_here() and {"avx2", "fma"} <= CPU_FLAGS  # the machine's own kernels are not the pinned
PIN_VARIABLES = (pinning.NUMPY_VARIABLE, pinning.TUNABLES_VARIABLE, pinning.MODE_VARIABLE)
STARTUP_DEADLINE_S = 120.0  # wall; bounds a process that never comes up


def unpinned(env: dict) -> dict:
    """`env` without the pin, as a shell that never sourced env.sh would have it."""
    return {name: value for name, value in env.items() if name not in PIN_VARIABLES}


# --- the pin ---------------------------------------------------------------------------------

def test_the_pinned_environment_sets_numpy_and_libm_and_keeps_the_rest():
    env = pinning.pinned_environment({"PATH": "/bin", "NPY_DISABLE_CPU_FEATURES": "X86_V4"})
    assert env["PATH"] == "/bin" and "NPY_DISABLE_CPU_FEATURES" not in env  # numpy refuses both at once
    assert env["NPY_ENABLE_CPU_FEATURES"] == "X86_V2"
    assert env["GLIBC_TUNABLES"] == "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-FMA4"
    assert pinning.is_pinned(env) and not pinning.is_pinned({"PATH": "/bin"})


def test_a_users_own_tunables_are_kept_beside_the_pin():
    other = pinning.pinned_environment({"GLIBC_TUNABLES": "glibc.malloc.tcache_count=7"})
    assert other["GLIBC_TUNABLES"] == "glibc.cpu.hwcaps=-AVX2,-FMA,-AVX,-FMA4:glibc.malloc.tcache_count=7"
    own_hwcaps = pinning.pinned_environment({"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX512F:glibc.malloc.check=0"})
    assert own_hwcaps["GLIBC_TUNABLES"] == "glibc.cpu.hwcaps=-AVX512F,-AVX2,-FMA,-AVX,-FMA4:glibc.malloc.check=0"
    assert pinning.is_pinned(own_hwcaps)
    partial = {"NPY_ENABLE_CPU_FEATURES": "X86_V2", "GLIBC_TUNABLES": "glibc.cpu.hwcaps=-FMA"}
    assert not pinning.is_pinned(partial)


def test_native_leaves_the_environment_alone_and_a_bad_mode_is_refused():
    assert pinning.pinned_environment({"FXTSMC_ARITHMETIC": "native"}) == {"FXTSMC_ARITHMETIC": "native"}
    with pytest.raises(ValueError, match="FXTSMC_ARITHMETIC: expected one of pinned, native, got 'fast'"):
        pinning.pinned_environment({"FXTSMC_ARITHMETIC": "fast"})


def test_env_sh_exports_the_pin(tmp_path):
    script = f'source "{ROOT / "env.sh"}" >/dev/null && env'
    shell = subprocess.run(["bash", "-c", script], env=unpinned(os.environ), capture_output=True, text=True,
                           timeout=60)
    assert shell.returncode == 0, shell.stderr
    exported = dict(line.partition("=")[::2] for line in shell.stdout.splitlines())
    assert pinning.is_pinned(exported)


# --- every kind of process -------------------------------------------------------------------

def test_this_test_process_runs_numpys_baseline_kernels():
    assert pinning.state() == "pinned"
    assert "X86_V3" not in enabled_x86_levels() and "X86_V4" not in enabled_x86_levels()


def test_a_process_started_without_the_pin_runs_itself_again_with_it():
    # `fxtsmc fingerprint` reports the levels numpy itself enabled in its process.
    result = subprocess.run(["fxtsmc", "fingerprint", "--json"], env=unpinned(os.environ), capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    assert out["arithmetic"] == "pinned" and "X86_V3" not in out["numpy_x86_levels"]
    assert out["hashes"] == FINGERPRINT


def _wait_for_environ(process: psutil.Process, deadline: float) -> dict:
    """A process's environment once it has exec'd its final image (a Python interpreter whose
    command line names our entry point), or its children's."""
    while time.monotonic() < deadline:
        try:
            return process.environ()
        except (psutil.AccessDenied, psutil.ZombieProcess):
            time.sleep(0.1)
    raise AssertionError(f"{process} never showed its environment")


def _pinned_within(argv: list[str], env: dict, pattern: str, tmp_path: Path) -> list[dict]:
    """Start `argv` without the pin; wait until every process of its group whose command line holds
    `pattern` has come up (with a node of the graph: until its ROS node exists, well after any
    re-exec); their environments as /proc/PID/environ shows them (what they started with)."""
    with open(tmp_path / "log.txt", "w") as log:
        process = subprocess.Popen(argv, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    deadline = time.monotonic() + STARTUP_DEADLINE_S
    try:
        found = []
        while time.monotonic() < deadline and not found:
            time.sleep(0.5)
            group = [psutil.Process(process.pid), *psutil.Process(process.pid).children(recursive=True)]
            found = [p for p in group if pattern in " ".join(p.cmdline())]
        assert found, (tmp_path / "log.txt").read_text()
        time.sleep(2.0)  # past a re-exec: the interpreter that replaced the first one
        return [_wait_for_environ(p, deadline) for p in found if p.is_running()]
    finally:
        os.killpg(process.pid, signal.SIGINT)
        try:
            process.wait(timeout=30)
        except subprocess.TimeoutExpired:
            terminate(process, 5)


@pytest.mark.parametrize("argv, pattern", [
    (["ros2", "run", "fxtsmc_sim", "plant"], "fxtsmc_sim/plant"),
    (["ros2", "run", "fxtsmc_tools", "graph"], "graph"),
    (["ros2", "bag", "record", "-s", "mcap", "-o", "BAG", "/joint_states"], "record"),
    (["fxtsmc", "bringup", "--scenario", "paper68", "--duration", "30", "--separate"], "fxtsmc_sim.plant_node"),
], ids=["ros2_run_node", "composed_graph", "recorder", "bringup_children"])
def test_every_kind_of_process_starts_pinned_without_env_sh(argv, pattern, ros_env, tmp_path):
    argv = [str(tmp_path / "bag") if arg == "BAG" else arg for arg in argv]
    environments = _pinned_within(argv, unpinned(ros_env), pattern, tmp_path)
    assert environments and all(pinning.is_pinned(env) for env in environments)


# --- the fingerprint -------------------------------------------------------------------------

def fingerprint(env: dict) -> dict:
    result = subprocess.run(["fxtsmc", "fingerprint", "--json"], env=env, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)["hashes"]


@pytest.fixture(scope="module")
def native_fingerprint():
    return fingerprint(dict(unpinned(os.environ), FXTSMC_ARITHMETIC="native"))


def test_pinned_the_fingerprint_is_the_committed_one_whatever_blas_kernel():
    # OpenBLAS's SSE3 kernels (Prescott) and Nehalem's run everywhere; forced, they change nothing,
    # because the loop's small products do not go through BLAS (fxtsmc_arithmetic.small_linalg).
    for core in (None, "Prescott", "Nehalem"):
        env = dict(os.environ) if core is None else dict(os.environ, OPENBLAS_CORETYPE=core)
        assert fingerprint(env) == FINGERPRINT, core


@pytest.mark.skipif(not HAS_X86_V3, reason="this CPU has no AVX2/FMA: its own kernels are the pinned ones")
def test_with_the_machines_own_kernels_the_fingerprint_differs(native_fingerprint):
    assert all(native_fingerprint[item] != FINGERPRINT[item] for item in FINGERPRINT)


@pytest.mark.skipif(not HAS_X86_V3, reason="this CPU has no AVX2/FMA: its own kernels are the pinned ones")
@pytest.mark.parametrize("half", [pinning.NUMPY_VARIABLE, pinning.TUNABLES_VARIABLE])
def test_each_half_of_the_pin_matters(half, native_fingerprint):
    env = dict(unpinned(os.environ), FXTSMC_ARITHMETIC="native")  # no re-exec: only `half` in force
    env[half] = pinning.pinned_environment({})[half]
    hashes = fingerprint(env)
    assert hashes["all"] not in (FINGERPRINT["all"], native_fingerprint["all"])


def test_the_docs_print_the_committed_fingerprint():
    text = DOC.read_text()
    for item, value in FINGERPRINT.items():
        assert f"| `{item}` | `{value}` |" in text, item
