"""Where the slip sensor node gets its two mouse positions: one class per source.

A source calls ``on_sample(stamp_ns, y1_m, y2_m)`` once per sample with the cumulative
surface displacement under mouse 1 and mouse 2 (m) and the sample's stamp (integer
nanoseconds on the node clock), and reports ``status()`` and ``describe()`` for ``/diagnostics``:

* ``sim``: :class:`slip_sensor.mouse_model.MousePair` (counts, lift-off, glitches) on the
  plant's true surface motion (``sim/surface``), one sample per sim step;
* ``replay``: the two position streams of a recorded MCAP bag, kept paired (the two
  samples that shared a stamp in the bag share one new stamp) and replayed with their
  recorded timing by a 1 ms timer. The bag is preloaded; timing and re-stamping are those
  of :mod:`fsr_driver.sources` (:class:`~fsr_driver.sources.BagReplay`,
  :class:`~fsr_driver.sources.ReplayTimeline`): at rate 1 the stamps are the recorded
  ones plus a constant, so the slip filter sees the recorded ``dt`` exactly;
* ``evdev``: the two real mice (:class:`slip_sensor.evdev_device.EvdevMousePair`), read
  without blocking by a 1 ms timer and sampled at 1 kHz on the node clock (sample and
  hold: a mouse at rest sends no events, its position holds). While a mouse is missing
  nothing is published (the streams go stale) and the status is ERROR; it is looked for
  again every ``reconnect_s``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rclpy.node import Node

from grasp_bag.replay import (
    MAX_BURST,
    BagReplay,
    ReplayConfig,
    make_timeline,
    replay_describe,
    replay_status,
)
from grasp_common import contract
from grasp_common.constants import MOUSE_RATE_HZ
from grasp_common.hops import stamped_subscription
from grasp_common.params import ParameterError
from grasp_common.qos import deep, reader_for
from grasp_common.runtime import every
from grasp_common.source import SensorSource
from slip_sensor.mouse_model import MousePair, MouseParams

SOURCES = ("sim", "replay", "evdev")
OnSample = Callable[[int, float, float], None]
AXES = ("rel_x", "rel_y")
"""Values of ``mouseN_axis``: the evdev axis names (a bare ``y`` would read as a YAML bool)."""
REPLAY_PERIOD_S = 0.001
"""Timer period of the replay and evdev sources (the mice report at 1 kHz)."""


class MouseSource(SensorSource):
    """Interface of a mouse-position source: it calls ``on_sample`` itself.

    It calls it from a timer or a subscription; health and clean-up as :class:`SensorSource`.
    """


class SimMouseSource(MouseSource):
    """Two simulated darkfield mice on the plant's true surface motion, one sample per step."""

    name = "sim"

    def __init__(
        self, node: Node, params: MouseParams, seed: int | None, on_sample: OnSample
    ) -> None:
        self._mice = MousePair(params, n=None, seed=seed)
        self._on_sample = on_sample
        self.samples = 0
        self.lift_off = 0
        self.malformed = 0
        stamped_subscription(
            node,
            contract.SIM_SURFACE.type,
            contract.SIM_SURFACE.name,
            deep(reader_for(contract.SIM_SURFACE)),
            self._on_surface,
            self._on_malformed,
        )

    def _on_malformed(self, _exc: ValueError) -> None:
        self.malformed += 1

    def _on_surface(self, stamp_ns: int, point: tuple[float, ...]) -> None:
        y1, y2, contact_flag = point
        contact = contact_flag > 0.5
        if not contact:
            self.lift_off += 1
        try:
            p1, p2 = self._mice.measure_pair(y1, y2, contact)
        except ValueError:  # non-finite truth: nothing to report
            return
        self.samples += 1
        self._on_sample(stamp_ns, p1, p2)

    def status(self) -> tuple[int, str]:
        """WARN until the first surface sample, then OK."""
        if self.samples == 0:
            return 1, "waiting for sim/surface"
        return 0, "measuring sim/surface"

    def describe(self) -> dict:
        """Return counts of surface, lift-off and malformed samples."""
        return {
            "surface_samples": self.samples,
            "lift_off_samples": self.lift_off,
            "malformed_surface": self.malformed,
        }


class ReplayMouseSource(MouseSource):
    """The two mouse streams of a bag, paired by stamp, with their recorded timing."""

    name = "replay"

    def __init__(
        self, node: Node, cfg: ReplayConfig, topics: tuple[str, str], on_sample: OnSample
    ) -> None:
        self.replay = BagReplay.load(
            cfg.bag,
            [("replay_topic1", topics[0]), ("replay_topic2", topics[1])],
            contract.MOUSE1_POSITION.type,
            lambda m: m.point.y,
        )
        self._clock = node.get_clock()
        self.timeline = make_timeline(self.replay, cfg, self._clock.now().nanoseconds)
        self._on_sample = on_sample
        self._now = 0
        self._timer = every(node, REPLAY_PERIOD_S, self._tick)

    def _tick(self) -> None:
        self._now = self._clock.now().nanoseconds
        idx, stamps = self.timeline.due(self._now, MAX_BURST)
        if idx.size == 0:
            if self.timeline.finished:
                self._timer.cancel()
            return
        values = self.replay.values
        for i, t_ns in zip(idx.tolist(), stamps.tolist(), strict=True):
            self._on_sample(t_ns, float(values[i, 0]), float(values[i, 1]))

    def status(self) -> tuple[int, str]:
        """Return the replay's status (see :func:`grasp_bag.replay.replay_status`)."""
        return replay_status(self.timeline, self.replay, self._now)

    def describe(self) -> dict:
        """Return the replay's key/values (see :func:`grasp_bag.replay.replay_describe`)."""
        return replay_describe(self.timeline, self.replay)


@dataclass(frozen=True)
class EvdevConfig:
    """The evdev parameters of the slip sensor (docs/hardware.md)."""

    mouse1_device: str = ""
    mouse2_device: str = ""
    mouse1_axis: str = "rel_y"
    mouse2_axis: str = "rel_y"
    mouse1_sign: int = 1
    mouse2_sign: int = 1
    grab: bool = True
    reconnect_s: float = 1.0


class EvdevMouseSource(MouseSource):
    """The two real mice, sampled at 1 kHz on the node clock while both are connected."""

    name = "evdev"

    def __init__(self, node: Node, cfg: EvdevConfig, dpi: float, on_sample: OnSample) -> None:
        from slip_sensor.evdev_decoder import AxisMapping
        from slip_sensor.evdev_device import (
            EvdevMousePair,
            EvdevUnavailableError,
            SelectorError,
            parse_selector,
        )

        selectors = (cfg.mouse1_device, cfg.mouse2_device)
        for i, selector in enumerate(selectors, start=1):
            try:
                parse_selector(selector)
            except SelectorError as exc:
                raise ParameterError(f"parameter 'mouse{i}_device' = {selector!r}: {exc}") from None
        mappings = []
        for i, (axis, sign) in enumerate(
            ((cfg.mouse1_axis, cfg.mouse1_sign), (cfg.mouse2_axis, cfg.mouse2_sign)), start=1
        ):
            try:
                mappings.append(AxisMapping(axis=axis.removeprefix("rel_"), sign=sign, dpi=dpi))
            except ValueError as exc:
                raise ParameterError(
                    f"parameters 'mouse{i}_axis', 'mouse{i}_sign': {exc}"
                ) from None
        try:
            self.pair = EvdevMousePair(
                selectors, mappings, on_sample=None, grab=cfg.grab, retry_s=cfg.reconnect_s
            )
        except EvdevUnavailableError as exc:
            raise ParameterError(f"parameter 'source' = 'evdev': {exc}") from None
        except SelectorError as exc:
            raise ParameterError(f"parameters 'mouse1_device', 'mouse2_device': {exc}") from None
        self._clock = node.get_clock()
        self._on_sample = on_sample
        self.samples = 0
        every(node, 1.0 / MOUSE_RATE_HZ, self._tick)

    def _tick(self) -> None:
        self.pair.poll(0.0)
        if not all(link.state == "connected" for link in self.pair.links):
            return
        y1, y2 = self.pair.decoder.positions()
        self.samples += 1
        self._on_sample(self._clock.now().nanoseconds, y1, y2)

    def status(self) -> tuple[int, str]:
        """Return the mouse pair's status."""
        return self.pair.status()

    def describe(self) -> dict:
        """Return the published samples and the mouse pair's key/values."""
        return {"published_samples": self.samples, **self.pair.describe()}

    def close(self) -> None:
        """Close the mouse pair's devices."""
        self.pair.close()


def make_source(
    name: str,
    node: Node,
    params: MouseParams,
    seed: int | None,
    on_sample: OnSample,
    replay: ReplayConfig | None = None,
    replay_topics: tuple[str, str] = (contract.MOUSE1_POSITION.name, contract.MOUSE2_POSITION.name),
    evdev: EvdevConfig | None = None,
) -> MouseSource:
    """Build the source called ``name``; ParameterError (naming the parameter) if it cannot run."""
    if name == "sim":
        return SimMouseSource(node, params, seed, on_sample)
    if name == "replay":
        return ReplayMouseSource(node, replay or ReplayConfig(""), replay_topics, on_sample)
    if name == "evdev":
        return EvdevMouseSource(node, evdev or EvdevConfig(), params.dpi, on_sample)
    raise ParameterError(f"parameter 'source' = {name!r} is not one of {list(SOURCES)}")
