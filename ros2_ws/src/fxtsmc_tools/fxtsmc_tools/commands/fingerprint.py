"""`fxtsmc fingerprint`: a hash of 1 s tapes of the suite's scenarios (fxtsmc_studies.fingerprint,
docs/portable_numbers.md): equal hashes on two machines, the same numbers bit for bit."""

from __future__ import annotations

import argparse
import json

from fxtsmc_arithmetic import pinning
from fxtsmc_arithmetic.numpy_internals import enabled_x86_levels
from fxtsmc_studies.fingerprint import fingerprint
from fxtsmc_tools.arguments import COMMANDS

HELP = COMMANDS["fingerprint"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fxtsmc fingerprint", description=HELP)
    parser.add_argument("--json", action="store_true")
    return parser


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    hashes = fingerprint()
    arithmetic, levels = pinning.state(), enabled_x86_levels()
    if args.json:
        print(json.dumps({"arithmetic": arithmetic, "numpy_x86_levels": levels, "hashes": hashes}))
        return 0
    print(f"arithmetic: {arithmetic}, numpy's kernels up to {levels[-1] if levels else 'its baseline'} "
          "(docs/portable_numbers.md)")
    for item, value in hashes.items():
        print(f"  {item:16s} {value}")
    return 0
