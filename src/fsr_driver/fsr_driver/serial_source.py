r"""FSR readings from a generic ADC that prints one reading per line on a serial port.

Any microcontroller or USB ADC that writes text lines works (``/dev/ttyUSB0``,
``/dev/ttyACM0``, a pseudo-terminal). Accepted lines (ASCII, ``\n`` or ``\r\n``):

=============================  ==================================================
``1.234``                      one number: a reading of the configured ``kind``
``123.4,1.234``                device time (s) and reading; the separator may be
                               ``,`` ``;`` tab or spaces
``t=123.4 v=1.234``            key=value pairs separated by spaces, ``,`` or ``;``:
                               ``t``/``time`` device time, s; exactly one of
                               ``v``/``voltage`` (V), ``r``/``ratio`` (V / supply)
                               or ``adc``/``code`` (integer code of an
                               ``adc_bits`` ADC, read as a ratio)
``# anything``, empty line     ignored
=============================  ==================================================

Everything else (text, several readings, NaN, a reading outside its span by more than
5 %, a line longer than :data:`MAX_LINE_BYTES`, bytes that are not ASCII) is counted as
malformed and skipped; the source never raises on input. Readings are calibrated with a
:class:`fsr_driver.calibration.Calibration` (ratio and voltage readings are converted with
its ``supply_v``).

The port is opened with pyserial when it is installed (baud rate, raw 8N1) and otherwise
with ``os.open`` and ``termios`` (raw mode, baud rate); bytes are read with ``select`` and
``os.read`` in both cases. A read error or hang-up (unplugged adapter) closes the port,
turns :meth:`SerialForceSource.status` to ERROR and stops the samples; the port is
reopened every ``retry_s`` seconds.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import select
import termios
import time
import tty
from collections.abc import Callable
from dataclasses import dataclass

from fsr_driver.calibration import (
    INPUT_KINDS,
    CalibratedStream,
    Calibration,
    CalibrationError,
    ForceSample,
)
from grasp_common.threads import PollThread

MAX_LINE_BYTES = 256
SPAN_MARGIN = 0.05
_KEYS = {
    "t": "t",
    "time": "t",
    "v": "voltage",
    "voltage": "voltage",
    "r": "ratio",
    "ratio": "ratio",
    "adc": "adc",
    "code": "adc",
}
_SPLIT = re.compile(r"[,;\s]+")


class MalformedLineError(ValueError):
    """A line that is not one of the accepted formats."""


@dataclass(frozen=True)
class ParsedLine:
    """One reading from a line: value in ``kind`` units and the device time, if given."""

    value: float
    kind: str
    t_device: float | None = None


def _number(text: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise MalformedLineError(f"{what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise MalformedLineError(f"{what} {text!r} is not finite")
    return value


def parse_line(
    line: str, kind: str = "voltage", supply_v: float = 5.0, adc_bits: int = 10
) -> ParsedLine | None:
    """Parse one line (module table); None for comments and blank lines.

    Raises
    ------
    MalformedLineError
        The line is none of the accepted formats or its reading is out of span.
    """
    text = line.strip()
    if not text or text.startswith("#"):
        return None
    fields = [f for f in _SPLIT.split(text) if f]
    t_device = None
    if "=" in text:
        values: dict[str, float] = {}
        for f in fields:
            key, sep, val = f.partition("=")
            name = _KEYS.get(key.lower())
            if not sep or name is None:
                raise MalformedLineError(f"unknown field {f!r}")
            if name in values:
                raise MalformedLineError(f"field {key!r} given twice")
            values[name] = _number(val, key)
        t_device = values.pop("t", None)
        if len(values) != 1:
            raise MalformedLineError("a line needs exactly one of v=, r= or adc=")
        ((name, value),) = values.items()
        if name == "adc":
            top = (1 << adc_bits) - 1
            if value != int(value) or not 0 <= value <= top:
                raise MalformedLineError(f"adc code {value:g} is not an integer in 0..{top}")
            name, value = "ratio", value / top
        kind = name
    elif len(fields) == 1:
        value = _number(fields[0], "reading")
    elif len(fields) == 2:
        t_device = _number(fields[0], "time")
        value = _number(fields[1], "reading")
    else:
        raise MalformedLineError(
            f"{len(fields)} fields; expected a reading, 'time,reading' or key=value pairs"
        )
    rail = supply_v if kind == "voltage" else 1.0
    if not -SPAN_MARGIN * rail <= value <= (1 + SPAN_MARGIN) * rail:
        raise MalformedLineError(f"{kind} {value:g} is outside 0..{rail:g}")
    return ParsedLine(value, kind, t_device)


class LineParser:
    """Bytes as they arrive -> parsed readings; counts what it skips.

    Parameters
    ----------
    kind : str
        Kind of bare numbers (``voltage`` or ``ratio``).
    supply_v, adc_bits : float, int
        Span of voltages and of ``adc=`` codes.
    """

    def __init__(self, kind: str = "voltage", supply_v: float = 5.0, adc_bits: int = 10) -> None:
        if kind not in INPUT_KINDS:
            raise ValueError(f"kind must be one of {', '.join(INPUT_KINDS)}, got {kind!r}")
        if not 1 <= adc_bits <= 32:
            raise ValueError(f"adc_bits must be in 1..32, got {adc_bits!r}")
        self.kind = kind
        self.supply_v = supply_v
        self.adc_bits = adc_bits
        self._buffer = bytearray()
        self._overlong = False
        self.lines = 0
        self.parsed = 0
        self.ignored = 0
        self.malformed = 0
        self.last_error = ""

    def reset(self) -> None:
        """Drop a partial line (after the port was reopened)."""
        self._buffer.clear()
        self._overlong = False

    def feed(self, data: bytes) -> list[ParsedLine]:
        """Consume bytes; return the readings of the lines they complete."""
        self._buffer.extend(data)
        out: list[ParsedLine] = []
        while True:
            end = self._buffer.find(b"\n")
            if end < 0:
                if len(self._buffer) > MAX_LINE_BYTES:
                    self._buffer.clear()
                    self._overlong = True
                break
            raw = bytes(self._buffer[:end])
            del self._buffer[: end + 1]
            self.lines += 1
            if self._overlong or len(raw) > MAX_LINE_BYTES:
                self._overlong = False
                self._bad(f"line longer than {MAX_LINE_BYTES} bytes")
                continue
            try:
                parsed = parse_line(raw.decode("ascii"), self.kind, self.supply_v, self.adc_bits)
            except UnicodeDecodeError:
                self._bad("bytes that are not ASCII")
                continue
            except MalformedLineError as exc:
                self._bad(str(exc))
                continue
            if parsed is None:
                self.ignored += 1
                continue
            self.parsed += 1
            out.append(parsed)
        return out

    def _bad(self, reason: str) -> None:
        self.malformed += 1
        self.last_error = reason


class PortHandle:
    """An open serial port: its non-blocking descriptor and how to close it."""

    def __init__(self, fd: int, closer: Callable[[], None]) -> None:
        self.fd = fd
        self._closer = closer

    def close(self) -> None:
        """Close the port; never raises (the device may be gone)."""
        with contextlib.suppress(OSError):
            self._closer()


def open_port(path: str, baudrate: int) -> PortHandle:
    """Open ``path`` non-blocking and raw at ``baudrate``; OSError on failure.

    Uses pyserial when installed, otherwise ``os.open`` and ``termios``.
    """
    try:
        import serial
    except ImportError:
        serial = None
    if serial is not None:
        try:
            port = serial.Serial(path, baudrate=baudrate, timeout=0, exclusive=True)
        except (serial.SerialException, ValueError) as exc:
            raise OSError(getattr(exc, "errno", None) or 5, str(exc)) from None
        os.set_blocking(port.fileno(), False)
        return PortHandle(port.fileno(), port.close)
    fd = os.open(path, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)
    try:
        if os.isatty(fd):
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            speed = getattr(termios, f"B{baudrate}", None)
            if speed is None:
                raise OSError(22, f"baud rate {baudrate} is not supported without pyserial")
            attrs[4] = attrs[5] = speed
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
    except (OSError, termios.error) as exc:
        os.close(fd)
        raise OSError(22, f"cannot configure {path} ({exc})") from None
    return PortHandle(fd, lambda: os.close(fd))


class SerialForceSource:
    """FSR force from a line-printing ADC on a serial port (the ``serial`` source).

    Parameters
    ----------
    port : str
        Device path, e.g. ``/dev/ttyUSB0`` or ``/dev/serial/by-id/...``.
    calibration : Calibration
        Curve for the readings (:func:`fsr_driver.calibration.nominal` or a fitted file).
    kind : str
        Kind of bare-number readings: ``voltage`` or ``ratio``.
    baudrate : int
        Line speed (ignored by pseudo-terminals and USB CDC devices).
    adc_bits : int
        Resolution of ``adc=`` codes.
    stale_after_s : float
        :meth:`sample` gives None once the newest reading is older than this.
    retry_s : float
        Seconds between attempts to (re)open the port.
    """

    name = "serial"

    def __init__(
        self,
        port: str,
        calibration: Calibration,
        kind: str = "voltage",
        baudrate: int = 115200,
        adc_bits: int = 10,
        stale_after_s: float = 0.1,
        retry_s: float = 1.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not port:
            raise CalibrationError("the serial source needs a port path")
        if not retry_s > 0:
            raise ValueError(f"retry_s must be > 0, got {retry_s!r}")
        self.port = port
        self.baudrate = int(baudrate)
        self.parser = LineParser(kind, calibration.supply_v, adc_bits)
        self.stream = CalibratedStream(calibration, kind, stale_after_s)
        self.retry_s = float(retry_s)
        self._clock = clock
        self._port: PortHandle | None = None
        self._next_try = float("-inf")
        self.state = "searching"
        self.reason = "not opened yet"
        self.opens = 0
        self._reader = PollThread(self.poll, "fsr_serial")

    # --- reading -----------------------------------------------------------------------------
    def poll(self, timeout_s: float = 0.1) -> list[ForceSample]:
        """(Re)open the port when due, read what arrives within ``timeout_s``, calibrate."""
        now = self._clock()
        if self._port is None:
            if now < self._next_try:
                self._reader.stopping.wait(min(timeout_s, self._next_try - now))
                return []
            try:
                self._port = open_port(self.port, self.baudrate)
            except OSError as exc:
                self.reason = exc.strerror or str(exc)
                self._next_try = now + self.retry_s
                return []
            self.state = "connected"
            self.reason = ""
            self.opens += 1
            self.parser.reset()
        try:
            ready, _, _ = select.select([self._port.fd], [], [], timeout_s)
            if not ready:
                return []
            data = os.read(self._port.fd, 4096)
            if not data:
                raise OSError(5, "end of file (port hung up)")
        except OSError as exc:
            self._lose(exc.strerror or str(exc))
            return []
        t = self._clock()
        return [self.stream.push(p.value, t, p.t_device, p.kind) for p in self.parser.feed(data)]

    def _lose(self, reason: str) -> None:
        if self._port is not None:
            self._port.close()
        self._port = None
        self.state = "lost"
        self.reason = reason
        self._next_try = self._clock() + self.retry_s
        self.stream.invalidate()

    def start(self) -> None:
        """Read in a daemon thread until :meth:`close`."""
        self._reader.start()

    def close(self) -> None:
        """Stop the thread and close the port."""
        self._reader.stop()
        if self._port is not None:
            self._port.close()
            self._port = None

    # --- the driver's interface -------------------------------------------------------------
    def sample(self, now_ns: int | None = None) -> float | None:
        """Newest force, N, or None when there is none fresher than ``stale_after_s``.

        Staleness is judged on the source's monotonic clock; ``now_ns`` (the node clock,
        possibly simulated) is accepted for the driver interface and not used.
        """
        s = self.stream.latest(self._clock())
        return None if s is None else s.force_n

    def drain(self) -> list[ForceSample]:
        """Every calibrated reading since the last call (to publish each one)."""
        return self.stream.drain()

    def status(self) -> tuple[int, str]:
        """``(level, message)``: ERROR while the port is closed, WARN on malformed lines."""
        if self.state != "connected":
            verb = "cannot be opened" if self.state == "searching" else "lost"
            return (
                2,
                f"serial port {self.port} {verb}: {self.reason}; retrying every {self.retry_s:g} s",
            )
        if self.parser.parsed == 0:
            return 1, f"serial port {self.port} open, no reading yet"
        if self.parser.malformed:
            return 1, (
                f"{self.parser.malformed} malformed lines skipped (last: {self.parser.last_error})"
            )
        return 0, f"reading {self.port}"

    def describe(self) -> dict:
        """Key/values for ``/diagnostics``."""
        p, s = self.parser, self.stream
        return {
            "port": self.port,
            "port_state": self.state,
            "port_opens": self.opens,
            "lines": p.lines,
            "readings": p.parsed,
            "malformed_lines": p.malformed,
            "ignored_lines": p.ignored,
            "saturated_samples": s.saturated,
            "out_of_calibrated_range": s.out_of_range,
            "calibration": s.calibration.source or s.calibration.model,
        }
