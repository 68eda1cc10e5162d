"""Where the slip sensor node gets its two mouse positions: one class per source.

A source calls ``on_sample(stamp, y1_m, y2_m)`` once per sample with the cumulative
surface displacement under mouse 1 and mouse 2 (m) and the sample's ``builtin_interfaces
/Time`` stamp. ``sim`` applies :class:`slip_sensor.mouse_model.MousePair` (counts, lift-off,
glitches) to the plant's true surface motion (``sim/surface``); ``replay`` (MCAP bags) and
``evdev`` (the real mice) plug in behind the same interface.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PointStamped
from rclpy.node import Node

from grasp_common import contract
from grasp_common.params import ParameterError
from grasp_common.qos import for_topic
from slip_sensor.mouse_model import MousePair, MouseParams

SOURCES = ("sim", "replay")
OnSample = Callable[[object, float, float], None]


class MouseSource:
    """Interface of a mouse-position source."""

    name = "source"

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        return {}


class SimMouseSource(MouseSource):
    """Two simulated darkfield mice on the plant's true surface motion, one sample per step."""

    name = "sim"

    def __init__(self, node: Node, params: MouseParams, seed: int | None,
                 on_sample: OnSample) -> None:
        self._mice = MousePair(params, n=1, seed=seed)
        self._on_sample = on_sample
        self._surface = np.zeros(2)
        self.samples = 0
        self.lift_off = 0
        node.create_subscription(PointStamped, contract.SIM_SURFACE.name, self._on_surface,
                                 for_topic(contract.SIM_SURFACE))

    def _on_surface(self, msg: PointStamped) -> None:
        p = msg.point
        s = self._surface
        s[0] = p.x
        s[1] = p.y
        contact = p.z > 0.5
        if not contact:
            self.lift_off += 1
        try:
            y = self._mice.measure(s, contact)
        except ValueError:  # non-finite truth: nothing to report
            return
        self.samples += 1
        self._on_sample(msg.header.stamp, float(y[0]), float(y[1]))

    def describe(self) -> dict:
        return {"surface_samples": self.samples, "lift_off_samples": self.lift_off}


def make_source(name: str, node: Node, params: MouseParams, seed: int | None,
                on_sample: OnSample) -> MouseSource:
    """The source called ``name``; ParameterError (naming 'source') if it cannot run."""
    if name == "sim":
        return SimMouseSource(node, params, seed, on_sample)
    if name == "replay":
        raise ParameterError("parameter 'source' = 'replay': the replay source is not "
                             "available yet; use 'sim'")
    raise ParameterError(f"parameter 'source' = {name!r} is not one of {list(SOURCES)}")
