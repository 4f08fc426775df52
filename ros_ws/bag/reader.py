"""Reading our bags (and any rosbag2 MCAP bag) record by record, surviving truncation.

The reader walks the MCAP records in file order instead of trusting the summary at the end, so
a bag whose recorder was killed reads up to its last complete chunk (with a warning) and
``repair`` rewrites it with a summary and metadata.yaml. Every failure is a one-line BagError
naming the file and the problem.
"""
from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Footer, Message, Schema
from mcap.stream_reader import StreamReader

from ros_ws.bag.writer import METADATA_FILE, BagError, BagWriter, TopicInfo


@dataclass(frozen=True)
class BagMessage:
    topic: str
    type_name: str
    log_time_ns: int
    data: bytes
    sequence: int
    publish_time_ns: int = 0


@dataclass
class BagContents:
    """What a pass over the file found."""

    topics: dict[str, TopicInfo] = field(default_factory=dict)
    first_ns: int | None = None
    last_ns: int = 0
    problem: str = ""          # why the pass stopped early ("" when the file is whole)


def mcap_file(path: str | Path) -> Path:
    """The .mcap file of a bag directory (or the file itself)."""
    path = Path(path)
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    if path.is_file():
        return path
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagError(f"{path}: not a bag (no .mcap file in it)")
    return files[0]


class BagReader:
    """Iterate messages in file order; ``contents`` tells what was read and what stopped it."""

    def __init__(self, path: str | Path) -> None:
        self.path = mcap_file(path)
        if self.path.stat().st_size == 0:
            raise BagError(f"{self.path}: empty file")
        self.contents = BagContents()
        self._known_types = _known_types()

    def messages(self, topics: list[str] | None = None) -> Iterator[BagMessage]:
        contents = BagContents()
        self.contents = contents
        schemas: dict[int, str] = {}
        channels: dict[int, TopicInfo] = {}
        wanted = set(topics) if topics else None
        with open(self.path, "rb") as stream:
            reader = StreamReader(stream, validate_crcs=True)
            try:
                for record in reader.records:
                    if isinstance(record, Footer):
                        break
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        if record.id in channels:       # the summary repeats each channel
                            continue
                        type_name = schemas.get(record.schema_id, "")
                        if type_name not in self._known_types:
                            raise BagError(f"{self.path}: topic {record.topic} has unknown "
                                           f"message type '{type_name}'")
                        info = TopicInfo(record.topic, type_name,
                                         record.metadata.get("offered_qos_profiles", ""),
                                         type_hash=record.metadata.get("topic_type_hash", ""))
                        channels[record.id] = info
                        contents.topics[record.topic] = info
                    elif isinstance(record, Message):
                        info = channels.get(record.channel_id)
                        if info is None:
                            raise BagError(f"{self.path}: message on an undeclared channel")
                        info.count += 1
                        if contents.first_ns is None:
                            contents.first_ns = record.log_time
                        contents.last_ns = max(contents.last_ns, record.log_time)
                        if wanted is None or info.name in wanted:
                            yield BagMessage(info.name, info.type_name, record.log_time,
                                             bytes(record.data), record.sequence,
                                             record.publish_time)
            except (McapError, EOFError, ValueError, zlib.error, KeyError, OSError) as exc:
                contents.problem = _describe(exc)
            except Exception as exc:  # corrupted bytes can raise anything while decoding
                contents.problem = _describe(exc)
        if not contents.topics and contents.problem:
            raise BagError(f"{self.path}: not readable ({contents.problem})")

    def read_all(self, topics: list[str] | None = None) -> list[BagMessage]:
        return list(self.messages(topics))


def _describe(exc: Exception) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return f"truncated or corrupted after the last complete record: {text}"


def _known_types() -> set[str]:
    from rosbags.typesys import Stores, get_typestore

    return set(get_typestore(Stores.ROS2_JAZZY).fielddefs)


def metadata(path: str | Path) -> dict | None:
    meta = Path(path) / METADATA_FILE
    if not meta.is_file():
        return None
    try:
        return yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    except (yaml.YAMLError, KeyError, TypeError):
        raise BagError(f"{meta}: not a rosbag2 metadata file") from None


def repair(path: str | Path, output: str | Path | None = None) -> tuple[Path, BagContents]:
    """Copy every readable message into a complete bag (default: ``<bag>-repaired``)."""
    source = mcap_file(path)
    bag_dir = source.parent if Path(path).is_file() else Path(path)
    target = Path(output) if output else bag_dir.with_name(bag_dir.name + "-repaired")
    reader = BagReader(source)
    writer = BagWriter(target)
    for msg in reader.messages():
        if msg.topic not in writer.topics:
            info = reader.contents.topics[msg.topic]
            writer.add_topic(info.name, info.type_name, info.qos)
        writer.write(msg.topic, msg.data, msg.log_time_ns, msg.sequence, msg.publish_time_ns)
    for info in reader.contents.topics.values():      # keep declared topics without messages
        if info.name not in writer.topics:
            writer.add_topic(info.name, info.type_name, info.qos)
    writer.close()
    return target, reader.contents
