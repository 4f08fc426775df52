"""QoS profiles as rosbag2 stores them (``offered_qos_profiles``: a YAML list, in a string in the
MCAP channel's metadata), both ways. Metadata version 9 (Jazzy) writes the policies by name
(rosbag2 jazzy ``src/rosbag2_storage/qos.cpp``); versions before 9 wrote rmw's numbers, which
are still read."""
from __future__ import annotations

import yaml

# rmw_qos_*_policy_e values, as bags before version 9 wrote them
POLICY = {"history": {"keep_last": 1, "keep_all": 2},
          "reliability": {"reliable": 1, "best_effort": 2},
          "durability": {"transient_local": 1, "volatile": 2}}
_INFINITE = {"sec": 9223372036, "nsec": 854775807}     # RMW_DURATION_INFINITE
PLAYBACK_MIN_DEPTH = 1000       # a replay keeps at least the graph's own history depth


class NoAliases(yaml.SafeDumper):
    """Plain YAML: every value written out, no anchors (rosbag2 writes none)."""

    def ignore_aliases(self, data) -> bool:
        return True


def qos_yaml(history: str, depth: int, reliability: str, durability: str) -> str:
    """offered_qos_profiles for one publisher with these policies (names as in POLICY)."""
    for kind, value in (("history", history), ("reliability", reliability),
                        ("durability", durability)):
        if value not in POLICY[kind]:
            raise ValueError(f"{kind} {value!r} is not one of {', '.join(POLICY[kind])}")
    profile = {"history": history, "depth": depth, "reliability": reliability,
               "durability": durability, "deadline": _INFINITE, "lifespan": _INFINITE,
               "liveliness": "automatic", "liveliness_lease_duration": _INFINITE,
               "avoid_ros_namespace_conventions": False}
    return yaml.dump([profile], Dumper=NoAliases, sort_keys=False)


def profile_yaml(qos) -> str:
    """offered_qos_profiles of an rclpy QoSProfile."""
    return qos_yaml(qos.history.name.lower(), qos.depth, qos.reliability.name.lower(),
                    qos.durability.name.lower())


def profile_from_yaml(text: str):
    """The rclpy QoSProfile to replay a topic with: its first offered profile (depth at least
    PLAYBACK_MIN_DEPTH); reliable keep-last where the text says nothing usable."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    name = {kind: {**{v: k for k, v in table.items()}, **{k: k for k in table}}
            for kind, table in POLICY.items()}          # by number (before v9) or by name
    try:
        first = (yaml.safe_load(text) or [])[0]
        history = name["history"][first["history"]]
        reliability = name["reliability"][first["reliability"]]
        durability = name["durability"][first["durability"]]
        depth = max(int(first["depth"]), PLAYBACK_MIN_DEPTH)
    except (yaml.YAMLError, IndexError, KeyError, TypeError, ValueError):
        return QoSProfile(depth=PLAYBACK_MIN_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    return QoSProfile(history=HistoryPolicy[history.upper()], depth=depth,
                      reliability=ReliabilityPolicy[reliability.upper()],
                      durability=DurabilityPolicy[durability.upper()])
