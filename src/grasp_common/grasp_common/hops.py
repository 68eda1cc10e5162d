"""The graph's fast hops: stamped float messages between nodes, in-process when they can be.

The 1 kHz streams (mouse positions, slip velocity, gripper command, the simulator's truth
and velocity command) are header-plus-float64 messages. This module publishes and takes
them as CDR bytes it packs itself (:class:`grasp_common.cdr.StampedCodec`), and, when the
publisher and a subscriber live in one process (nodes composed in one executor), hands the
sample straight to the subscriber as intra-process communication, as rclcpp's intra-process
manager does for composed C++ nodes:

* :class:`StampedPublisher` calls every in-process subscriber of its topic (same rclpy
  context, same resolved name) synchronously, in the publishing thread, with
  ``(stamp_ns, floats)``; it publishes on DDS only while some reader outside this
  process's own hop readers is matched (another process, a recorder, a test, a viewer),
  checked every :data:`grasp_common.cdr.MATCH_CHECK_S`. Remote readers therefore see every
  message, and a composed graph with nobody listening costs no DDS work on its hot path.
* A *tap* (:func:`add_tap`) is an in-process reader of the CDR bytes themselves, for a
  viewer or recorder composed with the nodes (the Foxglove bridge): every publisher of the
  topic in this process calls it with the bytes it would send on DDS, after its
  subscribers. A tap holds no DDS reader, so it makes no publisher publish on DDS.
* :func:`stamped_subscription` (a callback per sample) and :class:`StampedReader` (samples
  kept until taken) receive both: in-process samples directly, and every other publisher's
  over DDS (raw bytes, unpacked without a Python message object). A sample that arrives
  both ways (the publisher was also publishing on DDS for a remote reader) is recognised
  by its stamp and delivered once.

Measured on the 2-core machine this targets: a DDS hop inside one process costs the
publishing thread tens of microseconds of Fast DDS work at 1 kHz (cache-cold after each
sleep), an in-process hop a Python call. QoS is not negotiated in-process: the hop topics
are best effort or reliable with volatile durability, which a direct call satisfies. The
DDS ends declare rclpy's QoS override parameters (:func:`grasp_common.qos.overriding`), and
a publisher counts only the in-process subscribers whose DDS readers its (overridden) QoS
matches when it asks whether a reader outside them is there.
"""

from __future__ import annotations

import time
import weakref
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.node import Node

from grasp_common.cdr import MATCH_CHECK_S, StampedCodec, raw_publish, ros_type
from grasp_common.qos import compatible, create_publisher, create_subscription

RECENT = 256
"""In-process stamps a subscriber remembers to drop the same sample arriving over DDS."""

Callback = Callable[[int, tuple[float, ...]], None]
Tap = Callable[[bytes], None]


class _Topic:
    """The in-process ends of one topic in one rclpy context."""

    __slots__ = ("publishers", "receivers", "taps")

    def __init__(self) -> None:
        self.receivers: list[_Receiver] = []  # in-process subscribers, called in order
        self.taps: list[Tap] = []  # in-process readers of the CDR bytes
        self.publishers = 0  # StampedPublishers of this topic in this context


_TOPICS: dict[tuple[int, str], _Topic] = {}


def _topic(node: Node, resolved_name: str) -> _Topic:
    key = (id(node.context), resolved_name)
    entry = _TOPICS.get(key)
    if entry is None:
        entry = _TOPICS[key] = _Topic()
    return entry


def local_publishers(node: Node, resolved_name: str) -> int:
    """Count the :class:`StampedPublisher` of ``resolved_name`` that live in ``node``'s context.

    That is, this process's nodes composed with it.
    """
    entry = _TOPICS.get((id(node.context), resolved_name))
    return entry.publishers if entry is not None else 0


def add_tap(node: Node, resolved_name: str, tap: Tap) -> None:
    """Call ``tap(cdr_bytes)`` for every message of this process's publishers of ``resolved_name``.

    It runs in the publishing thread, after their in-process subscribers; undone with
    :func:`remove_tap`. See the module docstring.
    """
    taps = _topic(node, resolved_name).taps
    if tap not in taps:
        taps.append(tap)


def remove_tap(node: Node, resolved_name: str, tap: Tap) -> None:
    """Stop calling a tap of :func:`add_tap` (no error if it is not there)."""
    taps = _topic(node, resolved_name).taps
    if tap in taps:
        taps.remove(tap)


class StampedPublisher:
    """A publisher of a header-plus-floats type.

    In-process subscribers are called directly, DDS gets the CDR bytes while any other reader is
    matched.

    ``publish(stamp_ns, values)``; ``values`` in field order (see
    :data:`grasp_common.cdr.STAMPED_FLOATS`).
    """

    def __init__(
        self,
        node: Node,
        typename: str,
        topic: str,
        qos: Any,
        frame_id: str = "",
        overrides: bool = True,
    ) -> None:
        self.codec = StampedCodec(typename, frame_id)
        self.publisher = create_publisher(node, ros_type(typename), topic, qos, overrides)
        self._topic = _topic(node, self.publisher.topic_name)
        self._topic.publishers += 1
        self._receivers = self._topic.receivers  # the live lists
        self._taps = self._topic.taps
        self._encode = self.codec.encode
        self._publish = raw_publish(self.publisher)
        self._next_check_ns = 0
        self._remote = True
        self._matches: weakref.WeakKeyDictionary[_Receiver, bool] = weakref.WeakKeyDictionary()
        self.dds_published = 0

    def publish(self, stamp_ns: int, values: Sequence[float]) -> None:
        """Deliver to in-process subscribers and taps, and on DDS when a remote reader matches."""
        for receiver in self._receivers:
            receiver.deliver(stamp_ns, values)
        if self._taps:
            data = self._encode(stamp_ns, values)
            for tap in self._taps:
                tap(data)
            if self.has_remote_readers():
                self._publish(data)
                self.dds_published += 1
        elif self.has_remote_readers():
            self._publish(self._encode(stamp_ns, values))
            self.dds_published += 1

    def has_remote_readers(self) -> bool:
        """Whether a DDS reader other than this process's hop readers is matched."""
        now = time.monotonic_ns()
        if now >= self._next_check_ns:
            self._next_check_ns = now + int(MATCH_CHECK_S * 1e9)
            self._remote = self.publisher.get_subscription_count() > self._local_readers()
        return self._remote

    def _local_readers(self) -> int:
        """Return the DDS readers of this process's hop subscribers that this writer's QoS matches.

        The QoS is taken after overrides: each reader holds one, and counts among the matched
        subscriptions only if the profiles are compatible. Each pair is checked once (about 7 us).
        """
        matches = self._matches
        count = 0
        for receiver in self._receivers:
            match = matches.get(receiver)
            if match is None:
                match = matches[receiver] = compatible(self.publisher.qos_profile, receiver.qos)
            count += match
        return count

    @property
    def topic_name(self) -> str:
        """The publisher's fully resolved topic name."""
        return self.publisher.topic_name


class _Receiver:
    """An in-process end of a topic that also reads DDS, with duplicates removed.

    With ``in_process=False`` it reads DDS only (publishers of this process then publish
    on DDS for it, and its callback runs from the executor, not inside their publish).
    """

    def __init__(
        self, node: Node, typename: str, resolved_name: str, qos: Any, in_process: bool = True
    ) -> None:
        self.qos = qos  # of its DDS reader
        self._decode = StampedCodec(typename).decode
        self._recent: deque[int] = deque(maxlen=RECENT)
        self._recent_set: set[int] = set()
        self.malformed = 0
        self.duplicates = 0
        self._topic = _topic(node, resolved_name)
        self.in_process = in_process
        if in_process:
            self._topic.receivers.append(self)

    def _remember(self, stamp_ns: int) -> None:
        recent = self._recent
        if len(recent) == RECENT:
            self._recent_set.discard(recent[0])
        recent.append(stamp_ns)
        self._recent_set.add(stamp_ns)

    def _from_dds(self, data: bytes) -> tuple[int, tuple[float, ...]] | None:
        """Unpack a DDS sample; None when malformed or already delivered in-process."""
        try:
            stamp_ns, values = self._decode(data)
        except ValueError:
            self.malformed += 1
            return None
        if stamp_ns in self._recent_set:
            self.duplicates += 1
            return None
        return stamp_ns, values

    def deliver(self, stamp_ns: int, values: Sequence[float]) -> None:
        raise NotImplementedError

    def unlink(self) -> None:
        """Stop receiving in-process samples (the node is going away)."""
        if self.in_process and self in self._topic.receivers:
            self._topic.receivers.remove(self)


class StampedSubscription(_Receiver):
    """``callback(stamp_ns, floats)`` once per sample, from this process or over DDS.

    An in-process sample runs the callback inside the publisher's ``publish`` call. A
    callback that would run again inside itself (a cycle of in-process hops back to this
    subscription) raises RuntimeError: such a loop must take one hop over DDS
    (``in_process=False``), so the executor runs between its turns.
    """

    def __init__(
        self,
        node: Node,
        typename: str,
        topic: str,
        qos: Any,
        callback: Callback,
        on_error: Callable[[ValueError], None] | None = None,
        in_process: bool = True,
        overrides: bool = True,
    ) -> None:
        self.subscription = create_subscription(
            node, ros_type(typename), topic, self._on_bytes, qos, overrides, raw=True
        )
        super().__init__(
            node, typename, self.subscription.topic_name, self.subscription.qos_profile, in_process
        )
        self._callback = callback
        self._on_error = on_error
        self._running = False

    def deliver(self, stamp_ns: int, values: Sequence[float]) -> None:
        """Call the callback with an in-process sample (RuntimeError on a cycle of hops)."""
        if self._running:
            raise RuntimeError(
                f"in-process hops form a cycle back to the subscription of "
                f"{self.subscription.topic_name}; subscribe one of them with "
                f"in_process=False"
            )
        self._remember(stamp_ns)
        self._running = True
        try:
            self._callback(stamp_ns, tuple(values))
        finally:
            self._running = False

    def _on_bytes(self, data: bytes) -> None:
        before = self.malformed
        sample = self._from_dds(data)
        if sample is None:
            if self.malformed != before and self._on_error is not None:
                self._on_error(ValueError(f"malformed message on {self.subscription.topic_name}"))
            return
        self._callback(*sample)


def stamped_subscription(
    node: Node,
    typename: str,
    topic: str,
    qos: Any,
    callback: Callback,
    on_error: Callable[[ValueError], None] | None = None,
    in_process: bool = True,
    overrides: bool = True,
) -> StampedSubscription:
    """Subscribe to a header-plus-floats topic; ``callback(stamp_ns, floats)`` per sample.

    In-process samples are delivered directly, others over DDS; a malformed one goes to
    ``on_error``. See :class:`StampedSubscription` for ``in_process``; ``overrides`` declares the
    QoS override parameters (:func:`grasp_common.qos.overriding`).
    """
    return StampedSubscription(
        node, typename, topic, qos, callback, on_error, in_process, overrides
    )


class StampedReader(_Receiver):
    """Samples of a header-plus-floats topic kept until taken, with no callback per sample.

    A fast stream read by a slower loop (the simulator's velocity command at each step, the
    FSR's truth at 62.5 Hz, the supervisor at 100 Hz) or by another stream's callback (the
    slip filter's mouse 1, taken when mouse 2 arrives). DDS samples wait in a reader that no
    executor spins (:class:`grasp_common.runtime.LatestSample`); in-process samples in a
    queue of ``depth``.
    """

    def __init__(
        self,
        node: Node,
        typename: str,
        topic: str,
        qos: Any,
        depth: int = 100,
        overrides: bool = True,
    ) -> None:
        from grasp_common.runtime import LatestSample

        self.sample = LatestSample(node, ros_type(typename), topic, qos, overrides)
        super().__init__(node, typename, self.sample.topic, self.sample.qos)
        self._local: deque[tuple[int, tuple[float, ...]]] = deque(maxlen=depth)
        self.received = 0

    def deliver(self, stamp_ns: int, values: Sequence[float]) -> None:
        """Keep an in-process sample until :meth:`drain`."""
        self._remember(stamp_ns)
        self._local.append((stamp_ns, tuple(values)))

    def drain(self) -> list[tuple[int, tuple[float, ...]]]:
        """Every sample since the last call, ``(stamp_ns, floats)``, oldest stamp first."""
        out = list(self._local)
        self._local.clear()
        for data in self.sample.drain_raw():
            sample = self._from_dds(data)
            if sample is not None:
                out.append(sample)
        if len(out) > 1:
            out.sort(key=_stamp_of)
        self.received += len(out)
        return out

    def take(self) -> tuple[int, tuple[float, ...]] | None:
        """Return the newest sample (largest stamp) since the last call, or None."""
        samples = self.drain()
        return samples[-1] if samples else None


def _stamp_of(sample: tuple[int, tuple[float, ...]]) -> int:
    return sample[0]
