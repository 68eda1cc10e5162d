"""Where the FSR driver gets its force: one class per source, one interface.

The driver polls its source every ``period_s`` (:meth:`ForceSource.poll`) and publishes
every ``(stamp_ns, force_n)`` the source returns, stamped on the node clock:

* ``sim``: :class:`fsr_driver.fsr_model.FsrModel` (curve, noise, ADC) applied to the
  plant's true contact force (``sim/contact_force``), one sample per poll at ``rate_hz``;
* ``replay``: the FSR stream of a recorded MCAP bag with its recorded timing
  (:class:`BagReplay`, :class:`ReplayTimeline`);
* ``serial``: a line-printing ADC on a serial port (:mod:`fsr_driver.serial_source`);
* ``phidget``: a Phidget VoltageRatioInput (:mod:`fsr_driver.phidget_source`).

Every source reports ``status()`` (level 0 OK, 1 WARN, 2 ERROR, and a message) and
``describe()`` key/values for ``/diagnostics``. A source that cannot start raises
:class:`grasp_common.params.ParameterError` naming the parameter at fault.

Replay timing
-------------
:class:`BagReplay` preloads the samples of one or more topics (small bags: a minute of
both mice is 120 000 messages, about 3 MB as arrays) and pairs topics by header stamp.
The bag's own clock is kept: sample ``i`` sits at bag time
``p_i = stamp_i + min_k(log_k - stamp_k) - bag_start``, i.e. header-stamp spacing, moved
onto the recorder's log clock by the smallest receive delay of the stream, relative to the
bag's first message; so streams of one bag replayed by different nodes, and topics
replayed by log time (``grasp_bag play``), stay in step. :class:`ReplayTimeline` plays
``p_i`` at node time ``T0 + (p_i - start_offset) / rate`` and stamps the message with that
time: at ``rate`` 1 the replayed stamps are the recorded ones shifted by one constant, so
the stamp differences that filters integrate over are reproduced exactly, and a stamp is
the node-clock time of publication (as a live sensor's), so staleness checks downstream
behave as live. A late timer tick publishes the samples that fell due (up to
:data:`MAX_BURST` per tick), each with its own scheduled stamp.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from rclpy.node import Node

from fsr_driver.fsr_model import FsrModel, FsrParams
from grasp_bag.replay import (
    MAX_BURST,
    BagReplay,
    ReplayConfig,
    make_timeline,
    replay_describe,
    replay_status,
)
from grasp_common import contract
from grasp_common.hops import stamped_subscription
from grasp_common.params import ParameterError
from grasp_common.qos import reader_for
from grasp_common.source import SensorSource

SOURCES = ("sim", "replay", "serial", "phidget")
REPLAY_PERIOD_S = 0.001
"""Poll period of the replay source: at most 1 ms late, on the same millisecond grid as the
mouse replay (so a composed replay hands the controller the force and the slip samples in
the order they were recorded)."""
HARDWARE_PERIOD_S = 0.004
"""Poll period of the hardware sources (readings keep their receive time as stamp)."""

Sample = tuple[int, float]
"""``(stamp_ns, force_n)`` on the node clock."""


class ForceSource(SensorSource):
    """Interface of a force source: ``poll`` plus the health of :class:`SensorSource`."""

    period_s = 0.016

    def poll(self, now_ns: int) -> list[Sample]:
        """Return the samples to publish now (empty when the source has nothing new)."""
        raise NotImplementedError


class SimForceSource(ForceSource):
    """The FSR measurement chain applied to the simulated true force.

    The simulator publishes the true force at the FSR's sampling steps
    (``sim/fsr_force``, every 16th 1 ms step at 62.5 Hz); each sample is measured and
    published as it arrives, stamped with its step's time. The FSR thus samples the plant
    at exactly the steps the evaluation harness samples it at, in real time as in lockstep,
    and needs no timer (``period_s`` None).
    """

    name = "sim"
    period_s = None

    def __init__(self, node: Node, params: FsrParams, seed: int | None) -> None:
        self._model = FsrModel(params, n=None, seed=seed)
        self.on_samples: Callable[[list[Sample]], None] | None = None
        self._sub = stamped_subscription(
            node,
            contract.SIM_FSR_FORCE.type,
            contract.SIM_FSR_FORCE.name,
            reader_for(contract.SIM_FSR_FORCE),
            self._on_truth,
        )
        self.samples = 0
        self.nonfinite = 0
        self.saturated = 0

    def _on_truth(self, stamp_ns: int, wrench: tuple[float, ...]) -> None:
        force = wrench[2]
        if not math.isfinite(force):
            self.nonfinite += 1
            return
        reading = self._model.measure(force)
        self.samples += 1
        if reading.saturated:
            self.saturated += 1
        if self.on_samples is not None:
            self.on_samples([(stamp_ns, reading.force_n)])

    def poll(self, now_ns: int) -> list[Sample]:
        """Nothing: samples are published from the truth subscription's callback."""
        return []

    def status(self) -> tuple[int, str]:
        """WARN until the first true-force sample, then OK."""
        if self.samples == 0:
            return 1, f"waiting for {contract.SIM_FSR_FORCE.name}"
        return 0, f"measuring {contract.SIM_FSR_FORCE.name}"

    def describe(self) -> dict:
        """Return counts of measured, non-finite and saturated true-force samples."""
        return {
            "true_force_samples": self.samples,
            "nonfinite_truth": self.nonfinite,
            "saturated_samples": self.saturated,
        }


class ReplayForceSource(ForceSource):
    """The FSR stream of a bag (``fsr/force`` by default), with its recorded timing."""

    name = "replay"
    period_s = REPLAY_PERIOD_S

    def __init__(self, node: Node, cfg: ReplayConfig, topic: str) -> None:
        self.cfg = cfg
        self.replay = BagReplay.load(
            cfg.bag, [("replay_topic", topic)], contract.FSR_FORCE.type, lambda m: m.wrench.force.z
        )
        self.timeline = make_timeline(self.replay, cfg, node.get_clock().now().nanoseconds)
        self._now = 0

    def poll(self, now_ns: int) -> list[Sample]:
        """Return the bag samples that fell due by ``now_ns`` (at most :data:`MAX_BURST`)."""
        self._now = now_ns
        idx, stamps = self.timeline.due(now_ns, MAX_BURST)
        forces = self.replay.values[idx, 0]
        return [(int(s), float(f)) for s, f in zip(stamps, forces, strict=True)]

    def status(self) -> tuple[int, str]:
        """Return the replay's status (see :func:`grasp_bag.replay.replay_status`)."""
        return replay_status(self.timeline, self.replay, self._now)

    def describe(self) -> dict:
        """Return the replay's key/values (see :func:`grasp_bag.replay.replay_describe`)."""
        return replay_describe(self.timeline, self.replay)


# --- hardware sources -----------------------------------------------------------------------
@dataclass(frozen=True)
class HardwareConfig:
    """The hardware parameters of the FSR driver (docs/hardware.md)."""

    calibration_file: str = ""
    phidget_channel: int = 0
    phidget_serial: int = -1
    phidget_hub_port: int = -1
    data_interval_ms: int = 16
    serial_port: str = ""
    serial_baudrate: int = 115200
    reading_kind: str = "voltage"
    adc_bits: int = 10
    reconnect_s: float = 1.0


def load_calibration(path: str, params: FsrParams, kind: str):
    """Load the calibration in ``path``, or the sensor model's nominal curve when it is empty.

    Raises ParameterError naming 'calibration_file' for a missing or malformed file.
    """
    from fsr_driver.calibration import Calibration, CalibrationError, nominal

    if not path:
        return nominal(params, kind)
    try:
        return Calibration.load(path)
    except CalibrationError as exc:
        raise ParameterError(f"parameter 'calibration_file' = {path!r}: {exc}") from None


class HardwareForceSource(ForceSource):
    """A serial or Phidget core behind the driver interface.

    Each poll reads what has arrived (the serial port without blocking; the Phidget
    library delivers from its own thread) and returns every calibrated reading, stamped
    with its receive time moved onto the node clock. While the device is missing the
    core returns nothing, so ``fsr/force`` goes stale, and its status is ERROR.
    """

    period_s = HARDWARE_PERIOD_S

    def __init__(self, core: Any, clock: Callable[[], float]) -> None:
        self.core = core
        self.name = core.name
        self._clock = clock
        self._reads = getattr(core, "poll", None)

    def poll(self, now_ns: int) -> list[Sample]:
        """Return the core's calibrated readings, stamped on the node clock at receive time."""
        if self._reads is not None:
            self._reads(0.0)
        mono = self._clock()
        return [(now_ns - max(0, round((mono - s.t) * 1e9)), s.force_n) for s in self.core.drain()]

    def status(self) -> tuple[int, str]:
        """Return the core's status."""
        return self.core.status()

    def describe(self) -> dict:
        """Return the core's key/values."""
        return self.core.describe()

    def close(self) -> None:
        """Close the core (its port or device)."""
        self.core.close()


def make_serial_source(hw: HardwareConfig, params: FsrParams) -> HardwareForceSource:
    """Build the ``serial`` source (ParameterError naming the parameter at fault)."""
    import time

    from fsr_driver.serial_source import SerialForceSource

    if not hw.serial_port:
        raise ParameterError(
            "parameter 'serial_port' is empty: parameter 'source' = 'serial' "
            "needs the port's path (e.g. /dev/ttyUSB0)"
        )
    cal = load_calibration(hw.calibration_file, params, hw.reading_kind)
    try:
        core = SerialForceSource(
            hw.serial_port,
            cal,
            hw.reading_kind,
            hw.serial_baudrate,
            hw.adc_bits,
            retry_s=hw.reconnect_s,
            clock=time.monotonic,
        )
    except ValueError as exc:
        raise ParameterError(f"parameter 'source' = 'serial': {exc}") from None
    return HardwareForceSource(core, time.monotonic)


def make_phidget_source(hw: HardwareConfig, params: FsrParams) -> HardwareForceSource:
    """Build the ``phidget`` source (ParameterError naming the parameter at fault)."""
    import time

    from fsr_driver.phidget_source import PhidgetForceSource, PhidgetUnavailableError

    cal = load_calibration(hw.calibration_file, params, "ratio")
    try:
        core = PhidgetForceSource(
            cal,
            hw.phidget_channel,
            hw.phidget_serial,
            hw.phidget_hub_port,
            data_interval_ms=hw.data_interval_ms,
            clock=time.monotonic,
        )
    except PhidgetUnavailableError as exc:
        raise ParameterError(f"parameter 'source' = 'phidget': {exc}") from None
    except ValueError as exc:
        raise ParameterError(f"parameter 'data_interval_ms': {exc}") from None
    return HardwareForceSource(core, time.monotonic)


def make_source(
    name: str,
    node: Node,
    params: FsrParams,
    seed: int | None,
    replay: ReplayConfig | None = None,
    replay_topic: str = "fsr/force",
    hardware: HardwareConfig | None = None,
) -> ForceSource:
    """Build the source called ``name``; ParameterError (naming the parameter) if it cannot run."""
    if name == "sim":
        return SimForceSource(node, params, seed)
    if name == "replay":
        return ReplayForceSource(node, replay or ReplayConfig(""), replay_topic)
    if name == "serial":
        return make_serial_source(hardware or HardwareConfig(), params)
    if name == "phidget":
        return make_phidget_source(hardware or HardwareConfig(), params)
    raise ParameterError(f"parameter 'source' = {name!r} is not one of {list(SOURCES)}")
