"""The ROS environment every process of the project runs in.

Discovery stays on this machine unless the user opens it (ROS_AUTOMATIC_DISCOVERY_RANGE set to
something else, or ROS_STATIC_PEERS); graphs that must not see each other get their own
ROS_DOMAIN_ID.
"""
from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

DEFAULT_RMW = "rmw_fastrtps_cpp"
# With LOCALHOST discovery Fast DDS maps a domain to ports 7400 + 250·id: ids 1..101 are safe.
PRIVATE_DOMAIN_RANGE = (1, 101)


def configure_environment(env: dict | None = None) -> dict:
    """Set the defaults (localhost discovery, Fast DDS) in ``env`` (os.environ by default)."""
    env = os.environ if env is None else env
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("RMW_IMPLEMENTATION", DEFAULT_RMW)
    # the nodes' matrices are 4x4: a BLAS thread pool per process only adds threads
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    # Fast DDS's built-in transports: UDP only, for a wider discovery range (the cross-host
    # runs). With LOCALHOST, rmw_fastrtps sets its own transports, shared memory and UDP, and
    # this has no effect: there a killed process's leftovers in /dev/shm are dealt with by
    # clear_dead_shm_ports.
    env.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    return env


SHM_DIR = Path("/dev/shm")
DEAD_PORT_AGE_S = 5.0     # a live creator sizes a port segment within microseconds of making it
_PORT, _LOCK = "fastrtps_port", "_el"


def clear_dead_shm_ports(shm_dir: Path = SHM_DIR, age_s: float = DEAD_PORT_AGE_S) -> list[str]:
    """Remove what dead Fast DDS participants left in shared memory; the names removed.

    * An empty port segment (``fastrtps_port<N>``) older than ``age_s``: what a process leaves
      that was killed between creating a port's segment and sizing it (the graph kills nodes
      on purpose: fault runs, the launcher's last resort). The next participant to use that
      port (one per domain and participant index) waits for its creator to finish, forever:
      it never comes up. Fast DDS reclaims a dead owner's port that is whole, not an empty one.
    * A participant's data segment (``fastrtps_<id>``, 0.5 MB) whose lock file
      (``fastrtps_<id>_el``, older than ``age_s``) no process holds: its owner, which holds a
      flock on it for its life, is dead (a SIGKILLed one never removes them; unless a live
      participant of its domain reclaims them, they stay and fill /dev/shm).

    Files this user may not remove are left."""
    import fcntl
    import time

    removed = []
    now = time.time()
    try:
        entries = list(os.scandir(shm_dir))
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        if not name.startswith("fastrtps_"):
            continue
        try:
            if name.startswith(_PORT) and name[len(_PORT):].isdigit():
                info = entry.stat()
                if info.st_size == 0 and now - info.st_mtime > age_s:
                    os.unlink(entry.path)
                    removed.append(name)
            elif name.endswith(_LOCK) and not name.startswith(_PORT) \
                    and now - entry.stat().st_mtime > age_s:
                fd = os.open(entry.path, os.O_RDWR)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)    # held: its owner lives
                    segment = entry.path[:-len(_LOCK)]
                    for path in (segment, entry.path):
                        try:
                            os.unlink(path)
                            removed.append(os.path.basename(path))
                        except FileNotFoundError:
                            pass
                finally:
                    os.close(fd)
        except OSError:          # held by its owner, gone meanwhile, or not ours to remove
            continue
    return removed


# Domain ids whose Fast DDS ports stay clear of Linux's ephemeral range (ROS 2 docs).
VALID_DOMAIN_IDS = ((0, 101), (215, 232))


def check_domain_id(domain_id: int) -> int:
    """``domain_id`` if ROS 2 can use it on Linux, else ValueError saying what can."""
    if not any(lo <= domain_id <= hi for lo, hi in VALID_DOMAIN_IDS):
        raise ValueError(f"ROS domain id {domain_id} is outside 0-101 and 215-232 (the ids "
                         "whose ports stay clear of Linux's ephemeral range)")
    return domain_id


CLAIMS_DIR = Path(tempfile.gettempdir()) / "furuta_domains"


class DomainClaim:
    """A private domain id claimed on this machine: an exclusive lock on a file named by it, so
    two graphs started by different processes (two runs, a test and the run it starts, another
    user's study) never pick the same id. Held until ``release`` or the process's exit."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id, self._fd = domain_id, fd

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None


def claim_private_domain(rng: random.Random | None = None) -> DomainClaim:
    """A domain id of the private range that no other process on this machine has claimed
    (random among the free ones); RuntimeError if every one is taken."""
    rng = rng or random.SystemRandom()
    CLAIMS_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(range(PRIVATE_DOMAIN_RANGE[0], PRIVATE_DOMAIN_RANGE[1] + 1))
    rng.shuffle(ids)
    for domain_id in ids:
        fd = os.open(CLAIMS_DIR / f"{domain_id}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return DomainClaim(domain_id, fd)
    raise RuntimeError(f"every private ROS domain id ({PRIVATE_DOMAIN_RANGE[0]}-"
                       f"{PRIVATE_DOMAIN_RANGE[1]}) is claimed by a graph on this machine")


_HELD: list[DomainClaim] = []


def private_domain_id(rng: random.Random | None = None) -> int:
    """A domain id for a graph of its own, claimed on this machine until the process exits
    (claim_private_domain; use it directly to release one sooner)."""
    claim = claim_private_domain(rng)
    _HELD.append(claim)
    return claim.domain_id


KILL_AT_ENV = "FURUTA_FAULT_KILL_AT_S"   # a fault: the node SIGKILLs itself once /clock reaches
#                                        this (simulated s; interfaces.ros.node.arm_self_kill)
