"""One validation policy for every consumer of a stream (pure: no ROS).

Every node that takes ``fsr/force``, the mouse positions, ``slip/velocity`` or
``gripper/command`` (and the drivers, for what they publish) passes each sample through a
:class:`SampleGate` of that stream's :class:`StreamPolicy` before using it. A sample is
accepted when

* each checked value is finite and within ``[low, high]`` of its policy;
* its stamp, against the consumer's node clock, is not older than ``max_age_s`` and not
  ahead by more than ``max_ahead_s`` (:data:`MAX_AHEAD_S`, 50 ms).

Otherwise it is dropped (not used at all: the consumer keeps its previous valid sample)
and counted under exactly one reason, checked in this order: :data:`NONFINITE`,
:data:`OUT_OF_RANGE`, :data:`STALE`, :data:`FUTURE`.

Two ages. For the sensor streams (force, mouse positions, slip) ``max_age_s`` is
:data:`SENSOR_MAX_AGE_S` (1 s) everywhere: it rejects stamps that cannot be right (1970,
another day) and passes samples a loaded machine delivered late; how fresh a valid sample
is then is the consumer's own rule, stated in each node (the controller's ``fsr_timeout``
and the supervisor's ``stale_s`` against the slip sample's stamp, the supervisor's since
the last valid arrival once slip samples stop, the driver's ``fsr_timeout``). A command
acts on the hardware, so for ``gripper/command`` the age limit is the driver's watchdog
(:data:`GRIPPER_COMMAND`, set from ``watchdog_timeout``): a command older than that is
never executed.

Clocks. The stamp and the node clock are the same clock in every mode the graph runs in:
system time in real time; simulated time in lockstep (the simulator stamps its steps in
sim time and every other node's clock follows ``/clock``; a consumer's clock may lag the
newest step by a few steps, well inside :data:`MAX_AHEAD_S`); and the replay drivers stamp
each sample with the node-clock time of its publication. While a node on simulated time
has received no ``/clock`` yet its clock reads 0: the stamp checks are skipped then
(nothing to compare with), the value checks still apply.

Diagnostics rule (:meth:`SampleGate.report`): WARN while drops occur (any drop since the
previous report), OK otherwise; the counts by reason go into the key/values as
``<prefix>_<reason>_dropped``.

Mouse plausibility (:class:`JumpGate`): a cumulative position that moves more between two
samples than the surface can move in that time (:data:`MAX_SURFACE_SPEED_M_S`) is not
motion; such samples are dropped and counted, and a step that persists (a re-anchored
sensor) is re-based so the filter sees no motion across it. :class:`StampOrder` keeps a
stream in stamp order and re-synchronises after a run of out-of-order samples (a clock
that jumped back), so one sample stamped ahead can never latch a consumer up.

Cost, measured with ``timeit`` on the 2-core machine the graph targets: a
:meth:`SampleGate.check` 0.26 us, ``check2`` 0.29 us, a :class:`JumpGate` test and accept
0.4 us, :meth:`StampOrder.accept` 0.18 us: plain float and int compares, no NumPy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from grasp_common import contract
from grasp_common.constants import FSR_FULL_SCALE_N

NONFINITE = "nonfinite"
OUT_OF_RANGE = "range"
STALE = "stale"
FUTURE = "future"
JUMP = "jump"
LATE = "late"
REASONS = (NONFINITE, OUT_OF_RANGE, STALE, FUTURE)

OK, WARN, ERROR = 0, 1, 2

MAX_AHEAD_S = 0.05
"""A stamp may be this far ahead of the consumer's clock: clock offsets between hosts
(NTP keeps them within milliseconds) and, in lockstep, a consumer whose clock has not yet
taken the newest ``/clock`` step. More is a wrong clock or a forged stamp."""


SENSOR_MAX_AGE_S = 1.0
"""Oldest stamp of a sensor sample that can still be right: mouse samples are integrated
(slip distance), so a backlog after a stall is still used, and each consumer judges the
freshness of a force or slip sample by its own rule; a sample older than 1 s belongs to no
current control step (a stamp of 1970, a clock a day off)."""

MAX_SURFACE_SPEED_M_S = 1.0
"""Fastest plausible motion of the object's surface under a mouse. An object falling freely
out of the fingers reaches it after 5 cm (sqrt(2 g h)), more than the pads are long; a
mouse position that implies more, suddenly, is no motion of the grasped object (but one
reached smoothly is: :data:`MAX_SURFACE_ACCEL_M_S2`)."""

MOUSE_SLACK_M = 3 * 0.0254 / 4000
"""Allowed beyond :data:`MAX_SURFACE_SPEED_M_S` per sample: quantisation and a spurious
count of the 4000 DPI sensors (3 counts, 19 um)."""

MOUSE_REBASE_AFTER = 10
"""A position step that persists for this many samples (10 ms at 1 kHz) is a re-anchored
sensor: the stream is re-based there (the filter sees no motion across the step)."""

MOUSE_RANGE_M = 1000.0
"""|cumulative position| beyond a kilometre is no slip under a finger."""

THESIS_SEPARATION_M = 0.035
"""d between the two mice (thesis ch. 3; ``slip_sensor.mouse_model.SENSOR_SEPARATION_M``)."""

MAX_SURFACE_ACCEL_M_S2 = 50.0
"""How far a mouse sample may leave the course of the last accepted motion, as an
acceleration (5 g: above free fall and a gripper's own accelerations): a surface moving
faster than :data:`MAX_SURFACE_SPEED_M_S` is plausible when it got there smoothly."""

SLIP_SPEED_LIMIT_M_S = 2.0 * MAX_SURFACE_SPEED_M_S
"""|v| bound of ``slip/velocity``: the surface speed bound with room for the filter's
overshoot (about 10 % for a 3rd-order Butterworth)."""

SLIP_RATE_LIMIT_RAD_S = 2.0 * SLIP_SPEED_LIMIT_M_S / THESIS_SEPARATION_M
"""|w| bound of ``slip/velocity`` (114 rad/s): the two mice at the speed bound in opposite
directions, 35 mm apart."""

COMMAND_SPEED_LIMIT_M_S = 1.0
"""|v_g| bound of ``gripper/command``: the upper end of every speed limit parameter; a
command within it is then limited by the driver, a command beyond it is a fault."""


@dataclass(frozen=True)
class StreamPolicy:
    """What a valid sample of one stream is.

    Attributes
    ----------
    topic : str
        The stream (for messages).
    low, high : float
        Range of every checked value (inclusive).
    max_age_s : float
        Oldest accepted stamp, s before the consumer's clock.
    max_ahead_s : float
        Newest accepted stamp, s after the consumer's clock.
    """

    topic: str
    low: float
    high: float
    max_age_s: float
    max_ahead_s: float = MAX_AHEAD_S

    def __post_init__(self) -> None:
        if not (self.low <= self.high):
            raise ValueError(f"{self.topic}: low ({self.low}) must be <= high ({self.high})")
        for name in ("max_age_s", "max_ahead_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{self.topic}: {name} must be finite and > 0, got {value!r}")


FSR_FORCE = StreamPolicy(contract.FSR_FORCE.name, 0.0, FSR_FULL_SCALE_N, SENSOR_MAX_AGE_S)
MOUSE_POSITION = StreamPolicy(
    "slip_sensor/sensorN/position", -MOUSE_RANGE_M, MOUSE_RANGE_M, SENSOR_MAX_AGE_S
)
SLIP_V = StreamPolicy(
    contract.SLIP_VELOCITY.name, -SLIP_SPEED_LIMIT_M_S, SLIP_SPEED_LIMIT_M_S, SENSOR_MAX_AGE_S
)
SLIP_W = StreamPolicy(
    contract.SLIP_VELOCITY.name, -SLIP_RATE_LIMIT_RAD_S, SLIP_RATE_LIMIT_RAD_S, SENSOR_MAX_AGE_S
)
GRIPPER_COMMAND = StreamPolicy(
    contract.GRIPPER_COMMAND.name, -COMMAND_SPEED_LIMIT_M_S, COMMAND_SPEED_LIMIT_M_S, 0.05
)
"""0.05 s: the driver's default watchdog; the driver sets its ``watchdog_timeout``."""


class SampleGate:
    """The policy of one stream at one consumer, with its drop counts.

    ``check(stamp_ns, now_ns, value)`` (and ``check2`` for two values, the second against
    ``second``'s range) returns None when the sample is accepted, else the reason it was
    dropped (and counts it).
    """

    __slots__ = (
        "_age_ns",
        "_ahead_ns",
        "_hi",
        "_hi2",
        "_lo",
        "_lo2",
        "_reported",
        "accepted",
        "dropped",
        "policy",
        "second",
    )

    def __init__(self, policy: StreamPolicy, second: StreamPolicy | None = None) -> None:
        self.policy = policy
        self.second = second or policy
        self._lo, self._hi = policy.low, policy.high
        self._lo2, self._hi2 = self.second.low, self.second.high
        self._age_ns = round(policy.max_age_s * 1e9)
        self._ahead_ns = round(policy.max_ahead_s * 1e9)
        self.accepted = 0
        self.dropped: dict[str, int] = dict.fromkeys(REASONS, 0)
        self._reported = 0

    @property
    def max_age_s(self) -> float:
        """The consumer's own timeout for the stream, s."""
        return self._age_ns * 1e-9

    @max_age_s.setter
    def max_age_s(self, seconds: float) -> None:
        """Set the consumer's own timeout for the stream (finite, > 0)."""
        if not (math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"max_age_s must be finite and > 0, got {seconds!r}")
        self._age_ns = round(seconds * 1e9)

    def _drop(self, reason: str) -> str:
        self.dropped[reason] += 1
        return reason

    def _stamp(self, stamp_ns: int, now_ns: int) -> str | None:
        if now_ns:  # 0: a simulated clock without /clock yet, nothing to compare with
            age = now_ns - stamp_ns
            if age > self._age_ns:
                return self._drop(STALE)
            if -age > self._ahead_ns:
                return self._drop(FUTURE)
        self.accepted += 1
        return None

    def check(self, stamp_ns: int, now_ns: int, value: float) -> str | None:
        """None if ``value`` stamped ``stamp_ns`` is valid at ``now_ns``, else the reason."""
        if not (self._lo <= value <= self._hi):  # also false for NaN
            return self._drop(OUT_OF_RANGE if math.isfinite(value) else NONFINITE)
        return self._stamp(stamp_ns, now_ns)

    def check2(self, stamp_ns: int, now_ns: int, value: float, value2: float) -> str | None:
        """:meth:`check` for two values of one sample (``value2`` in ``second``'s range)."""
        if not (self._lo <= value <= self._hi and self._lo2 <= value2 <= self._hi2):
            finite = math.isfinite(value) and math.isfinite(value2)
            return self._drop(OUT_OF_RANGE if finite else NONFINITE)
        return self._stamp(stamp_ns, now_ns)

    @property
    def total_dropped(self) -> int:
        """Samples dropped so far, all reasons together."""
        return sum(self.dropped.values())

    def values(self, prefix: str) -> dict[str, Any]:
        """Diagnostics key/values: ``<prefix>_<reason>_dropped`` for every reason."""
        return {f"{prefix}_{reason}_dropped": n for reason, n in self.dropped.items()}

    def report(self) -> tuple[int, str]:
        """Return ``(WARN, text)`` if samples dropped since the last report, else ``(OK, "")``."""
        total = self.total_dropped
        new = total - self._reported
        self._reported = total
        if new <= 0:
            return OK, ""
        reasons = ", ".join(f"{r} {n}" for r, n in self.dropped.items() if n)
        return WARN, f"{new} {self.policy.topic} samples dropped ({reasons} in all)"


def merge_reports(level: int, message: str, gates: list[SampleGate]) -> tuple[int, str]:
    """Apply its gates' rule to a node's ``(level, message)``.

    The result has the worse level, and the gates' texts after the node's own message (unless that
    is just "ok").
    """
    texts = []
    for gate in gates:
        g_level, text = gate.report()
        if g_level > OK:
            level = max(level, g_level)
            texts.append(text)
    if not texts:
        return level, message
    head = [] if message in ("", "ok") else [message]
    return level, "; ".join(head + texts)


class StampOrder:
    """Strictly increasing stamps, re-synchronised after ``resync_after`` late samples.

    :meth:`accept` takes a stamp after the last accepted one. A stamp at or before it is
    late (dropped, counted); after ``resync_after`` late stamps in a row the stream's time
    went back (or the last accepted stamp was wrong, e.g. stamped ahead): the next stamp
    is accepted as the new time base.
    """

    __slots__ = ("_run", "last_ns", "late", "resync_after", "resyncs")

    def __init__(self, resync_after: int = 20) -> None:
        if resync_after < 1:
            raise ValueError(f"resync_after must be >= 1, got {resync_after!r}")
        self.resync_after = resync_after
        self.last_ns: int | None = None
        self.late = 0
        self.resyncs = 0
        self._run = 0

    def accept(self, stamp_ns: int) -> int:
        """Return the step from the last accepted stamp, ns (> 0), 0 at a new time base, -1 if late.

        0 when ``stamp_ns`` starts a time base (the first stamp, or a re-synchronisation); -1 when
        it is late.
        """
        last = self.last_ns
        if last is not None and stamp_ns <= last:
            if self._run < self.resync_after:
                self.late += 1
                self._run += 1
                return -1
            self.resyncs += 1
            last = None
        self.last_ns = stamp_ns
        self._run = 0
        return 0 if last is None else stamp_ns - last

    def reset(self) -> None:
        """Forget the time base (the next stamp starts it again)."""
        self.last_ns = None
        self._run = 0


class JumpGate:
    """Plausible motion of one cumulative position stream (a mouse).

    A sample is plausible when it moved at most ``max_speed_m_s * dt + slack_m`` from the
    last accepted one, ``dt`` from the stamps (at least ``min_dt_s``). :meth:`accept`
    takes a plausible sample; :meth:`reject` an implausible one, counted as a jump. A run
    of ``rebase_after`` rejected samples that are plausible among themselves is a step of
    the sensor (it re-anchored, a replayed bag looped): the stream is re-based so that
    the sample ends the run with no motion, and accepted. Both return the position with
    the re-basing offset removed (what the filter must see), ``reject`` None while the
    sample stays dropped.
    """

    __slots__ = (
        "_cand_ns",
        "_cand_y",
        "_min_dt",
        "_run",
        "_slack",
        "_speed",
        "_t_ns",
        "_v",
        "_y",
        "jumps",
        "offset",
        "rebase_after",
        "rebases",
    )

    def __init__(
        self,
        max_speed_m_s: float = MAX_SURFACE_SPEED_M_S,
        slack_m: float = MOUSE_SLACK_M,
        rebase_after: int = MOUSE_REBASE_AFTER,
        min_dt_s: float = 1.0 / contract.MOUSE_RATE_HZ,
    ) -> None:
        if not (max_speed_m_s > 0 and slack_m >= 0 and min_dt_s > 0 and rebase_after >= 1):
            raise ValueError(
                "JumpGate needs max_speed_m_s > 0, slack_m >= 0, min_dt_s > 0 and rebase_after >= 1"
            )
        self._speed = max_speed_m_s
        self._slack = slack_m
        self._min_dt = min_dt_s
        self.rebase_after = rebase_after
        self._t_ns: int | None = None
        self._y = 0.0
        self._v = 0.0  # speed of the last accepted step, m/s
        self._run = 0
        self._cand_ns = 0
        self._cand_y = 0.0
        self.offset = 0.0
        self.jumps = 0
        self.rebases = 0

    def _near(self, t_ns: int, y: float, ref_ns: int, ref_y: float) -> bool:
        dt = (t_ns - ref_ns) * 1e-9
        if dt < self._min_dt:
            dt = self._min_dt
        return abs(y - ref_y) <= self._speed * dt + self._slack

    def plausible(self, t_ns: int, y: float) -> bool:
        """Return whether ``y`` at ``t_ns`` is within reach of the last accepted sample.

        That is, within the speed bound, or on the course of the last accepted motion within
        :data:`MAX_SURFACE_ACCEL_M_S2` (a surface that got faster than the bound smoothly, an object
        falling through the fingers, is motion, not a jump).
        """
        if self._t_ns is None or self._near(t_ns, y, self._t_ns, self._y):
            return True
        dt = (t_ns - self._t_ns) * 1e-9
        if dt < self._min_dt:
            dt = self._min_dt
        return abs(y - self._y - self._v * dt) <= MAX_SURFACE_ACCEL_M_S2 * dt * dt + self._slack

    def accept(self, t_ns: int, y: float) -> float:
        """Take a plausible sample; the position to use."""
        if self._t_ns is not None:
            dt = (t_ns - self._t_ns) * 1e-9
            self._v = (y - self._y) / (dt if dt > self._min_dt else self._min_dt)
        self._t_ns = t_ns
        self._y = y
        self._run = 0
        return y - self.offset

    def reject(self, t_ns: int, y: float) -> float | None:
        """Count an implausible sample; the position to use if it ends a step, else None."""
        self.jumps += 1
        if self._run and self._near(t_ns, y, self._cand_ns, self._cand_y):
            self._run += 1
        else:
            self._run = 1
        self._cand_ns, self._cand_y = t_ns, y
        if self._run < self.rebase_after:
            return None
        self.offset += y - self._y  # the step is not motion
        self.rebases += 1
        self._t_ns = None  # no motion across the step
        self._v = 0.0
        return self.accept(t_ns, y)
