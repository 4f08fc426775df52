"""The player: publishes a bag's messages, as recorded (the same bytes), on the recorded timing.

Message i is published at  wall_start + (t_i − t_0) / rate  (t = the bag's log time). With
``clock`` it also publishes /clock from the bag's time before each new time stamp, so nodes
with use_sim_time follow the replay (the bag's own /clock is then not replayed).
"""
from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from interfaces.ros import contract as c
from interfaces.ros.node import stamp_msg
from ros_ws.bag.qos import profile_from_yaml
from ros_ws.bag.reader import BagMessage, BagReader
from ros_ws.bag.writer import BagError


@dataclass
class PlaybackStats:
    published: dict[str, int] = field(default_factory=dict)
    lateness_s: list[float] = field(default_factory=list)   # actual − scheduled publish time


class PlayerNode(Node):
    def __init__(self, messages: list[BagMessage], topics: dict, *, rate: float = 1.0,
                 publish_clock: bool = False, **kwargs) -> None:
        super().__init__("player", **kwargs)
        if rate <= 0.0:
            raise BagError(f"replay rate must be positive, got {rate}")
        self.rate = rate
        self.publish_clock = publish_clock
        skip = {c.CLOCK.name} if publish_clock else set()
        # in log-time order; within one time /clock last, as the plant publishes it (the
        # sort is stable: other messages of one log time keep their recorded order)
        self.messages = sorted((m for m in messages if m.topic not in skip),
                               key=lambda m: (m.log_time_ns, m.topic == c.CLOCK.name))
        self.publishers_by_topic = {}
        self.unplayable: dict[str, str] = {}    # topic -> type not installed (e.g. tf2_msgs)
        for name, info in topics.items():
            if name in skip:
                continue
            try:
                kind = c.message_class(info.type_name)
            except ValueError:
                self.unplayable[name] = info.type_name
                continue
            self.publishers_by_topic[name] = self.create_publisher(
                kind, name, profile_from_yaml(info.qos))
        self.messages = [m for m in self.messages if m.topic not in self.unplayable]
        self.clock_pub = (self.create_publisher(Clock, c.CLOCK.name, c.CLOCK.qos)
                          if publish_clock else None)
        self.stats = PlaybackStats({name: 0 for name in self.publishers_by_topic})

    def wait_for_subscribers(self, count: int, timeout_s: float, settle_s: float = 2.0) -> bool:
        """Until every topic has ``count`` subscribers, then ``settle_s`` more: a writer sees
        its reader before the reader has finished matching it, and the first message would
        be lost."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(p.get_subscription_count() >= count for p in self.publishers_by_topic.values()):
                time.sleep(settle_s)
                return True
            time.sleep(0.02)
        return False

    def play(self, should_stop=lambda: False) -> PlaybackStats:
        if not self.messages:
            return self.stats
        t0 = self.messages[0].log_time_ns
        start = time.monotonic()
        last_clock = None
        for msg in self.messages:
            due = start + (msg.log_time_ns - t0) / 1e9 / self.rate
            while True:
                now = time.monotonic()
                if now >= due or should_stop():
                    break
                time.sleep(min(due - now, 0.01) if due - now > 0.002 else 0.0)
            if should_stop():
                break
            if self.clock_pub is not None and msg.log_time_ns != last_clock:
                ns = msg.log_time_ns
                self.clock_pub.publish(Clock(clock=stamp_msg(ns)))
                last_clock = ns
            self.publishers_by_topic[msg.topic].publish(msg.data)
            self.stats.lateness_s.append(time.monotonic() - due)
            self.stats.published[msg.topic] += 1
        self.flush()
        return self.stats

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until every reliable reader acknowledged what was sent: destroying a writer
        drops samples still in flight."""
        from rclpy.duration import Duration

        ok = True
        for pub in self.publishers_by_topic.values():
            ok = pub.wait_for_all_acked(Duration(seconds=timeout_s)) and ok
        return ok


def replay(bag: str, *, rate: float = 1.0, topics: list[str] | None = None, loop: bool = False,
           clock: bool = False, wait_for_subscribers: int = 0, context=None) -> int:
    """Play a bag once (or in a loop until interrupted); 0 when all went out."""
    reader = BagReader(bag)
    messages = reader.read_all(topics)
    if reader.contents.problem:
        print(f"warning: {reader.path}: {reader.contents.problem}; replaying "
              f"{len(messages)} messages up to there", file=sys.stderr, flush=True)
    chosen = {n: i for n, i in reader.contents.topics.items() if not topics or n in topics}
    missing = [t for t in (topics or []) if t not in reader.contents.topics]
    if missing:
        raise BagError(f"{reader.path}: no topic {missing[0]} in the bag "
                       f"(it has {sorted(reader.contents.topics)})")
    own_context = context is None
    if own_context:
        rclpy.init()
    node = PlayerNode(messages, chosen, rate=rate, publish_clock=clock, context=context)
    if node.unplayable:
        if topics:
            node.destroy_node()
            raise BagError(f"{reader.path}: cannot replay {sorted(node.unplayable)}: type "
                           f"{sorted(set(node.unplayable.values()))} is not installed")
        print(f"not replayed: {', '.join(sorted(node.unplayable))} (message types not "
              f"installed: {', '.join(sorted(set(node.unplayable.values())))})",
              file=sys.stderr, flush=True)
    try:
        if wait_for_subscribers:
            node.wait_for_subscribers(wait_for_subscribers, 10.0)
        while True:
            stats = node.play()
            if not loop:
                break
        total = sum(stats.published.values())
        print(f"replayed {total} messages from {reader.path} at rate {rate}", flush=True)
        return 0
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        if own_context and rclpy.ok():
            rclpy.shutdown()
