"""A node process's end (interfaces.ros.node.end_node_process): its writers' flush must not
wait on a reader that is gone, nor on Fast DDS's default 3 s heartbeat. Each graph run's end
had the supervisor wait FLUSH_S for the plant, which had finished with the last command in
flight, and the plant wait for its heartbeat."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from interfaces.ros.node import FLUSH_S, flush_publishers

TOPIC = "exit_test"

READER = """
import sys
from rclpy.node import Node
from std_msgs.msg import Float64
from interfaces.ros.node import run_node

class Reader(Node):
    def __init__(self):
        super().__init__("exit_test_reader")
        self.create_subscription(Float64, sys.argv[1], self.on_sample, 10)
        self.samples = 0

    def on_sample(self, _msg):
        self.samples += 1
        if self.samples == 100:
            print("receiving", flush=True)

sys.exit(run_node(Reader))
"""


class Stream:
    """A reliable writer in this process and a reader process that has received from it."""

    def __init__(self, context, domain: int) -> None:
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from std_msgs.msg import Float64

        self.make = Float64
        self.node = Node("exit_test_writer", context=context)
        self.pub = self.node.create_publisher(Float64, TOPIC, 10)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.reader = subprocess.Popen(
            [sys.executable, "-c", READER, TOPIC], stdout=subprocess.PIPE, text=True,
            env=dict(os.environ, ROS_DOMAIN_ID=str(domain)))
        self.sent = 0
        self.deadline = time.monotonic() + 60.0
        while self.pub.get_subscription_count() == 0 and time.monotonic() < self.deadline:
            self.executor.spin_once(timeout_sec=0.05)
        assert self.pub.get_subscription_count() == 1, "the reader never matched"
        lines: list[str] = []
        threading.Thread(target=lambda: lines.extend(self.reader.stdout), daemon=True).start()
        self.publish_while(lambda: "receiving\n" not in lines)
        assert "receiving\n" in lines, "the reader never received"

    def publish_while(self, going) -> None:
        """At 1 kHz."""
        while going() and time.monotonic() < self.deadline:
            self.pub.publish(self.make(data=float(self.sent)))
            self.sent += 1
            time.sleep(0.001)

    def close(self) -> None:
        if self.reader.poll() is None:
            self.reader.kill()
        self.executor.shutdown()
        self.node.destroy_node()


@pytest.fixture
def stream(ros_context, ros_domain):
    s = Stream(ros_context, ros_domain)
    yield s
    s.close()


def test_a_reader_that_leaves_mid_stream_does_not_hold_its_writer(stream):
    """The reader process is interrupted while samples stream in, so some are in flight as it
    goes; then the writer flushes. A reader gone without a word would keep it waiting for
    their acknowledgement until FLUSH_S ran out; one withdrawn is not waited for."""
    stream.reader.send_signal(signal.SIGINT)
    stream.publish_while(lambda: stream.reader.poll() is None)
    assert stream.reader.returncode == 0
    start = time.monotonic()
    acked = flush_publishers(stream.node)
    waited = time.monotonic() - start
    assert acked and waited < FLUSH_S / 4, (acked, waited)


def test_a_live_reader_acknowledges_within_a_heartbeat_not_seconds(stream):
    """Five bursts, each flushed: a writer learns its reader has the samples at its next
    heartbeat, so each flush takes up to the heartbeat period (ros_ws/config/
    fastdds_profiles.xml: 0.1 s; Fast DDS's own, 3 s, would make most of them take seconds)."""
    waits = []
    for _ in range(5):
        burst_end = stream.sent + 50
        stream.publish_while(lambda end=burst_end: stream.sent < end)
        start = time.monotonic()
        assert flush_publishers(stream.node)
        waits.append(time.monotonic() - start)
    assert max(waits) < 1.0, waits
