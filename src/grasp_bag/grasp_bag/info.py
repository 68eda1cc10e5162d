"""``grasp_bag info``: what a bag holds (topics, types, counts, rates, time span, size)."""

from __future__ import annotations

import datetime as dt
import os
from typing import Any

from grasp_bag.reader import open_bag


def bag_info(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Summarise a bag as a JSON-ready dict; raises BagError on a bad bag."""
    reader = open_bag(path)
    duration = reader.duration_s
    topics = []
    for name, msgtype in sorted(reader.topics().items()):
        info = reader.topic_info(name)
        topics.append(
            {
                "name": name,
                "type": msgtype,
                "count": info.count,
                "rate_hz": info.count / duration if duration > 0 else None,
                "serialization_format": info.serialization_format,
                "offered_qos_profiles": info.offered_qos_profiles,
            }
        )
    meta = reader.metadata or {}
    return {
        "path": str(reader.path),
        "files": [p.name for p in reader.files],
        "storage_identifier": "mcap",
        "version": meta.get("version"),
        "size_bytes": reader.size_bytes,
        "duration_s": duration,
        "start_ns": reader.start_ns,
        "end_ns": reader.end_ns,
        "message_count": reader.count(),
        "compression": reader.compression,
        "chunk_count": reader.chunk_count,
        "topics": topics,
    }


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1024
    return f"{n} B"  # pragma: no cover


def _time(ns: int) -> str:
    stamp = dt.datetime.fromtimestamp(ns * 1e-9, tz=dt.UTC)
    return f"{stamp:%b %d %Y %H:%M:%S}.{stamp.microsecond // 1000:03d} UTC ({ns * 1e-9:.3f})"


def format_info(info: dict[str, Any]) -> str:
    """Format the summary as ``ros2 bag info`` lays it out."""
    rate = {
        t["name"]: ("-" if t["rate_hz"] is None else f"{t['rate_hz']:.1f} Hz")
        for t in info["topics"]
    }
    width = max((len(t["name"]) for t in info["topics"]), default=0)
    twidth = max((len(t["type"]) for t in info["topics"]), default=0)
    lines = [
        f"Files:             {', '.join(info['files'])}",
        f"Bag size:          {_size(info['size_bytes'])}",
        f"Storage id:        {info['storage_identifier']}"
        + (f" (rosbag2 format {info['version']})" if info["version"] else ""),
        f"Duration:          {info['duration_s']:.3f} s",
        f"Start:             {_time(info['start_ns'])}",
        f"End:               {_time(info['end_ns'])}",
        f"Messages:          {info['message_count']}",
        f"Compression:       {info['compression']} ({info['chunk_count']} chunks)",
        "Topic information:",
    ]
    for t in info["topics"]:
        lines.append(
            f"  {t['name']:<{width}}  {t['type']:<{twidth}}  count {t['count']:>8}"
            f"  {rate[t['name']]:>10}"
        )
    return "\n".join(lines)
