"""A graph across hosts: the plant in one network namespace, the rest in another, joined by a
veth pair (addresses only inside the two namespaces), Fast DDS over UDP with localhost discovery
and static peers, as on two real computers."""
from __future__ import annotations

import json
import os
import subprocess

import pytest

from support.runs import FURUTA, HANGING, scenario_file

RIG, CONTROL = "10.213.0.1", "10.213.0.2"


def _ip(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True)


@pytest.fixture
def two_hosts():
    """(rig namespace, control namespace); removed afterwards."""
    tag = f"fz{os.getpid() % 100000}"
    rig, control = f"{tag}r", f"{tag}c"
    if _ip("netns", "add", rig).returncode != 0:
        pytest.skip("network namespaces are not permitted here (ip netns add failed)")
    try:
        assert _ip("netns", "add", control).returncode == 0
        steps = [("link", "add", f"{tag}a", "type", "veth", "peer", "name", f"{tag}b"),
                 ("link", "set", f"{tag}a", "netns", rig),
                 ("link", "set", f"{tag}b", "netns", control),
                 ("-n", rig, "addr", "add", f"{RIG}/24", "dev", f"{tag}a"),
                 ("-n", control, "addr", "add", f"{CONTROL}/24", "dev", f"{tag}b"),
                 ("-n", rig, "link", "set", f"{tag}a", "up"),
                 ("-n", control, "link", "set", f"{tag}b", "up"),
                 ("-n", rig, "link", "set", "lo", "up"),
                 ("-n", control, "link", "set", "lo", "up")]
        for step in steps:
            result = _ip(*step)
            assert result.returncode == 0, (step, result.stderr)
        yield rig, control, f"{tag}b"
    finally:
        _ip("netns", "del", rig)
        _ip("netns", "del", control)


def _rx_bytes(namespace: str, device: str) -> int:
    out = subprocess.run(["ip", "netns", "exec", namespace, "cat",
                          f"/sys/class/net/{device}/statistics/rx_bytes"],
                         capture_output=True, text=True, check=True)
    return int(out.stdout)


def test_plant_on_one_host_controllers_on_another_swing_up_and_balance(tmp_path, two_hosts):
    rig, control, device = two_hosts
    scenario = scenario_file(tmp_path, "two_hosts", duration_s=6.0, initial_state=HANGING)
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", ROS_DOMAIN_ID="7")
    result = subprocess.run(
        ["ip", "netns", "exec", control, FURUTA, "run", scenario, "--out", str(tmp_path / "run"),
         "--peers", f"{RIG},{CONTROL}", "--node-prefix", f"plant=ip netns exec {rig}"],
        capture_output=True, text=True, timeout=600, env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    crossed = _rx_bytes(control, device)
    print(f"\ntwo hosts: swing-up {m['swing_up_time_s']} s, recovered {m['recovered']}, "
          f"latency p99 {m['sensor_to_command_latency_ms_p99']} ms, {crossed / 1e6:.1f} MB "
          "received over the veth")
    assert m["swing_up_time_s"] is not None and m["swing_up_time_s"] < 3.0
    assert m["recovered"] and m["safe_actions"] == 0
    assert crossed > 1_000_000          # the plant's traffic really crossed the link
