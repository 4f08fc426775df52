"""A node process's end (interfaces.ros.node.end_node_process): a reader that leaves must not
hold its writers. Each graph run's end had the supervisor wait FLUSH_S for the plant, which
had finished with the last command in flight."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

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


def test_a_reader_that_leaves_mid_stream_does_not_hold_its_writer(ros_context, ros_domain):
    """The reader process is interrupted while samples stream in at 1 kHz, so some are in
    flight as it goes; then the writer flushes. A reader gone without a word would keep it
    waiting for their acknowledgement until FLUSH_S ran out; one withdrawn is not waited for."""
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import Float64

    node = Node("exit_test_writer", context=ros_context)
    pub = node.create_publisher(Float64, TOPIC, 10)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    reader = subprocess.Popen([sys.executable, "-c", READER, TOPIC], stdout=subprocess.PIPE,
                              text=True, env=dict(os.environ, ROS_DOMAIN_ID=str(ros_domain)))
    try:
        deadline = time.monotonic() + 60.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert pub.get_subscription_count() == 1, "the reader never matched"
        lines: list[str] = []
        threading.Thread(target=lambda: lines.extend(reader.stdout), daemon=True).start()
        sent = 0
        while "receiving\n" not in lines and time.monotonic() < deadline:
            pub.publish(Float64(data=float(sent)))
            sent += 1
            time.sleep(0.001)
        assert "receiving\n" in lines, "the reader never received"
        reader.send_signal(signal.SIGINT)
        while reader.poll() is None and time.monotonic() < deadline:
            pub.publish(Float64(data=float(sent)))
            sent += 1
            time.sleep(0.001)
        assert reader.returncode == 0
        start = time.monotonic()
        acked = flush_publishers(node)
        waited = time.monotonic() - start
    finally:
        if reader.poll() is None:
            reader.kill()
        executor.shutdown()
        node.destroy_node()
    assert acked and waited < FLUSH_S / 4, (acked, waited)
