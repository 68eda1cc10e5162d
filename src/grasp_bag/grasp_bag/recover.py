"""``grasp_bag recover``: make a bag whole again after its recorder was killed.

A recorder killed by SIGKILL or a power cut leaves an MCAP file without summary section
and footer, and no ``metadata.yaml``. The file is read front to back; every complete
record is kept (schemas, channels and every chunk whose bytes are all there and whose
CRC matches) and reading stops at the first incomplete or corrupt record. The kept
messages are written to a new MCAP file with chunk index, statistics and summary, and
``metadata.yaml`` is rebuilt (topics with types, counts, offered QoS, time span).

What is lost is the part that never reached the file: the chunk being filled (at most
``--chunk-size`` bytes and, with the recorder's default, one second of messages) plus
what was still in the recorder's queue.
"""

from __future__ import annotations

import os
import shutil
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, DataEnd, Footer, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from grasp_bag.reader import MCAP_MAGIC, BagError

from .writer import BagWriter

_READ_ERRORS = (
    McapError,
    EOFError,
    struct.error,
    ValueError,
    KeyError,
    UnicodeDecodeError,
    MemoryError,
)


@dataclass
class RecoverReport:
    """What :func:`recover` kept."""

    source: Path
    bag: Path
    messages: int
    chunks: int
    topics: int
    bytes_kept: int
    bytes_total: int
    was_complete: bool
    stop_reason: str

    def summary(self) -> str:
        """One paragraph for the terminal."""
        state = (
            "the file was complete"
            if self.was_complete
            else f"reading stopped at byte {self.bytes_kept} of {self.bytes_total}: "
            f"{self.stop_reason}"
        )
        return (
            f"recovered {self.messages} messages on {self.topics} topics from "
            f"{self.chunks} complete chunks of {self.source.name} into {self.bag} "
            f"({state})"
        )


def _find_source(path: Path) -> tuple[Path, Path]:
    """(bag directory, mcap file) for a bag directory or an .mcap path."""
    if not path.exists():
        raise BagError(f"{path} does not exist")
    if path.is_file():
        return path.parent, path
    listed: list[str] = []
    meta = path / "metadata.yaml"
    if meta.is_file():
        try:
            info = yaml.safe_load(meta.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            listed = [str(f) for f in info.get("relative_file_paths") or []]
        except (yaml.YAMLError, TypeError, KeyError, UnicodeDecodeError):
            listed = []
    candidates = [path / f for f in listed if (path / f).is_file()] or sorted(path.glob("*.mcap"))
    if not candidates:
        raise BagError(f"{path} holds no .mcap file to recover")
    if len(candidates) > 1:
        raise BagError(
            f"{path} holds several .mcap files ({', '.join(c.name for c in candidates)})"
            f"; recover them one at a time"
        )
    return path, candidates[0]


ORIG_SUFFIX = ".orig"


def _check_in_place(source: Path, backup: Path) -> None:
    """Refuse an in-place recovery that would lose an original (BagError)."""
    if source.name.endswith(ORIG_SUFFIX):
        raise BagError(
            f"{source.name} is the original kept by an earlier recovery; recover "
            f"it into a new bag with -o OUT"
        )
    if backup.exists():
        raise BagError(
            f"{backup.name} exists: an earlier in-place recovery kept the original "
            f"there and a second one would replace it; recover into a new bag with "
            f"-o OUT, or move {backup.name} away first"
        )


def recover(
    path: str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    chunk_size: int = 1 << 20,
) -> RecoverReport:
    """Rewrite the complete part of a damaged bag as a valid bag.

    Parameters
    ----------
    path
        Bag directory or ``.mcap`` file.
    out
        New bag directory. None: repair in place (the original file is kept beside the
        new one as ``<name>.orig``; refused when that file exists already, so an original
        is never replaced).
    chunk_size
        Chunk size of the rewritten file, bytes.

    Raises
    ------
    BagError
        No such path, not an MCAP file, no complete chunk in the file, or an in-place
        recovery whose ``.orig`` exists already.
    """
    bag_dir, source = _find_source(Path(path))
    backup = source.with_name(source.name + ORIG_SUFFIX)
    if out is None:
        _check_in_place(source, backup)
    with source.open("rb") as f:
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise BagError(
                f"{source.name} is not an MCAP file: it does not start with the "
                f"MCAP magic bytes; nothing can be recovered"
            )
    total = source.stat().st_size
    target = Path(out) if out is not None else bag_dir / ".grasp_bag_recover"
    if out is None and target.exists():
        shutil.rmtree(target)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    compression = "none"
    writer: BagWriter | None = None
    mapping: dict[int, int] = {}
    kept, chunks, complete, reason = len(MCAP_MAGIC), 0, False, "end of file"
    pending: list[Message] = []

    def write_messages(messages: list[Message]) -> None:
        nonlocal writer
        if writer is None:
            writer = BagWriter(
                target,
                compression=compression,
                chunk_size=chunk_size,
                chunk_duration_s=None,
                file_name=source.name if out is None else None,
            )
        for m in messages:
            cid = mapping.get(m.channel_id)
            if cid is None:
                ch = channels[m.channel_id]
                schema = schemas.get(ch.schema_id)
                if schema is None:
                    raise BagError(f"{source.name}: channel {ch.topic} has no schema")
                qos = yaml.safe_load(ch.metadata.get("offered_qos_profiles") or "[]") or []
                cid = writer.add_topic(
                    ch.topic,
                    schema.name,
                    qos,
                    msgdef=schema.data.decode("utf-8"),
                    type_hash=ch.metadata.get("topic_type_hash"),
                )
                mapping[m.channel_id] = cid
            writer.write(cid, m.log_time, m.data, m.publish_time)

    try:
        with source.open("rb") as f:
            records = StreamReader(f, emit_chunks=True).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    break
                except _READ_ERRORS as exc:
                    reason = f"incomplete or corrupt record ({type(exc).__name__}: {exc})"
                    break
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except _READ_ERRORS as exc:
                        reason = f"corrupt chunk ({type(exc).__name__}: {exc})"
                        break
                    if chunks == 0 and record.compression:
                        compression = record.compression
                    chunks += 1
                    messages = []
                    for r in inner:
                        if isinstance(r, Schema):
                            schemas[r.id] = r
                        elif isinstance(r, Channel):
                            channels[r.id] = r
                        elif isinstance(r, Message):
                            messages.append(r)
                    write_messages(messages)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    pending.append(record)
                    write_messages(pending)
                    pending.clear()
                elif isinstance(record, DataEnd):
                    pass
                elif isinstance(record, Footer):
                    complete = True
                kept = f.tell()
    except BagError:
        if writer is not None:
            writer.abort()
        raise
    if writer is None:
        if out is None and target.exists():
            shutil.rmtree(target)
        raise BagError(
            f"{source.name} holds no complete chunk (stopped at byte {kept} of "
            f"{total}: {reason}); nothing can be recovered"
        )
    summary = writer.close()
    if out is None:  # swap the rewritten file in, keep the original beside it
        try:
            _check_in_place(source, backup)
        except BagError:
            shutil.rmtree(target)
            raise
        source.replace(backup)
        summary.mcap_path.replace(source)
        (target / "metadata.yaml").replace(bag_dir / "metadata.yaml")
        shutil.rmtree(target)
        result_dir = bag_dir
    else:
        result_dir = summary.path
    return RecoverReport(
        source,
        result_dir,
        summary.message_count,
        chunks,
        len(summary.topics),
        kept if not complete else total,
        total,
        complete,
        reason,
    )
