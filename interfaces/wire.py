"""The loop's hot messages, read and written straight from and to their serialised form.

Every control period the loop moves a handful of small messages through five processes; rclpy
turns each into a Python message object and back, which costs about 0.1 ms a message on a cold
cache, on the sensor-to-command path. These functions read and write the same bytes rclpy
would (OMG CDR, XCDR1, the encoding Fast DDS uses for ROS 2 types: little-endian here,
either endianness read), for the standard types the loop uses:

* sensor_msgs/JointState: encoders, estimate, proposals, commands, true state;
* sensor_msgs/Imu: the IMU;
* rosgraph_msgs/Clock: /clock.

The wire types stay the standard ones, so every other tool (the recorder, Foxglove, ros2 bag)
sees ordinary messages. Layout: a 4-byte encapsulation header, then each field aligned to its
size (4 for lengths and 32-bit integers, 8 for doubles) counted from the end of that header;
a string is its length including the NUL, then its bytes. Malformed bytes raise WireError.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from interfaces.units import NS_PER_S

_HEADER_LE = b"\x00\x01\x00\x00"      # CDR, little-endian
_BASE = 4                              # alignment counts from the end of the header


class WireError(ValueError):
    """Bytes that are not a well-formed message of the expected type."""


@dataclass(frozen=True, slots=True)
class JointStateData:
    stamp_ns: int
    frame_id: str
    name: tuple[str, ...]
    position: tuple[float, ...]
    velocity: tuple[float, ...]
    effort: tuple[float, ...]


@dataclass(frozen=True, slots=True)
class ImuData:
    stamp_ns: int
    frame_id: str
    orientation: tuple[float, float, float, float]          # x, y, z, w
    orientation_covariance: tuple[float, ...]               # 9, row-major
    angular_velocity: tuple[float, float, float]            # rad/s
    angular_velocity_covariance: tuple[float, ...]
    linear_acceleration: tuple[float, float, float]         # m/s²
    linear_acceleration_covariance: tuple[float, ...]


def _aligned(offset: int, size: int) -> int:
    return _BASE + (offset - _BASE + size - 1) // size * size


class _Reader:
    """A cursor over one serialised message."""

    def __init__(self, data: bytes, type_name: str) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise WireError(f"{type_name}: not CDR-encapsulated ({len(data)} bytes)")
        self.data, self.type_name = data, type_name
        self.order = "<" if data[1] == 1 else ">"
        self.offset = _BASE

    def _unpack(self, fmt: str, size: int, count: int = 1) -> tuple:
        self.offset = _aligned(self.offset, size)
        end = self.offset + size * count
        if end > len(self.data):
            raise WireError(f"{self.type_name}: truncated at byte {self.offset} of "
                            f"{len(self.data)}")
        values = struct.unpack_from(f"{self.order}{count}{fmt}", self.data, self.offset)
        self.offset = end
        return values

    def uint32(self) -> int:
        return self._unpack("I", 4)[0]

    def stamp_ns(self) -> int:
        sec, = self._unpack("i", 4)
        nanosec, = self._unpack("I", 4)
        if nanosec >= NS_PER_S:
            raise WireError(f"{self.type_name}: stamp nanosec {nanosec} out of range")
        return sec * NS_PER_S + nanosec

    def string(self) -> str:
        length = self.uint32()
        end = self.offset + length
        if end > len(self.data) or (length and self.data[end - 1] != 0):
            raise WireError(f"{self.type_name}: bad string of length {length} at byte "
                            f"{self.offset}")
        text = self.data[self.offset:end - 1].decode("utf-8", errors="replace") if length else ""
        self.offset = end
        return text

    def doubles(self, count: int | None = None) -> tuple[float, ...]:
        """A fixed array of ``count`` doubles, or (None) a sequence with its length first."""
        if count is None:
            count = self.uint32()
            if count > (len(self.data) - self.offset) // 8:
                raise WireError(f"{self.type_name}: sequence of {count} doubles in "
                                f"{len(self.data)} bytes")
        return self._unpack("d", 8, count) if count else ()

    def strings(self) -> tuple[str, ...]:
        count = self.uint32()
        if count > (len(self.data) - self.offset) // 4:
            raise WireError(f"{self.type_name}: sequence of {count} strings in "
                            f"{len(self.data)} bytes")
        return tuple(self.string() for _ in range(count))


class _Writer:
    def __init__(self) -> None:
        self.buffer = bytearray(_HEADER_LE)

    def _pad(self, size: int) -> None:
        self.buffer.extend(b"\x00" * (_aligned(len(self.buffer), size) - len(self.buffer)))

    def uint32(self, value: int) -> None:
        self._pad(4)
        self.buffer.extend(struct.pack("<I", value))

    def stamp(self, ns: int) -> None:
        self._pad(4)
        self.buffer.extend(struct.pack("<iI", ns // NS_PER_S, ns % NS_PER_S))

    def string(self, text: str) -> None:
        raw = text.encode("utf-8") + b"\x00"
        self.uint32(len(raw))
        self.buffer.extend(raw)

    def doubles(self, values, sequence: bool = True) -> None:
        values = [float(v) for v in values]
        if sequence:
            self.uint32(len(values))
        if values:
            self._pad(8)
            self.buffer.extend(struct.pack(f"<{len(values)}d", *values))

    def bytes(self) -> bytes:
        return bytes(self.buffer)


def encode_joint_state(stamp_ns: int, position=(), velocity=(), effort=(), names=(),
                       frame_id: str = "") -> bytes:
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    w.uint32(len(names))
    for name in names:
        w.string(name)
    for values in (position, velocity, effort):
        w.doubles(values)
    return w.bytes()


def decode_joint_state(data: bytes) -> JointStateData:
    r = _Reader(data, "sensor_msgs/JointState")
    return JointStateData(stamp_ns=r.stamp_ns(), frame_id=r.string(), name=r.strings(),
                          position=r.doubles(), velocity=r.doubles(), effort=r.doubles())


def encode_imu(stamp_ns: int, frame_id: str, orientation, orientation_covariance,
               angular_velocity, angular_velocity_covariance, linear_acceleration,
               linear_acceleration_covariance) -> bytes:
    w = _Writer()
    w.stamp(stamp_ns)
    w.string(frame_id)
    for values, size in ((orientation, 4), (orientation_covariance, 9), (angular_velocity, 3),
                         (angular_velocity_covariance, 9), (linear_acceleration, 3),
                         (linear_acceleration_covariance, 9)):
        if len(values) != size:
            raise WireError(f"sensor_msgs/Imu: a field of {size} values got {len(values)}")
        w.doubles(values, sequence=False)
    return w.bytes()


def decode_imu(data: bytes) -> ImuData:
    r = _Reader(data, "sensor_msgs/Imu")
    return ImuData(stamp_ns=r.stamp_ns(), frame_id=r.string(), orientation=r.doubles(4),
                   orientation_covariance=r.doubles(9), angular_velocity=r.doubles(3),
                   angular_velocity_covariance=r.doubles(9), linear_acceleration=r.doubles(3),
                   linear_acceleration_covariance=r.doubles(9))


def encode_clock(ns: int) -> bytes:
    w = _Writer()
    w.stamp(ns)
    return w.bytes()


def decode_clock(data: bytes) -> int:
    return _Reader(data, "rosgraph_msgs/Clock").stamp_ns()
