"""Fast DDS's shared-memory transport, which rmw_fastrtps uses for LOCALHOST discovery whatever
FASTDDS_BUILTIN_TRANSPORTS says: what a killed process leaves in /dev/shm must neither keep the
next graph from coming up nor pile up."""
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


def _held_shm_locks(pid: int) -> set[str]:
    """The /dev/shm files the process holds a flock on (from /proc/locks, by inode)."""
    inodes = {int(fields[5].split(":")[2]) for fields in
              (line.split() for line in Path("/proc/locks").read_text().splitlines())
              if len(fields) > 5 and fields[1] == "FLOCK" and fields[4] == str(pid)}
    return {p.name for p in SHM_DIR.iterdir() if p.name.startswith("fastrtps_")
            and _inode(p) in inodes}


def _inode(path: Path) -> int | None:
    try:
        return path.stat().st_ino
    except OSError:
        return None


AGE_S = 1.0     # the clean-up's age limit here (its unit test checks the default's role)


def _participant(name: str, domain: int) -> subprocess.Popen:
    code = ("import sys, time, rclpy; from rclpy.node import Node; rclpy.init(); "
            "n = Node(sys.argv[1]); print('up', flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code, name], stdout=subprocess.PIPE,
                            text=True, env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
    assert proc.stdout.readline().strip() == "up"
    return proc


def _data_segment(pid: int) -> str:
    """The participant's own data segment: the one lock it holds that is not a port's."""
    (lock,) = [n for n in _held_shm_locks(pid) if not n.startswith("fastrtps_port")]
    return lock[:-len("_el")]


def test_a_killed_participants_segment_goes_and_a_live_ones_stays(ros_domain):
    """A participant holds a flock on its data segment's lock file for its life. One that was
    SIGKILLed with no peer about leaves its 0.5 MB segment behind (with a live peer on its
    domain, Fast DDS was seen to remove it): the clean-up removes it; a live participant's
    is kept."""
    from interfaces.ros_env import clear_dead_shm_ports

    killed = _participant("killed", ros_domain)
    segment = _data_segment(killed.pid)
    killed.kill()
    killed.wait()
    time.sleep(AGE_S + 0.5)                # older than a segment being made
    assert (SHM_DIR / segment).exists()    # left behind
    clear_dead_shm_ports(age_s=AGE_S)
    assert not (SHM_DIR / segment).exists() and not (SHM_DIR / (segment + "_el")).exists()
    alive = _participant("alive", ros_domain)
    try:
        segment = _data_segment(alive.pid)
        time.sleep(AGE_S + 0.5)
        clear_dead_shm_ports(age_s=AGE_S)
        assert (SHM_DIR / segment).exists() and (SHM_DIR / (segment + "_el")).exists()
    finally:
        alive.kill()
        alive.wait()
