"""The ROS environment's housekeeping: what dead Fast DDS participants leave in shared memory."""
from __future__ import annotations

import fcntl
import os
import time

from interfaces.ros_env import DEAD_PORT_AGE_S, clear_dead_shm_ports


def test_only_what_no_live_participant_can_use_is_removed(tmp_path):
    old, new = time.time() - 10 * DEAD_PORT_AGE_S, time.time()
    files = {"fastrtps_port7411": old,              # dead: empty, long since made
             "fastrtps_port7413": new,              # empty, just made: its creator is at it
             "fastrtps_port7415": old,              # a whole port (Fast DDS's own to judge)
             "fastrtps_port7415_el": old,           # the port's lock file
             "sem.fastrtps_port7415_mutex": old,
             "fastrtps_00000000000000aa": old,      # a data segment whose owner is dead
             "fastrtps_00000000000000aa_el": old,
             "fastrtps_00000000000000bb": old,      # ... whose owner holds its lock
             "fastrtps_00000000000000bb_el": old,
             "fastrtps_00000000000000cc": new,      # ... just made, its lock not yet taken
             "fastrtps_00000000000000cc_el": new,
             "fastrtps_00000000000000dd": old,      # a segment without a lock file
             "other": old}
    for name, mtime in files.items():
        (tmp_path / name).write_bytes(b"x" * 64 if name == "fastrtps_port7415" else b"")
        os.utime(tmp_path / name, (mtime, mtime))
    owner = os.open(tmp_path / "fastrtps_00000000000000bb_el", os.O_RDWR)
    fcntl.flock(owner, fcntl.LOCK_EX | fcntl.LOCK_NB)     # as a live participant holds it
    try:
        removed = clear_dead_shm_ports(tmp_path)
    finally:
        os.close(owner)
    gone = {"fastrtps_port7411", "fastrtps_00000000000000aa", "fastrtps_00000000000000aa_el"}
    assert sorted(removed) == sorted(gone)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(set(files) - gone)
    assert clear_dead_shm_ports(tmp_path / "missing") == []
