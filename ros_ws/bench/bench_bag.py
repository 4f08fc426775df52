"""Recorder throughput before the first loss, and replay timing accuracy; exits 1 on a miss.

Throughput: the stress publisher (ros_ws.bench.bag_stress) at rising aggregate rates, 10 s each,
into `furuta record`; the highest rate with nothing lost, in messages/s and MB/s. Replay: a
synthetic 100 Hz bag replayed at rate 1; p99 deviation of the publish times from the recorded
schedule. Targets: ≥ 6,400 messages/s (twice the campaign graph's lockstep rate) lossless;
replay p99 deviation ≤ 2 ms.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from interfaces.ros import contract as c
from interfaces.ros_env import configure_environment, private_domain_id
from ros_ws.bag.reader import BagReader
from ros_ws.bench.verdict import verdict

RATES = (2000, 4000, 6400, 8000, 10000, 12000)
TARGET_RATE = 6400
FURUTA = str(Path(sys.executable).parent / "furuta")
ROOT = Path(__file__).resolve().parents[1]


def _throughput(rate: int, tmp: Path) -> tuple[bool, float, int]:
    env = configure_environment(dict(os.environ, ROS_DOMAIN_ID=str(private_domain_id())))
    bag = tmp / f"stress_{rate}"
    rec = subprocess.Popen([FURUTA, "record", "--output", str(bag), "--topics",
                            "sensors/joint_states", "sensors/imu", "sensors/rtk", "sim/true_state"],
                           env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    pub = subprocess.run([sys.executable, "-m", "ros_ws.bench.bag_stress", str(rate), "10"],
                         env=env, capture_output=True, text=True, cwd=ROOT, timeout=120)
    time.sleep(2.0)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    sent = sum(int(l.split()[2]) for l in pub.stdout.splitlines() if l.startswith("sent "))
    # what was published, not the frame tree the recorder derives from the encoders
    messages = [m for m in BagReader(bag).read_all()
                if m.topic not in (c.TF_NAME, c.TF_STATIC_NAME)]
    size_mb = sum(len(m.data) for m in messages) / 1e6
    return len(messages) == sent and sent > 0, size_mb / 10.0, sent


def _replay_accuracy(tmp: Path) -> float:

    import rclpy

    from interfaces.ros.node import joint_state_cdr
    from ros_ws.bag.player import PlayerNode
    from ros_ws.bag.reader import BagReader as Reader
    from ros_ws.bag.writer import BagWriter

    writer = BagWriter(tmp / "replay")
    writer.add_topic("/sensors/joint_states", "sensor_msgs/msg/JointState", "")
    for i in range(500):
        writer.write("/sensors/joint_states",
                     joint_state_cdr(i * 10**7, [0.0, 0.0], [0, 0], [0, 0]),
                     i * 10**7)
    writer.close()
    reader = Reader(tmp / "replay")
    messages = reader.read_all()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=private_domain_id())
    node = PlayerNode(messages, reader.contents.topics, context=context)
    stats = node.play()
    node.destroy_node()
    rclpy.shutdown(context=context)
    return float(np.percentile(np.abs(stats.lateness_s), 99) * 1e3)


def add_arguments(parser) -> None:
    """No options: the rates and the replay run are the targets'."""


def bench(args=None) -> int:
    configure_environment()
    best, best_mb = 0, 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for rate in RATES:
            ok, mb_s, sent = _throughput(rate, Path(tmp))
            print(f"{rate:6d} msg/s for 10 s: {'lossless' if ok else 'LOSS'} "
                  f"({sent} sent, {mb_s:.2f} MB/s)", flush=True)
            if not ok:
                break
            best, best_mb = rate, mb_s
        p99 = _replay_accuracy(Path(tmp))
    print(f"recorder: lossless up to {best} msg/s ({best_mb:.2f} MB/s of payload)")
    print(f"replay: p99 deviation from the recorded schedule {p99:.3f} ms")
    failures = []
    if best < TARGET_RATE:
        failures.append(f"recorder lossless only to {best} msg/s < {TARGET_RATE}")
    if p99 > 2.0:
        failures.append(f"replay p99 deviation {p99:.2f} ms > 2 ms")
    return verdict(failures)


def main(argv: list[str] | None = None) -> int:
    return bench()


if __name__ == "__main__":
    sys.exit(main())
