"""`fxtsmc design` on a seeded population of random arms (fxtsmc_robots.random_arms): the table of
docs/design.md, "A population of arms it was never shown".

    python benchmarks/design_population.py --seed 0 --count 50 [--runs 8] [--check-duration 10]
        [--folder DIR] [--json FILE] [--jobs 1]

Each arm is written as a URDF into --folder and designed as `fxtsmc design --urdf ARM
--repair-inertia --runs R --check-duration D` does (fxtsmc_studies.design_population, which
says what each row holds). Exit 1 if an arm within the load target did not pass its check.
"""

from __future__ import annotations

import argparse
import concurrent.futures
import json
import sys
import tempfile
from pathlib import Path


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--count", type=int, default=50)
    parser.add_argument("--runs", type=int, default=8, help="Monte-Carlo runs per arm")
    parser.add_argument("--check-duration", type=float, default=10.0,
                        help="s, of the scenario's run and of each Monte-Carlo run")
    parser.add_argument("--folder", type=Path, default=None, help="where the URDFs go (default: a temporary folder)")
    parser.add_argument("--json", type=Path, default=None, help="write the rows and the summary here")
    parser.add_argument("--jobs", type=int, default=1, help="arms designed in parallel processes")
    args = parser.parse_args(argv)
    from fxtsmc_robots.random_arms import write_population
    from fxtsmc_studies.design_population import arm_row, summary, table

    folder = args.folder or Path(tempfile.mkdtemp(prefix="fxtsmc_population_"))
    paths = [str(path) for _, path in write_population(folder, args.seed, args.count)]
    with concurrent.futures.ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(arm_row, path, args.runs, args.check_duration) for path in paths]
        for future in concurrent.futures.as_completed(futures):  # progress, one line an arm
            if future.exception() is None:
                print(f"{future.result()['arm']}: {future.result()['verdict'][:100]}", file=sys.stderr, flush=True)
        rows = [future.result() if future.exception() is None else  # a crash is a row, and fails the target
                {"arm": Path(path).stem, "verdict": f"crashed: {future.exception()!r}", "load_fraction": 0.0}
                for path, future in zip(paths, futures)]
    result = {"seed": args.seed, "count": args.count, "runs": args.runs, "check_duration_s": args.check_duration,
              "rows": rows, "summary": summary(rows)}
    if args.json:
        args.json.write_text(json.dumps(result, indent=1))
    print(f"seed {args.seed}, {args.count} arms, {args.runs} Monte-Carlo runs of {args.check_duration:g} s each; "
          f"URDFs in {folder}")
    print(table(rows))
    print(json.dumps(result["summary"]))
    return 0 if not result["summary"]["within_load_target_not_passed"] else 1


if __name__ == "__main__":
    sys.exit(main())
