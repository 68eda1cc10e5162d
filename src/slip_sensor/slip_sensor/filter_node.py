"""``slip_filter``: the two mouse streams -> slip velocities (3.28), (3.29) and distances.

Pairs ``slip_sensor/sensor1/position`` and ``.../sensor2/position`` by header stamp
(either may arrive first; a sample whose partner never comes is dropped and counted),
runs :class:`slip_sensor.slip_filter.SlipFilter` with ``dt`` from the stamps, and
publishes per pair ``slip/velocity`` (TwistStamped, stamp = the mouse sample's,
twist.linear.y = v m/s, twist.angular.z = w rad/s), every 10th pair ``slip/velocity_slow``
(the same sample, for 100 Hz readers) and ``slip/distance`` (PointStamped,
point.y = integrated slip m, point.z = slip angle rad).

Every mouse sample passes the graph's validation policy (:mod:`grasp_common.sample_checks`,
``MOUSE_POSITION``): non-finite, out-of-range, stale (older than 1 s) and future-stamped
(more than 50 ms ahead of the node clock) samples are dropped and counted by reason. Pairs
are taken in stamp order (:class:`~grasp_common.sample_checks.StampOrder`): a pair at or
before the last one is late and dropped, and after 20 late pairs in a row the filter
re-synchronises on the next pair (the stream's time went back). Each mouse's motion must
be plausible (:class:`~grasp_common.sample_checks.JumpGate`: at most 1 m/s of surface
motion): a pair with a jump is dropped and counted, a step that persists for 10 samples
is re-based so the filter sees no motion across it. ``/diagnostics`` is WARN while
samples are dropped.

Each mouse-2 sample wakes the node; the mouse-1 samples are drained from their reader
at that moment (one executor wake-up per pair instead of two).
"""

from __future__ import annotations

from typing import ClassVar

from rclpy.node import Node

from grasp_common import contract
from grasp_common.constants import MOUSE_RATE_HZ, SENSOR_SEPARATION_M
from grasp_common.hops import StampedPublisher, StampedReader, stamped_subscription
from grasp_common.params import (
    FRAME_PREFIX,
    ParameterError,
    ParamSpec,
    declare,
    frame_id,
    frame_id_spec,
)
from grasp_common.qos import deep, for_topic, reader_for
from grasp_common.runtime import FastClock, Health, LatestSample, node_main
from grasp_common.sample_checks import (
    MOUSE_POSITION,
    NONFINITE,
    JumpGate,
    SampleGate,
    StampOrder,
    merge_reports,
)
from slip_sensor.slip_filter import SlipFilter, SlipFilterParams

# Mouse-1 samples wait in their reader until the next mouse-2 sample: keep plenty.
_DRAIN_QOS = deep(reader_for(contract.MOUSE1_POSITION), 100)
_MAX_PENDING = 200


DISTANCE_EVERY = 10  # slip/distance and slip/velocity_slow at a tenth of the slip rate


class SlipFilterNode(Node):
    """Slip filter: smoothing, derivative, 45 Hz Butterworth, v = (v1+v2)/2, w = (v2-v1)/d."""

    PARAMS: ClassVar[list[ParamSpec]] = [
        ParamSpec(
            "rate_hz",
            MOUSE_RATE_HZ,
            "nominal mouse rate (Butterworth design)",
            10.0,
            10000.0,
            unit="Hz",
            read_only=True,
        ),
        ParamSpec(
            "smoothing_alpha",
            0.5,
            "exponential smoothing constant (1: none)",
            1e-3,
            1.0,
            read_only=True,
        ),
        ParamSpec("cutoff_hz", 45.0, "Butterworth cut-off", 0.1, 4999.0, unit="Hz", read_only=True),
        ParamSpec("order", 3, "Butterworth order", 1, 12, read_only=True),
        ParamSpec(
            "separation",
            SENSOR_SEPARATION_M,
            "distance d between the mice (3.29)",
            1e-3,
            1.0,
            unit="m",
            read_only=True,
        ),
        frame_id_spec(
            contract.FINGER_FRAME, what="slip/velocity, slip/velocity_slow and slip/distance"
        ),
        FRAME_PREFIX,
    ]

    def __init__(self, **kwargs) -> None:
        super().__init__("slip_filter", **kwargs)
        p = self.params = declare(self, self.PARAMS)
        try:
            fp = SlipFilterParams(
                rate_hz=p["rate_hz"],
                smoothing_alpha=p["smoothing_alpha"],
                cutoff_hz=p["cutoff_hz"],
                order=p["order"],
                separation_m=p["separation"],
            )
        except ValueError as exc:
            raise ParameterError(f"slip_filter parameters: {exc}") from None
        self.filter = SlipFilter(fp, n=None)
        self._pending1: dict[int, float] = {}
        self._pending2: dict[int, float] = {}
        self.clock = FastClock(self)
        self._gates = (SampleGate(MOUSE_POSITION), SampleGate(MOUSE_POSITION))
        self._jumps = (JumpGate(), JumpGate())
        self._order = StampOrder()
        self._filtered_ns: int | None = None
        self.pairs = 0
        self.jump_pairs = 0
        self.unpaired = 0
        self.malformed = 0
        self._reported_drops = 0
        frame = frame_id(p)
        self._pub_vel = StampedPublisher(
            self,
            contract.SLIP_VELOCITY.type,
            contract.SLIP_VELOCITY.name,
            for_topic(contract.SLIP_VELOCITY),
            frame,
        )
        self._pub_slow = StampedPublisher(
            self,
            contract.SLIP_VELOCITY_SLOW.type,
            contract.SLIP_VELOCITY_SLOW.name,
            for_topic(contract.SLIP_VELOCITY_SLOW),
            frame,
        )
        self._pub_dist = StampedPublisher(
            self,
            contract.SLIP_DISTANCE.type,
            contract.SLIP_DISTANCE.name,
            for_topic(contract.SLIP_DISTANCE),
            frame,
        )
        self._mouse1 = StampedReader(
            self, contract.MOUSE1_POSITION.type, contract.MOUSE1_POSITION.name, _DRAIN_QOS
        )
        stamped_subscription(
            self,
            contract.MOUSE2_POSITION.type,
            contract.MOUSE2_POSITION.name,
            deep(reader_for(contract.MOUSE2_POSITION)),
            self._on_mouse2,
            self._on_malformed,
        )
        self._rate_ref = (self.get_clock().now().nanoseconds, 0)
        self.rate_hz = 0.0
        self.health = Health(
            self, self._report, rate_hz=contract.DIAGNOSTICS_RATE_HZ, hardware_id="slip_filter"
        )

    def _on_malformed(self, _exc: ValueError) -> None:
        self.malformed += 1

    def _on_mouse2(self, t2_ns: int, point2: tuple[float, ...]) -> None:
        pending1, pending2 = self._pending1, self._pending2
        now_ns = self.clock.now_ns()
        check1, check2 = self._gates[0].check, self._gates[1].check
        for t1_ns, point1 in self._mouse1.drain():
            y1 = point1[1]
            if check1(t1_ns, now_ns, y1) is None:
                pending1[t1_ns] = y1
        y2 = point2[1]
        if check2(t2_ns, now_ns, y2) is None:
            pending2[t2_ns] = y2
        if not pending2:
            return
        if len(pending2) == 1 and t2_ns in pending2:  # the usual case: one new pair
            y1 = pending1.pop(t2_ns, None)
            if y1 is not None:
                self._process(t2_ns, y1, pending2.pop(t2_ns))
        else:
            for t_ns in sorted(pending2):
                y1 = pending1.pop(t_ns, None)
                if y1 is not None:
                    self._process(t_ns, y1, pending2.pop(t_ns))
        if pending1 or pending2:
            self._prune()

    def _process(self, t_ns: int, y1: float, y2: float) -> None:
        step_ns = self._order.accept(t_ns)
        if step_ns < 0:  # late
            return
        jump1, jump2 = self._jumps
        ok1 = jump1.plausible(t_ns, y1)
        if ok1 and jump2.plausible(t_ns, y2):  # the usual case
            y1 = jump1.accept(t_ns, y1)
            y2 = jump2.accept(t_ns, y2)
        else:
            y1 = jump1.accept(t_ns, y1) if ok1 else jump1.reject(t_ns, y1)
            y2 = jump2.accept(t_ns, y2) if jump2.plausible(t_ns, y2) else jump2.reject(t_ns, y2)
            if y1 is None or y2 is None:
                self.jump_pairs += 1
                return
        # dt from the last filtered pair (nominal after a re-synchronisation)
        last, self._filtered_ns = self._filtered_ns, t_ns
        dt = (t_ns - last) * 1e-9 if step_ns and last is not None and t_ns > last else None
        est = self.filter.update_pair(y1, y2, dt)
        twist = (0.0, est.v, 0.0, 0.0, 0.0, est.w)
        self._pub_vel.publish(t_ns, twist)
        self.pairs += 1
        if self.pairs % DISTANCE_EVERY == 0:  # an integral: 100 Hz loses nothing
            self._pub_slow.publish(t_ns, twist)
            self._pub_dist.publish(t_ns, (0.0, est.distance, est.angle))

    def _prune(self) -> None:
        """Drop samples older than the newest pair (their partner is lost)."""
        last = self._order.last_ns
        for pending in (self._pending1, self._pending2):
            if last is not None and pending:
                old = [t for t in pending if t <= last]
                for t in old:
                    del pending[t]
                self.unpaired += len(old)
            while len(pending) > _MAX_PENDING:
                del pending[min(pending)]
                self.unpaired += 1

    def _report(self) -> tuple[int, str, dict]:
        now = self.get_clock().now().nanoseconds
        t0, n0 = self._rate_ref
        if now > t0:
            self.rate_hz = (self.pairs - n0) / ((now - t0) * 1e-9)
        self._rate_ref = (now, self.pairs)
        gate1, gate2 = self._gates
        jump1, jump2 = self._jumps
        values = {
            "pairs": self.pairs,
            "rate_hz": self.rate_hz,
            "nonfinite_dropped": gate1.dropped[NONFINITE] + gate2.dropped[NONFINITE],
            "unpaired_dropped": self.unpaired,
            "late_dropped": self._order.late,
            "resyncs": self._order.resyncs,
            "jump_pairs_dropped": self.jump_pairs,
            "mouse1_jumps": jump1.jumps,
            "mouse2_jumps": jump2.jumps,
            "rebases": jump1.rebases + jump2.rebases,
            "malformed_dropped": self.malformed,
            **gate1.values("mouse1"),
            **gate2.values("mouse2"),
        }
        level, text = 0, "ok"
        if self.pairs == 0:
            level, text = 1, "waiting for both mouse streams"
        elif self.rate_hz < 0.5 * self.params["rate_hz"]:
            level, text = 1, f"slip rate low: {self.rate_hz:.0f} Hz"
        jumps = self.jump_pairs + self._order.late
        if jumps > self._reported_drops:
            level = max(level, 1)
            text = (f"{text}; " if text != "ok" else "") + (
                f"{self.jump_pairs} pairs with a jump, {self._order.late} late pairs dropped"
            )
        self._reported_drops = jumps
        level, text = merge_reports(level, text, list(self._gates))
        return level, text, values

    def close(self) -> None:
        """Destroy the node's LatestSample readers."""
        LatestSample.close(self)


main = node_main(SlipFilterNode)
