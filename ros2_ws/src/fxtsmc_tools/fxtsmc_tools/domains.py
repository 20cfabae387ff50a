"""`--domain auto`: a ROS_DOMAIN_ID that no participant on this host uses.

A DDS participant of domain d with participant id i listens on UDP port 7400 + 250 d + 10 + 2 i
(the RTPS well-known ports; Fast DDS picks i as the first whose port it can bind). A domain is
free when none of the first PROBED_PARTICIPANTS ports can be bound by anyone: binding one on
127.0.0.1 fails if any participant holds it, on the loopback or on every interface. Nothing is
sent. Two bring-ups choosing at once are kept apart by an exclusive lock on a file per domain,
held until the process exits. (The test suite claims its domains with locks of its own, held
until its process exits, so they would starve this choice; a domain a test graph uses holds
its ports.)
"""

from __future__ import annotations

import errno
import fcntl
import os
import socket
import tempfile
from pathlib import Path

PORT_BASE, DOMAIN_GAIN, UNICAST_OFFSET, PARTICIPANT_GAIN = 7400, 250, 10, 2  # RTPS 2.2 §9.6.1.1
AUTO_DOMAINS = range(1, 102)  # ports below Linux's ephemeral range (ROS 2's domain ID guide)
PROBED_PARTICIPANTS = 4  # ids probed to call a domain free
MAX_PARTICIPANTS = 32  # ids probed to count participants (the profile's maxInitialPeersRange)
LOCK_FOLDER = Path(tempfile.gettempdir()) / "fxtsmc-domains"

_held_locks: list[int] = []  # open lock files: a domain is ours while this process lives


def participant_port(domain_id: int, participant_id: int) -> int:
    return PORT_BASE + DOMAIN_GAIN * domain_id + UNICAST_OFFSET + PARTICIPANT_GAIN * participant_id


def participants_in_domain(domain_id: int, probed: int = PROBED_PARTICIPANTS) -> int:
    """How many of the first `probed` participant ids of the domain are held on this host."""
    held = 0
    for participant_id in range(probed):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
            try:
                probe.bind(("127.0.0.1", participant_port(domain_id, participant_id)))
            except OSError as error:
                if error.errno != errno.EADDRINUSE:
                    raise
                held += 1
    return held


def domain_in_use(domain_id: int) -> bool:
    return participants_in_domain(domain_id) > 0


def lock_domain(domain_id: int, folder: Path = LOCK_FOLDER) -> int | None:
    """An exclusive lock on the domain's file in `folder` (its open descriptor: the domain is
    ours while it stays open), or None when another process holds it."""
    folder.mkdir(exist_ok=True)
    fd = os.open(folder / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    return fd


def claim_free_domain(domains: range = AUTO_DOMAINS) -> int:
    """The first domain no participant uses and no other fxtsmc process has claimed; claimed
    for this process. RuntimeError when there is none."""
    for domain_id in domains:
        fd = lock_domain(domain_id)
        if fd is None:
            continue
        if domain_in_use(domain_id):
            os.close(fd)
            continue
        _held_locks.append(fd)
        return domain_id
    raise RuntimeError(f"no free ROS domain in {domains.start}-{domains.stop - 1}")
