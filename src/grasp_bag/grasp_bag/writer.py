"""Write rosbag2 MCAP bags (format version 9) from serialised CDR messages; no ROS needed.

The layout is the one ``ros2 bag record -s mcap`` produces: a directory ``NAME/`` with
``NAME_0.mcap`` (profile ``ros2``, one ``ros2msg`` schema per type, one ``cdr`` channel
per topic whose metadata carries ``offered_qos_profiles`` and ``topic_type_hash``, a
``rosbag2`` metadata record) and ``metadata.yaml``.

Chunks are closed when they reach ``chunk_size`` bytes or when their first message is
``chunk_duration_s`` old, and every closed chunk is handed to the operating system at
once, so a killed recorder loses at most the chunk being filled (see ``recover``).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import yaml
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_typestore

BAG_FORMAT_VERSION = 9
INFINITE_DURATION = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE
_MESSAGE_RECORD_OVERHEAD = 31  # opcode, length, channel id, sequence, log and publish time
COMPRESSIONS = {
    "none": CompressionType.NONE,
    "zstd": CompressionType.ZSTD,
    "lz4": CompressionType.LZ4,
}


class BagWriteError(Exception):
    """The bag cannot be written (target exists, unknown type, bad option)."""


def qos_profile(
    reliability: str, durability: str, depth: int, history: str = "keep_last"
) -> dict[str, Any]:
    """Convert a QoS profile to what rosbag2 format 9 stores in ``offered_qos_profiles``."""
    return {
        "history": history,
        "depth": int(depth),
        "reliability": reliability,
        "durability": durability,
        "deadline": dict(INFINITE_DURATION),
        "lifespan": dict(INFINITE_DURATION),
        "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE_DURATION),
        "avoid_ros_namespace_conventions": False,
    }


CONTRACT_QOS: dict[str, dict[str, Any]] = {
    "stream": qos_profile("reliable", "volatile", 5),
    "reliable": qos_profile("reliable", "volatile", 10),
    "transient_local": qos_profile("reliable", "transient_local", 1),
}


def qos_yaml(profiles: Sequence[dict[str, Any]]) -> str:
    """``offered_qos_profiles`` as the YAML string stored in MCAP channel metadata."""
    if not profiles:
        return ""
    return yaml.safe_dump(list(profiles), sort_keys=False, default_flow_style=False).strip()


def _library() -> str:
    try:
        return f"grasp_bag (mcap-python {version('mcap')})"
    except PackageNotFoundError:  # pragma: no cover - mcap is a hard dependency
        return "grasp_bag"


@dataclass
class TopicRecord:
    """A topic written to the bag and its running statistics."""

    name: str
    type: str
    channel_id: int
    offered_qos_profiles: list[dict[str, Any]]
    type_hash: str
    count: int = 0


@dataclass
class BagSummary:
    """What :meth:`BagWriter.close` wrote."""

    path: Path
    mcap_path: Path
    message_count: int
    start_ns: int
    end_ns: int
    topics: list[TopicRecord] = field(default_factory=list)
    chunk_count: int = 0


def build_metadata(
    file_name: str,
    topics: Sequence[TopicRecord],
    start_ns: int,
    end_ns: int,
    ros_distro: str = "jazzy",
) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` of ``metadata.yaml`` in format version 9."""
    count = sum(t.count for t in topics)
    start = start_ns if count else 0
    duration = max(0, end_ns - start_ns) if count else 0
    return {
        "version": BAG_FORMAT_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.name,
                    "type": t.type,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": list(t.offered_qos_profiles),
                    "type_description_hash": t.type_hash,
                },
                "message_count": t.count,
            }
            for t in topics
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }
        ],
        "custom_data": None,
        "ros_distro": ros_distro,
    }


def write_metadata_yaml(bag_dir: Path, info: dict[str, Any]) -> Path:
    """Write ``metadata.yaml`` atomically (temporary file, then rename)."""
    path = bag_dir / "metadata.yaml"
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(
        yaml.safe_dump(
            {"rosbag2_bagfile_information": info}, sort_keys=False, default_flow_style=False
        ),
        encoding="utf-8",
    )
    tmp.replace(path)
    return path


class BagWriter:
    """Append serialised messages to a new rosbag2 MCAP bag.

    Parameters
    ----------
    out_dir
        Bag directory to create; it must not exist or be empty.
    compression
        Chunk compression: ``none``, ``zstd`` or ``lz4``.
    chunk_size
        Close a chunk once it holds this many bytes of records.
    chunk_duration_s
        Close a chunk once its first message is this old (wall time); bounds the data a
        crash can lose in time as ``chunk_size`` bounds it in bytes. ``None``: size only.
    typestore
        rosbags typestore giving message definitions and type hashes (Jazzy by default).
    file_name
        Name of the MCAP file inside ``out_dir`` (``<dir name>_0.mcap`` as ros2 bag does).
    """

    def __init__(
        self,
        out_dir: str | os.PathLike[str],
        *,
        compression: str = "none",
        chunk_size: int = 1 << 20,
        chunk_duration_s: float | None = 1.0,
        typestore: Any = None,
        ros_distro: str = "jazzy",
        file_name: str | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if compression not in COMPRESSIONS:
            raise BagWriteError(
                f"compression must be one of {', '.join(COMPRESSIONS)}, not '{compression}'"
            )
        if chunk_size < 1024:
            raise BagWriteError(f"chunk size must be at least 1024 bytes, not {chunk_size}")
        if chunk_duration_s is not None and chunk_duration_s <= 0:
            raise BagWriteError(f"chunk duration must be > 0 s, not {chunk_duration_s}")
        self.path = Path(out_dir)
        if self.path.exists() and (not self.path.is_dir() or any(self.path.iterdir())):
            raise BagWriteError(f"{self.path} exists already and is not an empty directory")
        self.path.mkdir(parents=True, exist_ok=True)
        self.compression = compression
        self.chunk_size = int(chunk_size)
        self.chunk_duration_s = chunk_duration_s
        self.ros_distro = ros_distro
        self.typestore = typestore or get_typestore(Stores.ROS2_JAZZY)
        self.mcap_path = self.path / (file_name or f"{self.path.name}_0.mcap")
        self._clock = clock
        self._stream = self.mcap_path.open("wb")
        self._writer = Writer(
            self._stream, chunk_size=1 << 62, compression=COMPRESSIONS[compression]
        )
        self._writer.start(profile="ros2", library=_library())
        self._schemas: dict[str, int] = {}
        self._topics: dict[int, TopicRecord] = {}
        self._by_name: dict[str, TopicRecord] = {}
        self._chunk_bytes = 0
        self._chunk_opened: float | None = None
        self.chunk_count = 0
        self.start_ns = 2**63 - 1
        self.end_ns = 0
        self.message_count = 0
        self._closed = False

    # --- topics --------------------------------------------------------------------------
    def add_topic(
        self,
        name: str,
        msgtype: str,
        offered_qos_profiles: Sequence[dict[str, Any]] = (),
        msgdef: str | None = None,
        type_hash: str | None = None,
    ) -> int:
        """Register a topic (channel) and, once per type, its schema; return the channel id.

        ``msgdef``/``type_hash`` are needed only for types the typestore does not know.
        """
        if name in self._by_name:
            raise BagWriteError(f"topic {name} was added twice")
        if msgdef is None:
            if msgtype not in self.typestore.fielddefs:
                raise BagWriteError(f"no message definition for type '{msgtype}' of {name}")
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
        if type_hash is None:
            type_hash = (
                self.typestore.hash_rihs01(msgtype) if msgtype in self.typestore.fielddefs else ""
            )
        schema_id = self._schemas.get(msgtype)
        if schema_id is None:
            schema_id = self._writer.register_schema(msgtype, "ros2msg", msgdef.encode())
            self._schemas[msgtype] = schema_id
        qos = [dict(p) for p in offered_qos_profiles]
        channel_id = self._writer.register_channel(
            name,
            "cdr",
            schema_id,
            {"offered_qos_profiles": qos_yaml(qos), "topic_type_hash": type_hash},
        )
        record = TopicRecord(name, msgtype, channel_id, qos, type_hash)
        self._topics[channel_id] = record
        self._by_name[name] = record
        return channel_id

    @property
    def topics(self) -> list[TopicRecord]:
        """Topics in the order they were added."""
        return list(self._topics.values())

    # --- messages ------------------------------------------------------------------------
    def write(
        self, channel_id: int, log_time_ns: int, data: bytes, publish_time_ns: int | None = None
    ) -> None:
        """Append one serialised message (log time = time of reception, ns)."""
        self._topics[channel_id].count += 1
        self._writer.add_message(
            channel_id,
            log_time_ns,
            data,
            log_time_ns if publish_time_ns is None else publish_time_ns,
        )
        self.message_count += 1
        if log_time_ns < self.start_ns:
            self.start_ns = log_time_ns
        if log_time_ns > self.end_ns:
            self.end_ns = log_time_ns
        if self._chunk_opened is None:
            self._chunk_opened = self._clock()
        self._chunk_bytes += len(data) + _MESSAGE_RECORD_OVERHEAD
        if self._chunk_bytes >= self.chunk_size:
            self.flush_chunk()

    def poll(self) -> None:
        """Close the open chunk if it is older than ``chunk_duration_s`` (call when idle)."""
        if (
            self.chunk_duration_s is not None
            and self._chunk_opened is not None
            and self._clock() - self._chunk_opened >= self.chunk_duration_s
        ):
            self.flush_chunk()

    def flush_chunk(self) -> None:
        """Write the open chunk (compressed) with its message index and flush the file."""
        if self._chunk_opened is None:
            return
        self._writer.flush()
        self.chunk_count += 1
        self._chunk_bytes = 0
        self._chunk_opened = None

    # --- end -----------------------------------------------------------------------------
    def close(self) -> BagSummary:
        """Write the last chunk, the summary section and ``metadata.yaml``."""
        if self._closed:
            raise BagWriteError(f"{self.path} is closed already")
        self.flush_chunk()
        info = build_metadata(
            self.mcap_path.name, self.topics, self.start_ns, self.end_ns, self.ros_distro
        )
        self._writer.add_metadata(
            "rosbag2",
            {
                "serialized_metadata": yaml.safe_dump(
                    info, sort_keys=False, default_flow_style=False
                )
            },
        )
        self._writer.finish()
        self._stream.close()
        self._closed = True
        write_metadata_yaml(self.path, info)
        return BagSummary(
            self.path,
            self.mcap_path,
            self.message_count,
            self.start_ns if self.message_count else 0,
            self.end_ns,
            self.topics,
            self.chunk_count,
        )

    def abort(self) -> None:
        """Close the file without summary (used on errors; the bag can be recovered)."""
        if not self._closed:
            self._stream.close()
            self._closed = True
