"""Writing rosbag2 directories with MCAP storage: what `ros2 bag record` writes, without rclpy.

A bag is a directory holding ``<name>_0.mcap`` and ``metadata.yaml`` (rosbag2 version 8).
Each topic gets an MCAP schema with its ``ros2msg`` definition (dependencies appended) and a
channel with ``cdr`` encoding and the publisher's QoS, as rosbag2's MCAP plugin does, so
rosbags, the mcap readers, Foxglove and PlotJuggler open it. Chunks are compressed and written
through an unbuffered file as soon as they are full: a killed recorder loses at most one chunk.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

METADATA_FILE = "metadata.yaml"
ROSBAG2_VERSION = 8


class BagError(RuntimeError):
    """A bag cannot be read or written; the message names the file and the problem."""


class _WriteThrough:
    """A file whose every write reaches the OS at once (no user-space buffer to lose)."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        self._offset = 0

    def write(self, data) -> int:
        view = memoryview(data)
        while view:
            written = os.write(self._fd, view)
            view = view[written:]
        self._offset += len(data)
        return len(data)

    def tell(self) -> int:
        return self._offset

    def flush(self) -> None:
        """Every write already went to the OS."""

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


def message_definition(type_name: str) -> str:
    """The ros2msg text of a type with its dependencies (as rosbag2 embeds it)."""
    from rosbags.typesys import Stores, get_typestore

    text, _ = get_typestore(Stores.ROS2_JAZZY).generate_msgdef(type_name, ros_version=2)
    return text


@dataclass
class TopicInfo:
    name: str
    type_name: str
    qos: str
    channel_id: int = 0
    count: int = 0


@dataclass
class BagWriter:
    """Append messages (serialised CDR) to a new bag directory; ``close`` finishes it."""

    directory: Path
    chunk_size_bytes: int = 128 * 1024
    compression: str = "lz4"
    topics: dict[str, TopicInfo] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.directory = Path(self.directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise BagError(f"{self.directory}: exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.mcap_path = self.directory / f"{self.directory.name}_0.mcap"
        self._file = _WriteThrough(self.mcap_path)
        kind = {"lz4": CompressionType.LZ4, "none": CompressionType.NONE}.get(self.compression)
        if kind is None:
            raise BagError(f"compression '{self.compression}' is not one of lz4, none")
        self._writer = Writer(self._file, chunk_size=self.chunk_size_bytes, compression=kind)
        self._writer.start(profile="ros2", library="furuta-recorder")
        self.first_ns: int | None = None
        self.last_ns = 0
        self.closed = False

    def add_topic(self, name: str, type_name: str, qos: str) -> TopicInfo:
        schema = self._writer.register_schema(name=type_name, encoding="ros2msg",
                                              data=message_definition(type_name).encode())
        info = TopicInfo(name, type_name, qos)
        info.channel_id = self._writer.register_channel(
            topic=name, message_encoding="cdr", schema_id=schema,
            metadata={"offered_qos_profiles": qos})
        self.topics[name] = info
        return info

    def write(self, topic: str, data: bytes, log_time_ns: int, sequence: int = 0,
              publish_time_ns: int | None = None) -> None:
        """log_time: the graph's clock (sim time in lockstep); publish_time: when its writer
        published it (wall clock), used for latency."""
        info = self.topics[topic]
        self._writer.add_message(channel_id=info.channel_id, log_time=log_time_ns, data=data,
                                 publish_time=log_time_ns if publish_time_ns is None
                                 else publish_time_ns, sequence=sequence)
        info.count += 1
        if self.first_ns is None or log_time_ns < self.first_ns:
            self.first_ns = log_time_ns
        self.last_ns = max(self.last_ns, log_time_ns)

    @property
    def message_count(self) -> int:
        return sum(t.count for t in self.topics.values())

    def close(self) -> None:
        """Write the MCAP summary and metadata.yaml (idempotent)."""
        if self.closed:
            return
        self._writer.finish()
        self._file.close()
        write_metadata(self.directory, [self.mcap_path.name], list(self.topics.values()),
                       self.first_ns or 0, self.last_ns)
        self.closed = True


def write_metadata(directory: Path, files: list[str], topics: list[TopicInfo], first_ns: int,
                   last_ns: int) -> Path:
    count = sum(t.count for t in topics)
    duration = max(0, last_ns - first_ns)
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": first_ns},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type_name,
                                "serialization_format": "cdr",
                                "offered_qos_profiles": t.qos, "type_description_hash": ""},
             "message_count": t.count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": files,
        "files": [{"path": f, "starting_time": {"nanoseconds_since_epoch": first_ns},
                   "duration": {"nanoseconds": duration}, "message_count": count}
                  for f in files],
        "custom_data": {},
        "ros_distro": "jazzy",
    }
    path = Path(directory) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, sort_keys=False))
    tmp.replace(path)
    return path
