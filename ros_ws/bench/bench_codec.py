"""``furuta bench codec``: interfaces.wire's hand-written CDR against rosbags'
``serialize_cdr`` / ``deserialize_cdr`` for the graph's hot messages (JointState, Imu, Clock).

Both must give the same bytes (the benchmark exits 1 otherwise); the times, µs per message
(median and spread over 5 repeats of 20,000 calls each, rosbags' encode including building its
message object, as a caller must), say which is faster here. wire stays the graph's codec while
rosbags is not clearly faster: its strict checks (nanosecond range, field sizes, truncation)
would have to be kept in an adapter around rosbags, which costs what the difference saves.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from interfaces import wire

REPEATS, CALLS = 5, 20_000
STAMP_NS = 1_234_567_890_123
NAMES = ("arm_joint", "pendulum_joint")


def _store():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def cases():
    """(name, type, wire encode, rosbags encode, wire decode)."""
    store = _store()
    t = store.types
    stamp = t["builtin_interfaces/msg/Time"](sec=STAMP_NS // 10**9, nanosec=STAMP_NS % 10**9)
    header = t["std_msgs/msg/Header"]
    v3, q = t["geometry_msgs/msg/Vector3"], t["geometry_msgs/msg/Quaternion"]
    cov = [0.01 * i for i in range(9)]
    return [
        ("JointState", "sensor_msgs/msg/JointState",
         lambda: wire.encode_joint_state(STAMP_NS, [0.1, 0.2], [0.3, 0.4], [0.5, 0.6], NAMES,
                                         "base_link"),
         lambda: store.serialize_cdr(t["sensor_msgs/msg/JointState"](
             header=header(stamp=stamp, frame_id="base_link"), name=list(NAMES),
             position=np.array([0.1, 0.2]), velocity=np.array([0.3, 0.4]),
             effort=np.array([0.5, 0.6])), "sensor_msgs/msg/JointState"),
         wire.decode_joint_state),
        ("Imu", "sensor_msgs/msg/Imu",
         lambda: wire.encode_imu(STAMP_NS, "imu_link", [0.0, 0.0, 0.0, 1.0], cov,
                                 [0.1, 0.2, 0.3], cov, [0.0, 0.0, 9.81], cov),
         lambda: store.serialize_cdr(t["sensor_msgs/msg/Imu"](
             header=header(stamp=stamp, frame_id="imu_link"), orientation=q(0.0, 0.0, 0.0, 1.0),
             orientation_covariance=np.array(cov), angular_velocity=v3(0.1, 0.2, 0.3),
             angular_velocity_covariance=np.array(cov),
             linear_acceleration=v3(0.0, 0.0, 9.81),
             linear_acceleration_covariance=np.array(cov)), "sensor_msgs/msg/Imu"),
         wire.decode_imu),
        ("Clock", "rosgraph_msgs/msg/Clock",
         lambda: wire.encode_clock(STAMP_NS),
         lambda: store.serialize_cdr(t["rosgraph_msgs/msg/Clock"](clock=stamp),
                                     "rosgraph_msgs/msg/Clock"),
         wire.decode_clock),
    ]


def _us(call) -> list[float]:
    out = []
    for _ in range(REPEATS):
        start = time.perf_counter()
        for _ in range(CALLS):
            call()
        out.append((time.perf_counter() - start) / CALLS * 1e6)
    return out


def _fmt(values: list[float]) -> str:
    return f"{np.median(values):6.2f} ({min(values):.2f}–{max(values):.2f})"


def add_arguments(parser) -> None:
    """No options."""


def bench(args=None) -> int:
    store = _store()
    lines = ["CDR codec, µs per message: median (min–max) over 5 × 20,000 calls", "",
             "| message | wire encode | rosbags encode | wire decode | rosbags decode | "
             "same bytes |", "|---|---|---|---|---|---|"]
    ok = True
    for name, type_name, wire_enc, rb_enc, wire_dec in cases():
        data = wire_enc()
        same = bytes(rb_enc()) == data
        ok &= same
        lines.append(f"| {name} | {_fmt(_us(wire_enc))} | {_fmt(_us(rb_enc))} | "
                     f"{_fmt(_us(lambda d=data, f=wire_dec: f(d)))} | "
                     f"{_fmt(_us(lambda d=data, n=type_name: store.deserialize_cdr(d, n)))} | "
                     f"{'yes' if same else 'NO'} |")
    print("\n".join(lines))
    print("\nall outputs byte-identical" if ok else "\nMISS: the codecs disagree")
    return 0 if ok else 1


def main(argv: list[str] | None = None) -> int:
    return bench()


if __name__ == "__main__":
    sys.exit(main())
