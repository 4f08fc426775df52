"""tf2_msgs/msg/TFMessage as CDR for the bag, from interfaces.frames.

The wheels do not ship tf2_msgs, so the message is built with rosbags' type store (the ROS 2
Jazzy definitions). A message of a fixed frame tree always has the same layout: it is built
once with marker values, the markers' byte offsets found, and each later message is that
template with the stamp and the numbers written in place (~2 µs against ~60 µs for a
serialisation; a test checks it against rosbags' own).
"""
from __future__ import annotations

import math
import struct

from interfaces.frames import Transform
from interfaces.units import NS_PER_S
from interfaces.wire import decode_joint_state

TF_TYPE = "tf2_msgs/msg/TFMessage"


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def serialize_tf(transforms: list[Transform], stamp_ns: int) -> bytes:
    """One TFMessage, serialised by rosbags (the reference)."""
    store = _typestore()
    t = store.types
    time = t["builtin_interfaces/msg/Time"](sec=stamp_ns // NS_PER_S, nanosec=stamp_ns % NS_PER_S)
    items = [t["geometry_msgs/msg/TransformStamped"](
        header=t["std_msgs/msg/Header"](stamp=time, frame_id=tr.parent),
        child_frame_id=tr.child,
        transform=t["geometry_msgs/msg/Transform"](
            translation=t["geometry_msgs/msg/Vector3"](*map(float, tr.translation)),
            rotation=t["geometry_msgs/msg/Quaternion"](*map(float, tr.rotation))))
        for tr in transforms]
    return bytes(store.serialize_cdr(t[TF_TYPE](transforms=items), TF_TYPE))


class TfTemplate:
    """Fast TFMessages for one frame tree (the parent and child names of ``frames``)."""

    def __init__(self, frames: list[Transform]) -> None:
        self.count = len(frames)
        markers = [Transform(f.parent, f.child,
                             tuple(self._marker(i, k) for k in range(3)),
                             tuple(self._marker(i, 3 + k) for k in range(4)))
                   for i, f in enumerate(frames)]
        sec_marker, nsec_marker = 0x5A5A5A5A, 0x2C2C2C2C     # nanoseconds < 1e9
        data = serialize_tf(markers, sec_marker * NS_PER_S + nsec_marker)
        self.template = bytearray(data)
        self.stamp_offsets = _find_all(data, struct.pack("<iI", sec_marker, nsec_marker))
        if len(self.stamp_offsets) != self.count or data[1] != 1:   # little-endian CDR
            raise ValueError("unexpected TFMessage layout")
        self.value_offsets = [[data.index(struct.pack("<d", self._marker(i, k)))
                               for k in range(7)] for i in range(self.count)]

    @staticmethod
    def _marker(i: int, k: int) -> float:
        return 1.0e-300 * (1 + 7 * i + k) + 3.7e-299

    def encode(self, transforms: list[Transform], stamp_ns: int) -> bytes:
        """Same parents and children, in the same order, as the template's."""
        out = self.template
        stamp = struct.pack("<iI", stamp_ns // NS_PER_S, stamp_ns % NS_PER_S)
        for offset in self.stamp_offsets:
            out[offset:offset + 8] = stamp
        for offsets, tr in zip(self.value_offsets, transforms):
            for offset, value in zip(offsets, (*tr.translation, *tr.rotation)):
                struct.pack_into("<d", out, offset, value)
        return bytes(out)


def _find_all(data: bytes, needle: bytes) -> list[int]:
    found, start = [], 0
    while (i := data.find(needle, start)) >= 0:
        found.append(i)
        start = i + 1
    return found


class FrameTree:
    """The rig's tree as TFMessages: /tf_static once, /tf from each encoder sample."""

    def __init__(self, plant) -> None:
        from interfaces import frames

        self._frames, self.plant = frames, plant
        self._moving = TfTemplate(frames.joint_transforms(plant, 0.0, 0.0))
        self._static_frames = frames.static_transforms(plant)
        self._static_template = TfTemplate(self._static_frames)

    def static_message(self, stamp_ns: int = 0) -> bytes:
        return self._static_template.encode(self._static_frames, stamp_ns)

    def from_encoders(self, data: bytes) -> tuple[int, bytes] | None:
        """(stamp, /tf message) for a serialised encoder JointState; None for a malformed or
        non-finite sample (a fault run's): no frames from it."""
        try:
            sample = decode_joint_state(data)
        except ValueError:
            return None
        if len(sample.position) < 2 or not all(map(math.isfinite, sample.position[:2])):
            return None
        moving = self._frames.joint_transforms(self.plant, sample.position[0],
                                               sample.position[1])
        return sample.stamp_ns, self._moving.encode(moving, sample.stamp_ns)


def waiting(sub):
    """Every message waiting on a raw subscription, taken without an executor:
    (serialised bytes, message info)."""
    while True:
        with sub.handle:
            item = sub.handle.take_message(sub.msg_type, True)
        if item is None:
            return
        yield item
