"""``grasp_bag record``: record topics to a rosbag2 MCAP bag without blocking the callbacks.

Each topic gets a raw subscription (the callback receives the CDR bytes, nothing is
deserialised). The callback only appends ``(topic, receive time, bytes)`` to a bounded
queue; a writer thread drains it into :class:`~grasp_bag.writer.BagWriter`.
When the queue is full the message is dropped and counted: the counts are printed on exit
and published in the recorder's ``/diagnostics`` status (level WARN once anything dropped).

Subscriptions use the QoS the graph's own readers use for the topic (best effort for the
streams, reliable, transient local; ``grasp_common.qos.reader_for``) with a deep history
(``depth``) so a briefly busy recorder does not lose samples in the DDS reader; topics
outside the contract take the QoS their publishers offer. A
discovery timer subscribes to topics that appear later (names given on the command line
whose type is not known yet, and every new topic with ``--all``) and downgrades a
subscription that a new best-effort or volatile publisher could not match.
"""

from __future__ import annotations

import collections
import contextlib
import importlib
import os
import struct
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from grasp_common import contract
from grasp_common.entry import forget_unhandled_interrupt

from .writer import CONTRACT_QOS, INFINITE_DURATION, BagWriteError, BagWriter

#: Topics never recorded by ``--all`` unless named explicitly.
EXCLUDED_BY_DEFAULT = ("/rosout", "/parameter_events")
_INFINITE_NS = 9223372036854775807


@dataclass
class TopicCounters:
    """Per-topic counts of one recording."""

    name: str
    type: str
    received: int = 0
    dropped: int = 0


@dataclass
class RecordStats:
    """Outcome of a recording."""

    path: Path
    received: int
    written: int
    dropped: int
    topics: list[TopicCounters] = field(default_factory=list)
    error: str | None = None

    def summary(self) -> str:
        """One line for the terminal."""
        text = (
            f"wrote {self.written} messages on "
            f"{sum(1 for t in self.topics if t.received)} topics to {self.path}"
        )
        if self.dropped:
            worst = sorted(self.topics, key=lambda t: -t.dropped)[:3]
            text += (
                f"; DROPPED {self.dropped} messages (queue full: "
                + ", ".join(f"{t.name} {t.dropped}" for t in worst if t.dropped)
                + ")"
            )
        else:
            text += "; 0 dropped"
        if self.error:
            text += f"; ERROR: {self.error}"
        return text


class _Topic:
    """State of one recorded topic (shared by the executor and the writer thread)."""

    __slots__ = (
        "channel_id",
        "contract_qos",
        "dropped",
        "has_header",
        "msg_class",
        "name",
        "offered",
        "qos_key",
        "received",
        "subscription",
        "type",
    )

    def __init__(
        self, name: str, msgtype: str, msg_class: Any, contract_qos: str | None, has_header: bool
    ) -> None:
        self.name = name
        self.type = msgtype
        self.msg_class = msg_class
        self.contract_qos = contract_qos
        self.has_header = has_header
        self.subscription: Any = None
        self.qos_key: tuple[str, str] | None = None
        self.channel_id: int | None = None
        self.offered: list[dict[str, Any]] | None = None
        self.received = 0
        self.dropped = 0


def _message_class(msgtype: str) -> Any:
    pkg, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def _duration_dict(duration: Any) -> dict[str, int]:
    ns = int(duration.nanoseconds)
    if ns <= 0 or ns >= _INFINITE_NS:
        return dict(INFINITE_DURATION)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def qos_to_dict(qos: Any) -> dict[str, Any]:
    """Convert an rclpy ``QoSProfile`` to a rosbag2 format-9 ``offered_qos_profiles`` entry."""
    return {
        "history": qos.history.name.lower(),
        "depth": int(qos.depth),
        "reliability": qos.reliability.name.lower(),
        "durability": qos.durability.name.lower(),
        "deadline": _duration_dict(qos.deadline),
        "lifespan": _duration_dict(qos.lifespan),
        "liveliness": qos.liveliness.name.lower(),
        "liveliness_lease_duration": _duration_dict(qos.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions),
    }


def _contract_entry(name: str) -> contract.Topic | None:
    for candidate in (name, name.lstrip("/")):
        try:
            return contract.topic(candidate)
        except KeyError:
            continue
    return None


def _find_msgdef(msgtype: str, typestore: Any) -> bool:
    """Register ``msgtype`` (and what it uses) from ``share/<pkg>/msg/*.msg`` if found."""
    from rosbags.typesys import get_types_from_msg

    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    pending = [msgtype]
    found: dict[str, Any] = {}
    while pending:
        name = pending.pop()
        if name in typestore.fielddefs or name in found:
            continue
        pkg, kind, base = name.split("/")
        path = next(
            (
                Path(p) / "share" / pkg / kind / f"{base}.msg"
                for p in prefixes
                if (Path(p) / "share" / pkg / kind / f"{base}.msg").is_file()
            ),
            None,
        )
        if path is None:
            return False
        defs = get_types_from_msg(path.read_text(encoding="utf-8"), name)
        found.update(defs)
        for _, fields in defs.values():
            for _, (_, ref) in fields:
                for dep in _refs(ref):
                    if dep not in typestore.fielddefs and dep not in found:
                        pending.append(dep)
    typestore.register(found)
    return True


def _refs(desc: Any) -> list[str]:
    """Message type names a rosbags field description refers to."""
    if isinstance(desc, str) and desc.count("/") == 2:
        return [desc]
    if isinstance(desc, tuple):
        return [r for item in desc for r in _refs(item)]
    return []


class Recorder:
    """Record topics of a running graph into a rosbag2 MCAP bag.

    Parameters
    ----------
    node
        Node to attach the subscriptions to, or None to create ``grasp_bag_recorder``
        (rclpy must be initialised). The caller spins the node.
    out_dir
        Bag directory to create.
    topics
        Topic names (relative names resolve in the node's namespace). None: every topic
        of the contract, sim ground truth included.
    all_topics
        Also record every other topic that is or becomes visible in the graph (except
        ``/rosout`` and ``/parameter_events``).
    compression, chunk_size, chunk_duration_s
        MCAP chunking, see :class:`~grasp_bag.writer.BagWriter`.
    queue_size
        Messages the callbacks may queue ahead of the writer; beyond it they are dropped
        and counted. Bounds the recorder's memory.
    use_header_stamp
        Log time = ``header.stamp`` for types with a header (receive time otherwise).
    depth
        History depth of the subscriptions (reliability and durability follow the
        contract or the publishers).
    discovery_period_s
        Period of the poll for new topics and publishers (about 0.6 ms per poll with the
        graph's topics, so 0.25 s costs about 0.2 % of a core).
    """

    def __init__(
        self,
        node: Any | None,
        out_dir: str | os.PathLike[str],
        topics: Sequence[str] | None = None,
        *,
        all_topics: bool = False,
        compression: str = "none",
        chunk_size: int = 1 << 20,
        chunk_duration_s: float = 1.0,
        queue_size: int = 50_000,
        use_header_stamp: bool = False,
        depth: int = 1000,
        discovery_period_s: float = 0.25,
        diagnostics_rate_hz: float = 1.0,
    ) -> None:
        if queue_size < 1:
            raise BagWriteError(f"queue size must be >= 1, not {queue_size}")
        if depth < 1:
            raise BagWriteError(f"subscription depth must be >= 1, not {depth}")
        self._own_node = node is None
        if node is None:
            from rclpy.node import Node

            node = Node("grasp_bag_recorder")
        self.node = node
        self._writer = BagWriter(
            out_dir,
            compression=compression,
            chunk_size=chunk_size,
            chunk_duration_s=chunk_duration_s,
        )
        self.path = self._writer.path
        self._queue: collections.deque = collections.deque()
        self._queue_size = int(queue_size)
        self._use_header_stamp = use_header_stamp
        self._depth = int(depth)
        self._all = all_topics
        self._topics: dict[str, _Topic] = {}
        self._wanted: list[str] = []
        self._failed: set[str] = set()
        self._written = 0
        self.error: str | None = None
        self._stop = threading.Event()
        self._closed = False
        use_sim_time = (
            node.has_parameter("use_sim_time") and node.get_parameter("use_sim_time").value
        )
        clock = node.get_clock()
        self._now = (lambda: clock.now().nanoseconds) if use_sim_time else time.time_ns

        names = list(topics) if topics else []
        if not names:
            names = [t.name for t in contract.TOPICS]
        for name in names:
            resolved = node.resolve_topic_name(name)
            if resolved not in self._wanted:
                self._wanted.append(resolved)
            entry = _contract_entry(name)
            if entry is not None:
                self._subscribe(resolved, entry.type, entry.qos)
        self._thread = threading.Thread(
            target=self._write_loop, name="grasp_bag_writer", daemon=True
        )
        self._thread.start()
        self._discover()
        self._timer = node.create_timer(discovery_period_s, self._discover)
        from grasp_common.runtime import Health

        self._health = Health(
            node, self._report, rate_hz=diagnostics_rate_hz, hardware_id="grasp_bag"
        )

    # --- subscriptions -------------------------------------------------------------------
    def _subscription_qos(self, topic: _Topic, publishers: list[Any]):
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        if topic.contract_qos is not None:
            # The streams are read best effort, as the graph's own nodes read them
            # (grasp_common.qos.reader_for): no acknowledgements at 1 kHz.
            reliable = topic.contract_qos != "stream"
            latched = topic.contract_qos == "transient_local"
        else:
            reliable, latched = True, True
        if publishers:  # never ask more than every publisher offers
            reliable = reliable and all(
                p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers
            )
            latched = latched and all(
                p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers
            )
        elif topic.contract_qos is None:
            latched = False
        key = (
            "reliable" if reliable else "best_effort",
            "transient_local" if latched else "volatile",
        )
        profile = QoSProfile(
            history=HistoryPolicy.KEEP_LAST,
            depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE),
        )
        return key, profile

    def _subscribe(self, name: str, msgtype: str, contract_qos: str | None) -> None:
        if name in self._topics or name in self._failed:
            return
        try:
            msg_class = _message_class(msgtype)
        except (ImportError, AttributeError, ValueError):
            self._warn(f"not recording {name}: type {msgtype} is not importable here")
            self._failed.add(name)
            return
        store = self._writer.typestore
        if msgtype not in store.fielddefs and not _find_msgdef(msgtype, store):
            self._warn(f"not recording {name}: no message definition found for {msgtype}")
            self._failed.add(name)
            return
        fields = store.fielddefs[msgtype][1]
        has_header = bool(fields) and fields[0][1][1] == "std_msgs/msg/Header"
        topic = _Topic(name, msgtype, msg_class, contract_qos, has_header)
        self._topics[name] = topic
        self._create_subscription(topic, self.node.get_publishers_info_by_topic(name))

    def _create_subscription(self, topic: _Topic, publishers: list[Any]) -> None:
        key, profile = self._subscription_qos(topic, publishers)
        if topic.subscription is not None:
            self.node.destroy_subscription(topic.subscription)
        topic.qos_key = key
        topic.subscription = self.node.create_subscription(
            topic.msg_class, topic.name, self._callback(topic), profile, raw=True
        )

    def _callback(self, topic: _Topic):
        queue = self._queue
        limit = self._queue_size
        now = self._now
        append = queue.append

        def on_message(data: bytes) -> None:
            stamp = now()
            topic.received += 1
            if topic.offered is None:
                topic.offered = self._offered_qos(topic)
            if len(queue) >= limit:
                topic.dropped += 1
                return
            append((topic, stamp, data))

        return on_message

    def _offered_qos(self, topic: _Topic) -> list[dict[str, Any]]:
        try:
            infos = self.node.get_publishers_info_by_topic(topic.name)
        except Exception:  # graph query during shutdown
            infos = []
        profiles = [
            qos_to_dict(i.qos_profile)
            for i in infos
            if i.node_name != self.node.get_name() or i.node_namespace != self.node.get_namespace()
        ]
        if not profiles and topic.contract_qos is not None:
            profiles = [dict(CONTRACT_QOS[topic.contract_qos])]
        return profiles

    def _discover(self) -> None:
        """Subscribe to late topics; downgrade subscriptions new publishers cannot match."""
        if self._closed:
            return
        try:
            graph = dict(self.node.get_topic_names_and_types())
        except Exception:  # context shutting down
            return
        for name, types in graph.items():
            if name in self._topics or name in self._failed or not types:
                continue
            hidden = any(part.startswith("_") for part in name.split("/"))
            if name in self._wanted or (
                self._all and not hidden and name not in EXCLUDED_BY_DEFAULT
            ):
                if len(types) > 1:
                    self._warn(f"{name} has several types {types}; recording {types[0]}")
                entry = _contract_entry(name)
                self._subscribe(name, types[0], entry.qos if entry else None)
        for topic in list(self._topics.values()):
            publishers = self.node.get_publishers_info_by_topic(topic.name)
            key, _ = self._subscription_qos(topic, publishers)
            if key != topic.qos_key:
                self._warn(
                    f"{topic.name}: publishers offer {key[0]}/{key[1]}; "
                    f"re-subscribing with that QoS"
                )
                self._create_subscription(topic, publishers)

    # --- writer thread -------------------------------------------------------------------
    def _write_loop(self) -> None:
        queue = self._queue
        writer = self._writer
        header = self._use_header_stamp
        try:
            while True:
                try:
                    topic, stamp, data = queue.popleft()
                except IndexError:
                    if self._stop.is_set():
                        break
                    writer.poll()
                    time.sleep(0.002)
                    continue
                if topic.channel_id is None:
                    topic.channel_id = writer.add_topic(topic.name, topic.type, topic.offered or [])
                log_time = stamp
                if header and topic.has_header:
                    log_time = _header_stamp(data) or stamp
                writer.write(topic.channel_id, log_time, data, stamp)
                self._written += 1
                writer.poll()  # closes the chunk once it is chunk_duration_s old
        except Exception as exc:  # disk full, I/O error: stop recording, report it
            self.error = f"{type(exc).__name__}: {exc}"
            self._warn(f"writer stopped: {self.error}")

    # --- status --------------------------------------------------------------------------
    @property
    def stats(self) -> RecordStats:
        """Counts so far."""
        topics = [
            TopicCounters(t.name, t.type, t.received, t.dropped) for t in self._topics.values()
        ]
        return RecordStats(
            self.path,
            sum(t.received for t in topics),
            self._written,
            sum(t.dropped for t in topics),
            topics,
            self.error,
        )

    def _report(self) -> tuple[int, str, dict[str, Any]]:
        s = self.stats
        level, message = 0, f"recording {len(self._topics)} topics to {self.path}"
        if s.dropped:
            level, message = 1, f"dropped {s.dropped} messages (writer queue full)"
        if s.error:
            level, message = 2, f"writer stopped: {s.error}"
        values = {
            "bag": str(self.path),
            "topics": len(self._topics),
            "received": s.received,
            "written": s.written,
            "dropped": s.dropped,
            "queued": len(self._queue),
            "chunks": self._writer.chunk_count,
        }
        values.update({f"received {t.name}": t.received for t in s.topics})
        values.update({f"dropped {t.name}": t.dropped for t in s.topics if t.dropped})
        return level, message, values

    def _warn(self, text: str) -> None:
        print(f"grasp_bag record: {text}", file=sys.stderr, flush=True)

    # --- end -----------------------------------------------------------------------------
    def drain(self) -> int:
        """Take the messages the readers already hold into the bag; how many.

        A stop ends the spinning with messages received but not yet taken (the last ones of
        a burst, on a loaded machine): they were recorded before the stop, so they belong in
        the bag. Called by :meth:`close`; safe once the context is gone (takes nothing).
        """
        taken = 0
        for topic in self._topics.values():
            sub = topic.subscription
            if sub is None:
                continue
            # (suppress: a handle gone with the context)
            with contextlib.suppress(Exception), sub.handle:
                while taken < DRAIN_LIMIT:
                    got = sub.handle.take_message(sub.msg_type, sub.raw)
                    if got is None:
                        break
                    sub.callback(got[0])
                    taken += 1
        return taken

    def close(self) -> RecordStats:
        """Stop subscribing, write what is queued, close the bag (summary, metadata.yaml).

        What the readers hold at that moment is taken first (:meth:`drain`).
        """
        if self._closed:
            return self.stats
        self.drain()
        self._closed = True
        with contextlib.suppress(Exception):  # stop discovery and diagnostics on a shared node
            self.node.destroy_timer(self._timer)
            self.node.destroy_timer(self._health._timer)
            self.node.destroy_publisher(self._health._pub)
        for topic in self._topics.values():
            if topic.subscription is not None:
                with contextlib.suppress(Exception):  # the context may be shut down already
                    self.node.destroy_subscription(topic.subscription)
                topic.subscription = None
        self._stop.set()
        self._thread.join()
        if self.error is None:
            try:
                self._writer.close()
            except Exception as exc:
                self.error = f"{type(exc).__name__}: {exc}"
        else:
            self._writer.abort()
        if self._own_node:
            self.node.destroy_node()
        return self.stats


DRAIN_LIMIT = 100_000
"""Most messages :meth:`Recorder.drain` takes at the stop (readers keep at most their depth)."""


def _header_stamp(data: bytes) -> int:
    """``header.stamp`` in ns from the CDR bytes of a message that starts with a Header."""
    if len(data) < 12:
        return 0
    fmt = "<iI" if data[1] == 1 else ">iI"
    sec, nanosec = struct.unpack_from(fmt, data, 4)
    return sec * 1_000_000_000 + nanosec if sec >= 0 else 0


def record(
    out_dir: str | os.PathLike[str],
    topics: Sequence[str] | None = None,
    *,
    duration_s: float | None = None,
    args: list[str] | None = None,
    **options: Any,
) -> RecordStats:
    """Init rclpy, record until SIGINT/SIGTERM or ``duration_s``, close the bag, shut down.

    ``options`` are the keyword arguments of :class:`Recorder`.
    """
    import rclpy
    from rclpy.executors import ExternalShutdownException

    from grasp_common.runtime import STOP_POLL_S, init_for_stop_request, spin_nodes

    # SIGINT/SIGTERM set a flag the loop checks (no KeyboardInterrupt inside a callback)
    stop = init_for_stop_request(args)
    recorder: Recorder | None = None
    try:
        recorder = Recorder(None, out_dir, topics, **options)
        deadline = None if duration_s is None else time.monotonic() + duration_s
        stop.spinning()

        def done() -> bool:
            return (
                stop.requested
                or recorder.error is not None
                or (deadline is not None and time.monotonic() >= deadline)
            )

        # The project's spin loop (EventsExecutor; it runs the diagnostics' periodic
        # task): at the graph's ~7 kHz of messages the recorder needs about 30 % of a
        # core with it, about 85 % with the SingleThreadedExecutor
        # (benchmarks/bag_throughput.py). Normal scheduling: it writes files.
        if not stop.requested:
            spin_nodes([recorder.node], timeout_sec=STOP_POLL_S, until=done, real_time=False)
    except (KeyboardInterrupt, ExternalShutdownException):
        forget_unhandled_interrupt()  # a handled stop: exit with the code, not SIGINT
    finally:
        stop.spinning()
        stats = None
        if recorder is not None:
            stats = recorder.close()
        rclpy.try_shutdown()
        stop.restore()
    assert stats is not None
    return stats
