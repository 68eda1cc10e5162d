"""Replay of recorded sensor streams from a bag, with their original timing (no ROS).

The FSR and mouse drivers' ``source:=replay`` use it: :class:`BagReplay` loads a stream
(or the two mouse streams, paired by stamp) from a bag, :class:`ReplayTimeline` schedules
it on the node clock (rate factor, start offset, common start time, loop).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from grasp_bag.reader import BagError, open_bag
from grasp_common.params import ParameterError, ParamSpec

MAX_BURST = 4
"""Most samples a replay publishes per timer tick: after a stall the backlog goes out a few
at a time (with the scheduled stamps), so subscribers with a shallow sensor-data history
(depth 5) are not overrun."""


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _bag_topic(available: dict[str, str], name: str) -> str | None:
    """Return the bag's spelling of ``name`` (with or without the leading '/')."""
    for candidate in (name, "/" + name.lstrip("/"), name.lstrip("/")):
        if candidate in available:
            return candidate
    return None


@dataclass(frozen=True)
class BagReplay:
    """Samples of one or more topics of a bag, paired by header stamp (no ROS).

    Attributes
    ----------
    path : str
        The bag.
    topics : tuple of str
        Topic names as stored in the bag.
    positions_ns : numpy.ndarray
        Bag time of each sample, ns since the bag's first message (module docstring),
        strictly increasing.
    stamps_ns : numpy.ndarray
        Recorded header stamp of each sample, ns.
    values : numpy.ndarray
        Shape ``(n, len(topics))``: the value of each topic at that stamp.
    unpaired : int
        Messages dropped because another topic has no message with their stamp, or
        because their stamp repeats an earlier one on the same topic.
    """

    path: str
    topics: tuple[str, ...]
    positions_ns: np.ndarray
    stamps_ns: np.ndarray
    values: np.ndarray
    unpaired: int

    @classmethod
    def load(
        cls,
        path: str,
        topics: Sequence[tuple[str, str]],
        msg_type: str,
        value: Callable[[Any], float],
        bag_param: str = "bag",
    ) -> BagReplay:
        """Read ``topics`` (pairs of parameter name and topic name) of the bag at ``path``.

        Raises
        ------
        ParameterError
            Naming ``bag_param`` (no path, no such bag, truncated or corrupt bag) or the
            topic's parameter (topic missing, wrong type, no messages, nothing paired).
        """
        where = f"parameter '{bag_param}' = {path!r}"
        if not path:
            raise ParameterError(
                f"parameter '{bag_param}' is empty: parameter 'source' = "
                f"'replay' needs a bag directory or .mcap file"
            )
        try:
            bag = open_bag(path)
        except BagError as exc:
            raise ParameterError(f"{where}: {exc}") from None
        available = bag.topics()
        names = []
        for param, topic in topics:
            name = _bag_topic(available, topic)
            if name is None:
                raise ParameterError(
                    f"parameter '{param}' = {topic!r}: the bag {path} has "
                    f"no such topic (it has {', '.join(sorted(available))})"
                )
            if available[name] != msg_type:
                raise ParameterError(
                    f"parameter '{param}' = {topic!r}: the bag's topic is "
                    f"{available[name]}, not {msg_type}"
                )
            if bag.count(name) == 0:
                raise ParameterError(
                    f"parameter '{param}' = {topic!r}: the bag has no messages on it"
                )
            names.append(name)
        column = {name: j for j, name in enumerate(names)}
        stamps: list[list[int]] = [[] for _ in names]
        logs: list[list[int]] = [[] for _ in names]
        vals: list[list[float]] = [[] for _ in names]
        try:
            for topic, log_ns, msg in bag.messages(names):
                j = column[topic]
                stamps[j].append(_stamp_ns(msg))
                logs[j].append(log_ns)
                vals[j].append(float(value(msg)))
        except BagError as exc:
            raise ParameterError(f"{where}: {exc}") from None
        return cls._pair(
            path, tuple(names), stamps, logs, vals, bag.start_ns, [p for p, _ in topics]
        )

    @classmethod
    def _pair(
        cls,
        path: str,
        names: tuple[str, ...],
        stamps: list[list[int]],
        logs: list[list[int]],
        vals: list[list[float]],
        bag_start_ns: int,
        params: list[str],
    ) -> BagReplay:
        uniq = []
        for s in stamps:
            u, first = np.unique(np.asarray(s, dtype=np.int64), return_index=True)
            uniq.append((u, first))
        common = uniq[0][0]
        for u, _ in uniq[1:]:
            common = np.intersect1d(common, u, assume_unique=True)
        if common.size == 0:
            raise ParameterError(
                f"parameters {', '.join(repr(p) for p in params)}: no "
                f"header stamp is shared by all of {', '.join(names)}"
            )
        n = common.size
        values = np.empty((n, len(names)))
        log = np.full(n, np.iinfo(np.int64).max)
        for j, (u, first) in enumerate(uniq):
            idx = first[np.searchsorted(u, common)]
            values[:, j] = np.asarray(vals[j])[idx]
            log = np.minimum(log, np.asarray(logs[j], dtype=np.int64)[idx])
        # stamp clock -> log clock: the smallest receive delay seen (the first messages of
        # a recording often arrive late, in a burst)
        to_log = int(np.min(log - common))
        anchor = max(0, int(common[0]) + to_log - bag_start_ns)
        positions = (common - common[0]) + anchor
        unpaired = sum(len(s) for s in stamps) - n * len(names)
        return cls(path, names, positions, common, values, unpaired)

    def __len__(self) -> int:
        return int(self.positions_ns.size)

    @property
    def duration_s(self) -> float:
        """Bag time from the bag's first message to the last sample, s."""
        return float(self.positions_ns[-1]) * 1e-9 if len(self) else 0.0


class ReplayTimeline:
    """When each sample of a :class:`BagReplay` plays on the node clock (no ROS).

    Parameters
    ----------
    positions_ns : numpy.ndarray
        Strictly increasing bag times of the samples, ns.
    rate : float
        Playback speed factor (2: twice as fast); the stamps follow the playback.
    start_offset_s : float
        Bag time (s after the bag's first message) that plays at the start time;
        earlier samples are skipped.
    loop : bool
        Play again from ``start_offset_s`` after the last sample (one median sample
        period later); stamps keep increasing.

    Raises
    ------
    ValueError
        A rate that is not > 0, or a start offset beyond the last sample.
    """

    def __init__(
        self,
        positions_ns: np.ndarray,
        rate: float = 1.0,
        start_offset_s: float = 0.0,
        loop: bool = False,
    ) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be > 0, got {rate!r}")
        pos = np.asarray(positions_ns, dtype=np.int64)
        offset = self.offset_ns = round(start_offset_s * 1e9)
        self.first = int(np.searchsorted(pos, offset))
        if self.first >= pos.size:
            raise ValueError(
                f"start offset {start_offset_s:g} s is beyond the last sample "
                f"({pos[-1] * 1e-9 if pos.size else 0.0:.3f} s)"
            )
        rel = pos[self.first :] - offset
        self._delay = rel if rate == 1.0 else np.round(rel / rate).astype(np.int64)
        step = int(np.median(np.diff(rel))) if rel.size > 1 else 1_000_000
        self._pass_ns = int(self._delay[-1]) + max(1, round(step / rate))
        self.loop = loop
        self.rate = rate
        self.t0_ns: int | None = None
        self._due: np.ndarray | None = None
        self._cursor = 0
        self.passes = 0
        self.published = 0
        self.skipped = 0
        self.lag_ns = 0

    def start(self, t0_ns: int, now_ns: int | None = None) -> None:
        """Play the start offset at node time ``t0_ns``, skipping samples already due at ``now_ns``.

        Samples already due (a start time in the past) are skipped, so the replay joins in step.
        """
        self.t0_ns = int(t0_ns)
        self._due = self.t0_ns + self._delay
        self._cursor = 0
        if now_ns is not None and now_ns > self.t0_ns:
            late = int(np.searchsorted(self._due, now_ns, side="right"))
            if self.loop:
                late = min(late, self._due.size - 1)
            self._cursor = late
            self.skipped += late

    @property
    def started(self) -> bool:
        """True once :meth:`start` has been called."""
        return self._due is not None

    @property
    def finished(self) -> bool:
        """True once the last sample has played (never when looping)."""
        return self._due is not None and not self.loop and self._cursor >= self._due.size

    def due(self, now_ns: int, limit: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Return indices and node-clock stamps of the samples that fall due up to ``now_ns``.

        Indices are into the replay's arrays; oldest first, each returned once; at most ``limit``
        (the rest follow on the next calls, with their scheduled stamps).
        """
        if self._due is None:
            raise RuntimeError("start() the timeline first")
        idx, stamps = [], []
        room = np.iinfo(np.int64).max if limit is None else int(limit)
        while room > 0:
            end = int(np.searchsorted(self._due, now_ns, side="right"))
            end = min(end, self._cursor + room)
            if end > self._cursor:
                room -= end - self._cursor
                idx.append(np.arange(self._cursor, end) + self.first)
                stamps.append(self._due[self._cursor : end])
                self.published += end - self._cursor
                self._cursor = end
                self.lag_ns = max(0, now_ns - int(self._due[end - 1]))
            if not (self.loop and self._cursor >= self._due.size):
                break
            self.t0_ns += self._pass_ns
            self._due = self.t0_ns + self._delay
            self._cursor = 0
            self.passes += 1
        if not idx:
            return np.empty(0, dtype=np.int64), np.empty(0, dtype=np.int64)
        return np.concatenate(idx), np.concatenate(stamps)

    def next_due_ns(self) -> int | None:
        """Node time of the next sample, or None when finished."""
        if self._due is None or self.finished:
            return None
        return int(self._due[min(self._cursor, self._due.size - 1)])


# --- replay source --------------------------------------------------------------------------
@dataclass(frozen=True)
class ReplayConfig:
    """The replay parameters shared by the FSR and mouse drivers."""

    bag: str
    rate: float = 1.0
    start_offset: float = 0.0
    start_time: float = 0.0
    loop: bool = False


#: The replay parameters of both sensor drivers (each adds its own topic parameters).
REPLAY_PARAMS = (
    ParamSpec("bag", "", "replay: bag directory or .mcap file", read_only=True),
    ParamSpec("rate", 1.0, "replay: playback speed factor", 0.01, 100.0, read_only=True),
    ParamSpec(
        "start_offset",
        0.0,
        "replay: bag time to start from, after its first message",
        0.0,
        1e6,
        unit="s",
        read_only=True,
    ),
    ParamSpec(
        "start_time",
        0.0,
        "replay: node-clock time at which start_offset plays (0: at start-up)",
        0.0,
        1e10,
        unit="s",
        read_only=True,
    ),
    ParamSpec("loop", False, "replay: play the bag again and again", read_only=True),
)


def replay_config(values: dict) -> ReplayConfig:
    """Return the :class:`ReplayConfig` of a node's parameter snapshot."""
    return ReplayConfig(
        values["bag"], values["rate"], values["start_offset"], values["start_time"], values["loop"]
    )


def make_timeline(replay: BagReplay, cfg: ReplayConfig, now_ns: int) -> ReplayTimeline:
    """Start a timeline for ``replay`` (ParameterError naming 'start_offset')."""
    try:
        timeline = ReplayTimeline(replay.positions_ns, cfg.rate, cfg.start_offset, cfg.loop)
    except ValueError as exc:
        raise ParameterError(f"parameter 'start_offset' = {cfg.start_offset!r}: {exc}") from None
    t0 = now_ns if cfg.start_time <= 0 else round(cfg.start_time * 1e9)
    timeline.start(t0, now_ns)
    return timeline


def replay_status(timeline: ReplayTimeline, replay: BagReplay, now_ns: int) -> tuple[int, str]:
    """``(level, message)`` of a replay: waiting, playing or at the end of the bag."""
    name = Path(replay.path).name
    if timeline.finished:
        return 1, (
            f"end of bag {name}: {timeline.published} samples replayed, publishing "
            f"stopped (loop:=true repeats it)"
        )
    nxt = timeline.next_due_ns()
    if timeline.published == 0 and nxt is not None and nxt > now_ns:
        return 1, f"replay of {name} starts in {(nxt - now_ns) * 1e-9:.1f} s"
    return 0, f"replaying {name}" + (f" (pass {timeline.passes + 1})" if timeline.loop else "")


def replay_describe(timeline: ReplayTimeline, replay: BagReplay) -> dict:
    """Key/values of a replay for ``/diagnostics``."""
    out = {
        "bag": replay.path,
        "bag_topics": ",".join(replay.topics),
        "bag_samples": len(replay),
        "bag_duration_s": replay.duration_s,
        "replayed": timeline.published,
        "skipped_late_start": timeline.skipped,
        "lag_ms": timeline.lag_ns * 1e-6,
        "unpaired_in_bag": replay.unpaired,
        "loops": timeline.passes,
        "end_of_bag": timeline.finished,
    }
    if timeline.t0_ns is not None and timeline.rate == 1.0:
        # this pass's replayed stamp = recorded stamp + stamp_offset_ns, exactly
        out["stamp_offset_ns"] = int(
            timeline.t0_ns - timeline.offset_ns + replay.positions_ns[0] - replay.stamps_ns[0]
        )
    return out
