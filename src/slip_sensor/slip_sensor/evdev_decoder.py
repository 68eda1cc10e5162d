"""Linux input events of the two laser mice -> finger-frame positions (pure core).

The thesis read its two darkfield sensors as raw HID mice (ch. 3, "Slip Sensors"). On Linux
each mouse is an evdev device that reports relative motion as ``EV_REL`` events
(``REL_X``, ``REL_Y``, integer counts) grouped into frames closed by ``SYN_REPORT``; the
kernel stamps every event with its time (``input_event.time``, seconds and microseconds).
This module turns such event sequences, given as ``(sec, usec, type, code, value)``
tuples, into cumulative positions; it imports neither ROS nor python-evdev, so recorded
sequences test it deterministically.

* **Frames.** Counts of a frame are applied at its ``SYN_REPORT``; one
  :class:`PositionSample` per frame that holds relative motion, stamped with the
  ``SYN_REPORT``'s kernel time. A mouse reports only while it moves, up to its polling rate
  (1000 Hz for the thesis' sensors): that is the stream's native rate.
* **Mapping.** ``axis`` names the device axis (``"x"`` = ``REL_X`` or ``"y"`` = ``REL_Y``)
  that lies along the finger's y axis, ``sign`` (+1/-1) makes +y point along gravity
  (the convention of :mod:`slip_sensor.mouse_model`), and ``dpi`` sets the count size
  ``0.0254 / dpi`` m (4000 DPI: 6.35e-6 m). The other device axis is reported as the
  cross-finger coordinate ``x_m`` with ``cross_sign``.
* **SYN_DROPPED.** The kernel's buffer overflowed: the events since the last
  ``SYN_REPORT`` and all events up to and including the next ``SYN_REPORT`` are discarded
  (the evdev protocol). Relative motion lost this way cannot be recovered; the position
  holds and :attr:`MouseDecoder.drops` counts the event.
* **Time.** A frame stamped earlier than the previous one (a wall-clock step) is still
  published and counted in :attr:`MouseDecoder.time_steps_back`.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

EV_SYN = 0x00
EV_KEY = 0x01
EV_REL = 0x02
SYN_REPORT = 0
SYN_DROPPED = 3
REL_X = 0x00
REL_Y = 0x01

RawEvent = tuple[int, int, int, int, int]
"""``(sec, usec, type, code, value)`` of one ``struct input_event``."""

_AXIS_CODES = {"x": REL_X, "y": REL_Y}


@dataclass(frozen=True)
class AxisMapping:
    """How one mouse's device axes map to the finger frame.

    Attributes
    ----------
    axis : str
        Device axis along the finger's y axis: ``"x"`` (REL_X) or ``"y"`` (REL_Y).
    sign : int
        +1 or -1, so that positive y is motion of the object along gravity.
    dpi : float
        Programmed resolution, counts per inch (4000 in the thesis).
    cross_sign : int
        +1 or -1 applied to the other device axis (reported as ``x_m``).
    """

    axis: str = "y"
    sign: int = 1
    dpi: float = 4000.0
    cross_sign: int = 1

    def __post_init__(self) -> None:
        if self.axis not in _AXIS_CODES:
            raise ValueError(f"axis must be 'x' or 'y', got {self.axis!r}")
        for name in ("sign", "cross_sign"):
            if getattr(self, name) not in (1, -1):
                raise ValueError(f"{name} must be +1 or -1, got {getattr(self, name)!r}")
        if not (isinstance(self.dpi, int | float) and 0 < self.dpi < float("inf")):
            raise ValueError(f"dpi must be finite and > 0, got {self.dpi!r}")

    @property
    def meters_per_count(self) -> float:
        """Surface motion per count, m."""
        return 0.0254 / self.dpi

    @property
    def along_code(self) -> int:
        """``REL_*`` code of the device axis along the finger's y axis."""
        return _AXIS_CODES[self.axis]

    @property
    def cross_code(self) -> int:
        """``REL_*`` code of the other device axis."""
        return REL_X if self.axis == "y" else REL_Y


@dataclass(frozen=True)
class PositionSample:
    """One frame of one mouse in the finger frame.

    Attributes
    ----------
    sensor : int
        1 or 2 (mouse 2 sits on the side of the object's centre of mass).
    sec, usec : int
        Kernel event time of the frame's ``SYN_REPORT``.
    y_m : float
        Cumulative displacement along the finger's y axis, m (+y along gravity).
    x_m : float
        Cumulative displacement across the finger, m.
    counts_y, counts_x : int
        The same as whole counts.
    """

    sensor: int
    sec: int
    usec: int
    y_m: float
    x_m: float
    counts_y: int
    counts_x: int

    @property
    def t(self) -> float:
        """Event time as float seconds."""
        return self.sec + self.usec * 1e-6

    @property
    def nanosec(self) -> int:
        """Sub-second part of the event time, ns (for a ``builtin_interfaces/Time``)."""
        return self.usec * 1000


class MouseDecoder:
    """Events of one mouse -> :class:`PositionSample` per ``SYN_REPORT`` frame.

    Parameters
    ----------
    sensor : int
        1 or 2, copied into every sample.
    mapping : AxisMapping
        Axis, sign and resolution of this mouse.
    """

    def __init__(self, sensor: int, mapping: AxisMapping = AxisMapping()) -> None:
        if sensor not in (1, 2):
            raise ValueError(f"sensor must be 1 or 2, got {sensor!r}")
        self.sensor = sensor
        self.mapping = mapping
        self.counts_y = 0
        self.counts_x = 0
        self.frames = 0
        self.drops = 0
        self.discarded_events = 0
        self.time_steps_back = 0
        self.last_time: tuple[int, int] | None = None
        self._pending_along = self._pending_cross = self._pending_events = 0
        self._pending_rel = False
        self._dropping = False

    def resync(self) -> None:
        """Forget the frame in progress (after a reconnect); the position is kept."""
        self._pending_along = self._pending_cross = self._pending_events = 0
        self._pending_rel = False
        self._dropping = False

    def reset(self) -> None:
        """Set the position to zero and forget the frame in progress."""
        self.resync()
        self.counts_y = self.counts_x = 0

    @property
    def in_drop(self) -> bool:
        """True between a ``SYN_DROPPED`` and the ``SYN_REPORT`` that ends it."""
        return self._dropping

    def feed(self, event: RawEvent) -> PositionSample | None:
        """Consume one event; return a sample when it closes a frame with motion."""
        sec, usec, etype, code, value = event
        if etype == EV_SYN:
            if code == SYN_DROPPED:
                self.drops += 1
                self.discarded_events += self._pending_events
                self.resync()
                self._dropping = True
                return None
            if code != SYN_REPORT:
                return None
            if self._dropping:
                self._dropping = False
                return None
            return self._close_frame(sec, usec)
        if self._dropping:
            self.discarded_events += 1
            return None
        self._pending_events += 1
        if etype == EV_REL:
            m = self.mapping
            if code == m.along_code:
                self._pending_along += value
                self._pending_rel = True
            elif code == m.cross_code:
                self._pending_cross += value
                self._pending_rel = True
        return None

    def feed_many(self, events: Iterable[RawEvent]) -> list[PositionSample]:
        """Consume events in order; return the samples they complete."""
        out = []
        for event in events:
            sample = self.feed(event)
            if sample is not None:
                out.append(sample)
        return out

    def _close_frame(self, sec: int, usec: int) -> PositionSample | None:
        if not self._pending_rel:
            self.resync()
            return None
        m = self.mapping
        self.counts_y += m.sign * self._pending_along
        self.counts_x += m.cross_sign * self._pending_cross
        self.resync()
        if self.last_time is not None and (sec, usec) < self.last_time:
            self.time_steps_back += 1
        self.last_time = (sec, usec)
        self.frames += 1
        mpc = m.meters_per_count
        return PositionSample(
            self.sensor,
            sec,
            usec,
            self.counts_y * mpc,
            self.counts_x * mpc,
            self.counts_y,
            self.counts_x,
        )

    @property
    def y_m(self) -> float:
        """Current cumulative y position, m."""
        return self.counts_y * self.mapping.meters_per_count


class PairDecoder:
    """The two mice of one finger: events tagged with their sensor (1 or 2).

    Keeps the newest position of both so a consumer that publishes both streams together
    (``on_sample(stamp, y1, y2)``) gets the other mouse's last value.
    """

    def __init__(
        self, mapping1: AxisMapping = AxisMapping(), mapping2: AxisMapping = AxisMapping()
    ) -> None:
        self.decoders = (MouseDecoder(1, mapping1), MouseDecoder(2, mapping2))

    def feed(self, sensor: int, event: RawEvent) -> PositionSample | None:
        """Consume one event of mouse ``sensor``."""
        if sensor not in (1, 2):
            raise ValueError(f"sensor must be 1 or 2, got {sensor!r}")
        return self.decoders[sensor - 1].feed(event)

    def feed_many(self, tagged: Iterable[tuple[int, RawEvent]]) -> list[PositionSample]:
        """Consume ``(sensor, event)`` pairs in arrival order."""
        out = []
        for sensor, event in tagged:
            sample = self.feed(sensor, event)
            if sample is not None:
                out.append(sample)
        return out

    def positions(self) -> tuple[float, float]:
        """Newest ``(y1, y2)``, m."""
        return self.decoders[0].y_m, self.decoders[1].y_m


class LinkMonitor:
    """Connection state of one device, with a reconnect schedule (pure, clock injected).

    States: ``searching`` (never connected), ``connected``, ``lost`` (was connected; the
    last error is kept). :meth:`due` tells when to look for the device again.

    Parameters
    ----------
    label : str
        Name used in messages, e.g. ``"mouse 1 (phys:usb-0000:00:14.0-2/input0)"``.
    retry_s : float
        Seconds between attempts to find or reopen the device.
    """

    def __init__(self, label: str, retry_s: float = 1.0) -> None:
        if not retry_s > 0:
            raise ValueError(f"retry_s must be > 0, got {retry_s!r}")
        self.label = label
        self.retry_s = float(retry_s)
        self.state = "searching"
        self.reason = "not found yet"
        self.connects = 0
        self.losses = 0
        self._next_try = float("-inf")

    def due(self, now: float) -> bool:
        """Return True when not connected and the retry interval has passed."""
        return self.state != "connected" and now >= self._next_try

    def attempt_failed(self, now: float, reason: str) -> None:
        """Note a failed attempt to open the device; try again after ``retry_s``."""
        self.reason = reason
        self._next_try = now + self.retry_s

    def connected(self) -> None:
        """Note that the device is open."""
        self.state = "connected"
        self.reason = ""
        self.connects += 1

    def lost(self, now: float, reason: str) -> None:
        """Note the open device failing (unplugged, read error); look again after ``retry_s``."""
        self.state = "lost"
        self.reason = reason
        self.losses += 1
        self._next_try = now + self.retry_s

    def status(self) -> tuple[int, str]:
        """``(level, message)`` with diagnostic levels 0 OK, 2 ERROR."""
        if self.state == "connected":
            return 0, f"{self.label} connected"
        verb = "not found" if self.state == "searching" else "lost"
        return 2, f"{self.label} {verb}: {self.reason}; retrying every {self.retry_s:g} s"
