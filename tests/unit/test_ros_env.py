"""The ROS environment's housekeeping: Fast DDS's dead shared-memory ports."""
from __future__ import annotations

import os
import time

from interfaces.ros_env import DEAD_PORT_AGE_S, clear_dead_shm_ports


def test_only_empty_port_segments_older_than_their_creation_are_removed(tmp_path):
    old = time.time() - 10 * DEAD_PORT_AGE_S
    files = {"fastrtps_port7411": (b"", old),             # dead: empty, long since made
             "fastrtps_port7413": (b"", time.time()),     # empty, just made: its creator is at it
             "fastrtps_port7415": (b"x" * 64, old),       # a whole port (Fast DDS's own to judge)
             "fastrtps_port7411_el": (b"", old),          # the port's lock file
             "fastrtps_0123456789abcdef": (b"", old),     # a participant's data segment
             "sem.fastrtps_port7411_mutex": (b"", old),
             "other": (b"", old)}
    for name, (data, mtime) in files.items():
        (tmp_path / name).write_bytes(data)
        os.utime(tmp_path / name, (mtime, mtime))
    assert clear_dead_shm_ports(tmp_path) == ["fastrtps_port7411"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(files) - {"fastrtps_port7411"})
    assert clear_dead_shm_ports(tmp_path / "missing") == []
