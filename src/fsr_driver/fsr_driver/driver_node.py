"""``fsr_driver``: the FlexiForce A201 force sensor as ``fsr/force``.

Polls its source (:mod:`fsr_driver.sources`, parameter ``source``) and publishes every
sample it returns on ``fsr/force`` (WrenchStamped, frame ``fsr_finger``, wrench.force.z =
measured normal grip force F_a, N), stamped on the node clock:

* ``sim``: the sensor model on ``sim/contact_force`` at ``rate_hz`` (62.5 Hz, the thesis'
  Phidget rate);
* ``replay``: the ``replay_topic`` stream of ``bag`` with its recorded timing, re-stamped
  at publication (see :mod:`fsr_driver.sources`); ``rate``, ``start_offset``,
  ``start_time`` and ``loop`` control the playback;
* ``serial`` / ``phidget``: the hardware of docs/hardware.md, calibrated
  with ``calibration_file`` (the nominal curve when empty).

Only samples that pass the graph's validation policy are published
(:mod:`grasp_common.sample_checks`, ``FSR_FORCE``: finite, within [0, 111] N, stamped no
more than 1 s before and 50 ms after the node clock; the consumers judge freshness by
their own rules); the others are dropped and counted by reason.

``/diagnostics`` carries the source's status (ERROR while a device is missing: the stream
stops and goes stale) and its counters, WARN while samples are dropped.
"""

from __future__ import annotations

import math
from typing import ClassVar

from rclpy.node import Node

from fsr_driver.calibration import INPUT_KINDS
from fsr_driver.fsr_model import FULL_SCALE_N, FsrParams
from fsr_driver.sources import SOURCES, HardwareConfig, make_source
from grasp_bag.replay import REPLAY_PARAMS, replay_config
from grasp_common import contract
from grasp_common.constants import FSR_RATE_HZ
from grasp_common.hops import StampedPublisher
from grasp_common.params import (
    FRAME_PREFIX,
    ParameterError,
    ParamSpec,
    declare,
    frame_id,
    frame_id_spec,
)
from grasp_common.qos import for_topic
from grasp_common.runtime import Health, LatestSample, every, node_main
from grasp_common.sample_checks import FSR_FORCE, SampleGate, merge_reports


class FsrDriverNode(Node):
    """FSR driver: source -> FSR model -> fsr/force at 62.5 Hz."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec("source", "sim", "where the force comes from", choices=SOURCES, read_only=True),
        ParamSpec("rate_hz", FSR_RATE_HZ, "sampling rate", 1.0, 1000.0, unit="Hz", read_only=True),
        ParamSpec(
            "exponent", 0.85, "power-law exponent of the FSR curve", 0.1, 2.0, read_only=True
        ),
        ParamSpec("adc_bits", 10, "ADC resolution", 1, 24, read_only=True),
        ParamSpec(
            "noise_std_v", 2.0e-3, "voltage noise at the ADC", 0.0, 0.5, unit="V", read_only=True
        ),
        ParamSpec(
            "seed",
            2,
            "seed of the noise generator (-1: fresh entropy)",
            -1,
            2**31 - 1,
            read_only=True,
        ),
        # replay
        ParamSpec(
            "replay_topic", contract.FSR_FORCE.name, "replay: the bag's FSR topic", read_only=True
        ),
        *REPLAY_PARAMS,
        # hardware
        ParamSpec(
            "calibration_file",
            "",
            "serial/phidget: calibration YAML (empty: the nominal curve)",
            read_only=True,
        ),
        ParamSpec(
            "phidget_channel", 0, "phidget: VoltageRatioInput channel", 0, 255, read_only=True
        ),
        ParamSpec(
            "phidget_serial",
            -1,
            "phidget: device serial number (-1: any)",
            -1,
            2**31 - 1,
            read_only=True,
        ),
        ParamSpec(
            "phidget_hub_port", -1, "phidget: VINT hub port (-1: any)", -1, 15, read_only=True
        ),
        ParamSpec(
            "data_interval_ms",
            16,
            "phidget: data interval (16 ms = 62.5 Hz)",
            1,
            60000,
            unit="ms",
            read_only=True,
        ),
        ParamSpec("serial_port", "", "serial: port path, e.g. /dev/ttyUSB0", read_only=True),
        ParamSpec(
            "serial_baudrate",
            115200,
            "serial: line speed",
            50,
            4_000_000,
            unit="baud",
            read_only=True,
        ),
        ParamSpec(
            "reading_kind",
            "voltage",
            "serial: what a bare number is",
            choices=INPUT_KINDS,
            read_only=True,
        ),
        ParamSpec(
            "reconnect_s",
            1.0,
            "serial: seconds between attempts to reopen the port",
            0.05,
            60.0,
            unit="s",
            read_only=True,
        ),
        frame_id_spec(contract.FSR_FRAME, what="fsr/force"),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("fsr_driver", **kwargs)
        p = self.params = declare(self, self.PARAMS)
        try:
            fsr = FsrParams(
                full_scale_n=FULL_SCALE_N,
                rate_hz=p["rate_hz"],
                exponent=p["exponent"],
                adc_bits=p["adc_bits"],
                noise_std_v=p["noise_std_v"],
            )
        except ValueError as exc:
            raise ParameterError(f"fsr_driver parameters: {exc}") from None
        replay = replay_config(p)
        hardware = HardwareConfig(
            p["calibration_file"],
            p["phidget_channel"],
            p["phidget_serial"],
            p["phidget_hub_port"],
            p["data_interval_ms"],
            p["serial_port"],
            p["serial_baudrate"],
            p["reading_kind"],
            p["adc_bits"],
            p["reconnect_s"],
        )
        self.source = make_source(
            p["source"],
            self,
            fsr,
            None if p["seed"] < 0 else p["seed"],
            replay,
            p["replay_topic"],
            hardware,
        )
        self._pub = StampedPublisher(
            self,
            contract.FSR_FORCE.type,
            contract.FSR_FORCE.name,
            for_topic(contract.FSR_FORCE),
            frame_id(p),
        )
        self.force = math.nan
        self.published = 0
        self._gate = SampleGate(FSR_FORCE)
        self.missed = 0
        if self.source.period_s is None:  # the source pushes its samples
            self.source.on_samples = self._publish_samples
        else:
            every(self, self.source.period_s, self._tick)
        self.health = Health(
            self,
            self._report,
            rate_hz=contract.DIAGNOSTICS_RATE_HZ,
            hardware_id=f"fsr/{self.source.name}",
        )

    def _tick(self) -> None:
        samples = self.source.poll(self.get_clock().now().nanoseconds)
        if not samples:
            self.missed += 1
            return
        self._publish_samples(samples)

    def _publish_samples(self, samples: list[tuple[int, float]]) -> None:
        now_ns = self.get_clock().now().nanoseconds
        check = self._gate.check
        for stamp_ns, force in samples:
            if check(stamp_ns, now_ns, force) is not None:
                continue
            self._pub.publish(stamp_ns, (0.0, 0.0, force, 0.0, 0.0, 0.0))
            self.force = force
            self.published += 1

    def _report(self) -> tuple[int, str, dict]:
        level, message = self.source.status()
        values = {
            "source": self.source.name,
            "published": self.published,
            "ticks_without_input": self.missed,
            "force_n": self.force,
            **self.source.describe(),
            **self._gate.values("fsr"),
        }
        if self.published == 0 and level == 0:
            level, message = 1, f"no input from source '{self.source.name}' yet"
        level, message = merge_reports(level, message, [self._gate])
        return level, message, values

    def close(self) -> None:
        """Close the source and destroy the node's LatestSample readers."""
        self.source.close()
        LatestSample.close(self)


main = node_main(FsrDriverNode)
