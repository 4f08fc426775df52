"""A stress publisher for the recorder: the plant's sensor topics at a given aggregate rate.

``python -m ros_ws.bench.bag_stress RATE DURATION`` waits until every topic has a subscriber,
publishes RATE messages/s in total for DURATION s, then prints ``sent <topic> <count>`` lines.
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.node import Node

from interfaces.ros import contract as c
from interfaces.ros.node import joint_state_cdr
from interfaces.ros_env import configure_environment
from sim_node.ros.messages import imu_cdr, rtk_msg
from sim_node.sensors import ImuReading, RtkReading

STRESS_TOPICS = (c.JOINT_STATES, c.IMU, c.RTK, c.TRUE_STATE)


def sample(topic: c.Topic, stamp_ns: int):
    import numpy as np

    if topic is c.IMU:
        return imu_cdr(stamp_ns, ImuReading(np.array([0, 0, 0, 1.0]), np.ones(3), np.ones(3),
                                            1e-4, 1e-4, 1e-3))
    if topic is c.RTK:
        return rtk_msg(stamp_ns, RtkReading(np.ones(3), np.eye(3) * 1e-4))
    return joint_state_cdr(stamp_ns, [0.1, 0.2], [0.3, 0.4], [0.5, 0.0])


def publish(rate_hz: float, duration_s: float, wait_s: float = 20.0) -> dict[str, int]:
    configure_environment()
    rclpy.init()
    node = Node("stress_publisher")
    pubs = [(t, node.create_publisher(t.type, t.name, t.qos)) for t in STRESS_TOPICS]
    deadline = time.monotonic() + wait_s
    while any(p.get_subscription_count() == 0 for _, p in pubs):
        if time.monotonic() > deadline:
            raise SystemExit("stress: no subscriber appeared")
        time.sleep(0.05)
    time.sleep(0.5)
    sent = {t.name: 0 for t, _ in pubs}
    start = time.perf_counter()
    total = 0
    while time.perf_counter() - start < duration_s:
        for topic, pub in pubs:
            pub.publish(sample(topic, total * 1000))
            sent[topic.name] += 1
            total += 1
        ahead = start + total / rate_hz - time.perf_counter()
        if ahead > 0:
            time.sleep(ahead)
    achieved = total / (time.perf_counter() - start)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    print(f"achieved {achieved:.0f} msg/s", flush=True)
    return sent


if __name__ == "__main__":
    counts = publish(float(sys.argv[1]), float(sys.argv[2]))
    for name, count in counts.items():
        print(f"sent {name} {count}", flush=True)
