"""Robotiq 2F-85 / 2F-140 over Modbus RTU: the ``robotiq`` backend of ``gripper_driver``.

The register map, bit fields and line settings are those of Robotiq's "2F-85 & 2F-140
Instruction Manual", section 4 (Control): 4.2 Gripper Register Mapping (table 4-1), 4.3
Robot Output Registers & Functionalities, 4.4 Robot Input Registers & Status (4.4.4
POSITION REQUEST ECHO, 4.4.5 POSITION, 4.4.6 CURRENT: 10 mA per count) and 4.7 Modbus RTU
Communication (4.7.1 Connection Setup: RS-485, 115200 baud, 8 data bits, no parity,
1 stop bit, slave ID 9, output registers from 0x03E8, input registers from 0x07D0, about
200 Hz "the usual speed", i.e. at least 5 ms between requests; the worked example
transactions, which the unit tests reproduce byte for byte). The status is read with
function 3 (read holding registers), which the 2016 edition lists and uses in its
examples; the 2019 edition's examples read the same registers with function 4, which the
emulator serves as well.

Registers are 16 bit; each holds two of the manual's bytes, the lower-numbered byte in the
high half::

    output, from 0x03E8 (1000)              input, from 0x07D0 (2000)
    1000  ACTION REQUEST | reserved         2000  GRIPPER STATUS | reserved
    1001  reserved | POSITION REQUEST       2001  FAULT STATUS | POSITION REQUEST ECHO
    1002  SPEED | FORCE                     2002  POSITION | CURRENT

ACTION REQUEST: rACT bit 0 (activate; clearing it resets the gripper and its faults),
rGTO bit 3 (go to the requested position), rATR bit 4 (automatic release), rARD bit 5
(release direction, 1 = opening). GRIPPER STATUS: gACT bit 0, gGTO bit 3, gSTA bits 4-5
(3 = activation completed), gOBJ bits 6-7 (object detection). Positions run from 0
(open) to 255 (closed). Activation is a write of rACT = 0, then rACT = 1, then waiting
for gSTA = 3; the gripper moves its fingers to both mechanical ends while it calibrates.

How the velocity contract drives a position-controlled gripper
--------------------------------------------------------------
The controller commands the finger closing velocity v_g of (3.7). :class:`PositionStreamer`
turns it into one position request per I/O cycle: the requested position integrates v_g
from the measured position and stays within a look-ahead of it (``current + v_g * dt``
with a lead of :data:`LOOKAHEAD_CYCLES` cycles, at least one position count), clamped to
the driver's travel limits; the SPEED register carries |v_g| (the slowest speed the limits
allow when v_g = 0) and the FORCE register the driver's force limit. Both registers take
the largest value that does not exceed the limit (Robotiq's specifications give their
ranges, not their scale: a linear scale between the model's slowest and fastest speed,
smallest and largest force is assumed). A zero command requests the measured position: the fingers
stop where they are. If the link dies, the gripper runs on at most to its last request,
one lead (1.5 mm at 50 mm/s and 100 Hz).

Joint state: the gap is ``stroke * (255 - POSITION) / 255``; its rate of change is the
finite difference over the readings of the last :data:`VELOCITY_WINDOW_S`; the effort is
``current_to_force * CURRENT (mA)``, a rough estimate (the motor current also carries the
friction of the linkage), to be calibrated against the FSR.

I/O rate. One cycle is a write of the three output registers (function 16: 15 bytes out,
8 back) and a read of the three input registers (function 3: 8 bytes out, 11 back):
42 bytes of 10 bits, 3.65 ms on the wire at 115200 baud, plus the gripper's turnaround,
the USB adapter's latency (1 ms each way with the FTDI latency timer at 1 ms, up to 16 ms
at its default) and pymodbus' reply polling (1 ms steps). Measured against the emulator
paced at 115200 baud: 6.4 ms for the write and 5.1 ms for the read (medians), 87 cycles/s
when more are asked for. Two requests a cycle at 100 Hz is also the manual's 5 ms spacing,
so ``io_rate_hz`` is at most 100 (the default); the achieved rate is reported.
"""

from __future__ import annotations

import contextlib
import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

from grasp_common.threads import PollThread
from gripper_sim.driver_core import DriverLimits

OUTPUT_ADDRESS = 0x03E8
INPUT_ADDRESS = 0x07D0
REGISTER_COUNT = 3
DEFAULT_SLAVE_ID = 9
DEFAULT_BAUD_RATE = 115200

ACT = 0x01  # rACT / gACT
GTO = 0x08  # rGTO / gGTO
ATR = 0x10  # rATR
ARD = 0x20  # rARD: automatic release opens (0: closes)
ACTIVATION_COMPLETED = 3  # gSTA

OBJECT_STATUS = {
    0: "fingers in motion",
    1: "fingers stopped by a contact while opening",
    2: "fingers stopped by a contact while closing",
    3: "fingers at the requested position",
}
GRIPPER_STATE = {0: "reset", 1: "activation in progress", 2: "not used", 3: "activation completed"}
FAULTS = {
    0x00: "no fault",
    0x05: "action delayed: the activation must be completed first",
    0x07: "the activation bit must be set before any action",
    0x08: "maximum operating temperature exceeded; let it cool down",
    0x09: "no communication during at least 1 second",
    0x0A: "under minimum operating voltage",
    0x0B: "automatic release in progress",
    0x0C: "internal fault",
    0x0D: "activation fault: check for interference",
    0x0E: "overcurrent triggered",
    0x0F: "automatic release completed",
}
MAJOR_FAULT = 0x0A  # gFLT from here on needs a reset (rACT 0 -> 1)

LOOKAHEAD_CYCLES = 3.0
VELOCITY_WINDOW_S = 0.05
REPLY_TIMEOUT_S = 0.05
ACTIVATION_TIMEOUT_S = 10.0
STALE_STATE_S = 0.5
SILENT_REPLIES = 10
RECENT_ERRORS_S = 5.0

# pymodbus logs every timeout; the backend counts them and reports them in /diagnostics.
# (Its debug output would also format every frame: off unless someone turns it on.)
_PYMODBUS_LOG = logging.getLogger("pymodbus")
_PYMODBUS_LOG.addHandler(logging.NullHandler())
_PYMODBUS_LOG.propagate = False
if _PYMODBUS_LOG.level == logging.NOTSET:
    _PYMODBUS_LOG.setLevel(logging.WARNING)


# --------------------------------------------------------------------------- register map
def _pack(high: int, low: int) -> int:
    return (high & 0xFF) << 8 | (low & 0xFF)


def _unpack(registers: Sequence[int]) -> list[int]:
    if len(registers) != REGISTER_COUNT:
        raise ValueError(f"expected {REGISTER_COUNT} registers, got {len(registers)}")
    out: list[int] = []
    for r in registers:
        if not 0 <= int(r) <= 0xFFFF:
            raise ValueError(f"register value {r!r} is not 16 bit")
        out += [int(r) >> 8, int(r) & 0xFF]
    return out


def _byte(value: int, what: str) -> int:
    if not 0 <= int(value) <= 255:
        raise ValueError(f"{what} must be in 0..255, got {value!r}")
    return int(value)


@dataclass(frozen=True)
class Request:
    """The robot output registers (manual 4.3): action bits and bytes 3-5."""

    activate: bool = False
    go_to: bool = False
    auto_release: bool = False
    release_opening: bool = False
    position: int = 0
    speed: int = 0
    force: int = 0

    def registers(self) -> list[int]:
        """Return the three registers written from 0x03E8."""
        action = (
            (ACT if self.activate else 0)
            | (GTO if self.go_to else 0)
            | (ATR if self.auto_release else 0)
            | (ARD if self.release_opening else 0)
        )
        return [
            _pack(action, 0),
            _pack(0, _byte(self.position, "position")),
            _pack(_byte(self.speed, "speed"), _byte(self.force, "force")),
        ]

    @classmethod
    def from_registers(cls, registers: Sequence[int]) -> Request:
        """Decode the three output registers (reserved bits are ignored)."""
        action, _, _, position, speed, force = _unpack(registers)
        return cls(
            bool(action & ACT),
            bool(action & GTO),
            bool(action & ATR),
            bool(action & ARD),
            position,
            speed,
            force,
        )


@dataclass(frozen=True)
class Status:
    """The robot input registers (manual 4.4)."""

    activated: bool = False  # gACT
    going: bool = False  # gGTO
    state: int = 0  # gSTA
    object: int = 0  # gOBJ
    fault: int = 0  # FAULT STATUS byte: kFLT (high nibble) and gFLT (low nibble)
    position_echo: int = 0
    position: int = 0
    current: int = 0  # 10 mA per count

    def registers(self) -> list[int]:
        """Return the three registers read from 0x07D0."""
        status = (
            (ACT if self.activated else 0)
            | (GTO if self.going else 0)
            | (self.state & 3) << 4
            | (self.object & 3) << 6
        )
        return [
            _pack(status, 0),
            _pack(_byte(self.fault, "fault"), _byte(self.position_echo, "position echo")),
            _pack(_byte(self.position, "position"), _byte(self.current, "current")),
        ]

    @classmethod
    def from_registers(cls, registers: Sequence[int]) -> Status:
        """Decode the three input registers."""
        status, _, fault, echo, position, current = _unpack(registers)
        return cls(
            bool(status & ACT),
            bool(status & GTO),
            (status >> 4) & 3,
            (status >> 6) & 3,
            fault,
            echo,
            position,
            current,
        )

    @property
    def ready(self) -> bool:
        """Activated (gACT = 1, gSTA = 3) and without a fault that needs a reset."""
        return self.activated and self.state == ACTIVATION_COMPLETED and not self.major_fault

    @property
    def fault_code(self) -> int:
        """gFLT, the gripper's fault (the low nibble of FAULT STATUS)."""
        return self.fault & 0x0F

    @property
    def major_fault(self) -> bool:
        """A fault that only a reset clears (gFLT 0x0A-0x0F)."""
        return self.fault_code >= MAJOR_FAULT

    @property
    def object_detected(self) -> bool:
        """The fingers stopped on something (gOBJ 1 or 2)."""
        return self.object in (1, 2)

    @property
    def current_ma(self) -> float:
        """Motor current, mA (manual 4.4.6: 10 mA per count)."""
        return 10.0 * self.current


def fault_text(fault: int) -> str:
    """``0x0E overcurrent triggered``-style text of a FAULT STATUS byte."""
    code = fault & 0x0F
    text = FAULTS.get(code, "reserved fault code")
    controller = fault >> 4
    extra = f" (controller fault kFLT 0x{controller:X})" if controller else ""
    return f"0x{code:02X} {text}{extra}"


# --------------------------------------------------------------------------- model and units
@dataclass(frozen=True)
class GripperModel:
    """Stroke and the ranges of the SPEED and FORCE registers (manual, specifications)."""

    name: str
    stroke_m: float
    speed_m_s: tuple[float, float]
    force_n: tuple[float, float]


MODEL_2F85 = GripperModel("2F-85", 0.085, (0.020, 0.150), (20.0, 235.0))
MODEL_2F140 = GripperModel("2F-140", 0.140, (0.030, 0.250), (10.0, 125.0))
MODELS = (MODEL_2F85, MODEL_2F140)


def model_for_stroke(stroke_m: float) -> GripperModel:
    """Return the model with the nearest stroke, with the stroke set to ``stroke_m``."""
    if not (math.isfinite(stroke_m) and stroke_m > 0):
        raise ValueError(f"stroke must be > 0 m, got {stroke_m!r}")
    nearest = min(MODELS, key=lambda m: abs(m.stroke_m - stroke_m))
    return replace(nearest, stroke_m=float(stroke_m))


def register_value(register: int, span: tuple[float, float]) -> float:
    """Return the value of a 0..255 SPEED or FORCE register on a linear ``span``."""
    lo, hi = span
    return lo + _byte(register, "register") * (hi - lo) / 255.0


def register_at_most(value: float, span: tuple[float, float]) -> int:
    """Return the largest register whose value does not exceed ``value`` (0 below the span)."""
    lo, hi = span
    if not value >= lo:  # also NaN
        return 0
    r = min(255, math.floor((value - lo) * 255.0 / (hi - lo)))
    while r > 0 and register_value(r, span) > value:
        r -= 1
    while r < 255 and register_value(r + 1, span) <= value:
        r += 1
    return r


def gap_of_position(position: float, stroke_m: float) -> float:
    """Finger opening, m, of a POSITION count (0 open .. 255 closed)."""
    return stroke_m * (255.0 - position) / 255.0


def position_of_gap(gap_m: float, stroke_m: float) -> float:
    """Return the (fractional) POSITION count of an opening ``gap_m``."""
    return 255.0 * (1.0 - gap_m / stroke_m)


def travel_counts(limits: DriverLimits, stroke_m: float) -> tuple[int, int]:
    """``(lowest, highest)`` POSITION request within the driver's travel limits."""
    lowest = min(255, max(0, math.ceil(position_of_gap(limits.max_gap_m, stroke_m))))
    while lowest > 0 and gap_of_position(lowest - 1, stroke_m) <= limits.max_gap_m:
        lowest -= 1
    while lowest < 255 and gap_of_position(lowest, stroke_m) > limits.max_gap_m:
        lowest += 1
    highest = min(255, max(0, math.floor(position_of_gap(limits.min_gap_m, stroke_m))))
    while highest < 255 and gap_of_position(highest + 1, stroke_m) >= limits.min_gap_m:
        highest += 1
    while highest > 0 and gap_of_position(highest, stroke_m) < limits.min_gap_m:
        highest -= 1
    return lowest, highest


class PositionStreamer:
    """Closing velocity -> one position request per I/O cycle (module docstring).

    Parameters
    ----------
    model : GripperModel
        Stroke and register ranges.
    lookahead_s : float
        How far ahead of the measured position a request may lead, in seconds of motion
        (never less than one position count).
    """

    def __init__(self, model: GripperModel, lookahead_s: float) -> None:
        if not lookahead_s > 0:
            raise ValueError(f"lookahead_s must be > 0, got {lookahead_s!r}")
        self.model = model
        self.lookahead_s = float(lookahead_s)
        self._target = math.nan

    def reset(self, position: int) -> None:
        """Start from the measured ``position`` (after activation or a reconnection)."""
        self._target = float(position)

    def step(
        self, velocity_m_s: float, dt_s: float, position: int, limits: DriverLimits
    ) -> Request:
        """Return the request for this cycle.

        ``velocity_m_s`` is the closing velocity (positive closes), ``dt_s`` the time since
        the previous request, ``position`` the latest POSITION reading.
        """
        v = velocity_m_s if math.isfinite(velocity_m_s) else 0.0
        v = min(limits.max_speed_m_s, max(-limits.max_speed_m_s, v))
        lowest, highest = travel_counts(limits, self.model.stroke_m)
        if v == 0.0 or not math.isfinite(self._target):
            target = float(position)
        else:
            rate = v * 255.0 / self.model.stroke_m  # counts/s, positive closes
            lead = max(abs(rate) * self.lookahead_s, 1.0)
            # never behind the fingers in the commanded direction (a reversal acts at once);
            # within half a count the fraction is kept, so rounding does not ratchet
            base = max(self._target, position - 0.5) if v > 0 else min(self._target, position + 0.5)
            target = base + rate * max(0.0, dt_s)
            target = min(position + lead, max(position - lead, target))
        target = min(float(highest), max(float(lowest), target))
        self._target = target
        request = min(highest, max(lowest, math.floor(target + 0.5)))
        speed = abs(v) if v != 0.0 else limits.max_speed_m_s
        return Request(
            activate=True,
            go_to=True,
            position=request,
            speed=register_at_most(speed, self.model.speed_m_s),
            force=register_at_most(limits.max_force_n, self.model.force_n),
        )


# --------------------------------------------------------------------------- the I/O
@dataclass(frozen=True)
class RobotiqSettings:
    """Line, device and calibration settings of :class:`RobotiqGripper`."""

    port: str
    baud_rate: int = DEFAULT_BAUD_RATE
    slave_id: int = DEFAULT_SLAVE_ID
    stroke_m: float = 0.085
    current_to_force_n_per_ma: float = 0.1
    io_rate_hz: float = 100.0
    reconnect_s: float = 1.0
    reply_timeout_s: float = REPLY_TIMEOUT_S
    activation_timeout_s: float = ACTIVATION_TIMEOUT_S

    def __post_init__(self) -> None:
        if not self.port:
            raise ValueError("port must name the gripper's serial port")
        if not 1 <= self.slave_id <= 247:
            raise ValueError(f"slave_id must be in 1..247, got {self.slave_id!r}")
        if not self.baud_rate > 0:
            raise ValueError(f"baud_rate must be > 0, got {self.baud_rate!r}")
        for name in (
            "stroke_m",
            "io_rate_hz",
            "reconnect_s",
            "reply_timeout_s",
            "activation_timeout_s",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value!r}")
        if not (
            math.isfinite(self.current_to_force_n_per_ma) and self.current_to_force_n_per_ma >= 0
        ):
            raise ValueError("current_to_force_n_per_ma must be >= 0")


class PortLostError(Exception):
    """The serial port failed (unplugged adapter, closed pty)."""


class RobotiqGripper:
    """A Robotiq 2F on a serial port, driven from its own I/O thread.

    :meth:`command` only stores the velocity (no serial I/O in the caller's thread); the
    thread writes one position request and reads the status every ``1 / io_rate_hz``.
    It activates the gripper when it is not activated, resets it after a fault that
    needs a reset (every ``reconnect_s`` while the fault stays), and reopens the port
    every ``reconnect_s`` after a serial error or when no reply came for ``reconnect_s``
    (at least ten reply timeouts, so a short burst of bad replies keeps the port).
    A velocity older than the limits' ``watchdog_s`` counts as zero.

    Parameters
    ----------
    settings : RobotiqSettings
        Port, slave, stroke, calibration, rates.
    limits : callable
        Returns the driver's current :class:`DriverLimits` (read every cycle).
    log : callable, optional
        ``log(level, text)`` for events (level 20 info, 30 warning, 40 error).
    clock : callable
        Monotonic seconds.
    """

    def __init__(
        self,
        settings: RobotiqSettings,
        limits: Callable[[], DriverLimits],
        log: Callable[[int, str], None] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.settings = settings
        self.model = model_for_stroke(settings.stroke_m)
        self._limits = limits
        self._log = log or (lambda level, text: None)
        self._clock = clock
        self.period_s = 1.0 / settings.io_rate_hz
        self.streamer = PositionStreamer(self.model, LOOKAHEAD_CYCLES * self.period_s)
        self._client = None
        self._received = b""
        self._velocity = 0.0
        self._velocity_t = -math.inf
        self._readings: deque[tuple[float, float]] = deque()
        self._state: tuple[float, float, float] | None = None
        self._state_t = -math.inf
        self._lock = threading.Lock()
        self._next_open = -math.inf
        self._next_cycle = -math.inf
        self._last_request_t = math.nan
        self._phase_t = 0.0
        self._last_reply_t = -math.inf
        self._last_error_t = -math.inf
        self._open_t = -math.inf
        self.phase = "closed"  # closed, connected, activating, ready, fault
        self.port_state = "searching"  # searching, connected, lost
        self.reason = ""  # why the link was lost, or why the activation failed
        self.open_error = ""  # why the port cannot be opened
        self.status: Status | None = None
        self.last_request: Request | None = None
        self.transactions = 0
        self.crc_errors = 0
        self.timeouts = 0
        self.malformed_replies = 0
        self.exception_replies = 0
        self.opens = 0
        self.activations = 0
        self.fault_resets = 0
        self.faults = 0
        self.last_fault = ""
        self.last_error = ""
        self.cycle_rate_hz = 0.0
        self._cycle_t = math.nan
        self._thread = PollThread(self.poll, "robotiq_io", self.period_s)

    # --- the driver's side (any thread) -----------------------------------------------------
    def command(self, velocity_m_s: float) -> None:
        """Store the closing velocity, m/s, for the next cycle (no I/O here)."""
        self._velocity = float(velocity_m_s)
        self._velocity_t = self._clock()

    def state(self) -> tuple[float, float, float] | None:
        """Return ``(gap m, d(gap)/dt m/s, effort N)``, or None.

        None before the first reading, while the port is not open and when the newest reading is
        older than :data:`STALE_STATE_S`.
        """
        with self._lock:
            state, t = self._state, self._state_t
        if state is None or self._client is None or self._clock() - t > STALE_STATE_S:
            return None
        return state

    def age(self) -> float:
        """Seconds since the last status reading (inf before the first)."""
        return self._clock() - self._state_t

    def start(self) -> None:
        """Start the I/O thread."""
        self._thread.start()

    def close(self) -> None:
        """Stop the I/O thread, ask the fingers to stay where they are, close the port."""
        self._thread.stop()
        if self._client is not None:
            status = self.status
            if self.phase == "ready" and status is not None:
                hold = self.streamer.step(0.0, 0.0, status.position, self._limits())
                with contextlib.suppress(PortLostError):
                    self._write(hold)
            self._close_port()

    # --- the I/O thread ---------------------------------------------------------------------
    def poll(self, period_s: float) -> None:
        """One I/O cycle, then wait for the next (called by the I/O thread)."""
        now = self._clock()
        if math.isfinite(self._cycle_t) and now > self._cycle_t:
            rate = 1.0 / (now - self._cycle_t)
            self.cycle_rate_hz = (
                rate if self.cycle_rate_hz == 0.0 else 0.9 * self.cycle_rate_hz + 0.1 * rate
            )
        self._cycle_t = now
        try:
            self.cycle(now)
        except PortLostError as exc:
            self._lose(str(exc) or "serial error")
        except Exception as exc:  # the I/O thread must outlive a bug: report, reopen
            self._lose(f"unexpected error {exc!r}")
        self._next_cycle = max(self._next_cycle + period_s, now)
        wait = self._next_cycle - self._clock()
        if wait > 0:
            self._thread.stopping.wait(wait)

    def cycle(self, now: float) -> None:
        """Open, activate, stream or reset, as the phase asks (raises PortLostError)."""
        if self._client is None:
            if now >= self._next_open:
                self._open(now)
            return
        if self.phase == "connected":
            status = self._read()
            if status is None:
                pass
            elif status.ready:
                self._start_streaming(status, now)
            elif status.major_fault:
                self._enter_fault(status, now)
            else:
                self._activate(now)
        elif self.phase == "activating":
            status = self._read()
            if status is not None and status.ready:
                self._log(
                    20,
                    f"gripper activated ({self.model.name}, slave "
                    f"{self.settings.slave_id} on {self.settings.port})",
                )
                self._start_streaming(status, now)
            elif now - self._phase_t > self.settings.activation_timeout_s:
                self.reason = (
                    f"activation did not complete within {self.settings.activation_timeout_s:g} s"
                )
                self._log(40, self.reason)
                self._activate(now)
        elif self.phase == "fault":
            status = self._read()
            if status is not None and not status.major_fault:
                self._log(20, f"gripper fault {self.last_fault} cleared")
                self.phase = "connected"
            elif now - self._phase_t >= self.settings.reconnect_s:
                self.fault_resets += 1
                self._log(30, f"resetting the gripper after fault {self.last_fault}")
                self._activate(now)
        else:  # ready
            self._stream(now)
        self._check_silence(now)

    def _stream(self, now: float) -> None:
        status = self.status
        limits = self._limits()
        v = self._velocity if now - self._velocity_t <= limits.watchdog_s else 0.0
        dt = now - self._last_request_t if math.isfinite(self._last_request_t) else 0.0
        request = self.streamer.step(v, dt, status.position, limits)
        if self._write(request):
            self._last_request_t = now
        status = self._read()
        if status is None:
            return
        if status.major_fault:
            self._enter_fault(status, now)
        elif not status.ready:
            self._log(
                30,
                f"gripper not activated any more (gSTA {status.state}, "
                f"gACT {int(status.activated)}); activating",
            )
            self._activate(now)

    def _start_streaming(self, status: Status, now: float) -> None:
        self.streamer.reset(status.position)
        self._last_request_t = math.nan
        self.reason = ""
        self.phase = "ready"
        self._phase_t = now

    def _activate(self, now: float) -> None:
        """Activate: rACT = 0 (reset, clears the faults), then rACT = 1; gSTA = 3 is awaited."""
        self.activations += 1
        self.phase = "activating"
        self._phase_t = now
        self._write(Request())
        self._write(Request(activate=True))

    def _enter_fault(self, status: Status, now: float) -> None:
        if self.phase != "fault":
            self.faults += 1
            self.last_fault = fault_text(status.fault)
            self._log(
                40, f"gripper fault {self.last_fault}; resetting in {self.settings.reconnect_s:g} s"
            )
        self.phase = "fault"
        self._phase_t = now

    def _check_silence(self, now: float) -> None:
        """Close the port after no reply for ``reconnect_s``; it is reopened ``reconnect_s`` later.

        The port closes only after at least :data:`SILENT_REPLIES` reply timeouts as well.
        """
        since = max(self._last_reply_t, self._open_t)
        silence = max(self.settings.reconnect_s, SILENT_REPLIES * self.settings.reply_timeout_s)
        if now - since >= silence:
            raise PortLostError(
                f"no reply from slave {self.settings.slave_id} for "
                f"{now - since:.1f} s (last: {self.last_error or 'none'})"
            )

    # --- transactions -----------------------------------------------------------------------
    def _trace(self, sending: bool, data: bytes) -> bytes:
        if sending:
            self._received = b""
        else:
            self._received = bytes(data)
        return data

    def _transact(self, call):
        from pymodbus.exceptions import ConnectionException, ModbusException

        self._received = b""
        self.transactions += 1
        try:
            response = call(self._client)
        except ConnectionException:
            raise PortLostError("serial I/O failed (adapter unplugged or port closed)") from None
        except ModbusException as exc:
            self._failed(str(exc))
            return None
        except OSError as exc:
            raise PortLostError(exc.strerror or str(exc)) from None
        if response.isError():
            self.exception_replies += 1
            self._error(
                f"exception reply {getattr(response, 'exception_code', '?')} to "
                f"function {response.function_code & 0x7F}"
            )
            return None
        self._last_reply_t = self._clock()
        return response

    def _failed(self, text: str) -> None:
        from pymodbus.framer import FramerRTU

        data = self._received
        if not data:
            self.timeouts += 1
            self._error(f"no reply within {self.settings.reply_timeout_s * 1e3:.0f} ms")
        elif len(data) < 4 or not FramerRTU.check_CRC(data[:-2], int.from_bytes(data[-2:], "big")):
            self.crc_errors += 1
            self._error(f"reply with a bad CRC ({len(data)} bytes)")
        else:
            self.malformed_replies += 1
            self._error(f"unexpected reply ({text})")

    def _error(self, text: str) -> None:
        self.last_error = text
        self._last_error_t = self._clock()

    def _write(self, request: Request) -> bool:
        slave = self.settings.slave_id
        registers = request.registers()
        response = self._transact(
            lambda c: c.write_registers(OUTPUT_ADDRESS, registers, device_id=slave)
        )
        if response is None:
            return False
        self.last_request = request
        return True

    def _read(self) -> Status | None:
        slave = self.settings.slave_id
        response = self._transact(
            lambda c: c.read_holding_registers(INPUT_ADDRESS, count=REGISTER_COUNT, device_id=slave)
        )
        if response is None:
            return None
        try:
            status = Status.from_registers(response.registers)
        except ValueError as exc:
            self.malformed_replies += 1
            self._error(str(exc))
            return None
        self._update(status)
        return status

    def _update(self, status: Status) -> None:
        t = self._clock()
        gap = gap_of_position(status.position, self.model.stroke_m)
        readings = self._readings
        readings.append((t, gap))
        while len(readings) > 2 and t - readings[1][0] >= VELOCITY_WINDOW_S:
            readings.popleft()
        t0, gap0 = readings[0]
        velocity = (gap - gap0) / (t - t0) if t - t0 > 1e-6 else 0.0
        effort = self.settings.current_to_force_n_per_ma * status.current_ma
        with self._lock:
            self._state = (gap, velocity, effort)
            self._state_t = t
        self.status = status

    # --- the port ---------------------------------------------------------------------------
    def _open(self, now: float) -> None:
        from pymodbus.client import ModbusSerialClient

        s = self.settings
        client = ModbusSerialClient(
            s.port,
            baudrate=s.baud_rate,
            bytesize=8,
            parity="N",
            stopbits=1,
            timeout=s.reply_timeout_s,
            retries=0,
            trace_packet=self._trace,
        )
        if not client.connect():
            client.close()
            self.open_error = _why_not(s.port)
            self._next_open = now + s.reconnect_s
            return
        self._client = client
        self._open_t = now
        self._readings.clear()
        self.opens += 1
        self.port_state = "connected"
        self.reason = self.open_error = ""
        self.phase = "connected"
        self._log(20, f"opened {s.port} ({s.baud_rate} baud, slave {s.slave_id})")

    def _lose(self, reason: str) -> None:
        self._close_port()
        self.port_state = "lost"
        self.phase = "closed"
        self.reason = reason
        self.open_error = ""
        self._next_open = self._clock() + self.settings.reconnect_s
        self._log(
            40,
            f"gripper link on {self.settings.port} lost: {reason}; retrying every "
            f"{self.settings.reconnect_s:g} s",
        )

    def _close_port(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            with contextlib.suppress(OSError):
                client.close()

    # --- diagnostics ------------------------------------------------------------------------
    def health(self) -> tuple[int, str] | None:
        """``(level, message)`` for /diagnostics: 0 OK, 1 WARN, 2 ERROR."""
        s = self.settings
        if self._client is None:
            retry = f"retrying every {s.reconnect_s:g} s"
            if self.port_state == "lost":
                again = f"; reopening: {self.open_error}" if self.open_error else ""
                return 2, f"serial port {s.port} lost: {self.reason}{again}; {retry}"
            if not self.open_error:
                return 1, f"opening serial port {s.port}"
            return 2, f"serial port {s.port} cannot be opened: {self.open_error}; {retry}"
        status = self.status
        if self.phase == "fault" and status is not None:
            return 2, (
                f"gripper fault {fault_text(status.fault)}; resetting (rACT 0 -> 1) "
                f"every {s.reconnect_s:g} s, {self.fault_resets} resets so far"
            )
        if self.phase in ("connected", "activating"):
            if self.reason.startswith("activation did not"):
                return 2, f"{self.reason}; activating again"
            return 1, "activating the gripper (rACT 0 -> 1, waiting for gSTA = 3)"
        if status is not None and status.fault_code:
            return 1, f"gripper fault {fault_text(status.fault)}"
        if self._clock() - self._last_error_t < RECENT_ERRORS_S:
            return 1, (
                f"link errors: {self.crc_errors} CRC errors, {self.timeouts} "
                f"timeouts, {self.malformed_replies + self.exception_replies} other "
                f"(last: {self.last_error})"
            )
        limits = self._limits()
        if (
            limits.max_speed_m_s < self.model.speed_m_s[0]
            or limits.max_force_n < self.model.force_n[0]
        ):
            return 1, (
                f"limits below the {self.model.name}'s slowest speed "
                f"{self.model.speed_m_s[0]:g} m/s or smallest force "
                f"{self.model.force_n[0]:g} N: the fingers step at that speed, the "
                f"gripper's own force limit is its smallest"
            )
        return 0, f"streaming position requests to the {self.model.name}"

    def diagnostics(self) -> dict:
        """Key/values for /diagnostics."""
        status = self.status
        request = self.last_request
        values = {
            "port": self.settings.port,
            "port_state": self.port_state,
            "gripper_state": self.phase,
            "model": self.model.name,
            "slave_id": self.settings.slave_id,
            "port_opens": self.opens,
            "activations": self.activations,
            "faults": self.faults,
            "fault_resets": self.fault_resets,
            "last_fault": self.last_fault,
            "transactions": self.transactions,
            "crc_errors": self.crc_errors,
            "timeouts": self.timeouts,
            "malformed_replies": self.malformed_replies,
            "exception_replies": self.exception_replies,
            "io_rate_hz": round(self.cycle_rate_hz, 1),
            "last_error": self.last_error,
        }
        if status is not None:
            values.update(
                {
                    "fault": fault_text(status.fault),
                    "object": OBJECT_STATUS[status.object],
                    "object_detected": status.object_detected,
                    "activation": GRIPPER_STATE[status.state],
                    "position": status.position,
                    "position_request_echo": status.position_echo,
                    "current_ma": status.current_ma,
                }
            )
        if request is not None:
            values.update(
                {
                    "position_request": request.position,
                    "speed_register": request.speed,
                    "force_register": request.force,
                    "speed_limit_m_s": register_value(request.speed, self.model.speed_m_s),
                    "force_limit_n": register_value(request.force, self.model.force_n),
                }
            )
        return values


def _why_not(port: str) -> str:
    import os

    if not os.path.exists(port):
        return "no such device"
    if not os.access(port, os.R_OK | os.W_OK):
        return "permission denied (is the user in the dialout group?)"
    return "busy or not a serial port"
