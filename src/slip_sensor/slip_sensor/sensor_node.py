"""``slip_sensor``: the two darkfield laser mice as position streams.

Publishes ``slip_sensor/sensor1/position`` and ``slip_sensor/sensor2/position``
(PointStamped, frame ``slip_finger``, point.y = cumulative surface displacement under the
mouse, m, +y along gravity) at the source's rate (1000 Hz), both stamped with the sample
time, from a source of :mod:`slip_sensor.sources` (parameter ``source``):

* ``sim``: the mouse model on the plant's ``sim/surface``;
* ``replay``: the ``replay_topic1`` / ``replay_topic2`` streams of ``bag``, paired by stamp
  and replayed with their recorded timing (``rate``, ``start_offset``, ``start_time``,
  ``loop``);
* ``evdev``: the two real mice ``mouse1_device`` / ``mouse2_device`` (docs/hardware.md),
  with ``mouseN_axis``, ``mouseN_sign``, ``dpi``, ``grab``, ``reconnect_s``.

Only sample pairs that pass the graph's validation policy are published
(:mod:`grasp_common.sample_checks`, ``MOUSE_POSITION``: finite, within 1 km, stamped no
more than 1 s before and 50 ms after the node clock); the others are dropped and counted
by reason.

``/diagnostics`` carries the source's status (ERROR while a mouse is missing: nothing is
published, so the streams go stale) and its counters, WARN while samples are dropped.
"""

from __future__ import annotations

from typing import ClassVar

from rclpy.node import Node

from grasp_bag.replay import REPLAY_PARAMS, replay_config
from grasp_common import contract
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
from grasp_common.runtime import FastClock, Health, node_main
from grasp_common.sample_checks import MOUSE_POSITION, SampleGate, merge_reports
from slip_sensor.mouse_model import DPI, MouseParams
from slip_sensor.sources import AXES, SOURCES, EvdevConfig, make_source


class SlipSensorNode(Node):
    """Two laser-mouse position streams at 1 kHz."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec(
            "source", "sim", "where the mouse motion comes from", choices=SOURCES, read_only=True
        ),
        ParamSpec(
            "dpi",
            float(DPI),
            "mouse resolution",
            100.0,
            50000.0,
            unit="counts/inch",
            read_only=True,
        ),
        ParamSpec(
            "spurious_count_prob",
            1.0e-4,
            "probability of a +-1 count glitch per report",
            0.0,
            1.0,
            read_only=True,
        ),
        ParamSpec(
            "scale_std",
            0.0,
            "relative spread of each mouse's resolution",
            0.0,
            0.49,
            read_only=True,
        ),
        ParamSpec(
            "seed",
            1,
            "seed of the glitch generator (-1: fresh entropy)",
            -1,
            2**31 - 1,
            read_only=True,
        ),
        # replay
        ParamSpec(
            "replay_topic1",
            contract.MOUSE1_POSITION.name,
            "replay: the bag's mouse-1 topic",
            read_only=True,
        ),
        ParamSpec(
            "replay_topic2",
            contract.MOUSE2_POSITION.name,
            "replay: the bag's mouse-2 topic",
            read_only=True,
        ),
        *REPLAY_PARAMS,
        # evdev
        ParamSpec(
            "mouse1_device",
            "",
            "evdev: selector of mouse 1 (uniq:, phys:, name: or a /dev/input path)",
            read_only=True,
        ),
        ParamSpec(
            "mouse2_device",
            "",
            "evdev: selector of mouse 2, on the side of the object's centre of mass",
            read_only=True,
        ),
        ParamSpec(
            "mouse1_axis",
            "rel_y",
            "evdev: device axis of mouse 1 along the finger",
            choices=AXES,
            read_only=True,
        ),
        ParamSpec(
            "mouse2_axis",
            "rel_y",
            "evdev: device axis of mouse 2 along the finger",
            choices=AXES,
            read_only=True,
        ),
        ParamSpec(
            "mouse1_sign",
            1,
            "evdev: +1 or -1 so that +y is along gravity (mouse 1)",
            -1,
            1,
            read_only=True,
        ),
        ParamSpec(
            "mouse2_sign",
            1,
            "evdev: +1 or -1 so that +y is along gravity (mouse 2)",
            -1,
            1,
            read_only=True,
        ),
        ParamSpec(
            "grab", True, "evdev: grab the mice so they do not move the cursor", read_only=True
        ),
        ParamSpec(
            "reconnect_s",
            1.0,
            "evdev: seconds between looks for a missing mouse",
            0.05,
            60.0,
            unit="s",
            read_only=True,
        ),
        frame_id_spec(contract.FINGER_FRAME, what="both mouse position streams"),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("slip_sensor", **kwargs)
        p = self.params = declare(self, self.PARAMS)
        try:
            mouse = MouseParams(
                dpi=p["dpi"], spurious_count_prob=p["spurious_count_prob"], scale_std=p["scale_std"]
            )
        except ValueError as exc:
            raise ParameterError(f"slip_sensor parameters: {exc}") from None
        frame = frame_id(p)
        self._pub1 = StampedPublisher(
            self,
            contract.MOUSE1_POSITION.type,
            contract.MOUSE1_POSITION.name,
            for_topic(contract.MOUSE1_POSITION),
            frame,
        )
        self._pub2 = StampedPublisher(
            self,
            contract.MOUSE2_POSITION.type,
            contract.MOUSE2_POSITION.name,
            for_topic(contract.MOUSE2_POSITION),
            frame,
        )
        self.published = 0
        self.clock = FastClock(self)
        self._gate = SampleGate(MOUSE_POSITION, MOUSE_POSITION)
        replay = replay_config(p)
        evdev = EvdevConfig(
            p["mouse1_device"],
            p["mouse2_device"],
            p["mouse1_axis"],
            p["mouse2_axis"],
            p["mouse1_sign"],
            p["mouse2_sign"],
            p["grab"],
            p["reconnect_s"],
        )
        self.source = make_source(
            p["source"],
            self,
            mouse,
            None if p["seed"] < 0 else p["seed"],
            self._on_sample,
            replay,
            (p["replay_topic1"], p["replay_topic2"]),
            evdev,
        )
        self.health = Health(
            self,
            self._report,
            rate_hz=contract.DIAGNOSTICS_RATE_HZ,
            hardware_id=f"mice/{self.source.name}",
        )

    def _on_sample(self, stamp_ns: int, y1: float, y2: float) -> None:
        if self._gate.check2(stamp_ns, self.clock.now_ns(), y1, y2) is not None:
            return
        # Mouse 1 first: the filter wakes on mouse 2 and finds its partner waiting.
        self._pub1.publish(stamp_ns, (0.0, y1, 0.0))
        self._pub2.publish(stamp_ns, (0.0, y2, 0.0))
        self.published += 1

    def _report(self) -> tuple[int, str, dict]:
        level, message = self.source.status()
        values = {
            "source": self.source.name,
            "samples": self.published,
            **self.source.describe(),
            **self._gate.values("mice"),
        }
        if self.published == 0 and level == 0:
            level, message = 1, f"no samples from source '{self.source.name}' yet"
        level, message = merge_reports(level, message, [self._gate])
        return level, message, values

    def close(self) -> None:
        """Close the source."""
        self.source.close()


main = node_main(SlipSensorNode)
