"""Helpers for tests that drive a ROS graph through an rclpy executor."""
from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Callable, Iterable

from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from interfaces.ros import contract as c
from interfaces.units import ns_from_stamp
from sim_node.ros.plant_node import PlantNode


class Collector(Node):
    """Subscribes to the given topics and keeps every message (raw bytes too)."""

    def __init__(self, context, topics: Iterable[c.Topic], name: str = "collector") -> None:
        super().__init__(name, context=context)
        self.topics = list(topics)
        self.messages: dict[str, list] = defaultdict(list)
        self.raw: dict[str, list[bytes]] = defaultdict(list)
        self.subs = []
        for topic in self.topics:
            self.subs.append(self.create_subscription(
                topic.type, topic.name, lambda m, n=topic.name: self.messages[n].append(m),
                topic.qos))
            self.subs.append(self.create_subscription(
                topic.type, topic.name, lambda m, n=topic.name: self.raw[n].append(m),
                topic.qos, raw=True))

    def all_matched(self) -> bool:
        return all(s.get_publisher_count() > 0 for s in self.subs)

    def stamps_s(self, topic: c.Topic) -> list[float]:
        return [ns_from_stamp(m.header.stamp) / 1e9 for m in self.messages[topic.name]]


def spin_until(executor, predicate: Callable[[], bool], timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def drain(executor, collector: Collector | Callable[[], int], quiet_spins: int = 3) -> None:
    """Take what is still queued for ``collector`` (or for whatever readers ``count`` counts
    the messages of): spin until ``quiet_spins`` waits in a row (50 ms each) bring no message,
    however slowly a loaded machine runs them (a fixed wall-clock wait can end before the
    executor has taken what had arrived). Call it once the writers are done: their samples are
    in the reader's queue (acknowledged) by then."""
    count = collector if callable(collector) else \
        (lambda: sum(len(v) for v in collector.messages.values()))
    quiet, seen = 0, -1
    while quiet < quiet_spins:
        executor.spin_once(timeout_sec=0.05)
        now = count()
        quiet, seen = (quiet + 1, seen) if now == seen else (0, now)


def peers_matched(nodes: Iterable[Node]) -> bool:
    """Every reader of ``nodes`` has its writer and every command writer its reader: before
    that, a sample or a command of t = 0 could be missed."""
    command = c.absolute_name(c.COMMAND)
    for node in nodes:
        if not all(s.get_publisher_count() > 0 for s in node.subscriptions):
            return False
        if not all(p.get_subscription_count() > 0 for p in node.publishers
                   if p.topic_name == command):
            return False
    return True


def make_plant(context, **overrides) -> PlantNode:
    params = [Parameter(k, value=v) for k, v in {"autostart": False, **overrides}.items()]
    return PlantNode(context=context, parameter_overrides=params)


def start_plant(executor, node: Node, timeout_s: float = 10.0) -> None:
    """Call plant/start from ``node`` once the service is there."""
    client = node.create_client(Trigger, c.START_SERVICE)
    assert client.wait_for_service(timeout_sec=timeout_s), "plant/start did not appear"
    future = client.call_async(Trigger.Request())
    assert spin_until(executor, future.done, timeout_s)
    assert future.result().success


def run_plant(context, collector_topics, duration_s: float, *, setup=None, timeout_s=60.0,
              **overrides):
    """Run a lockstep plant for duration_s with a collector; returns (plant, collector)."""
    plant = make_plant(context, duration_s=duration_s, **overrides)
    collector = Collector(context, collector_topics)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(plant)
    executor.add_node(collector)
    extra = setup(executor) if setup else []
    assert spin_until(executor, collector.all_matched, 10.0), "collector never matched"
    assert spin_until(executor, lambda: peers_matched(extra), 10.0), "peers unmatched"
    start_plant(executor, collector)
    assert spin_until(executor, lambda: plant.finished, timeout_s), "plant did not finish"
    drain(executor, collector)
    executor.shutdown()
    for node in extra:
        node.destroy_node()
    return plant, collector
