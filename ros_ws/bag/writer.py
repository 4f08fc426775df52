"""Writing rosbag2 directories with MCAP storage: what Jazzy's `ros2 bag record` writes,
without rclpy.

Followed from rosbag2's jazzy branch: ``rosbag2_storage_mcap/src/mcap_storage.cpp``
(``create_topic``: one schema per type, named by the type, ``ros2msg`` encoding; one channel per
topic with ``cdr`` encoding and the metadata ``offered_qos_profiles`` and ``topic_type_hash``;
``update_metadata``: a metadata record ``rosbag2`` with ``serialized_metadata``, the bag's
metadata as YAML) and ``rosbag2_storage/include/rosbag2_storage/yaml.hpp`` with
``src/rosbag2_storage/qos.cpp`` (metadata version 9: ``offered_qos_profiles`` a YAML list in
``metadata.yaml``, QoS policies by name). A bag is a directory holding ``<name>_0.mcap`` and
``metadata.yaml``. Beyond rosbag2: chunks are compressed and written through an unbuffered file
as soon as they are full, so a killed recorder loses at most one chunk (``furuta bag repair``
restores the rest).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.writer import CompressionType, Writer

from ros_ws.bag.qos import NoAliases

METADATA_FILE = "metadata.yaml"
ROSBAG2_VERSION = 9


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


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def message_definition(type_name: str) -> str:
    """The ros2msg text of a type with its dependencies (as rosbag2 embeds it)."""
    text, _ = _typestore().generate_msgdef(type_name, ros_version=2)
    return text


def type_description_hash(type_name: str) -> str:
    """The type's RIHS01 hash (REP 2011), as the message's own package states it in
    ``share/<pkg>/msg/<Type>.json`` (rosidl's type description); for a type whose package is
    not installed (tf2_msgs: the wheels do not ship it), as rosbags computes it from the same
    definitions (it agrees with the installed files for every type they hold: a test)."""
    import json
    import os
    import sys

    package, _, name = type_name.split("/")
    prefixes = [sys.prefix, *filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(":"))]
    for prefix in prefixes:
        path = Path(prefix) / "share" / package / "msg" / f"{name}.json"
        if path.is_file():
            hashes = json.loads(path.read_text())["type_hashes"]
            return next(h["hash_string"] for h in hashes if h["type_name"] == type_name)
    return _typestore().hash_rihs01(type_name)


@dataclass
class TopicInfo:
    name: str
    type_name: str
    qos: str
    channel_id: int = 0
    count: int = 0
    type_hash: str = ""


@dataclass
class BagWriter:
    """Append messages (serialised CDR) to a new bag directory; ``close`` finishes it."""

    directory: Path
    chunk_size_bytes: int = 128 * 1024
    compression: str = "lz4"
    topics: dict[str, TopicInfo] = field(default_factory=dict)
    schemas: dict[str, int] = field(default_factory=dict)      # type name -> schema id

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
        """One channel per topic; one schema per type (shared by the topics of that type)."""
        if name in self.topics:
            raise BagError(f"{self.directory}: topic {name} added twice")
        if type_name not in self.schemas:
            self.schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding="ros2msg", data=message_definition(type_name).encode())
        info = TopicInfo(name, type_name, qos, type_hash=type_description_hash(type_name))
        info.channel_id = self._writer.register_channel(
            topic=name, message_encoding="cdr", schema_id=self.schemas[type_name],
            metadata={"offered_qos_profiles": qos, "topic_type_hash": info.type_hash})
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
        info = bag_information([self.mcap_path.name], list(self.topics.values()),
                               self.first_ns or 0, self.last_ns)
        self._writer.add_metadata("rosbag2", {"serialized_metadata": yaml.dump(
            info, Dumper=NoAliases, sort_keys=False)})
        self._writer.finish()
        self._file.close()
        write_metadata(self.directory, [self.mcap_path.name], list(self.topics.values()),
                       self.first_ns or 0, self.last_ns)
        self.closed = True


def bag_information(files: list[str], topics: list[TopicInfo], first_ns: int,
                    last_ns: int) -> dict:
    """rosbag2's BagMetadata (version 9) as a dict, in its key order."""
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
                                "offered_qos_profiles": yaml.safe_load(t.qos) or [],
                                "type_description_hash": t.type_hash},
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
    return info


def write_metadata(directory: Path, files: list[str], topics: list[TopicInfo], first_ns: int,
                   last_ns: int) -> Path:
    info = bag_information(files, topics, first_ns, last_ns)
    path = Path(directory) / METADATA_FILE
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.dump({"rosbag2_bagfile_information": info}, Dumper=NoAliases,
                             sort_keys=False))
    tmp.replace(path)
    return path
