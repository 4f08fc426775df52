"""Whom a graph may talk to: this host only, on a private domain, unless asked."""
from __future__ import annotations

import os
from dataclasses import dataclass, field

from interfaces.config import ConfigError

DISCOVERY_RANGES = ("LOCALHOST", "SUBNET", "SYSTEM_DEFAULT", "OFF")
DISCOVERY_VARIABLES = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_STATIC_PEERS", "ROS_DOMAIN_ID")


@dataclass(frozen=True)
class Network:
    """The discovery policy of one run.

    discovery_range and peers become ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_STATIC_PEERS of
    every node (whatever the calling shell had); node_prefix runs a node under a command, e.g.
    {"plant": ["ip", "netns", "exec", "rig"]} for a plant in another network namespace.
    """
    discovery_range: str = "LOCALHOST"
    peers: tuple[str, ...] = ()
    node_prefix: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.discovery_range not in DISCOVERY_RANGES:
            raise ConfigError(f"discovery range {self.discovery_range!r} is not one of "
                              f"{', '.join(DISCOVERY_RANGES)}")

    def apply(self, env: dict) -> dict:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = self.discovery_range
        if self.peers:
            env["ROS_STATIC_PEERS"] = ";".join(self.peers)
        else:
            env.pop("ROS_STATIC_PEERS", None)
        return env


class discovery_environment:
    """os.environ's discovery variables set as in ``env`` while rclpy reads them (the
    launcher's own node joins the graph the way the nodes do)."""

    def __init__(self, env: dict) -> None:
        self.env, self.saved = env, {}

    def __enter__(self) -> None:
        self.saved = {k: os.environ.get(k) for k in DISCOVERY_VARIABLES}
        for k in DISCOVERY_VARIABLES:
            if k in self.env:
                os.environ[k] = self.env[k]
            else:
                os.environ.pop(k, None)

    def __exit__(self, *_) -> None:
        for k, v in self.saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
