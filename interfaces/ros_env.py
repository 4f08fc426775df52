"""The ROS environment every process of the project runs in.

Discovery stays on this machine unless the user opens it (ROS_AUTOMATIC_DISCOVERY_RANGE set to
something else, or ROS_STATIC_PEERS); graphs that must not see each other get their own
ROS_DOMAIN_ID.
"""
from __future__ import annotations

import os
import random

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
    return env


# Domain ids whose Fast DDS ports stay clear of Linux's ephemeral range (ROS 2 docs).
VALID_DOMAIN_IDS = ((0, 101), (215, 232))


def check_domain_id(domain_id: int) -> int:
    """``domain_id`` if ROS 2 can use it on Linux, else ValueError saying what can."""
    if not any(lo <= domain_id <= hi for lo, hi in VALID_DOMAIN_IDS):
        raise ValueError(f"ROS domain id {domain_id} is outside 0-101 and 215-232 (the ids "
                         "whose ports stay clear of Linux's ephemeral range)")
    return domain_id


def private_domain_id(rng: random.Random | None = None) -> int:
    """A domain id for a graph of its own (random, so parallel runs rarely meet)."""
    rng = rng or random.SystemRandom()
    return rng.randint(*PRIVATE_DOMAIN_RANGE)
