"""``furuta bag info``: topics, types, counts, duration and rates, like `ros2 bag info`."""
from __future__ import annotations

from pathlib import Path

from ros_ws.bag.reader import BagReader, metadata


def bag_info(path: str | Path) -> str:
    reader = BagReader(path)
    counts: dict[str, int] = {}
    for msg in reader.messages():
        counts[msg.topic] = counts.get(msg.topic, 0) + 1
    c = reader.contents
    first = c.first_ns or 0
    duration_s = max(0, c.last_ns - first) / 1e9
    meta = metadata(reader.path.parent)
    lines = [f"Files:             {reader.path.name}",
             f"Bag size:          {reader.path.stat().st_size / 1024:.1f} KiB",
             "Storage id:        mcap",
             f"Duration:          {duration_s:.3f} s",
             f"Start:             {first / 1e9:.3f} s",
             f"Messages:          {sum(counts.values())}",
             f"metadata.yaml:     {'present' if meta else 'MISSING (run furuta bag repair)'}",
             "Topic information:"]
    width = max((len(t) for t in c.topics), default=10)
    for name, info in sorted(c.topics.items()):
        n = counts.get(name, 0)
        rate = (n - 1) / duration_s if n > 1 and duration_s > 0 else 0.0
        lines.append(f"  {name:<{width}}  {info.type_name:<42} {n:7d} msgs  {rate:8.1f} Hz")
    if c.problem:
        lines.append(f"WARNING: {reader.path}: {c.problem}; read up to the last good chunk")
    return "\n".join(lines)
