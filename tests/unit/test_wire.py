"""interfaces.wire reads and writes exactly the bytes rclpy does, and refuses malformed ones."""
from __future__ import annotations

import math
import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState

from interfaces import wire
from interfaces.ros.node import stamp_msg

RNG = random.Random(7)


def _floats(n: int) -> list[float]:
    return [RNG.uniform(-1e3, 1e3) for _ in range(n)]


def _joint_states():
    yield JointState()                                         # everything empty
    for names, frame in ((["arm_joint", "pendulum_joint"], "base_link"), (["a"], ""),
                         (["ab", "abc", "abcd", "abcde"], "xyz")):   # every string padding
        for n in (0, 1, 2, 3):
            msg = JointState(name=names, position=_floats(n), velocity=_floats(len(names)),
                             effort=_floats(n % 2))
            msg.header.stamp = stamp_msg(RNG.randrange(0, 10**12))
            msg.header.frame_id = frame
            yield msg


@pytest.mark.parametrize("msg", list(_joint_states()))
def test_joint_state_bytes_are_rclpys(msg):
    data = serialize_message(msg)
    got = wire.decode_joint_state(data)
    assert got.stamp_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    assert got.frame_id == msg.header.frame_id and list(got.name) == list(msg.name)
    assert got.position == tuple(msg.position) and got.velocity == tuple(msg.velocity)
    assert got.effort == tuple(msg.effort)
    ours = wire.encode_joint_state(got.stamp_ns, got.position, got.velocity, got.effort,
                                   got.name, got.frame_id)
    back = deserialize_message(ours, JointState)
    assert serialize_message(back) == data or ours == _zero_padded(data, ours)
    assert list(back.position) == list(msg.position) and list(back.name) == list(msg.name)


def _zero_padded(theirs: bytes, ours: bytes) -> bytes:
    """rclpy leaves alignment padding uninitialised; compare with ours where theirs differ
    only in bytes that ours has as zero padding. rclpy's buffer may also end in zero padding
    to the next 8-byte boundary of the payload (seen now and then for the same message): bytes
    past the last field that no reader reads, dropped here."""
    extra = theirs[len(ours):]
    if extra and not extra.strip(b"\0") and (len(theirs) - 4) % 8 == 0 and len(extra) < 8:
        theirs = theirs[:len(ours)]
    assert len(theirs) == len(ours), (theirs.hex(), ours.hex())
    return bytes(o if t != o and o == 0 else t for t, o in zip(theirs, ours))


def test_imu_bytes_are_rclpys():
    msg = Imu()
    msg.header.stamp = stamp_msg(1_234_567_891)
    msg.header.frame_id = "imu_link"
    o = msg.orientation
    o.x, o.y, o.z, o.w = _floats(4)
    msg.angular_velocity.x, msg.angular_velocity.y, msg.angular_velocity.z = _floats(3)
    a = msg.linear_acceleration
    a.x, a.y, a.z = _floats(3)
    msg.orientation_covariance = _floats(9)
    msg.angular_velocity_covariance = _floats(9)
    msg.linear_acceleration_covariance = _floats(9)
    data = serialize_message(msg)
    got = wire.decode_imu(data)
    assert got.stamp_ns == 1_234_567_891 and got.frame_id == "imu_link"
    assert got.orientation == (o.x, o.y, o.z, o.w)
    assert got.linear_acceleration == (a.x, a.y, a.z)
    assert got.angular_velocity_covariance == tuple(msg.angular_velocity_covariance)
    ours = wire.encode_imu(got.stamp_ns, got.frame_id, got.orientation,
                           got.orientation_covariance, got.angular_velocity,
                           got.angular_velocity_covariance, got.linear_acceleration,
                           got.linear_acceleration_covariance)
    assert _zero_padded(data, ours) == ours
    assert deserialize_message(ours, Imu).orientation.w == o.w


def test_clock_bytes_are_rclpys():
    for ns in (0, 10_000_000, 3_600 * 10**9 + 5):
        data = serialize_message(Clock(clock=stamp_msg(ns)))
        assert wire.decode_clock(data) == ns
        assert _zero_padded(data, wire.encode_clock(ns)) == wire.encode_clock(ns)


def test_non_finite_values_pass_through_unchanged():
    data = wire.encode_joint_state(5, [math.nan, math.inf], [-math.inf], [0.0])
    got = deserialize_message(data, JointState)
    assert math.isnan(got.position[0]) and got.position[1] == math.inf
    assert wire.decode_joint_state(serialize_message(got)).velocity == (-math.inf,)


def test_big_endian_bytes_are_read():
    little = wire.encode_joint_state(7 * 10**9 + 3, [1.5], [], [2.5], ["arm_joint"], "b")
    big = bytearray(b"\x00\x00\x00\x00")
    big += (7).to_bytes(4, "big") + (3).to_bytes(4, "big")
    big += (2).to_bytes(4, "big") + b"b\x00" + b"\x00\x00"
    big += (1).to_bytes(4, "big") + (10).to_bytes(4, "big") + b"arm_joint\x00" + b"\x00\x00"
    import struct
    big += (1).to_bytes(4, "big") + struct.pack(">d", 1.5)
    big += (0).to_bytes(4, "big")
    big += (1).to_bytes(4, "big") + struct.pack(">d", 2.5)        # already 8-aligned
    assert wire.decode_joint_state(bytes(big)) == wire.decode_joint_state(little)


@pytest.mark.parametrize("cut", [0, 3, 4, 9, 20, 40, 60, -1])
def test_truncated_bytes_are_refused(cut):
    data = wire.encode_joint_state(1, [1.0, 2.0], [3.0, 4.0], [5.0], ["arm_joint", "b"], "base")
    with pytest.raises(wire.WireError, match="JointState"):
        wire.decode_joint_state(data[:cut])


def test_absurd_lengths_and_stamps_are_refused():
    data = bytearray(wire.encode_joint_state(1, [1.0], [], [], ["a"], ""))
    bad_count = bytearray(data)
    bad_count[20:24] = (10**9).to_bytes(4, "little")          # the name sequence's length
    with pytest.raises(wire.WireError, match="sequence of 1000000000 strings"):
        wire.decode_joint_state(bytes(bad_count))
    bad_nsec = bytearray(data)
    bad_nsec[8:12] = (2 * 10**9).to_bytes(4, "little")
    with pytest.raises(wire.WireError, match="nanosec"):
        wire.decode_joint_state(bytes(bad_nsec))
    with pytest.raises(wire.WireError, match="not CDR"):
        wire.decode_imu(b"\x07\x07\x00\x00" + bytes(200))
    with pytest.raises(wire.WireError, match="9 values got 2"):
        wire.encode_imu(0, "", (0, 0, 0, 1), (1, 2), (0, 0, 0), [0] * 9, (0, 0, 0), [0] * 9)


def test_a_node_drops_a_malformed_message_counts_it_and_goes_on(ros_context):
    """Garbage bytes on estimator/state: the swing-up skips them (counted, logged) and answers
    the next good estimate."""
    import time

    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    from control_nodes.ros.controller_node import SwingUpNode
    from interfaces.ros import contract as c
    from interfaces.ros.node import joint_state_cdr

    node = SwingUpNode(context=ros_context)
    probe = Node("probe", context=ros_context)
    answers = []
    probe.create_subscription(c.SWING_UP_TORQUE.type, c.SWING_UP_TORQUE.name,
                              lambda m: answers.append(m.header.stamp.nanosec),
                              c.SWING_UP_TORQUE.qos)
    estimates = probe.create_publisher(c.ESTIMATE.type, c.ESTIMATE.name, c.ESTIMATE.qos)
    executor = SingleThreadedExecutor(context=ros_context)
    for n in (node, probe):
        executor.add_node(n)
    try:
        deadline = time.monotonic() + 10.0
        while estimates.get_subscription_count() < 1 and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        estimates.publish(b"\x00\x01\x00\x00" + b"\xff" * 9)       # truncated garbage
        estimates.publish(joint_state_cdr(20_000_000, [0.0, math.pi], [0.0, 0.0], [0.0, 0.0]))
        while not answers and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        assert answers == [20_000_000]
        assert node.malformed_messages == 1
    finally:
        executor.shutdown()
        node.destroy_node()
        probe.destroy_node()


def test_wire_and_rosbags_write_the_same_bytes():
    """`furuta bench codec` compares the two codecs' speed; their output must be identical."""
    from ros_ws.bench.bench_codec import cases

    for name, _, wire_encode, rosbags_encode, wire_decode in cases():
        data = wire_encode()
        assert bytes(rosbags_encode()) == data, name
        wire_decode(data)
