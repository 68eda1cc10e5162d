"""``grasp_bag play``: publish a bag's messages with their recorded timing.

Messages go out in log-time order, each when ``(log_time - start) / rate`` has passed
since playback began; the stored CDR bytes are published as they are (rclpy's
``Publisher.publish`` takes ``bytes`` and publishes them raw), with the QoS the original
publishers offered (transient local for latched topics such as ``grasp/state``).
``--clock HZ`` publishes ``/clock`` (rosgraph_msgs/Clock) with the bag time at that rate
so nodes with ``use_sim_time`` follow the bag.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from grasp_bag.reader import BagError, BagReader, TopicInfo, open_bag
from grasp_common import contract
from grasp_common.entry import forget_unhandled_interrupt

from .record import _message_class

DEFAULT_CLOCK_HZ = 40.0
_STREAM_DEPTH = 1000


@dataclass
class PlayStats:
    """Outcome of a playback."""

    published: int = 0
    loops: int = 0
    wall_s: float = 0.0
    per_topic: dict[str, int] = field(default_factory=dict)
    clock_ticks: int = 0

    def summary(self) -> str:
        """One line for the terminal."""
        return (
            f"published {self.published} messages on {len(self.per_topic)} topics in "
            f"{self.wall_s:.2f} s ({self.loops} pass{'es' if self.loops != 1 else ''})"
            + (f", {self.clock_ticks} /clock messages" if self.clock_ticks else "")
        )


def _absolute(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def parse_remaps(remaps: Sequence[str]) -> dict[str, str]:
    """``["from:=to", ...]`` as ``{"/from": "/to"}``; raises BagError on a bad entry."""
    out: dict[str, str] = {}
    for item in remaps:
        if ":=" not in item:
            raise BagError(f"remap '{item}' must have the form FROM:=TO")
        src, dst = item.split(":=", 1)
        if not src or not dst:
            raise BagError(f"remap '{item}' must have the form FROM:=TO")
        out[_absolute(src)] = _absolute(dst)
    return out


def select_topics(reader: BagReader, topics: Sequence[str] | None) -> list[str]:
    """Select the bag topics to play (all when None); names may be given without leading slash."""
    available = reader.topics()
    if not topics:
        return list(available)
    chosen = []
    for name in topics:
        absolute = _absolute(name)
        if absolute not in available:
            raise BagError(
                f"{reader.path} has no topic {absolute} (it has {', '.join(sorted(available))})"
            )
        chosen.append(absolute)
    return chosen


def playback_qos(info: TopicInfo):
    """Choose the QoS to publish ``info``'s topic with, from what its publishers offered."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profiles = info.offered_qos_profiles
    if profiles:
        reliable = any(p.get("reliability") == "reliable" for p in profiles)
        latched = any(p.get("durability") == "transient_local" for p in profiles)
    else:
        entry = None
        with contextlib.suppress(KeyError):
            entry = contract.topic(info.name.lstrip("/"))
        qos = entry.qos if entry else "reliable"
        reliable, latched = True, qos == "transient_local"  # every contract writer is reliable
    depth = 1 if latched else _STREAM_DEPTH
    if latched:  # keep as many latched samples as the original publisher did
        depth = max([1] + [int(p.get("depth", 1)) for p in profiles])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


MATCH_SETTLE_S = 0.5
"""Wait this long after the last subscriber matched before playing: the player learns of a
subscriber before the subscriber has matched the player's writer, and a best-effort
subscriber drops what arrives in between (seen: the first of 40 messages lost, under load)."""


class Player:
    """Publish a bag from a node (the node need not be spun).

    Parameters
    ----------
    node
        rclpy node to create the publishers on.
    reader
        The opened bag.
    rate
        Playback speed factor (2.0 plays twice as fast).
    start_offset_s
        Skip this much of the bag's beginning.
    topics, remap
        Topics to play (all when None) and ``{"/from": "/to"}`` renames.
    clock_hz
        Publish ``/clock`` at this rate (None: no clock).
    """

    def __init__(
        self,
        node: Any,
        reader: BagReader,
        *,
        rate: float = 1.0,
        start_offset_s: float = 0.0,
        topics: Sequence[str] | None = None,
        remap: dict[str, str] | None = None,
        clock_hz: float | None = None,
    ) -> None:
        if not rate > 0:
            raise BagError(f"rate must be > 0, not {rate}")
        if start_offset_s < 0:
            raise BagError(f"start offset must be >= 0 s, not {start_offset_s}")
        if clock_hz is not None and not clock_hz > 0:
            raise BagError(f"clock rate must be > 0 Hz, not {clock_hz}")
        self.node = node
        self.reader = reader
        self.rate = float(rate)
        self.start_ns = reader.start_ns + int(start_offset_s * 1e9)
        self.clock_hz = clock_hz
        self.topics = select_topics(reader, topics)
        remap = remap or {}
        self.publishers: dict[str, Any] = {}
        for name in self.topics:
            info = reader.topic_info(name)
            try:
                msg_class = _message_class(info.type)
            except (ImportError, AttributeError, ValueError):
                raise BagError(
                    f"cannot play {name}: its type {info.type} is not installed "
                    f"(no Python module for it)"
                ) from None
            self.publishers[name] = node.create_publisher(
                msg_class, remap.get(name, name), playback_qos(info)
            )
        self._clock_pub = None
        if clock_hz is not None:
            from rosgraph_msgs.msg import Clock

            from grasp_common.qos import RELIABLE

            self._clock_pub = node.create_publisher(Clock, "/clock", RELIABLE)
        self._wall0 = 0.0
        self._stop = threading.Event()
        self.stats = PlayStats()

    def wait_for_subscribers(self, timeout_s: float) -> list[str]:
        """Wait until every publisher has a subscriber, then :data:`MATCH_SETTLE_S` more.

        Return the topics still without one.
        """
        deadline = time.monotonic() + timeout_s
        while True:
            missing = [
                name for name, pub in self.publishers.items() if pub.get_subscription_count() == 0
            ]
            if not missing:
                time.sleep(MATCH_SETTLE_S)
                return missing
            if time.monotonic() >= deadline:
                return missing
            time.sleep(0.02)

    def bag_time_ns(self) -> int:
        """Return the bag time corresponding to now."""
        return self.start_ns + int((time.perf_counter() - self._wall0) * self.rate * 1e9)

    def stop(self) -> None:
        """Ask :meth:`run` to return after the message in flight."""
        self._stop.set()

    def _clock_loop(self) -> None:
        from rosgraph_msgs.msg import Clock

        period = 1.0 / self.clock_hz
        next_tick = time.perf_counter()
        while not self._stop.is_set():
            ns = self.bag_time_ns()
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
            try:
                self._clock_pub.publish(msg)
            except Exception:  # context shut down under us
                return
            self.stats.clock_ticks += 1
            next_tick += period
            self._stop.wait(max(0.0, next_tick - time.perf_counter()))

    def run(self, loop: bool = False) -> PlayStats:
        """Play once (or until stopped with ``loop``); return counts."""
        begin = time.perf_counter()
        self._wall0 = begin
        clock_thread = None
        if self._clock_pub is not None:
            clock_thread = threading.Thread(target=self._clock_loop, daemon=True)
            clock_thread.start()
        per_topic = self.stats.per_topic
        try:
            while not self._stop.is_set():
                self._wall0 = time.perf_counter()
                self._play_once(per_topic)
                self.stats.loops += 1
                if not loop or self.stats.published == 0:
                    break
        finally:
            self._stop.set()
            if clock_thread is not None:
                clock_thread.join()
        self.stats.wall_s = time.perf_counter() - begin
        return self.stats

    def _play_once(self, per_topic: dict[str, int]) -> None:
        start, scale = self.start_ns, 1e-9 / self.rate
        publishers = self.publishers
        perf_counter, sleep = time.perf_counter, time.sleep
        for msg in self.reader.raw_messages(self.topics):
            if msg.log_time_ns < start:
                continue
            if self._stop.is_set():
                return
            delay = self._wall0 + (msg.log_time_ns - start) * scale - perf_counter()
            if delay > 0:
                sleep(delay)
            data = msg.data if isinstance(msg.data, bytes) else bytes(msg.data)
            try:
                publishers[msg.topic].publish(data)
            except Exception:
                if not self.node.context.ok():  # shut down by a signal: stop quietly
                    return
                raise
            per_topic[msg.topic] = per_topic.get(msg.topic, 0) + 1
            self.stats.published += 1


def play(
    bag: str | os.PathLike[str],
    *,
    rate: float = 1.0,
    start_offset_s: float = 0.0,
    loop: bool = False,
    topics: Sequence[str] | None = None,
    remap: Sequence[str] = (),
    clock_hz: float | None = None,
    delay_s: float = 0.0,
    wait_for_subscribers_s: float | None = None,
    args: list[str] | None = None,
) -> PlayStats:
    """Open ``bag``, init rclpy, play it, shut down; BagError on bad input.

    Playback starts after ``delay_s``, and with ``wait_for_subscribers_s`` once every
    played topic has a matched subscriber (or that many seconds have passed).
    """
    if delay_s < 0:
        raise BagError(f"delay must be >= 0 s, not {delay_s}")
    reader = open_bag(bag)
    remaps = parse_remaps(remap)
    select_topics(reader, topics)  # fail on a bad topic before touching ROS

    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node

    from grasp_common.dds_profile import use_project_profile

    use_project_profile()
    rclpy.init(args=args)
    node = Node("grasp_bag_player")
    player: Player | None = None
    try:
        player = Player(
            node,
            reader,
            rate=rate,
            start_offset_s=start_offset_s,
            topics=topics,
            remap=remaps,
            clock_hz=clock_hz,
        )
        if wait_for_subscribers_s is not None:
            missing = player.wait_for_subscribers(wait_for_subscribers_s)
            if missing:
                print(
                    f"grasp_bag play: no subscriber on {', '.join(missing)} after "
                    f"{wait_for_subscribers_s:g} s; playing anyway",
                    file=sys.stderr,
                )
        if delay_s:
            time.sleep(delay_s)
        return player.run(loop=loop)
    except (KeyboardInterrupt, ExternalShutdownException):
        forget_unhandled_interrupt()  # a handled stop: exit with the code, not SIGINT
        return player.stats if player else PlayStats()
    finally:
        if player is not None:
            player.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        sys.stdout.flush()
