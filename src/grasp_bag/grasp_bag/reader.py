"""Read rosbag2 MCAP bags without ROS: topics, counts, raw CDR and decoded messages.

A bag is a directory holding ``metadata.yaml`` (rosbag2 format, any version up to 9) and
the ``.mcap`` files it lists, or a single ``.mcap`` file. Messages are decoded with the
``rosbags`` typestore of ROS 2 Jazzy; types the store does not know are registered from
the message definitions stored in the bag (``ros2msg`` schemas), so decoded messages
give attribute access (``msg.wrench.force.z``, ``msg.header.stamp.sec``).

Every problem with the input (no such path, no ``metadata.yaml``, not an MCAP file, a
file cut short by a crash, an undecodable type) raises :class:`BagError` with a message
that names the file and the problem; nothing else escapes from :func:`open_bag`.

The module imports no ROS so replay sources, plotting and offline analysis share it.
"""

from __future__ import annotations

import heapq
import itertools
import os
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import yaml
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

MCAP_MAGIC = b"\x89MCAP0\r\n"
_FOOTER_RECORD_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, length, summary_start, offset_start, crc
_FOOTER_OPCODE = 0x02


class BagError(Exception):
    """The bag cannot be read; the message says which file and why."""


class RawMessage(NamedTuple):
    """One stored message, still serialised (CDR)."""

    topic: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag."""

    name: str
    type: str
    count: int
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class _McapFile:
    path: Path
    channels: dict[int, Channel]
    schemas: dict[int, Schema]
    counts: dict[int, int]
    start_ns: int
    end_ns: int
    chunk_count: int
    compression: set[str]
    metadata_records: dict[str, dict[str, str]]


def _check_mcap_file(path: Path) -> Footer:
    """Validate magic bytes and footer of ``path``; return the footer or raise BagError."""
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(len(MCAP_MAGIC))
        if head != MCAP_MAGIC:
            raise BagError(
                f"{path.name} is not an MCAP file: it does not start with the MCAP "
                f"magic bytes (found {head[:8]!r})"
            )
        tail_size = _FOOTER_RECORD_SIZE + len(MCAP_MAGIC)
        if size < len(MCAP_MAGIC) + tail_size:
            raise BagError(
                f"{path.name} is truncated after byte {size}: no summary section; "
                f"run 'grasp_bag recover'"
            )
        f.seek(size - tail_size)
        tail = f.read(tail_size)
    if tail[-len(MCAP_MAGIC) :] != MCAP_MAGIC or tail[0] != _FOOTER_OPCODE:
        raise BagError(
            f"{path.name} is truncated after byte {size}: no summary section; "
            f"run 'grasp_bag recover'"
        )
    summary_start, summary_offset_start, crc = struct.unpack_from("<QQI", tail, 9)
    if summary_start >= size or summary_offset_start >= size:
        raise BagError(f"{path.name} is corrupt: its footer points past the end of the file")
    return Footer(
        summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc
    )


def _read_mcap_summary(path: Path) -> _McapFile:
    footer = _check_mcap_file(path)
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary() if footer.summary_start else None
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except (McapError, struct.error, ValueError, EOFError) as exc:
        raise BagError(
            f"{path.name} is corrupt: its summary section cannot be read ({exc})"
        ) from None
    if summary is None:
        return _scan_mcap(path)
    stats = summary.statistics
    counts = dict(stats.channel_message_counts) if stats else {}
    if stats is None:  # no statistics record: count from the message indexes
        for _, _, m in _iter_file(path, None):
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    compression = {c.compression or "none" for c in summary.chunk_indexes}
    start = (
        stats.message_start_time
        if stats
        else min((c.message_start_time for c in summary.chunk_indexes), default=0)
    )
    end = (
        stats.message_end_time
        if stats
        else max((c.message_end_time for c in summary.chunk_indexes), default=0)
    )
    return _McapFile(
        path,
        dict(summary.channels),
        dict(summary.schemas),
        counts,
        start,
        end,
        len(summary.chunk_indexes),
        compression,
        metadata,
    )


def _scan_mcap(path: Path) -> _McapFile:
    """Build the summary of an MCAP file without a summary section by reading it through."""
    channels: dict[int, Channel] = {}
    schemas: dict[int, Schema] = {}
    counts: dict[int, int] = {}
    start, end, chunks = 2**63 - 1, 0, 0
    try:
        with path.open("rb") as f:
            for record in StreamReader(f, emit_chunks=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                    start = min(start, record.log_time)
                    end = max(end, record.log_time)
    except (McapError, struct.error, ValueError, EOFError) as exc:
        raise BagError(f"{path.name} is corrupt ({exc}); run 'grasp_bag recover'") from None
    return _McapFile(
        path, channels, schemas, counts, start if counts else 0, end, chunks, set(), {}
    )


def _iter_file(path: Path, topics: set[str] | None):
    """Yield ``(schema, channel, message)`` of one file in log-time order.

    When the chunks do not overlap in time (a recorder writes them so) they are read in
    order and sorted one at a time, which is faster than the reader's general k-way merge.
    """
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        chunks = (
            sorted(summary.chunk_indexes, key=lambda c: c.message_start_time) if summary else []
        )
        if not chunks or any(
            b.message_start_time < a.message_end_time for a, b in itertools.pairwise(chunks)
        ):
            yield from reader.iter_messages(
                topics=sorted(topics) if topics is not None else None, log_time_order=True
            )
            return
        channels = summary.channels
        wanted = (
            None if topics is None else {cid for cid, ch in channels.items() if ch.topic in topics}
        )
        for index in chunks:
            if (
                wanted is not None
                and index.message_index_offsets
                and not (wanted & index.message_index_offsets.keys())
            ):
                continue
            f.seek(index.chunk_start_offset + 1 + 8)
            chunk = Chunk.read(ReadDataStream(f))
            messages = [
                r
                for r in breakup_chunk(chunk)
                if isinstance(r, Message) and (wanted is None or r.channel_id in wanted)
            ]
            messages.sort(key=_log_time)
            for m in messages:
                yield None, channels[m.channel_id], m


def _log_time(message: Message) -> int:
    return message.log_time


def _load_metadata(bag_dir: Path) -> dict[str, Any]:
    meta_path = bag_dir / "metadata.yaml"
    if not meta_path.is_file():
        mcaps = sorted(bag_dir.glob("*.mcap"))
        hint = f"; if the recorder was killed, run 'grasp_bag recover {bag_dir}'" if mcaps else ""
        raise BagError(f"{bag_dir} is not a rosbag2 bag: it has no metadata.yaml{hint}")
    try:
        doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise BagError(f"{meta_path} is not valid YAML ({str(exc).splitlines()[0]})") from None
    info = doc.get("rosbag2_bagfile_information") if isinstance(doc, dict) else None
    if not isinstance(info, dict):
        raise BagError(f"{meta_path} has no 'rosbag2_bagfile_information' section")
    storage = info.get("storage_identifier")
    if storage != "mcap":
        raise BagError(f"{meta_path}: storage '{storage}' is not supported (only 'mcap')")
    files = info.get("relative_file_paths")
    if not isinstance(files, list) or not files:
        raise BagError(f"{meta_path} lists no storage files (relative_file_paths)")
    for name in files:
        if not (bag_dir / str(name)).is_file():
            raise BagError(f"{meta_path} lists '{name}', which does not exist in {bag_dir}")
    return info


def _qos_from_channel(channel: Channel) -> list[dict[str, Any]]:
    text = channel.metadata.get("offered_qos_profiles", "")
    if not text:
        return []
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError:
        return []
    return value if isinstance(value, list) else []


class BagReader:
    """An opened bag: summary from the MCAP summary sections, messages on demand.

    Use :func:`open_bag` to build one.
    """

    def __init__(
        self, path: Path, files: list[_McapFile], metadata: dict[str, Any] | None, typestore: Any
    ) -> None:
        self.path = path
        self.metadata = metadata
        self._files = files
        self.typestore = typestore
        topics: dict[str, TopicInfo] = {}
        meta_qos: dict[str, list[dict[str, Any]]] = {}
        if metadata:
            for entry in metadata.get("topics_with_message_count") or []:
                tm = entry.get("topic_metadata", {})
                qos = tm.get("offered_qos_profiles", [])
                if isinstance(qos, str):  # format version <= 8 stores a YAML string
                    qos = yaml.safe_load(qos) or []
                meta_qos[tm.get("name", "")] = qos
        for mf in files:
            for cid, ch in mf.channels.items():
                schema = mf.schemas.get(ch.schema_id)
                msgtype = schema.name if schema else ch.metadata.get("type", "")
                old = topics.get(ch.topic)
                count = mf.counts.get(cid, 0) + (old.count if old else 0)
                qos = meta_qos.get(ch.topic) or _qos_from_channel(ch)
                topics[ch.topic] = TopicInfo(ch.topic, msgtype, count, ch.message_encoding, qos)
        self._topics = topics

    # --- summary -------------------------------------------------------------------------
    def topics(self) -> dict[str, str]:
        """Topic name -> ROS 2 type name (``geometry_msgs/msg/WrenchStamped``)."""
        return {name: t.type for name, t in self._topics.items()}

    def topic_info(self, topic: str) -> TopicInfo:
        """Type, count and offered QoS profiles of one topic."""
        try:
            return self._topics[topic]
        except KeyError:
            raise BagError(f"{self.path} has no topic {topic}") from None

    def count(self, topic: str | None = None) -> int:
        """Count the messages on ``topic`` (all topics when None)."""
        if topic is None:
            return sum(t.count for t in self._topics.values())
        return self.topic_info(topic).count

    @property
    def files(self) -> list[Path]:
        """The MCAP files of the bag."""
        return [f.path for f in self._files]

    @property
    def start_ns(self) -> int:
        """Log time of the first message, ns."""
        starts = [f.start_ns for f in self._files if sum(f.counts.values())]
        return min(starts) if starts else 0

    @property
    def end_ns(self) -> int:
        """Log time of the last message, ns."""
        ends = [f.end_ns for f in self._files if sum(f.counts.values())]
        return max(ends) if ends else 0

    @property
    def duration_s(self) -> float:
        """Time from the first to the last message, s."""
        return (self.end_ns - self.start_ns) * 1e-9

    @property
    def size_bytes(self) -> int:
        """Total size of the MCAP files, bytes."""
        return sum(f.path.stat().st_size for f in self._files)

    @property
    def chunk_count(self) -> int:
        """Number of MCAP chunks."""
        return sum(f.chunk_count for f in self._files)

    @property
    def compression(self) -> str:
        """Chunk compression: ``none``, ``zstd``, ``lz4`` (or several, comma separated)."""
        kinds = set().union(*(f.compression for f in self._files)) if self._files else set()
        return ",".join(sorted(kinds)) if kinds else "none"

    # --- messages ------------------------------------------------------------------------
    def raw_messages(self, topics: Iterable[str] | None = None) -> Iterator[RawMessage]:
        """Yield serialised messages in log-time order, optionally only of ``topics``."""
        wanted = self._select(topics)
        streams = [self._raw_file(f.path, wanted) for f in self._files]
        if len(streams) == 1:
            yield from streams[0]
        else:
            yield from heapq.merge(*streams, key=lambda m: m.log_time_ns)

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[tuple[str, int, Any]]:
        """``(topic, log_time_ns, msg)`` in log-time order with decoded messages."""
        deserialize = self.typestore.deserialize_cdr
        types = self.topics()
        for raw in self.raw_messages(topics):
            msgtype = types[raw.topic]
            try:
                msg = deserialize(raw.data, msgtype)
            except Exception as exc:  # rosbags raises several error types on bad CDR
                raise BagError(
                    f"{self.path}: a message on {raw.topic} at {raw.log_time_ns} ns "
                    f"cannot be decoded as {msgtype} ({exc})"
                ) from None
            yield raw.topic, raw.log_time_ns, msg

    def _select(self, topics: Iterable[str] | None) -> set[str] | None:
        if topics is None:
            return None
        wanted = set(topics)
        unknown = wanted - set(self._topics)
        if unknown:
            raise BagError(
                f"{self.path} has no topic {', '.join(sorted(unknown))} "
                f"(it has {', '.join(sorted(self._topics)) or 'no topics'})"
            )
        return wanted

    def _raw_file(self, path: Path, wanted: set[str] | None) -> Iterator[RawMessage]:
        try:
            for _, channel, m in _iter_file(path, wanted):
                yield RawMessage(channel.topic, m.log_time, m.publish_time, m.data)
        except (McapError, struct.error, ValueError, EOFError, OSError) as exc:
            raise BagError(f"{path.name} is corrupt ({exc}); run 'grasp_bag recover'") from None

    def close(self) -> None:
        """Nothing stays open between calls; kept for use as a context manager."""

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_typestore(files: list[_McapFile], source: str | os.PathLike[str] = "") -> Any:
    """Return the Jazzy typestore plus the bag's own message definitions for types it lacks.

    Raises BagError naming the topic when a type is neither known nor defined in the bag.
    """
    store = get_typestore(Stores.ROS2_JAZZY)
    for mf in files:
        for ch in mf.channels.values():
            schema = mf.schemas.get(ch.schema_id)
            msgtype = schema.name if schema else ""
            if msgtype in store.fielddefs:
                continue
            if schema is None or schema.encoding != "ros2msg" or not schema.data:
                what = f"type '{msgtype}'" if msgtype else "no type"
                raise BagError(
                    f"{mf.path.name}: topic {ch.topic} has {what} and no message "
                    f"definition in the bag, and it is not a known ROS 2 Jazzy type"
                )
            try:
                defs = get_types_from_msg(schema.data.decode("utf-8"), msgtype)
                store.register({k: v for k, v in defs.items() if k not in store.fielddefs})
            except Exception as exc:  # rosbags raises its own parser errors
                raise BagError(
                    f"{mf.path.name}: the message definition of {msgtype} (topic "
                    f"{ch.topic}) cannot be parsed ({exc})"
                ) from None
    return store


def open_bag(path: str | os.PathLike[str], check_types: bool = True) -> BagReader:
    """Open a bag directory (with ``metadata.yaml``) or a single ``.mcap`` file.

    Parameters
    ----------
    path
        Bag directory or MCAP file.
    check_types
        Require that every topic's type can be decoded (known to the Jazzy typestore or
        defined in the bag); raise BagError otherwise.

    Raises
    ------
    BagError
        Missing path or metadata, not an MCAP file, truncated or corrupt file, unknown type.
    """
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p} does not exist")
    metadata = None
    if p.is_dir():
        metadata = _load_metadata(p)
        mcap_paths = [p / str(name) for name in metadata["relative_file_paths"]]
    else:
        mcap_paths = [p]
    files = []
    for mp in mcap_paths:
        try:
            files.append(_read_mcap_summary(mp))
        except OSError as exc:
            raise BagError(f"{mp} cannot be read ({exc.strerror})") from None
    typestore = make_typestore(files, p) if check_types else get_typestore(Stores.ROS2_JAZZY)
    return BagReader(p, files, metadata, typestore)


__all__ = [
    "BagError",
    "BagReader",
    "RawMessage",
    "TopicInfo",
    "make_typestore",
    "open_bag",
]
