"""Where the FSR driver gets its force: one class per source, one interface.

A source returns the newest raw force (N) when the driver samples it, or None when it has
nothing new. ``sim`` applies :class:`fsr_driver.fsr_model.FsrModel` (curve, noise, ADC,
calibration) to the plant's true contact force (``sim/contact_force``); ``replay`` (MCAP
bags) and ``hardware`` (Phidget InterfaceKit) plug in behind the same interface.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from fsr_driver.fsr_model import FsrModel, FsrParams
from grasp_common import contract
from grasp_common.params import ParameterError
from grasp_common.qos import for_topic
from grasp_common.runtime import LatestSample

SOURCES = ("sim", "replay")


class ForceSource:
    """Interface of a force source."""

    name = "source"

    def sample(self, now_ns: int) -> float | None:
        """The measured force now, N, or None when the source has no fresh input."""
        raise NotImplementedError

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        return {}


class SimForceSource(ForceSource):
    """The FSR measurement chain applied to the simulated true force.

    ``timeout_s``: a true force older than this is not measured (the sim is gone).
    """

    name = "sim"

    def __init__(self, node: Node, params: FsrParams, seed: int | None,
                 timeout_s: float = 0.1) -> None:
        self._node = node
        self._model = FsrModel(params, n=1, seed=seed)
        self._truth = LatestSample(node, WrenchStamped, contract.SIM_CONTACT_FORCE.name,
                                   for_topic(contract.SIM_CONTACT_FORCE))
        self._timeout_ns = int(timeout_s * 1e9)
        self._force = math.nan
        self._rx_ns = None
        self.saturated = 0

    def sample(self, now_ns: int) -> float | None:
        msg = self._truth.take()
        if msg is not None and math.isfinite(msg.wrench.force.z):
            self._force = msg.wrench.force.z
            self._rx_ns = now_ns
        if self._rx_ns is None or now_ns - self._rx_ns > self._timeout_ns:
            return None
        reading = self._model.measure(self._force)
        if reading.saturated[0]:
            self.saturated += 1
        return float(reading.force_n[0])

    def describe(self) -> dict:
        return {"true_force_samples": self._truth.received, "saturated_samples": self.saturated}


def make_source(name: str, node: Node, params: FsrParams, seed: int | None) -> ForceSource:
    """The source called ``name``; ParameterError (naming 'source') if it cannot run."""
    if name == "sim":
        return SimForceSource(node, params, seed)
    if name == "replay":
        raise ParameterError("parameter 'source' = 'replay': the replay source is not "
                             "available yet; use 'sim'")
    raise ParameterError(f"parameter 'source' = {name!r} is not one of {list(SOURCES)}")
