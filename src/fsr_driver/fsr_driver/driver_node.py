"""``fsr_driver``: the FlexiForce A201 force sensor as ``fsr/force``.

Samples its source (:mod:`fsr_driver.sources`) at ``rate_hz`` (62.5 Hz, the thesis'
Phidget rate) and publishes ``fsr/force`` (WrenchStamped, frame ``fsr_finger``,
wrench.force.z = measured normal grip force F_a, N), stamped with the node clock.
"""

from __future__ import annotations

from typing import ClassVar

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from fsr_driver.fsr_model import FSR_RATE_HZ, FULL_SCALE_N, FsrParams
from fsr_driver.sources import SOURCES, make_source
from grasp_common import contract
from grasp_common.params import ParameterError, ParamSpec, declare
from grasp_common.qos import for_topic
from grasp_common.runtime import Health, LatestSample, node_main


class FsrDriverNode(Node):
    """FSR driver: source -> FSR model -> fsr/force at 62.5 Hz."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec("source", "sim", "where the force comes from", choices=SOURCES,
                  read_only=True),
        ParamSpec("rate_hz", FSR_RATE_HZ, "sampling rate", 1.0, 1000.0, unit="Hz",
                  read_only=True),
        ParamSpec("exponent", 0.85, "power-law exponent of the FSR curve", 0.1, 2.0,
                  read_only=True),
        ParamSpec("adc_bits", 10, "ADC resolution", 1, 24, read_only=True),
        ParamSpec("noise_std_v", 2.0e-3, "voltage noise at the ADC", 0.0, 0.5, unit="V",
                  read_only=True),
        ParamSpec("seed", 2, "seed of the noise generator (-1: fresh entropy)", -1,
                  2**31 - 1, read_only=True),
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("fsr_driver", **kwargs)
        p = self.params = declare(self, self.PARAMS)
        try:
            fsr = FsrParams(full_scale_n=FULL_SCALE_N, rate_hz=p["rate_hz"],
                            exponent=p["exponent"], adc_bits=p["adc_bits"],
                            noise_std_v=p["noise_std_v"])
        except ValueError as exc:
            raise ParameterError(f"fsr_driver parameters: {exc}") from None
        self.source = make_source(p["source"], self, fsr, None if p["seed"] < 0 else p["seed"])
        self._msg = WrenchStamped()
        self._msg.header.frame_id = contract.FSR_FRAME
        self._pub = self.create_publisher(WrenchStamped, contract.FSR_FORCE.name,
                                          for_topic(contract.FSR_FORCE))
        self.published = 0
        self.missed = 0
        self.create_timer(1.0 / p["rate_hz"], self._tick)
        self.health = Health(self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ,
                             hardware_id=f"fsr/{self.source.name}")

    def _tick(self) -> None:
        now = self.get_clock().now()
        force = self.source.sample(now.nanoseconds)
        if force is None:
            self.missed += 1
            return
        self._msg.header.stamp = now.to_msg()
        self._msg.wrench.force.z = force
        self._pub.publish(self._msg)
        self.published += 1

    def _report(self) -> tuple[int, str, dict]:
        values = {"source": self.source.name, "published": self.published,
                  "ticks_without_input": self.missed, "force_n": self._msg.wrench.force.z,
                  **self.source.describe()}
        if self.published == 0:
            return 1, f"no input from source '{self.source.name}' yet", values
        return 0, "ok", values

    def close(self) -> None:
        LatestSample.close(self)


main = node_main(FsrDriverNode)
