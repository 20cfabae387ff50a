"""A ROS domain per test: processes started by tests keep DDS on this machine and get a domain of
their own, claimed with a file lock, so parallel test runs (and the workers of one run under
pytest-xdist) never hear each other.

Domains 0-101 map to UDP ports below Linux's ephemeral range (ROS 2's domain ID guide);
FXTSMC_TEST_DOMAINS=LO-HI sets another range (e.g. to leave room for a graph of your own), and
FXTSMC_TEST_DOMAIN_LOCKS another folder for the locks. Under pytest-xdist each worker draws from
its own share of the range (worker_share): the locks alone would keep the workers apart too, but
a worker could then hold every domain and leave none to the other.
"""

from __future__ import annotations

import itertools
import os
import tempfile
import time
from pathlib import Path

from fxtsmc_bringup.domains import LOCK_FOLDER as BRINGUP_LOCKS, MAX_PARTICIPANTS, lock_domain, participants_in_domain

_held_domains: list[tuple[int, int]] = []  # (domain, locked fd), held until this process exits
_domain_draws = itertools.count()
REUSE_WAIT_S = 60.0  # wall: bounds the wait for a domain of this process to empty (a failure only)


def configured_range() -> range:
    low, high = (int(x) for x in os.environ.get("FXTSMC_TEST_DOMAINS", "1-101").split("-"))
    return range(low, high + 1)


def worker_share(domains: range, worker: int, workers: int) -> range:
    """Worker `worker` of `workers`' contiguous share of `domains` (the shares are disjoint and
    cover the range; each has at least one domain)."""
    if not 0 <= worker < workers <= len(domains):
        raise RuntimeError(f"{workers} test workers cannot share the {len(domains)} ROS domains {domains.start}-"
                           f"{domains.stop - 1}: give FXTSMC_TEST_DOMAINS a wider range, or run fewer workers")
    bounds = [domains.start + len(domains) * k // workers for k in range(workers + 1)]
    return range(bounds[worker], bounds[worker + 1])


def domains_of_this_process() -> range:
    """This process's domains: the configured range, or this xdist worker's share of it."""
    domains = configured_range()
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # "gw0", "gw1", ... under pytest-xdist
    if worker.startswith("gw"):
        return worker_share(domains, int(worker[2:]), int(os.environ["PYTEST_XDIST_WORKER_COUNT"]))
    return domains


def no_bringup_holds(domain: int) -> bool:
    """No bring-up holds the domain on this host (fxtsmc_bringup.domains.hold_domain), this process
    included: a test that ran run_bringup in-process keeps its domain's lock until the process
    exits, and a later bring-up in that domain would be refused."""
    fd = lock_domain(domain, BRINGUP_LOCKS)  # flock: a second open file conflicts in the same process too
    if fd is None:
        return False
    os.close(fd)
    return True


def fresh_domain_id() -> int:
    """A ROS_DOMAIN_ID that no other test process on this machine uses and where no participant
    is left: each one is claimed by an exclusive lock on a file in the temp folder, held until
    this process exits, so that two test runs at once never hear each other (a domain shared by
    two runs mixes their graphs). When this process holds every free one, it reuses its own
    oldest in which no participant is left (a process of an earlier test still shutting down
    would be heard by the next test's graph: its states mixed into a lockstep run), waiting up to
    REUSE_WAIT_S for one."""
    domains = domains_of_this_process()
    start = int(os.environ.get("FXTSMC_TEST_DOMAIN_BASE", os.getpid())) + next(_domain_draws)
    locks = Path(os.environ.get("FXTSMC_TEST_DOMAIN_LOCKS", Path(tempfile.gettempdir()) / "fxtsmc-test-domains"))
    held = {domain for domain, _ in _held_domains}
    for k in range(len(domains)):
        domain = domains[(start + k) % len(domains)]
        if domain in held or not no_bringup_holds(domain) or _participants_left(domain):
            continue
        fd = lock_domain(domain, locks)
        if fd is not None:
            _held_domains.append((domain, fd))
            return domain
    deadline = time.monotonic() + REUSE_WAIT_S
    while True:
        mine = [entry for entry in _held_domains if entry[0] in domains and no_bringup_holds(entry[0])
                and not _participants_left(entry[0])]
        if mine:
            _held_domains.remove(mine[0])
            _held_domains.append(mine[0])
            return mine[0][0]
        if time.monotonic() > deadline:
            raise RuntimeError(f"every ROS domain in {domains} is held by other test runs, or still has "
                               f"participants {REUSE_WAIT_S:g} s after its test")
        time.sleep(0.1)


def _participants_left(domain: int) -> bool:
    return participants_in_domain(domain, MAX_PARTICIPANTS) > 0
