"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``: a YAML list in a string), both
ways, from one table of rmw's policy numbers."""
from __future__ import annotations

import yaml

# rmw_qos_*_policy_e values as rosbag2 writes them
POLICY = {"history": {"keep_last": 1, "keep_all": 2},
          "reliability": {"reliable": 1, "best_effort": 2},
          "durability": {"transient_local": 1, "volatile": 2}}
_INFINITE = {"sec": 2147483647, "nsec": 4294967295}
PLAYBACK_MIN_DEPTH = 1000       # a replay keeps at least the graph's own history depth


class _NoAliases(yaml.SafeDumper):
    """Plain YAML: every value written out, no anchors (rosbag2 writes none)."""

    def ignore_aliases(self, data) -> bool:
        return True


def qos_yaml(history: str, depth: int, reliability: str, durability: str) -> str:
    """offered_qos_profiles for one publisher with these policies (names as in POLICY)."""
    profile = {"history": POLICY["history"][history], "depth": depth,
               "reliability": POLICY["reliability"][reliability],
               "durability": POLICY["durability"][durability],
               "deadline": _INFINITE, "lifespan": _INFINITE, "liveliness": 1,
               "liveliness_lease_duration": _INFINITE, "avoid_ros_namespace_conventions": False}
    return yaml.dump([profile], Dumper=_NoAliases, sort_keys=False)


def profile_yaml(qos) -> str:
    """offered_qos_profiles of an rclpy QoSProfile."""
    return qos_yaml(qos.history.name.lower(), qos.depth, qos.reliability.name.lower(),
                    qos.durability.name.lower())


def profile_from_yaml(text: str):
    """The rclpy QoSProfile to replay a topic with: its first offered profile (depth at least
    PLAYBACK_MIN_DEPTH); reliable keep-last where the text says nothing usable."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    number = {kind: {v: k for k, v in table.items()} for kind, table in POLICY.items()}
    try:
        first = (yaml.safe_load(text) or [])[0]
        history = number["history"][first["history"]]
        reliability = number["reliability"][first["reliability"]]
        durability = number["durability"][first["durability"]]
        depth = max(int(first["depth"]), PLAYBACK_MIN_DEPTH)
    except (yaml.YAMLError, IndexError, KeyError, TypeError, ValueError):
        return QoSProfile(depth=PLAYBACK_MIN_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(history=HistoryPolicy[history.upper()], depth=depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy[durability.upper()])
