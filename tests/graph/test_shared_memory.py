"""Fast DDS's shared-memory transport, which rmw_fastrtps uses for LOCALHOST discovery whatever
FASTDDS_BUILTIN_TRANSPORTS says: what a killed process leaves in /dev/shm must not keep the
next graph from coming up."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from interfaces.ros_env import DEAD_PORT_AGE_S, SHM_DIR


def test_a_dead_empty_port_does_not_keep_a_node_from_coming_up(ros_domain):
    """A process killed between creating a port's segment and sizing it leaves it empty; a
    participant that later takes that port (the first one on this domain takes these two)
    waits for the segment to be sized, forever, unless it is removed first."""
    ports = [SHM_DIR / f"fastrtps_port{7400 + 250 * ros_domain + 10 + k}" for k in (0, 1)]
    old = time.time() - 10 * DEAD_PORT_AGE_S
    for port in ports:           # this domain is ours alone: whatever is there is dead
        port.write_bytes(b"")
        os.utime(port, (old, old))
    furuta = str(Path(sys.executable).parent / "furuta")
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_domain))
    done = subprocess.run([furuta, "check"], env=env, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and "a message crossed Fast DDS" in done.stdout, done.stdout
    assert all(not p.exists() or p.stat().st_size > 0 for p in ports)
