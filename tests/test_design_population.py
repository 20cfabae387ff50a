"""`fxtsmc design` on a few arms of the seeded population (fxtsmc_robots.random_arms, seed 0), briefly
(one Monte-Carlo run, 3 s each): a design that passes its check settles within its stated tolerance
and is saturated at most 1 % of the time after 0.1 s; one that is refused names the joint, the bound
and the numbers. The whole population is benchmarks/design_population.py (docs/design.md)."""

import re

import pytest

from fxtsmc_robots.random_arms import random_arm
from fxtsmc_studies.design_population import LOAD_TARGET, arm_row, summary, table

ARMS = (11, 25, 40)  # two 2-joint arms (one with a rejected tensor, repaired) and a 3-joint one


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    folder = tmp_path_factory.mktemp("population")
    found = []
    for index in ARMS:
        arm = random_arm(0, index)
        path = folder / f"{arm.name}.urdf"
        path.write_text(arm.urdf)
        found.append(arm_row(str(path), runs=1, check_duration=3.0))
    return found


def test_every_arm_passes_its_check_or_says_why_not(rows):
    for row in rows:
        verdict = row["verdict"]
        if verdict == "checked":
            assert row["settling_time_s"] is not None and row["mc_settled"] == "1/1"
            assert row["saturated_fraction"] <= 0.01 and row["mc_saturated_fraction"] <= 0.01
            assert row["tolerance_rad"] >= 1e-3
        else:
            assert re.match(r"(refused|FAILED its check): .*joint\d", verdict), verdict
    assert any(row["verdict"] == "checked" for row in rows)
    assert any(row["repairs"] for row in rows)  # arm 11's rejected tensor, repaired


def test_the_summary_counts_the_target(rows):
    counted = summary(rows)
    assert counted["arms"] == len(ARMS) == counted["passed"] + counted["failed_check"] + counted["refused"]
    assert set(counted["within_load_target_not_passed"]) == {
        row["arm"] for row in rows if row["load_fraction"] <= LOAD_TARGET and row["verdict"] != "checked"}
    assert table(rows).count("\n") == len(ARMS) + 1
