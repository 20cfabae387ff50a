"""One graph per ROS domain on this host, and `--domain auto`: a ROS_DOMAIN_ID no participant uses.

Every bring-up holds its domain's lock (`hold_domain`) before it starts anything: an exclusive lock
on a file per domain, held until its process exits (the kernel drops it, also on a crash), with
the holder's PID and command line in the file. A second bring-up of the same domain on this host
meets the lock and refuses, naming the first, before it creates a process or a participant; so of
two started together exactly one runs. (Before, each listened for the other's node: both could see
both, and both refused.) A graph started otherwise (`ros2 launch`, `ros2 run`) is found by the
bring-up's discovery check.

`--domain auto`:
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
import time
from pathlib import Path

PORT_BASE, DOMAIN_GAIN, UNICAST_OFFSET, PARTICIPANT_GAIN = 7400, 250, 10, 2  # RTPS 2.2 §9.6.1.1
AUTO_DOMAINS = range(1, 102)  # ports below Linux's ephemeral range (ROS 2's domain ID guide)
PROBED_PARTICIPANTS = 4  # ids probed to call a domain free
MAX_PARTICIPANTS = 32  # ids probed to count participants (the profile's maxInitialPeersRange)
LOCK_FOLDER = Path(tempfile.gettempdir()) / "fxtsmc-domains"

_held_locks: dict[int, int] = {}  # domain -> open lock file: a domain is ours while this process lives
HOLDER_LINE_CHARS = 160  # of the holder's command line kept in the lock file
HOLDER_WAIT_S = 2.0  # how long a refused bring-up waits for the holder's line in the lock file


class DomainTaken(RuntimeError):
    """Another bring-up on this host holds the domain; the message names it."""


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
        _held_locks[domain_id] = fd
        _write_holder(fd)
        return domain_id
    raise RuntimeError(f"no free ROS domain in {domains.start}-{domains.stop - 1}")


def _write_holder(fd: int) -> None:
    """This process's PID and command line into its lock file."""
    command = " ".join(Path("/proc/self/cmdline").read_bytes().decode(errors="replace").split("\0")).split()
    line = f"PID {os.getpid()}: {' '.join(command)}"[:HOLDER_LINE_CHARS]  # one line, however it was started
    os.ftruncate(fd, 0)
    os.pwrite(fd, line.encode(), 0)


def holder_of(domain_id: int, folder: Path = LOCK_FOLDER) -> str:
    """Who holds the domain's lock, as its file says, waiting a moment for a holder just starting:
    until it has written its line, the file is empty or still names the holder before it, which
    has exited (the kernel dropped its lock), and that line is not taken for the holder's."""
    deadline = time.monotonic() + HOLDER_WAIT_S
    while True:
        try:
            text = (folder / f"{domain_id}.lock").read_text().strip()
        except OSError:
            text = ""
        if (text and _names_a_live_process(text)) or time.monotonic() > deadline:
            return text if text and _names_a_live_process(text) else "a process that has not said who it is yet"
        time.sleep(0.01)


def _names_a_live_process(line: str) -> bool:
    """Whether a holder's line ("PID n: command") names a process that exists."""
    try:
        pid = int(line.split(":", 1)[0].removeprefix("PID "))
        os.kill(pid, 0)
    except (ValueError, ProcessLookupError):
        return False
    except PermissionError:  # another user's process: it exists
        return True
    return True


def hold_domain(domain_id: int, folder: Path = LOCK_FOLDER) -> None:
    """Make this process the graph of `domain_id` on this host until it exits (a domain it already
    holds, e.g. from claim_free_domain, is kept). DomainTaken naming the holder otherwise."""
    if domain_id in _held_locks:
        return
    fd = lock_domain(domain_id, folder)
    if fd is None:
        raise DomainTaken(f"ROS_DOMAIN_ID {domain_id} has another graph: the bring-up of {holder_of(domain_id, folder)}; "
                          "stop it, or run in a domain of its own (--domain auto)")
    _held_locks[domain_id] = fd
    _write_holder(fd)
