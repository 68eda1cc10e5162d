"""``slip_sensor``: the two darkfield laser mice as position streams.

Publishes ``slip_sensor/sensor1/position`` and ``slip_sensor/sensor2/position``
(PointStamped, frame ``slip_finger``, point.y = cumulative surface displacement under the
mouse, m, +y along gravity) at the source's rate (1000 Hz), both stamped with the sample
time, from a source of :mod:`slip_sensor.sources`.
"""

from __future__ import annotations

from typing import ClassVar

from geometry_msgs.msg import PointStamped
from rclpy.node import Node

from grasp_common import contract
from grasp_common.params import ParameterError, ParamSpec, declare
from grasp_common.qos import for_topic
from grasp_common.runtime import Health, node_main
from slip_sensor.mouse_model import DPI, MouseParams
from slip_sensor.sources import SOURCES, make_source


class SlipSensorNode(Node):
    """Two laser-mouse position streams at 1 kHz."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec("source", "sim", "where the mouse motion comes from", choices=SOURCES,
                  read_only=True),
        ParamSpec("dpi", float(DPI), "mouse resolution", 100.0, 50000.0, unit="counts/inch",
                  read_only=True),
        ParamSpec("spurious_count_prob", 1.0e-4, "probability of a +-1 count glitch per "
                  "report", 0.0, 1.0, read_only=True),
        ParamSpec("scale_std", 0.0, "relative spread of each mouse's resolution", 0.0, 0.49,
                  read_only=True),
        ParamSpec("seed", 1, "seed of the glitch generator (-1: fresh entropy)", -1,
                  2**31 - 1, read_only=True),
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("slip_sensor", **kwargs)
        p = self.params = declare(self, self.PARAMS)
        try:
            mouse = MouseParams(dpi=p["dpi"], spurious_count_prob=p["spurious_count_prob"],
                                scale_std=p["scale_std"])
        except ValueError as exc:
            raise ParameterError(f"slip_sensor parameters: {exc}") from None
        self._m1 = PointStamped()
        self._m2 = PointStamped()
        for m in (self._m1, self._m2):
            m.header.frame_id = contract.FINGER_FRAME
        self._pub1 = self.create_publisher(PointStamped, contract.MOUSE1_POSITION.name,
                                           for_topic(contract.MOUSE1_POSITION))
        self._pub2 = self.create_publisher(PointStamped, contract.MOUSE2_POSITION.name,
                                           for_topic(contract.MOUSE2_POSITION))
        self.published = 0
        self.source = make_source(p["source"], self, mouse,
                                  None if p["seed"] < 0 else p["seed"], self._on_sample)
        self.health = Health(self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ,
                             hardware_id=f"mice/{self.source.name}")

    def _on_sample(self, stamp, y1: float, y2: float) -> None:
        m1, m2 = self._m1, self._m2
        m1.header.stamp = stamp
        m1.point.y = y1
        m2.header.stamp = stamp
        m2.point.y = y2
        self._pub1.publish(m1)
        self._pub2.publish(m2)
        self.published += 1

    def _report(self) -> tuple[int, str, dict]:
        values = {"source": self.source.name, "samples": self.published,
                  **self.source.describe()}
        if self.published == 0:
            return 1, f"no samples from source '{self.source.name}' yet", values
        return 0, "ok", values


main = node_main(SlipSensorNode)
