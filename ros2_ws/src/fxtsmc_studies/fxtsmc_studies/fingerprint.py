"""`fxtsmc fingerprint`: a short hash of the suite's arithmetic, to compare machines.

The 1 s tapes (control 1 kHz, physics 10 kHz, the paper's law sampled explicitly, its most
sensitive form) of paper68, paper69, iiwa7, one robot from its URDF (iiwa7's URDF through
`--urdf`, with its scenario rule and config/iiwa7.yaml), and draws 0 and 101 of the README's
Monte-Carlo (`fxtsmc sweep --scenario paper68 --monte-carlo 200 --seed 0 --initial-error-deg
100`), each hashed over its floats (q, q̇, τ, s, k, q_d, τ_p). Equal hashes: the machines compute
the same numbers, bit for bit. With the pinned arithmetic (fxtsmc_arithmetic.pinning) every
x86-64 machine gives the hashes that tests/test_portable_numbers.py holds; with
FXTSMC_ARITHMETIC=native each CPU level gives its own (docs/portable_numbers.md).
"""

from __future__ import annotations

import hashlib

import numpy as np

from fxtsmc_robots.robots import get_robot
from fxtsmc_sim.robot_source import scenario_of
from fxtsmc_studies import sweep
from fxtsmc_studies.closed_loop import run_closed_loop

DURATION_S = 1.0
CONTROL_RATE_HZ, PHYSICS_RATE_HZ = 1000.0, 10_000.0
BUILT_IN = ("paper68", "paper69", "iiwa7")
URDF_ITEM = "urdf:iiwa7"  # iiwa7's URDF and params file, through the URDF route
MONTE_CARLO = {"seed": 0, "runs": 200, "initial_error_deg": 100.0, "draws": (0, 101)}
ITEMS = (*BUILT_IN, URDF_ITEM, *(f"monte_carlo:{draw}" for draw in MONTE_CARLO["draws"]))
HASH_DIGITS = 16  # hex digits kept of each SHA-256


def tape_hash(tape) -> str:
    """The first HASH_DIGITS hex digits of the SHA-256 of a tape's floats, signal by signal."""
    digest = hashlib.sha256()
    for signal in (tape.q, tape.q_dot, tape.tau, tape.s, tape.k, tape.q_d, tape.tau_p):
        digest.update(np.ascontiguousarray(signal, dtype=np.float64).tobytes())
    return digest.hexdigest()[:HASH_DIGITS]


def item_tape(item: str):
    """The 1 s tape of one of ITEMS."""
    if item.startswith("monte_carlo:"):
        draw = int(item.partition(":")[2])
        specs = sweep.build_sweep(scenario_of("paper68"), monte_carlo=MONTE_CARLO["runs"], seed=MONTE_CARLO["seed"],
                                  initial_error_deg=MONTE_CARLO["initial_error_deg"])
        settings = sweep.SweepSettings(scenario="paper68", control_rate_hz=CONTROL_RATE_HZ,
                                       physics_rate_hz=PHYSICS_RATE_HZ, duration_s=DURATION_S)
        return sweep.spec_tape(settings, specs[draw])
    if item == URDF_ITEM:
        iiwa7 = get_robot("iiwa7")
        scenario = scenario_of(urdf=iiwa7.urdf_path, params_file=iiwa7.params_file)
    elif item in BUILT_IN:
        scenario = scenario_of(item)
    else:
        raise KeyError(f"unknown fingerprint item {item!r}; known: {', '.join(ITEMS)}")
    return run_closed_loop(scenario=scenario, control_rate_hz=CONTROL_RATE_HZ, physics_rate_hz=PHYSICS_RATE_HZ,
                           duration_s=DURATION_S)


def fingerprint(items=ITEMS) -> dict[str, str]:
    """{item: tape_hash} for `items`, and "all": the hash of those hashes in order."""
    hashes = {item: tape_hash(item_tape(item)) for item in items}
    hashes["all"] = hashlib.sha256(" ".join(hashes.values()).encode()).hexdigest()[:HASH_DIGITS]
    return hashes
